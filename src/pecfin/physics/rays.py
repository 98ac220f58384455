"""The fin flexible in two directions, on the compiled path (docs/model.md §12.8).

The part of kind ``PART_RAYS`` (:mod:`pecfin.physics.layout`): m rays across the chord, each a
chain of n segments as today's fin (docs/model.md §5) rowed by the one servo at the root and
moving in its own horizontal plane, so the body stays planar and the fin is m n bodies. Ray j
is a chain of its own: its strip's structural mass in its segments' inertia, its strip's blade
elements (Eqs. 15-23 with the strip width b_j as chord) and its share of the spanwise joints
(Eq. 24). Two things couple the rays. The water's sectional added mass A (Eq. P8) couples the
segments of one span station through their normal velocities, each segment obeying
Kirchhoff's equations with the momentum of the whole section (exact at any amplitude). The
plate's chordwise-bending and twist energy (Eqs. P5-P6) acts on the angles relative to the
servo arm, linear in the small chordwise deflection (§12.1).
With ``chord_rigid`` the rays share one chain's state (a constraint): the fin is the chain.
"""
import numpy as np

from pecfin._jit import jit, jit_inline
from pecfin.physics import chain as C
from pecfin.physics.chain import strip_loads, twist_bias, twist_row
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


@jit
def rays_contribution(W, Mc, y, p, a, th0, thd0, u, v, r, rho, diag):
    """The two-direction fin's compact mass matrix Mc (lower triangle) and generalised forces
    W[QC] (coupled formulation; the body's three columns, then the rays' joint rates, ray by
    ray), as :func:`pecfin.physics.dynamics.chain_contribution` writes a chain's. Adds the
    fin's fluid force, moment and powers to ``diag``, and the vertical force of the strips'
    tilted surface with its roll and pitch moments (docs/model.md §12.8)."""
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
    Wr = np.zeros((m, C.N_ROWS, W.shape[1]))   # each ray's frames and twist rows
    tw = np.empty((m, 4))                      # each ray's segment twist (a1, a2, w) and b2
    w = np.zeros(ns * m)
    servo_power = 0.0                          # the servo's power into this fin, every ray
    if not rigid:
        ray_deflections(w, y, p, a, th0)
    for j in range(m):
        sj = 0 if rigid else j * ns
        ax, ay = p[a + PART.mount_x], p[a + PART.mount_y]
        for i in range(ns):
            e1x, e1y, e2x, e2y = C.store_frame(Wr[j], i, y[th_at + sj + i], cmu, smu, sigma,
                                               ax, ay)
            ax += l * e1x
            ay += l * e1y
    for i in range(ns):
        for j in range(m):
            sj = 0 if rigid else j * ns        # ray j's angles in the state, columns in Mc
            ray_segment(Wr[j], Mc, tw, j, i, sj, y, p, a, u, v, r, rho, diag, w, rigid, m, ns,
                        nb, p[b_at + j], p[z_at + j], p[in_at + 4 * j], p[in_at + 4 * j + 1],
                        p[in_at + 4 * j + 2], p[in_at + 4 * j + 3])
        sectional_added_mass(W, Mc, Wr, tw, i, p, a, m, ns, nb, rigid, l)
    for j in range(m):
        sj = 0 if rigid else j * ns
        for c in range(nb + ns * m if not rigid else nb + ns):
            W[C.QC, c] += Wr[j, C.QC, c]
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
        servo_power += plate_coupling(W, y, p, a, th0, thd0, N, nb)
    diag[DIAG.p_servo] += servo_power
    diag[DIAG.p_servo_positive] += max(servo_power, 0.0)   # a servo recovers no energy


