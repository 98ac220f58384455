"""A chain of rigid segments: frames, twists, inertia (Eqs. 22-28; docs/model.md §1, §5, D12, D13).

A chain is n rigid segments of length l; joint 1 sits at its root, the mount (D2). theta_i is
the absolute angle of segment i in body axes (D3) from the mount's direction mu (the span's
direction at theta = 0: +y for the left fin, -y for the right, -x for a fin pointing aft),
turning by sigma theta_i: the span points along mu + sigma theta_i. Each segment has the
right-handed frame e1 = s_i (span), e2 = z x s_i, and a twist xi_i = (a1, a2, omega): the
velocity of its pivot A_i in that frame and its angular velocity about +z. The twist is
linear in the generalised velocities nu = (u, v, r, the chain's joint rates): xi = J nu.

The kernels below are per segment and scalar (numba inlines them into
:func:`pecfin.physics.dynamics.evaluate`); :mod:`pecfin.physics.reference` derives the same
quantities independently with dense matrices.
"""
import numpy as np

from pecfin._jit import jit_inline
from pecfin.physics.hydro.blade_element import segment_fluid_forces
from pecfin.physics.hydro.lighthill import trailing_edge_force
from pecfin.physics.hydro.tail import tail_segment_forces
from pecfin.physics.layout import DIAG, PART


@jit_inline
def chain_fields(p, a):
    """A chain's fields from its block at ``a`` in p, as both assembly paths read them:
    segments n; the offsets of its angles, rates, K_S and K_D; its mount's direction (cos,
    sin) and sense sigma; the segment length l [m]; a segment's inertia (m1, m2, kc, ki)
    (D13)."""
    return (int(p[a + PART.n]), int(p[a + PART.theta_at]), int(p[a + PART.omega_at]),
            int(p[a + PART.K_S]), int(p[a + PART.K_D]), p[a + PART.mount_cos],
            p[a + PART.mount_sin], p[a + PART.sigma], p[a + PART.seg_len], p[a + PART.m1],
            p[a + PART.m2], p[a + PART.kc], p[a + PART.ki])


@jit_inline
def segment_frame(sin_t, cos_t, mount_cos, mount_sin, sigma):
    """Span e1 and normal e2 = z x e1 of a segment at angle theta (sin, cos given), body axes:
    e1 = (cos(mu + sigma theta), sin(mu + sigma theta)) (D3)."""
    e1x = mount_cos * cos_t - sigma * mount_sin * sin_t
    e1y = mount_sin * cos_t + sigma * mount_cos * sin_t
    return e1x, e1y, -e1y, e1x


@jit_inline
def store_frame(W, i, theta, mount_cos, mount_sin, sigma, px, py):
    """Segment i's sin, cos, span e1 and normal e2 (:func:`segment_frame`) and its pivot
    (px, py) into the workspace rows SN..PY, as both assembly paths need them; returns
    (e1x, e1y, e2x, e2y)."""
    sni, csi = np.sin(theta), np.cos(theta)
    e1x, e1y, e2x, e2y = segment_frame(sni, csi, mount_cos, mount_sin, sigma)
    W[SN, i], W[CS, i] = sni, csi
    W[E1X, i], W[E1Y, i], W[E2X, i], W[E2Y, i] = e1x, e1y, e2x, e2y
    W[PX, i], W[PY, i] = px, py
    return e1x, e1y, e2x, e2y


#: rows of a chain's workspace W (indexed, not sliced: views cost reference counts in the
#: right-hand side's inner loops): per segment sin, cos, span and normal axes, pivot and
#: fluid force; per generalised coordinate of the chain's compact block the twist Jacobian
#: rows and the generalised force
SN, CS, E1X, E1Y, E2X, E2Y, PX, PY, F1, F2, G1, G2, GW, QC = range(14)
N_ROWS = 14


@jit_inline
def twist_row(W, i, y, omega_at, l, sigma, nb):
    """The chain's part of segment i's twist and of its Jacobian rows.

    Writes J1[nb + j] = l sin(theta_i - theta_j) and J2[nb + j] = sigma l cos(theta_i -
    theta_j), j < i, into rows G1, G2 of the workspace (sines and cosines of the angles read
    from its rows SN, CS, rates from y[omega_at + j]): the pivot velocity from the chain's
    own motion is e1.pdot = J1 thetadot, e2.pdot = J2 thetadot. Returns (e1.pdot, e2.pdot)
    and the centripetal sums (C w^2, S w^2) of :func:`twist_bias`.
    """
    P1, P2, Sc, Ss = 0.0, 0.0, 0.0, 0.0
    for j in range(i):
        sd = l * (W[SN, i] * W[CS, j] - W[CS, i] * W[SN, j])     # l sin(theta_i - theta_j)
        cd = l * (W[CS, i] * W[CS, j] + W[SN, i] * W[SN, j])     # l cos(theta_i - theta_j)
        omj = y[omega_at + j]
        P1 += sd * omj
        P2 += cd * omj
        Sc += cd * omj * omj
        Ss += sd * omj * omj
        W[G1, nb + j], W[G2, nb + j] = sd, sigma * cd
    return P1, sigma * P2, Sc, Ss


