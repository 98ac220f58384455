"""Compiled adaptive implicit integrator for the stiff fish/fin ODEs.

The whole integration loop runs inside numba: stepping, Newton iterations,
the finite-difference Jacobian, the LU factorisations and the dense output.
The right-hand side is an ``@njit`` function passed as the first argument::

    @njit
    def rhs(t, y, p):          # y: float64[::1] (n), p: float64[::1]
        return dydt            # a NEW C-contiguous float64[n] array

    status, y_out, stats, t_last, y_last = solve(rhs, t0, y0, t_out, p, rtol, atol,
                                                 h0, max_steps[, t_stops, struct])
    # B problems (rows of P and of y0; t0, t_out, t_stops shared or one per problem),
    # in parallel threads:
    status, y_out, stats, t_last, y_last = solve_batch(rhs, t0, y0, t_out, P, rtol, atol,
                                                       h0, max_steps[, t_stops, struct])

See :func:`solve` and :func:`solve_batch` for the arguments and the return tuples.

Layout
------
As SciPy's ``integrate/_ivp`` (one solver, its helpers apart) and diffrax (the
tableau as data): :mod:`~pecfin.solve.radau.tableau` holds the coefficients and
the step-control constants, :mod:`~pecfin.solve.radau.linalg` the Jacobian, the
LU routines, the structured Newton-system solve and the norms,
:mod:`~pecfin.solve.radau.control` the scalar step control (initial step, stops,
Newton rate, step-size proposal), :mod:`~pecfin.solve.radau.core` the stepping
loop ``radau5_advance`` (its docstring says why it is one function) and its set-up,
:mod:`~pecfin.solve.radau.workspace` a run's state, :mod:`~pecfin.solve.radau.integrator`
the resumable run, :mod:`~pecfin.solve.radau.batch_integrator` the batch kernels and the
batch of runs, :mod:`~pecfin.solve.radau.watch` a run read at control times (the only
readers of workspace slots outside the core), :mod:`~pecfin.solve.radau.checks` the
argument checks, and this module the Python entry points.

Method
------
Radau IIA of order 5 (3-stage collocation at the Radau points), following
Hairer's RADAU5 [HW]_ (Sec. IV.8), with the changes listed below.

* **Stability.**  Radau IIA is L-stable and stiffly accurate (R(inf) = 0): the
  fin's fast, real, heavily damped modes (eigenvalues to about -1e6 while the
  steps are ~1e-5..1e-2 s, h*lambda up to -1e4) are damped and do not ring;
  the stiffly accurate last stage avoids order reduction in y.
* **Order and error estimate.**  Order 5 at the step points (stage order 3).
  The local error is estimated with Hairer's embedded order-3 formula
  filtered through (I - h*gamma0*J)^-1 (bounded for stiff components),
  refined once with an extra rhs call on the first step, after a rejection
  and after a stop.
* **Linear algebra.**  The 3n x 3n Newton matrix is block-diagonalised
  (A^-1 = T Lambda T^-1): one real n x n system (gamma/h I - J) and one
  complex one ((alpha - i beta)/h I - J).  With a ``struct`` (positions whose
  rate is exactly a velocity state, and quadratures nothing else depends on:
  for a fish, the fin angles and X, Y, psi, energies) each is solved by block
  elimination (:func:`~pecfin.solve.radau.linalg.newton_solve`): only the
  core (velocities and the rest) is LU-factorised, and the quadratures get
  their own small system; for pecfin's 22 states that is 9 + 7 instead of 22
  unknowns, an LU pair in 1.5 us instead of 5 us.  The factorisations are
  small compiled partial-pivoting routines (:mod:`~pecfin.solve.radau.linalg`).
  The result equals the dense solve.  **Groups** (the struct's optional tail):
  sets of core states (a fish's parts' rates) whose rates read another group's
  states only through the remaining core states, the hub (the body's accelerations),
  so that the Jacobian's block A_{Gi,Gj} is C_i A_{H,Gj}.  Subtracting C_i (fitted by
  least squares, :func:`~pecfin.solve.radau.linalg.couple_groups`) times the hub rows
  leaves an arrow-shaped matrix: one LU per group and a Schur complement of the hub's
  size (3 for a fish), instead of one LU of the whole core; for two fins of n segments
  about 4x fewer operations per LU and 2x per solve.  Used when every group has at
  least max(``GROUP_MIN`` = 10, hub size) states (below that the dense core LU is
  the faster, timed on the fish's systems); on the fish's Jacobian the result
  equals the dense solve to the Jacobian's accuracy (``tests/solve/test_radau_groups.py``).
* **Newton.**  Simplified Newton with Hairer's convergence-rate control
  (theta, faccon, predicted divergence -> smaller step); starting values are
  extrapolated from the previous step's collocation polynomial.  The verdict
  waits for the third iteration (``NEWT_VERDICT``; RADAU5 judges the second):
  with extrapolated starting values the first increment is small, and on the
  refined fins (n >= 6) the second is often as large (theta 0.5-1.3) while the
  third is 10-100 x smaller, so RADAU5's test rejected steps whose iteration
  converges; a deferred second iteration does not count as converged, and the
  rate is then estimated from the third alone.  On a 60 s swim at n = 48 this
  turns 467 Newton failures, 137 Jacobians and 4497 steps into 30, 1 and 1418.  Stopping
  test: predicted remaining error <= 0.03 of the tolerance (RADAU5:
  min(0.03, sqrt(rtol)), which costs ~40 % more rhs calls at rtol 1e-6 for the
  same accuracy).
* **Jacobian and LU reuse.**  The Jacobian (forward differences, one rhs call
  per column that is not ``inert``, increments sqrt(eps*max(1e-5, |y_j|))) is
  computed once and recomputed only when the Newton contraction factor theta
  of the last step exceeded ``THET = 0.3`` (RADAU5 default 0.001, which
  recomputes it almost every step on the nonlinear fin problem; on 8 fin runs
  from rest 0.1 recomputed it every ~9 steps, 0.3 every ~45, for 15 % fewer
  rhs calls and the same accuracy), or after a second Newton failure with the
  same stale Jacobian: the first retries with the old Jacobian at the smaller
  step (RADAU5 recomputes it at once; on the refined fins, n >= 12, the failures
  come from the nonlinearity within a step, not from a stale Jacobian, and this
  halves the Jacobians).  An error-test rejection with good
  Newton convergence only refactorises (RADAU5 recomputes J there too).  The
  LU factors are kept, and the step size left unchanged, while the proposed
  change h_new/h lies in [``QUOT1``, ``QUOT2``] = [0.9, 1.5] (RADAU5:
  [1, 1.2]; on pecfin's runs [1, 1.2] takes 5 % fewer steps but as many rhs
  calls, and more LUs).  A linear problem uses a single Jacobian.
* **Step size.**  Gustafsson's predictive controller [G]_ (RADAU5 default),
  safety factor depending on the Newton iterations, 1/5 <= h_new/h <= 8, and
  at most the step at which the Newton iteration last failed, a cap that grows
  by ``HNEWT_GROWTH`` = 1.05 per accepted step (not in RADAU5: where the Newton
  iteration, not the error, limits the step, as on fins of n >= 12 segments,
  the error controller would propose steps that fail again and again; the cap
  cuts the Newton failures, and the Jacobians and LUs they cost, by 2-3x);
  the predictive formula is skipped for the first step after a rejection or
  a stop (it would shrink the step again after a forced reduction).
* **Stops** (``t_stops``, optional).  Times where the rhs is not smooth, such
  as servo stroke changes (the forcing is C1 only).  Steps end exactly on
  them.  A jump of the forcing's second derivative kicks the fast, stiff
  modes; their transients must be resolved, and the first accepted step after
  a stop is small.  The integrator remembers it (times the controller's growth
  factor, at most 2) and starts the step after the next stop with it, instead
  of finding it anew by ~7 rejections per stop.  For periodic strokes this
  halves the work; without ``t_stops`` the steps crossing a stroke change are
  rejected until they are small enough, which is correct but slower.
* **Dense output.**  The collocation polynomial of each accepted step (cubic
  through y_old, the stages and y_new; order 3, exact at the step end).  Every
  output time inside an accepted step is filled from it: steps are never
  shortened for outputs, only the last one is clipped to ``t_out[-1]``.

Why Radau IIA(5) and not an ESDIRK or a Rosenbrock-W method: at rtol 1e-6 and
tighter (the convergence checks go to 1e-9) the order-5 method takes the
fewest steps; with the fin's stiffness linear in the velocities, simplified
Newton converges in 1-3 iterations with a Jacobian reused over ~100 steps,
so a step costs ~3-9 rhs calls and 2-6 triangular solves, and LUs are needed
only when h changes.  A Rosenbrock method needs an LU at every step and an
exact (or W-method-tolerant) Jacobian; an ESDIRK needs 5 sequential implicit
stage solves per step at order 4 (one real LU, cheaper, but ~1.5-2x the steps
at rtol <= 1e-6).  Measured numbers: ``benchmarks/integrator_bench.py``.

Tolerances
----------
``rtol`` (scalar) and ``atol`` (scalar or float64[n]); the step is accepted
when the RMS over the components of err_i / (atol_i + rtol*|y_i|) is <= 1.
They are used as given (RADAU5 first maps rtol to 0.1*rtol**(2/3), which makes
the run ~2x cheaper but the global error ~10-20x rtol on the fin problems):
here the global error is about rtol or below (tests), and it converges as
rtol decreases.

Status codes
------------
0 success; 1 ``max_steps`` attempted steps (accepted + rejected) reached;
2 step size below 1e-14*max(|t|, |t_out[-1]-t0|) (or below the rounding level
of t); 3 non-finite value in the state or its derivative at an accepted
point or at t0, or the step collapsed because the rhs kept returning
non-finite values.  On failure the outputs not reached stay NaN and
``t_last``/``y_last`` are the last accepted time and state.

Compilation and caching
-----------------------
The rhs is passed to the core as a first-class function (a function pointer
of the fixed signature ``RHS_SIGNATURE``), so the core, the one kernel behind
``solve``, the resumable core (start, advance) and the batch kernels are compiled once
for all rhs and cached with ``cache=True`` (NUMBA_CACHE_DIR if set, else pecfin's
source-keyed directory, :mod:`pecfin._jit`).  The resumable core is compiled at import,
``solve``'s kernel and the core on the first call of ``solve``, the batch kernels on their
first use (each announced on a cold cache, :mod:`pecfin.solve.warmup`).  A new rhs
costs only its own compilation.  ``solve`` and ``solve_batch`` are Python functions that
check and convert their arguments; the rhs must return a C-contiguous float64
array (``np.empty``, arithmetic on such arrays: fine; a slice such as
``y[::2]``: not).  Many problems go through ``solve_batch`` (or
``BatchIntegrator``, as :mod:`pecfin.solve.batch` does); from ``@njit`` code call
:func:`~pecfin.solve.radau.core.radau5` itself.  The core and its helpers use
fast-math flags that keep NaN and inf semantics (contraction, reciprocals,
reassociation), since failures are detected by them.

References
----------
.. [HW] E. Hairer, G. Wanner, *Solving Ordinary Differential Equations II.
   Stiff and Differential-Algebraic Problems*, 2nd ed., Springer 1996,
   Sec. IV.8, and their Fortran code RADAU5.
.. [G] K. Gustafsson, "Control-theoretic techniques for stepsize selection
   in implicit Runge-Kutta methods", ACM TOMS 20 (1994) 496-517.
"""

