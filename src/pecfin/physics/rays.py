"""The fin flexible in two directions, on the compiled path (docs/model.md §12.9).

The part of kind ``PART_RAYS`` (:mod:`pecfin.physics.layout`): m rays across the chord, each a
chain of n segments as today's fin (docs/model.md §5) rowed by the one servo at the root and
moving in its own horizontal plane, so the body stays planar and the fin is m n bodies. Ray j
is a chain of its own: its strip's structural mass and its share of the sectional added mass
in its segments' inertia, its strip's blade elements (Eqs. 15-23 with the strip width b_j as
chord) and its share of the spanwise joints (Eq. 24). What couples the rays is linear in the
small chordwise deflection (§12.1): the plate's chordwise-bending and twist energy (Eqs. P5-P6)
on the angles relative to the servo arm, and the part of the sectional added mass that moves
the rays apart, (A - diag(A 1)) on the deflection rates (Eqs. P7-P8), a constant inertia.
With ``chord_rigid`` the rays share one chain's state (a constraint): the fin is the chain.
"""
import numpy as np

from pecfin._jit import jit_inline
from pecfin.physics import chain as C
from pecfin.physics.chain import strip_loads, twist_row
from pecfin.physics.joints import joint_torque
from pecfin.physics.layout import DIAG, PART


@jit_inline
def ray_deflections(w, y, p, a, th0):
    """The small deflection of every ray at its segments' midpoints relative to the servo arm,
    w_ji = l (sum_{k<i} vartheta_jk + vartheta_ji / 2), vartheta = theta - theta_0, into w
    (m n), ray-major (Eq. P1's node map at the midpoints)."""
    m, N = int(p[a + PART.rays]), int(p[a + PART.n])
    ns, th_at, l = N // m, int(p[a + PART.theta_at]), p[a + PART.seg_len]
    for j in range(m):
        s = 0.0
        for i in range(ns):
            d = y[th_at + j * ns + i] - th0
            w[j * ns + i] = l * (s + 0.5 * d)
            s += d


@jit_inline
def chordwise_slope(w, j, i, ns, p, a, m):
    """dw/dz at ray j, segment i [-]: the central difference of :func:`ray_deflections` across
    the rays (one-sided at the edge rays), z_j from ``ray_height``."""
    z_at = int(p[a + PART.ray_height])
    lo, hi = max(j - 1, 0), min(j + 1, m - 1)
    return (w[hi * ns + i] - w[lo * ns + i]) / (p[z_at + hi] - p[z_at + lo])