@jit_inline
def twist_bias(a1, a2, omega_i, r, P1, P2, Sc, Ss, sigma):
    """Time derivative of the twist at zero generalised acceleration, (b1, b2); b_omega = 0.

    From d/dt(e1 . V_A) with e1dot = sigma thetadot_i e2 and the pivot acceleration
    r z x pdot - l sum_{j<i} s_j thetadot_j^2 (docs/model.md §5, D7). Elementwise.
    """
    b1 = sigma * omega_i * a2 - r * P2 - Sc
    b2 = -sigma * omega_i * a1 + r * P1 + sigma * Ss
    return b1, b2


@jit_inline
def kirchhoff_wrench(m1, m2, kc, a1, a2, w, b1, b2):
    """Inertial wrench K b + ad*(xi) K xi of a segment with inertia (m1, m2, kc) on its twist
    (a1, a2, w) and twist bias (b1, b2): Kirchhoff's equations in the segment's frame
    (D7, D13). Elementwise: scalars or arrays."""
    mu1s, mu2s = m1 * a1, m2 * a2 + kc * w
    W1 = m1 * b1 - w * mu2s
    W2 = m2 * b2 + w * mu1s
    W3 = kc * b2 + a1 * mu2s - a2 * mu1s
    return W1, W2, W3


@jit_inline
def segment_loads(W, i, p, a, omi, u, v, r, rho, paper, diag, P1, P2, Sc, Ss):
    """:func:`strip_loads` of a chain's segment i: the part's chord and segment inertia."""
    return strip_loads(W, i, p, a, omi, u, v, r, rho, paper, diag, P1, P2, Sc, Ss,
                       p[a + PART.chord], p[a + PART.m1], p[a + PART.m2], p[a + PART.kc])


@jit_inline
def strip_loads(W, i, p, a, omi, u, v, r, rho, paper, diag, P1, P2, Sc, Ss, chord, m1, m2, kc):
    """Segment i's twist, fluid load and inertial wrench, from the chain's part of its pivot
    velocity (P1, P2) = (e1, e2) . pdot_i and the centripetal sums (Sc, Ss) of
    :func:`twist_row` (frame and pivot read from W's rows E1X..PY). Writes the fluid force
    into W's rows F1, F2 and adds it, its moment about C and its power to ``diag``.

    Returns (f1, f2, mh): the fluid force in the segment frame and its moment about the
    pivot (Eqs. 20-23), (W1, W2, W3): the inertial wrench K b + ad*(xi) K xi (D7, D13; in the
    paper formulation from the twist relative to the body, D8), and (j1r, j2r): the yaw
    rate's column of the twist Jacobian, e1 . (z x p_i) and e2 . (z x p_i). The last segment
    of a chain with a trailing edge (``te_mass`` > 0) carries Lighthill's reactive force there
    in its fluid load, and a part with ``tail_law`` = 1 the caudal fin's cross-flow drag and
    friction in place of the blade elements (docs/model.md §11.3). ``chord`` [m] is the
    blade elements' chord and (m1, m2, kc) the segment's inertia on its twist (D13): a chain's own, or
    one ray's strip of a two-direction fin (docs/model.md §12.8).
    """
    e1x, e1y, e2x, e2y = W[E1X, i], W[E1Y, i], W[E2X, i], W[E2Y, i]
    px, py = W[PX, i], W[PY, i]
    sigma, l = p[a + PART.sigma], p[a + PART.seg_len]
    j1r = -(e2x * px + e2y * py)                         # e1 . (z x p_i)
    j2r = e1x * px + e1y * py                            # e2 . (z x p_i)
    a1 = e1x * u + e1y * v + j1r * r + P1                # twist relative to the water (D14)
    a2 = e2x * u + e2y * v + j2r * r + P2
    w = r + sigma * omi
    if p[a + PART.tail_law] == 1.0:                      # the caudal fin, docs/model.md §11.3
        f1, f2, mh, pw = tail_segment_forces(a1, a2, w, l, chord, rho, p,
                                             int(p[a + PART.nodes]), int(p[a + PART.weights]),
                                             int(p[a + PART.k]), p[a + PART.crossflow_cd],
                                             p[a + PART.friction_k])
    else:
        f1, f2, mh, pw = segment_fluid_forces(a1, a2, w, l, chord, rho, p,
                                              int(p[a + PART.nodes]), int(p[a + PART.weights]),
                                              int(p[a + PART.k]))
    m_te = p[a + PART.te_mass]
    if m_te > 0.0 and i == int(p[a + PART.n]) - 1:       # docs/model.md §11.3
        g1, g2, gm, gp = trailing_edge_force(a1, a2, w, l, m_te)
        f1 += g1
        f2 += g2
        mh += gm
        pw += gp
        gx, gy = g1 * e1x + g2 * e2x, g1 * e1y + g2 * e2y
        diag[DIAG.reactive_fx] += gx
        diag[DIAG.reactive_fy] += gy
        diag[DIAG.reactive_mz] += gm + px * gy - py * gx
    W[F1, i], W[F2, i] = f1, f2
    fxs, fys = f1 * e1x + f2 * e2x, f1 * e1y + f2 * e2y
    mzs = mh + px * fys - py * fxs
    diag[DIAG.fin_fx] += fxs
    diag[DIAG.fin_fy] += fys
    diag[DIAG.fin_mz] += mzs
    diag[DIAG.p_water] -= pw
    if p[a + PART.caudal] == 1.0:
        diag[DIAG.caudal_fx] += fxs
        diag[DIAG.caudal_fy] += fys
        diag[DIAG.caudal_mz] += mzs
    if paper:
        A1, A2, Wz, rr = P1, P2, sigma * omi, 0.0
    else:
        A1, A2, Wz, rr = a1, a2, w, r
    b1, b2 = twist_bias(A1, A2, omi, rr, P1, P2, Sc, Ss, sigma)
    W1, W2, W3 = kirchhoff_wrench(m1, m2, kc, A1, A2, Wz, b1, b2)
    return f1, f2, mh, W1, W2, W3, j1r, j2r