import numpy as np
from numba import njit, types
from numba.core.dispatcher import Dispatcher

from pecfin._jit import Compilation
from pecfin.solve.radau.checks import single_args
from pecfin.solve.radau.core import RHS_SIGNATURE, RHS_TYPE, radau5
from pecfin.solve.radau.batch_integrator import BatchIntegrator
from pecfin.solve.radau.integrator import Integrator
from pecfin.solve.radau.workspace import N_STATS, RUNNING, STATS_FIELDS

__all__ = ["solve", "solve_batch", "Integrator", "BatchIntegrator", "RUNNING",
           "STATUS_MESSAGES", "STATS_FIELDS", "RHS_SIGNATURE"]

STATUS_MESSAGES = {
    0: "success",
    1: "maximum number of steps reached",
    2: "step size became too small",
    3: "non-finite value in the state or its derivative",
}


# --- single problem ----------------------------------------------------------------------------
_F64 = types.float64
_I64 = types.int64
_A1 = types.float64[::1]
_A2 = types.float64[:, ::1]
_IA1 = types.int64[::1]


_SOLVE_ARGS = (RHS_TYPE, _F64, _A1, _A1, _A1, _F64, _A1, _F64, _I64, _A1, _IA1)


def _solve_py(rhs, t0, y0, t_out, p, rtol, atol, h0, max_steps, t_stops, struct):
    y_out = np.full((t_out.shape[0], y0.shape[0]), np.nan)
    stats = np.zeros(N_STATS, dtype=np.int64)
    status, t_last, y_last = radau5(rhs, t0, y0.copy(), t_out, p, rtol, atol, h0, max_steps,
                                    t_stops, struct, y_out, stats)
    return status, y_out, stats, t_last, y_last.copy()


