"""Radau IIA(5) as data: the method's coefficients and the step-control constants.

The coefficients are those of Hairer and Wanner's RADAU5 (subroutines RADCOR and COEFST of
``radau5.f``; [HW] Sec. IV.8, Table 5.6 of Sec. IV.5 for A, b, c), written in closed form
where RADAU5 has one, as SciPy's ``integrate/_ivp/radau.py`` does. The core reads the scalars
below as compile-time constants (numba freezes module globals); the arrays ``A`` and ``C``
are the tableau itself, for reference and for the tests that check ``T``, ``TI``, ``GAMMA``,
``ALPHA`` and ``BETA`` against it.

References: see :mod:`pecfin.solve.radau`.
"""
import numpy as np

_S6 = 6.0 ** 0.5

# --- the Butcher tableau (b = last row of A: stiffly accurate) -------------------------------
#: collocation nodes c1, c2 (c3 = 1)
C1 = (4.0 - _S6) / 10.0
C2 = (4.0 + _S6) / 10.0
C = np.array([C1, C2, 1.0])
#: Runge-Kutta matrix ([HW] IV.5, Table 5.6)
A = np.array([[(88.0 - 7.0 * _S6) / 360.0, (296.0 - 169.0 * _S6) / 1800.0,
               (-2.0 + 3.0 * _S6) / 225.0],
              [(296.0 + 169.0 * _S6) / 1800.0, (88.0 + 7.0 * _S6) / 360.0,
               (-2.0 - 3.0 * _S6) / 225.0],
              [(16.0 - _S6) / 36.0, (16.0 + _S6) / 36.0, 1.0 / 9.0]])

# --- node differences of the collocation polynomial (dense output, starting values) ---------
C1M1 = C1 - 1.0
C2M1 = C2 - 1.0
C1MC2 = C1 - C2
INV_C1, INV_C2, INV_C1M1, INV_C2M1, INV_C1MC2 = (1.0 / C1, 1.0 / C2, 1.0 / C1M1, 1.0 / C2M1,
                                                 1.0 / C1MC2)

# --- embedded error estimator (RADAU5's DD1..DD3) --------------------------------------------
DD1 = -(13.0 + 7.0 * _S6) / 3.0
DD2 = (-13.0 + 7.0 * _S6) / 3.0
DD3 = -1.0 / 3.0

# --- eigen-decomposition of A^-1 ---------------------------------------------------------
# T^-1 A^-1 T = [[GAMMA, 0, 0], [0, ALPHA, BETA], [0, -BETA, ALPHA]]
#: real eigenvalue gamma (RADAU5: 1/U1)
GAMMA = 3.0 + 3.0 ** (2.0 / 3.0) - 3.0 ** (1.0 / 3.0)
#: complex pair alpha -/+ i beta (RADAU5: ALPH/CNO, BETA/CNO)
ALPHA = 3.0 + 0.5 * (3.0 ** (1.0 / 3.0) - 3.0 ** (2.0 / 3.0))
BETA = 0.5 * (3.0 ** (5.0 / 6.0) + 3.0 ** (7.0 / 6.0))
#: T (T33 = 0) and T^-1, RADAU5's T11..T32 and TI11..TI33
T11, T12, T13 = 0.09443876248897524, -0.14125529502095421, 0.03002919410514742
T21, T22, T23 = 0.25021312296533332, 0.20412935229379994, -0.38294211275726192
T31, T32 = 1.0, 1.0
TI11, TI12, TI13 = 4.17871859155190428, 0.32768282076106237, 0.52337644549944951
TI21, TI22, TI23 = -4.17871859155190428, -0.32768282076106237, 0.47662355450055044
TI31, TI32, TI33 = 0.50287263494578682, -2.57192694985560522, 0.59603920482822492
T = np.array([[T11, T12, T13], [T21, T22, T23], [T31, T32, 0.0]])
TI = np.array([[TI11, TI12, TI13], [TI21, TI22, TI23], [TI31, TI32, TI33]])

# --- step control (RADAU5 defaults unless noted; the module docstring says why) --------------
EPS = 2.220446049250313e-16   # double precision unit roundoff (RADAU5: UROUND)
NIT = 7          # max Newton iterations
NEWT_VERDICT = 3  # the first iteration whose rate can end it (RADAU5: 2; see pecfin.solve.radau)
SAFE = 0.9       # safety factor of the step-size proposal
FACL = 5.0       # h_new >= h / FACL
FACR = 0.125     # h_new <= h / FACR
THET = 0.3       # recompute J after a step whose Newton rate theta exceeded this (RADAU5: 0.001)
QUOT1 = 0.9      # keep h and LU if h_new/h in [QUOT1, QUOT2]
HNEWT_GROWTH = 1.05 # per accepted step, the cap at the step where Newton last failed grows
QUOT2 = 1.5      # (RADAU5: 1.2)
GROUP_MIN = 10   # grouped Newton solve when every group has >= this many members (by timing
#                   one LU pair and one solve pair of the fish's systems, n = 2..24: the
#                   grouped path is the faster from n ~ 10)
HMIN_REL = 1e-14  # smallest step, relative to max(|t|, |t_end - t0|)