@jit_inline
def paper_root_force(W, thdd, y, p, a):
    """Paper formulation (D8): a chain's load on the body from its angular accelerations
    ``thdd`` (frames and fluid forces read from W): the root force
    F_0 = sum_i (F_h,i - m_p a_i), a_i of segment i's midpoint relative to the body (Eq. 22),
    and its moment r_C x F_0 about C (Eqs. 35-36).

    Parameters
    ----------
    W : float64[N_ROWS, :]
        The chain's workspace (frames and fluid forces).
    thdd : float64[:]
        The chain's angular accelerations [rad/s^2].
    y, p : float64[:]
        State and parameter array.
    a : int
        Offset of the part's block in p.

    Returns
    -------
    tuple of float
        F_0 (x, y) [N] in body axes and its moment about C [N m].
    """
    n, om_at = int(p[a + PART.n]), int(p[a + PART.omega_at])
    sigma, l, mp = p[a + PART.sigma], p[a + PART.seg_len], p[a + PART.m_p]
    sx, sy, fx0, fy0 = 0.0, 0.0, 0.0, 0.0
    for i in range(n):
        e1x, e1y, e2x, e2y = W[E1X, i], W[E1Y, i], W[E2X, i], W[E2Y, i]
        omi = y[om_at + i]
        gx = l * (sigma * e2x * thdd[i] - e1x * omi * omi)
        gy = l * (sigma * e2y * thdd[i] - e1y * omi * omi)
        fx0 += W[F1, i] * e1x + W[F2, i] * e2x - mp * (sx + 0.5 * gx)
        fy0 += W[F1, i] * e1y + W[F2, i] * e2y - mp * (sy + 0.5 * gy)
        sx += gx
        sy += gy
    return fx0, fy0, p[a + PART.mount_x] * fy0 - p[a + PART.mount_y] * fx0


def segment_inertia(m_s, m_a, l, formulation, paper_inertia="lumped"):
    """Inertia (m1, m2, c, I) of one segment on its twist: T = 1/2 [m1 a1^2 + m2 a2^2 +
    2 c a2 omega + I omega^2].

    coupled (D13): a uniform rod of structural mass m_s (pivot inertia m_s l^2/3, Eq. 28) plus
    the fluid's added mass m_a spread along it on the normal velocity only, with its own
    rotational part: m1 = m_s, m2 = m_s + m_a, c = m2 l/2, I = m2 l^2/3.
    paper (D8), ``paper_inertia``:
    'lumped': Eq. (27)'s m_p = m_a + m_s translating in every direction, with the rod's I_p
    (Eq. 28) and the added mass lumped at mid-segment: m1 = m2 = m_p, c = m_p l/2,
    I = m_s l^2/3 + m_a l^2/4.
    'structural': the chain rotates with the rod's own inertia only (m1 = m2 = m_s,
    c = m_s l/2, I = I_p = m_s l^2/3, Eq. 28); m_p of Eq. (27) enters only the root force.
    (The literal split - m_p translating, only I_p rotating about the pivot - has an
    indefinite mass matrix when m_a > m_s/3: docs/model.md D8.)
    """
    if formulation == "coupled":
        m2 = m_s + m_a
        return m_s, m2, 0.5 * m2 * l, m2 * l * l / 3.0
    if paper_inertia == "structural":
        return m_s, m_s, 0.5 * m_s * l, m_s * l * l / 3.0
    mp = m_s + m_a
    return mp, mp, 0.5 * mp * l, m_s * l * l / 3.0 + 0.25 * m_a * l * l