#: compiled on the first call of :func:`solve` (:func:`solve_kernel`), not at import
_solve_kernel = njit(cache=True)(_solve_py)


def solve_kernel():
    """``solve``'s kernel, compiled (or loaded from the cache) for its one signature on first
    use (the rhs a function pointer: one compilation for every rhs), announced on a cold
    cache (stage ``"solve"``)."""
    if isinstance(_solve_kernel, Dispatcher) and not _solve_kernel.signatures:
        with Compilation("solve"):
            _solve_kernel.compile(_SOLVE_ARGS)
        _solve_kernel.disable_compile()
    return _solve_kernel


def solve(rhs, t0, y0, t_out, p, rtol, atol, h0, max_steps, t_stops=None, struct=None):
    """Integrate y' = rhs(t, y, p) from (t0, y0) and sample it at ``t_out``.

    A Python function around one compiled kernel (compiled once, then loaded from numba's
    cache) that serves every rhs without recompilation.

    Parameters
    ----------
    rhs : ``@njit`` function ``rhs(t, y, p) -> float64[n]`` returning a new
        C-contiguous array; it is called through a function pointer of the
        signature ``RHS_SIGNATURE`` = float64[::1](float64, float64[::1],
        float64[::1]) (numba compiles that specialisation on first use).
    t0 : float, initial time.
    y0 : float64[::1] [n], initial state (not modified).
    t_out : float64[m >= 1], non-decreasing output times with
        ``t_out[0] >= t0``; the integration ends exactly at ``t_out[-1]``.
    p : float64[::1], parameters passed through to ``rhs``.
    rtol : float > 0, relative tolerance.
    atol : float, or float64[n] (per component), >= 0.  The step is
        accepted when the RMS over components of err_i / (atol_i +
        rtol*|y_i|) is below 1 (err from the embedded order-3 estimator).
    h0 : float, first trial step; ``<= 0`` chooses it automatically.
    max_steps : int, maximum number of attempted steps (accepted + rejected).
    t_stops : float64[k], optional.  Times inside (t0, t_out[-1]) where
        the rhs is not smooth (e.g. stroke changes: the forcing's second
        derivative jumps).  Steps end exactly on them and restart with the
        step size that worked after the previous stop, which avoids most
        of the rejections at such points.  Omit it for none.
    struct : int64[3 + 2 n_pos + n_quad + n_inert], optional.  The structure
        ``[n_pos, n_quad, n_inert, pos..., vel..., quad..., inert...]`` that makes
        the Newton systems small (see :func:`~pecfin.solve.radau.linalg.newton_solve`):
        ``y[pos[k]]' = y[vel[k]]`` exactly; no derivative outside ``quad`` depends on the
        ``quad`` states; nothing depends on the ``inert`` states (their Jacobian
        columns are zero and are not differenced).  An optional tail
        ``[n_groups, sizes..., members...]`` declares groups of core states that
        read each other only through the rest of the core (see Method, Linear
        algebra).  Omit it for a dense system.
        A wrong structure gives a wrong Newton matrix: slow convergence or
        rejected steps, not a wrong solution beyond the tolerances.

    Returns
    -------
    (status, y_out, stats, t_last, y_last) with

    status : int
        0 success, 1 ``max_steps`` reached, 2 step size too small
        (< 1e-14*max(|t|, |t_out[-1]-t0|)), 3 non-finite value in the state
        or in the derivative (also when the step collapsed on non-finite
        rhs values).
    y_out : float64[m, n]
        Solution at ``t_out`` from the dense output (``y0`` exactly where
        ``t_out == t0``, the step-end value exactly at ``t_out[-1]``); rows
        not reached because of a failure are NaN.
    stats : int64[7]
        (n_steps accepted, n_rejected (error test + Newton failures), n_rhs
        calls (Jacobian columns included), n_jac evaluations, n_lu
        factorisations (each = one real + one complex LU), n_rejected_newton
        (the rejections by a Newton failure), n_newton iterations); see STATS_FIELDS.
    t_last : float
        ``t_out[-1]`` on success, else the time of the failure (the last
        accepted point).
    y_last : float64[n]
        The state at ``t_last`` (a copy).
    """
    return solve_kernel()(rhs, *single_args(t0, y0, t_out, p, rtol, atol, h0, max_steps,
                                            t_stops, struct))