@jit_inline
def rays_contribution(W, Mc, y, p, a, th0, thd0, u, v, r, rho, diag):
    """The two-direction fin's compact mass matrix Mc (lower triangle) and generalised forces
    W[QC] (coupled formulation; the body's three columns, then the rays' joint rates, ray by
    ray), as :func:`pecfin.physics.dynamics.chain_contribution` writes a chain's. Adds the
    fin's fluid force, moment and powers to ``diag``, and the vertical force of the strips'
    tilted surface with its roll and pitch moments (docs/model.md §12.9)."""
    m, N = int(p[a + PART.rays]), int(p[a + PART.n])
    rigid = p[a + PART.chord_rigid] == 1.0
    ns = N if rigid else N // m
    th_at, om_at = int(p[a + PART.theta_at]), int(p[a + PART.omega_at])
    ks_at, kd_at = int(p[a + PART.K_S]), int(p[a + PART.K_D])
    cmu, smu, sigma, l = (p[a + PART.mount_cos], p[a + PART.mount_sin], p[a + PART.sigma],
                          p[a + PART.seg_len])
    b_at, z_at, in_at = int(p[a + PART.ray_width]), int(p[a + PART.ray_height]), \
        int(p[a + PART.ray_inertia])
    nb = 3
    Mc[:, :] = 0.0
    W[C.QC, :] = 0.0
    w = np.zeros(ns * m)
    servo_power = 0.0                          # the servo's power into this fin, every ray
    if not rigid:
        ray_deflections(w, y, p, a, th0)
    for j in range(m):
        sj = 0 if rigid else j * ns            # ray j's angles in the state, columns in Mc
        m1, m2, kc, ki = p[in_at + 4 * j], p[in_at + 4 * j + 1], p[in_at + 4 * j + 2], \
            p[in_at + 4 * j + 3]
        zj = p[z_at + j]
        ax, ay = p[a + PART.mount_x], p[a + PART.mount_y]
        for i in range(ns):
            e1x, e1y, e2x, e2y = C.store_frame(W, i, y[th_at + sj + i], cmu, smu, sigma, ax, ay)
            ax += l * e1x
            ay += l * e1y
        for i in range(ns):
            e1x, e1y, e2x, e2y = W[C.E1X, i], W[C.E1Y, i], W[C.E2X, i], W[C.E2Y, i]
            omi = y[om_at + sj + i]
            for c in range(3):
                W[C.G1, c], W[C.G2, c], W[C.GW, c] = 0.0, 0.0, 0.0
            for c in range(nb + sj, nb + sj + i + 1):
                W[C.G1, c], W[C.G2, c], W[C.GW, c] = 0.0, 0.0, 0.0
            P1, P2, Sc, Ss = twist_row(W, i, y, om_at + sj, l, sigma, nb + sj)
            W[C.GW, nb + sj + i] = sigma
            fx0, fy0 = diag[DIAG.fin_fx], diag[DIAG.fin_fy]
            f1, f2, mh, W1, W2, W3, j1r, j2r = strip_loads(W, i, p, a, omi, u, v, r, rho, False,
                                                           diag, P1, P2, Sc, Ss,
                                                           p[b_at + j], m1, m2, kc)
            W[C.G1, 0], W[C.G1, 1], W[C.G1, 2] = e1x, e1y, j1r
            W[C.G2, 0], W[C.G2, 1], W[C.G2, 2] = e2x, e2y, j2r
            W[C.GW, 2] = 1.0
            # the strip's surface tilts by dw/dz: its normal force has a vertical part
            # (diagnostic, the body stays planar); the horizontal force acts at height z_j
            g = 0.0 if rigid or m < 2 else chordwise_slope(w, j, i, ns, p, a, m)
            fz = -g * f2
            fxs, fys = diag[DIAG.fin_fx] - fx0, diag[DIAG.fin_fy] - fy0
            xm, ym = W[C.PX, i] + 0.5 * l * e1x, W[C.PY, i] + 0.5 * l * e1y
            diag[DIAG.fin_fz] += fz
            diag[DIAG.fin_mx] += ym * fz - zj * fys
            diag[DIAG.fin_my] += zj * fxs - xm * fz
            kk = 3 + i + 1                                    # body columns, ray's own columns
            for q in range(kk):
                c = q if q < 3 else nb + sj + q - 3
                g1a, g2a, gwa = W[C.G1, c], W[C.G2, c], W[C.GW, c]
                W[C.QC, c] += g1a * (f1 - W1) + g2a * (f2 - W2) + gwa * (mh - W3)
                for q2 in range(q + 1):                       # lower triangle (Cholesky)
                    b = q2 if q2 < 3 else nb + sj + q2 - 3
                    g1b, g2b, gwb = W[C.G1, b], W[C.G2, b], W[C.GW, b]
                    Mc[c, b] += (m1 * g1a * g1b + m2 * g2a * g2b
                                 + kc * (g2a * gwb + gwa * g2b) + ki * gwa * gwb)
        # ray j's spanwise joints, Eq. (24), with its strip's share of EI and b
        prev, prevd = th0, thd0
        for i in range(ns):
            q = sj + i
            tau, diss = joint_torque(y[th_at + q], prev, y[om_at + q], prevd,
                                     p[ks_at + j * ns + i], p[kd_at + j * ns + i])
            W[C.QC, nb + q] -= tau
            if i > 0:
                W[C.QC, nb + q - 1] += tau
            else:
                servo_power -= tau * thd0      # the servo's torque on ray j, M_1 = -tau_1
            diag[DIAG.p_diss] += diss
            prev, prevd = y[th_at + q], y[om_at + q]
    if not rigid:
        servo_power += plate_coupling(W, Mc, y, p, a, th0, thd0, N, nb)
    diag[DIAG.p_servo] += servo_power
    diag[DIAG.p_servo_positive] += max(servo_power, 0.0)   # a servo recovers no energy


@jit_inline
def plate_coupling(W, Mc, y, p, a, th0, thd0, N, nb):
    """What couples the rays (docs/model.md §12.9): the plate's chordwise-bending and twist
    stiffness K on vartheta = theta - theta_0 (Eqs. P5-P6), Q -= K vartheta, whose reaction on
    the servo arm, -1^T K vartheta, is part of the servo's torque; and the constant added
    inertia (A - diag(A 1)) (x) M_s on the rays' rates (Eqs. P7-P8), no velocity terms.
    Returns the servo's power into the chordwise springs [W]."""
    th_at = int(p[a + PART.theta_at])
    K_at, M_at = int(p[a + PART.plate_K]), int(p[a + PART.plate_M])
    reaction = 0.0
    for q in range(N):
        s = 0.0
        for q2 in range(N):
            s += p[K_at + q * N + q2] * (y[th_at + q2] - th0)
        W[C.QC, nb + q] -= s
        reaction += s
        for q2 in range(q + 1):
            Mc[nb + q, nb + q2] += p[M_at + q * N + q2]
    return -reaction * thd0
