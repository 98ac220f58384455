"""The Radau core's workspace: every value a run carries from one step to the next, in arrays
the caller owns, so that the compiled core can stop after any number of steps and continue
later exactly where it stopped (:func:`~pecfin.solve.radau.core.radau5_advance`).

A workspace is a tuple of arrays, allocated once per run (:func:`allocate`); its layout:

* ``fw`` float64[NFW]: the scalars (time, step sizes, controller history, tolerance scalars)
  at the indices ``F_*`` below;
* ``iw`` int64[NIW]: the counters, indices and flags at ``I_*`` (``I_STATUS`` is
  :data:`RUNNING` until the run has ended, then its status code);
* ``vec`` float64[NVEC, n]: the state y, f(t, y), the absolute tolerances, the inverse error
  scales and the last step's collocation polynomial (rows ``V_*``);
* ``jac`` float64[n, n]: the Jacobian;
* ``e1``/``eq1`` float64 and ``e2``/``eq2`` complex128: the LU factors of the real and complex
  Newton systems (core and quadratures, :mod:`~pecfin.solve.radau.linalg`), ``piv`` int64[2, m]
  and ``qpiv`` int64[2, nq] their pivots (row 0 real, row 1 complex).

A batch stacks B workspaces along a leading axis (:func:`allocate` with ``batch=B``).
"""
import numpy as np
from numba import njit

#: iw[I_STATUS] while a run can continue (the status codes of a finished run are >= 0)
RUNNING = -1
#: iw[I_STATUS] of a run its caller ended between two chunks (a wall-time budget, say)
STOPPED = 4

(F_T, F_H, F_HOLD, F_HACC, F_ERRACC, F_FACCON, F_THETA, F_HPROP, F_HSTOP, F_TB, F_TEND,
 F_FNEWT, F_HMIN, F_BTOL, F_RTOL, F_HNEWT) = range(16)
NFW = 16
(I_KOUT, I_ISTOP, I_NEED_JAC, I_NEED_LU, I_CALJAC, I_FIRST, I_REJECT, I_LAND, I_NONFINITE,
 I_LANDED, I_NACCPT, I_STATUS, I_STALE) = range(13)
NIW = 13
V_Y, V_F0, V_ATOL, V_ISCAL, V_CONT1, V_CONT2, V_CONT3 = range(7)
NVEC = 7
#: a run's counters ``stats`` (int64[N_STATS]), in order: n_rejected counts every rejected
#: step, n_rejected_newton those of them whose Newton iteration failed (the rest failed the
#: error test), n_newton the Newton iterations (each 3 rhs calls, a real and a complex solve)
STATS_FIELDS = ("n_steps", "n_rejected", "n_rhs", "n_jac", "n_lu", "n_rejected_newton",
                "n_newton")
N_STATS = len(STATS_FIELDS)


@njit(cache=True)
def core_sizes(struct, n):
    """(m, nq): the sizes of the core and quadrature Newton systems for ``struct`` (checked, as
    :func:`~pecfin.solve.radau.linalg.split_structure` reads it)."""
    if struct.shape[0] == 0:
        return n, 0 * n
    return n - struct[0] - struct[1], struct[1]


def allocate(n, struct, batch=None):
    """A zeroed workspace for states of size n and the checked ``struct`` (one run, or ``batch``
    runs stacked along a leading axis)."""
    m, nq = core_sizes(struct, n)
    lead = () if batch is None else (batch,)
    return (np.zeros(lead + (NFW,)), np.zeros(lead + (NIW,), dtype=np.int64),
            np.zeros(lead + (NVEC, n)), np.zeros(lead + (n, n)),
            np.zeros(lead + (m, m)), np.zeros(lead + (nq, nq)),
            np.zeros(lead + (m, m), dtype=np.complex128),
            np.zeros(lead + (nq, nq), dtype=np.complex128),
            np.zeros(lead + (2, m), dtype=np.int64), np.zeros(lead + (2, nq), dtype=np.int64))
