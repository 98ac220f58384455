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
from pecfin._jit import jit_inline


@jit_inline
def segment_frame(sin_t, cos_t, mount_cos, mount_sin, sigma):
    """Span e1 and normal e2 = z x e1 of a segment at angle theta (sin, cos given), body axes:
    e1 = (cos(mu + sigma theta), sin(mu + sigma theta)) (D3)."""
    e1x = mount_cos * cos_t - sigma * mount_sin * sin_t
    e1y = mount_sin * cos_t + sigma * mount_cos * sin_t
    return e1x, e1y, -e1y, e1x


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