@jit_inline
def ray_segment(Wj, Mc, tw, j, i, sj, y, p, a, u, v, r, rho, diag, w, rigid, m, ns, nb, width,
                zj, m1, m2, kc, ki):
    """Segment i of ray j: its twist rows (in Wj's rows G1, G2, GW), its strip's blade
    elements and structural inertia into Wj[QC] and Mc, as a chain's segment (Eqs. 15-23,
    D7, D13), its twist and bias b2 into tw[j], and the vertical force of the tilted strip."""
    sigma, l, om_at = p[a + PART.sigma], p[a + PART.seg_len], int(p[a + PART.omega_at])
    e1x, e1y, e2x, e2y = Wj[C.E1X, i], Wj[C.E1Y, i], Wj[C.E2X, i], Wj[C.E2Y, i]
    omi = y[om_at + sj + i]
    for c in range(3):
        Wj[C.G1, c], Wj[C.G2, c], Wj[C.GW, c] = 0.0, 0.0, 0.0
    for c in range(nb + sj, nb + sj + i + 1):
        Wj[C.G1, c], Wj[C.G2, c], Wj[C.GW, c] = 0.0, 0.0, 0.0
    P1, P2, Sc, Ss = twist_row(Wj, i, y, om_at + sj, l, sigma, nb + sj)
    Wj[C.GW, nb + sj + i] = sigma
    fx0, fy0 = diag[DIAG.fin_fx], diag[DIAG.fin_fy]
    f1, f2, mh, W1, W2, W3, j1r, j2r = strip_loads(Wj, i, p, a, omi, u, v, r, rho, False, diag,
                                                   P1, P2, Sc, Ss, width, m1, m2, kc)
    Wj[C.G1, 0], Wj[C.G1, 1], Wj[C.G1, 2] = e1x, e1y, j1r
    Wj[C.G2, 0], Wj[C.G2, 1], Wj[C.G2, 2] = e2x, e2y, j2r
    Wj[C.GW, 2] = 1.0
    a1 = e1x * u + e1y * v + j1r * r + P1      # the twist relative to the water (D14)
    a2 = e2x * u + e2y * v + j2r * r + P2
    _, b2 = twist_bias(a1, a2, omi, r, P1, P2, Sc, Ss, sigma)
    tw[j, 0], tw[j, 1], tw[j, 2], tw[j, 3] = a1, a2, r + sigma * omi, b2
    # the strip's surface tilts by dw/dz: its normal force has a vertical part (diagnostic,
    # the body stays planar); the horizontal force acts at the ray's height z_j
    g = 0.0 if rigid or m < 2 else chordwise_slope(w, j, i, ns, p, a, m)
    fz = -g * f2
    fxs, fys = diag[DIAG.fin_fx] - fx0, diag[DIAG.fin_fy] - fy0
    xm, ym = Wj[C.PX, i] + 0.5 * l * e1x, Wj[C.PY, i] + 0.5 * l * e1y
    diag[DIAG.fin_fz] += fz
    diag[DIAG.fin_mx] += ym * fz - zj * fys
    diag[DIAG.fin_my] += zj * fxs - xm * fz
    kk = 3 + i + 1                                    # body columns, ray's own columns
    for q in range(kk):
        c = q if q < 3 else nb + sj + q - 3
        g1a, g2a, gwa = Wj[C.G1, c], Wj[C.G2, c], Wj[C.GW, c]
        Wj[C.QC, c] += g1a * (f1 - W1) + g2a * (f2 - W2) + gwa * (mh - W3)
        for q2 in range(q + 1):                       # lower triangle (Cholesky)
            b = q2 if q2 < 3 else nb + sj + q2 - 3
            g1b, g2b, gwb = Wj[C.G1, b], Wj[C.G2, b], Wj[C.GW, b]
            Mc[c, b] += (m1 * g1a * g1b + m2 * g2a * g2b
                         + kc * (g2a * gwb + gwa * g2b) + ki * gwa * gwb)


@jit_inline
def sectional_added_mass(W, Mc, Wr, tw, i, p, a, m, ns, nb, rigid, l):
    """The fluid's inertia on the rays' segments i (Eq. P8, docs/model.md §12.8): kinetic energy
    T_i = 1/2 sum_jk A_jk int_0^l v_j v_k dxi of the normal velocities v_j = a2_j + xi w_j,
    A the sectional added mass [kg/m]. T_i depends on the segments' twists alone, so each
    segment obeys Kirchhoff's equations with the momentum mu_j = dT_i/dxi_j: into Mc the
    inertia sum_jk A_jk [l g2_j g2_k + l^2/2 (g2_j gw_k + gw_j g2_k) + l^3/3 gw_j gw_k], into
    W[QC] -g_j . (-w_j mu2_j, dmu2_j, dmuw_j + a1_j mu2_j), dmu the momentum's rate at zero
    acceleration (the twist biases b2_k). One ray: today's strip added mass (D13)."""
    A_at = int(p[a + PART.plate_A])
    for j in range(m):
        mu2, d2, dw = 0.0, 0.0, 0.0
        for k in range(m):
            Ajk = p[A_at + j * m + k]
            mu2 += Ajk * (l * tw[k, 1] + 0.5 * l * l * tw[k, 2])
            d2 += Ajk * l * tw[k, 3]
            dw += Ajk * 0.5 * l * l * tw[k, 3]
        F1, F2, F3 = -tw[j, 2] * mu2, d2, dw + tw[j, 0] * mu2
        sj = 0 if rigid else j * ns
        for q in range(3 + i + 1):
            c = q if q < 3 else nb + sj + q - 3
            W[C.QC, c] -= Wr[j, C.G1, c] * F1 + Wr[j, C.G2, c] * F2 + Wr[j, C.GW, c] * F3
            for k in range(m):
                Ajk = p[A_at + j * m + k]
                sk = 0 if rigid else k * ns
                for q2 in range(3 + i + 1):
                    b = q2 if q2 < 3 else nb + sk + q2 - 3
                    if b > c:
                        continue                      # lower triangle (Cholesky)
                    g2a, gwa = Wr[j, C.G2, c], Wr[j, C.GW, c]
                    g2b, gwb = Wr[k, C.G2, b], Wr[k, C.GW, b]
                    Mc[c, b] += Ajk * (l * g2a * g2b + 0.5 * l * l * (g2a * gwb + gwa * g2b)
                                       + l * l * l / 3.0 * gwa * gwb)