# --- many problems -----------------------------------------------------------------------------
def solve_batch(rhs, t0, y0, t_out, p, rtol, atol, h0, max_steps, t_stops=None, struct=None):
    """Run :func:`solve` on many independent problems in parallel (``numba.prange``).

    A Python function around a compiled, cached ``parallel=True`` kernel.  Problem b has the
    parameters ``p[b]``, the initial state ``y0[b]`` (or ``y0`` for all, if 1-D), the start
    time ``t0[b]`` (or ``t0`` for all, if a float), the output times ``t_out[b]`` and the
    stops ``t_stops[b]`` (or one 1-D ``t_out``/``t_stops`` for all); ``rtol``, ``atol``
    (scalar or [n]), ``h0``, ``max_steps`` and ``struct`` are shared.  ``p`` is [B, k] or B
    rows of different lengths, ``t_out`` and ``t_stops`` may be sequences of arrays of
    different lengths: they are zero-padded to the longest row (each problem integrates
    over its own times; the rhs sees its ``p`` row padded).  Threads: numba's
    (``numba.set_num_threads``).

    Returns ``(status int64[B], y_out float64[B, m, n], stats int64[B, 7],
    t_last float64[B], y_last float64[B, n])``, m the longest output grid; row b is exactly
    what ``solve(rhs, t0[b], y0[b], t_out[b], p[b], rtol, atol, h0, max_steps, t_stops[b],
    struct)`` returns, its outputs in ``y_out[b, :len(t_out[b])]`` (the rows past them NaN).
    """
    run = BatchIntegrator(rhs, t0, y0, t_out, p, rtol, atol, h0, max_steps, t_stops, struct)
    run.advance()
    return run.result()
