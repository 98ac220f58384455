"""Fin chain kinematics and segment inertia (Eqs. 22-28; MODEL.md 1, 5, D12, D13).

A fin is n rigid segments of length l; joint 1 sits at the root (D2). theta_i is the absolute
angle of segment i in body axes (D3), the same sense on both fins; sigma = +1 for the left
(port) fin and -1 for the right. Each segment i has a right-handed frame (e1, e2):
e1 = s_i (span), e2 = z x s_i = sigma n_i, and its twist xi_i = (a1, a2, omega) is the velocity
of its pivot A_i in that frame and its angular velocity about +z. The twist is linear in the
generalised velocities nu = (u, v, r, thetadot_left, thetadot_right): xi = J nu.
"""
import numpy as np

from pecfin._jit import jit


@jit
def chain_geometry(theta, sigma, l, root_x, root_y):
    """Unit vectors, pivot positions and the chain's coupling matrices of one fin.

    Returns e1x, e1y, e2x, e2y, px, py (body axes, from C) and the strictly lower-triangular
    S[i, j] = l sin(theta_i - theta_j), C[i, j] = l cos(theta_i - theta_j), j < i, so that the
    pivot velocity from the fin's own motion is  e1.pdot = S thetadot,  e2.pdot = sigma C thetadot.
    """
    sn, cs = np.sin(theta), np.cos(theta)
    e1x, e1y = -sn, sigma * cs                       # span unit vector s (MODEL.md 1)
    e2x, e2y = -sigma * cs, -sn                      # z x s = sigma n
    px = root_x + l * (np.cumsum(e1x) - e1x)         # pivot A_i = root + l sum_{j<i} s_j
    py = sigma * root_y + l * (np.cumsum(e1y) - e1y)
    d = np.expand_dims(theta, 1) - np.expand_dims(theta, 0)
    low = np.tril(np.ones_like(d), -1)
    S = l * np.sin(d) * low
    C = l * np.cos(d) * low
    return e1x, e1y, e2x, e2y, px, py, S, C


@jit
def twist_jacobian(e1x, e1y, e2x, e2y, px, py, S, C, sigma, col, ndof, body):
    """Rows J1, J2, Jw (n x ndof) mapping nu to the segments' twists (a1, a2, omega).

    ``col`` is the column of this fin's first angle rate. With ``body`` False the body's
    columns stay zero: the chain seen from a frame fixed to the body (MODEL.md D8).
    """
    n = e1x.shape[0]
    J1 = np.zeros((n, ndof))
    J2 = np.zeros((n, ndof))
    Jw = np.zeros((n, ndof))
    if body:
        # pivot velocity (u, v) + r z x p_i, projected on e1 and e2
        J1[:, 0], J1[:, 1], J1[:, 2] = e1x, e1y, -(e2x * px + e2y * py)
        J2[:, 0], J2[:, 1], J2[:, 2] = e2x, e2y, e1x * px + e1y * py
        Jw[:, 2] = 1.0
    J1[:, col:col + n] = S
    J2[:, col:col + n] = sigma * C
    for i in range(n):
        Jw[i, col + i] = sigma
    return J1, J2, Jw


@jit
def twist_bias(a1, a2, thetadot, r, S, C, sigma):
    """Time derivative of the twist at zero generalised acceleration, (b1, b2); b_omega = 0.

    From d/dt(e1 . V_A) with e1dot = sigma thetadot_i e2 and the pivot acceleration
    r z x pdot - l sum_{j<i} s_j thetadot_j^2 (MODEL.md 5, D7).
    """
    P1 = S @ thetadot
    P2 = sigma * (C @ thetadot)
    w2 = thetadot * thetadot
    b1 = sigma * thetadot * a2 - r * P2 - C @ w2
    b2 = -sigma * thetadot * a1 + r * P1 + sigma * (S @ w2)
    return b1, b2


def segment_inertia(m_s, m_a, l, formulation):
    """Inertia (m1, m2, c, I) of one segment on its twist: T = 1/2 [m1 a1^2 + m2 a2^2 +
    2 c a2 omega + I omega^2].

    coupled (D13): a uniform rod of structural mass m_s (pivot inertia m_s l^2/3, Eq. 28) plus
    the fluid's added mass m_a spread along it on the normal velocity only, with its own
    rotational part: m1 = m_s, m2 = m_s + m_a, c = m2 l/2, I = m2 l^2/3.
    paper (D8): Eq. (27)'s m_p = m_a + m_s translating in every direction, with the rod's I_p
    (Eq. 28) and the added mass lumped at mid-segment: m1 = m2 = m_p, c = m_p l/2,
    I = m_s l^2/3 + m_a l^2/4. (The printed split, m_p translating and only I_p rotating about
    the pivot, has an indefinite mass matrix when m_a > m_s/3: see docs/model.md.)
    """
    if formulation == "coupled":
        m2 = m_s + m_a
        return m_s, m2, 0.5 * m2 * l, m2 * l * l / 3.0
    mp = m_s + m_a
    return mp, mp, 0.5 * mp * l, m_s * l * l / 3.0 + 0.25 * m_a * l * l