@jit_inline
def plate_coupling(W, y, p, a, th0, thd0, N, nb):
    """The plate's chordwise-bending and twist stiffness on vartheta = theta - theta_0
    (Eqs. P5-P6, docs/model.md §12.8): Q -= K vartheta with K = K_chord + K_twist of
    :func:`pecfin.physics.plate.stiffness_matrix`, applied in O(m n) without forming K:
    K_chord vartheta = D2 C^T (h_z w_k C vartheta), C vartheta the inner rays' chordwise
    curvature plus nu12 their hinge curvature at the nodes (the node deflections a running
    sum, C^T a running sum back), K_twist from the neighbouring rays' slope differences. The
    reaction -1^T K vartheta on the servo arm is part of the servo's torque. Returns the
    servo's power into the chordwise springs [W]."""
    m, th_at = int(p[a + PART.rays]), int(p[a + PART.theta_at])
    ns, l = N // m, p[a + PART.seg_len]
    D2, nu, D66 = p[a + PART.plate_D2], p[a + PART.plate_nu12], p[a + PART.plate_D66]
    hz = p[a + PART.chord] / (m - 1) if m > 1 else 1.0
    F = np.zeros(N)                            # K vartheta
    if D2 > 0.0 and m >= 3:
        w = np.zeros((m, ns + 1))              # node deflections, w_j0 = 0 at the root
        G = np.zeros((m, ns + 1))              # C^T's node-map part, before the running sum
        for j in range(m):
            for k in range(ns):
                w[j, k + 1] = w[j, k] + l * (y[th_at + j * ns + k] - th0)
        for j in range(1, m - 1):
            prev = 0.0                         # vartheta at the servo arm
            for k in range(ns + 1):
                node = l if 0 < k < ns else 0.5 * l          # trapezoid weight along the span
                ell = 0.5 * l if k == 0 else l               # the hinge's span (§12.3)
                vt = y[th_at + j * ns + k] - th0 if k < ns else 0.0
                ks = (vt - prev) / ell if k < ns else 0.0    # no moment at the tip
                cz = (w[j - 1, k] - 2.0 * w[j, k] + w[j + 1, k]) / (hz * hz) + nu * ks
                sm = D2 * hz * node * cz
                G[j - 1, k] += sm / (hz * hz)
                G[j, k] -= 2.0 * sm / (hz * hz)
                G[j + 1, k] += sm / (hz * hz)
                if k < ns:
                    F[j * ns + k] += nu * sm / ell
                    if k > 0:
                        F[j * ns + k - 1] -= nu * sm / ell
                prev = vt
        for j in range(m):                     # F_ji += l sum_{k > i} G_jk
            acc = 0.0
            for i in range(ns - 1, -1, -1):
                acc += G[j, i + 1]
                F[j * ns + i] += l * acc
    if D66 > 0.0 and m >= 2:
        kt = 4.0 * D66 * l / hz
        for j in range(m - 1):
            for i in range(ns):
                t = kt * (y[th_at + (j + 1) * ns + i] - y[th_at + j * ns + i])
                F[(j + 1) * ns + i] += t
                F[j * ns + i] -= t
    reaction = 0.0
    for q in range(N):
        W[C.QC, nb + q] -= F[q]
        reaction += F[q]
    return -reaction * thd0
