"""Indices of the flat parameter array ``p`` and of the state vector ``y``.

``p`` is a float64 array: a fixed header (below), then per-joint stiffness K_S[n] and damping
K_D[n], the quadrature nodes[k] and weights[k] on [0, 1], and, for a sampled servo profile,
its spline table. The state is
``y = [X, Y, psi, u, v, r, theta_L(n), theta_R(n), thetadot_L(n), thetadot_R(n)]``,
optionally followed by the energy integrals [W_servo, E_diss, W_water, W_servo+] [J]: servo
work, joint dissipation, work done on the water, and servo work counting positive power only.
With the fins removed (``fins.present = false``) it is the first six entries only.
"""
import numpy as np

from pecfin._jit import jit_inline

# header of p
N_SEG, N_QUAD, FINS, FORM = 0, 1, 2, 3            # n, k, fins present (0/1), 0 coupled / 1 paper
RHO = 4                                           # water density [kg/m^3]
MB, MX, MY, IZ, YR = 5, 6, 7, 8, 9                # m_b, m_x, m_y [kg], I_z [kg m^2], Y_rdot [kg m]
CHORD, SEGLEN = 10, 11                            # c, l [m]
KM1, KM2, KC, KI = 12, 13, 14, 15                 # segment inertia on its twist (fin.segment_inertia)
MP = 16                                           # m_p of Eq. (27) [kg] (paper formulation)
ROOTX, ROOTY = 17, 18                             # fin root (x_f, y_f) [m]
SA, CD, CL, CM, LIFT_BOUNDED = 19, 20, 21, 22, 23  # S_A [m^2], C_D, C_L, C_M [kg m^2], 0/1
FREQ, RATIO, TH_A, TH_B, IDLE = 24, 25, 26, 27, 28  # f [Hz], recovery ratio, angles [rad]
BEAT_L, BEAT_R = 29, 30                           # which fins beat (0/1)
PROFILE = 31                                      # 0 strokes (D11), 1 sampled table
MSEG = 32                                         # structural mass of one segment m_fin/n [kg]
HEADER = 33


@jit_inline
def tails(n, k):
    """Offsets in p of K_S[n], K_D[n], the quadrature nodes[k] and weights[k], and the sampled
    profile's table (past the end when there is none)."""
    return HEADER, HEADER + n, HEADER + 2 * n, HEADER + 2 * n + k, HEADER + 2 * n + 2 * k


# state
X, Y, PSI, U, V, R = 0, 1, 2, 3, 4, 5
BODY = 6
EXTRA_ENERGY = 4


def newton_structure(n_state: int, n_fin: int):
    """The state's structure for the integrator's Newton systems (pecfin.solve.integrator.solve):
    theta' = thetadot exactly (Eq. 24's chain written first order); X, Y, psi and the energy
    integrals are quadratures that no other rate depends on (Eqs. 6-8: the forces are in body
    axes), and nothing depends on X, Y or the energies at all. int64
    [n_pos, n_quad, n_inert, pos..., vel..., quad..., inert...]."""
    pos = list(range(BODY, BODY + 2 * n_fin))
    vel = list(range(BODY + 2 * n_fin, BODY + 4 * n_fin))
    energy = list(range(BODY + 4 * n_fin, n_state))
    quad = [X, Y, PSI] + energy
    inert = [X, Y] + energy
    return np.array([len(pos), len(quad), len(inert)] + pos + vel + quad + inert, dtype=np.int64)
