"""Blade-element forces on a fin segment (Eqs. 15-21; MODEL.md 4, D6).

Each element at distance sigma from its pivot moves through still water with velocity
w = (a1, a2 + sigma omega) in the segment frame (e1 along the span, e2 normal). With
V^2 = w1^2 + w2^2 and the angle of attack alpha = atan2(|w_n|, |w_s|):
- normal force, Eqs. (15), (17): dF_n = 1/2 C_N rho c V^2 ds with C_N = 3.4 sin(alpha),
  opposing the normal motion: the smooth form -1/2 rho c 3.4 w2 V ds along e2;
- tangential force, Eqs. (16), (18): dF_t = 1/2 C_T rho c V^2 ds, C_T = 0.4 cos^2(2 alpha) for
  alpha <= pi/4 and 0 beyond, against the spanwise motion (D6). With cos 2 alpha =
  (w1^2 - w2^2)/V^2 this is -0.2 rho c sign(w1) (w1^2 - w2^2)^2 / V^2 ds along e1.
The chord is vertical, so alpha lies between the flow and the span: applying Dickinson's
chordwise fits spanwise is the paper's heuristic (MODEL.md 4). Eqs. (20)-(21) integrate along
the span by Gauss-Legendre quadrature, k points per segment.
"""
import numpy as np

from pecfin._jit import jit

C_N_SLOPE = 3.4   # Eq. (17): C_N = 3.4 sin(alpha)
C_T_MAX = 0.4     # Eq. (18): C_T = 0.4 cos^2(2 alpha)


@jit
def element_forces(w1, w2, rho, chord):
    """Force per unit span (dF_t along e1, dF_n along e2) on elements moving at (w1, w2).

    Elementwise: scalars or arrays alike. Eqs. (15)-(18) in the smooth vector form above.
    """
    V2 = w1 * w1 + w2 * w2
    dfn = -0.5 * C_N_SLOPE * rho * chord * w2 * np.sqrt(V2)              # Eqs. (15), (17)
    d = w1 * w1 - w2 * w2                                                 # V^2 cos(2 alpha)
    ct = (d > 0.0) * d * d / np.maximum(V2, 1e-300)                      # C_T V^2 / 0.4, Eq. (18)
    dft = -0.5 * C_T_MAX * rho * chord * np.sign(w1) * ct                # Eq. (16), D6
    return dft, dfn


@jit
def segment_forces(a1, a2, omega, l, chord, rho, nodes, weights):
    """Force (f1, f2) and moment m about the pivot of each segment, and the power sum dF.w.

    a1, a2, omega: segment twists (arrays over segments); nodes, weights: quadrature on [0, 1].
    """
    s = l * nodes                                               # element positions on [0, l]
    w1 = np.expand_dims(a1, 1) + 0.0 * s
    w2 = np.expand_dims(a2, 1) + np.expand_dims(omega, 1) * s
    dft, dfn = element_forces(w1, w2, rho, chord)
    wl = l * weights                                            # Eqs. (20)-(21)
    f1 = dft @ wl
    f2 = dfn @ wl
    m = dfn @ (wl * s)
    power = (dft * w1 + dfn * w2) @ wl
    return f1, f2, m, power
