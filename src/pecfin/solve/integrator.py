"""Compiled adaptive implicit integrator for the stiff fish/fin ODEs.

The whole integration loop runs inside numba: stepping, Newton iterations,
the finite-difference Jacobian, the LU factorisations and the dense output.
The right-hand side is an ``@njit`` function passed as the first argument::

    @njit
    def rhs(t, y, p):          # y: float64[::1] (n), p: float64[::1]
        return dydt            # a NEW C-contiguous float64[n] array

    status, y_out, stats, t_last, y_last = solve(rhs, t0, y0, t_out, p, rtol, atol,
                                                 h0, max_steps[, t_stops, struct])
    # batch of B problems (rows of p, and of y0), in parallel threads:
    status, y_out, stats, t_last, y_last = solve_batch(rhs, t0, y0, t_out, P, rtol, atol,
                                                       h0, max_steps[, t_stops, struct])

See :func:`solve` for the arguments and the return tuple.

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
  elimination (:func:`_structured_solve`): only the core (velocities and the
  rest) is LU-factorised, and the quadratures get their own small system;
  for pecfin's 22 states that is 9 + 7 instead of 22 unknowns, an LU pair in
  1.5 us instead of 5 us.  The factorisations are the small compiled
  partial-pivoting routines below.  The result equals the dense solve.
* **Newton.**  Simplified Newton with Hairer's convergence-rate control
  (theta, faccon, predicted divergence -> smaller step); starting values are
  extrapolated from the previous step's collocation polynomial.  Stopping
  test: predicted remaining error <= 0.03 of the tolerance (RADAU5:
  min(0.03, sqrt(rtol)), which costs ~40 % more rhs calls at rtol 1e-6 for the
  same accuracy).
* **Jacobian and LU reuse.**  The Jacobian (forward differences, one rhs call
  per column that is not ``inert``, increments sqrt(eps*max(1e-5, |y_j|))) is
  computed once and recomputed only when the Newton contraction factor theta
  of the last step exceeded ``_THET = 0.3`` (RADAU5 default 0.001, which
  recomputes it almost every step on the nonlinear fin problem; on 8 fin runs
  from rest 0.1 recomputed it every ~9 steps, 0.3 every ~45, for 15 % fewer
  rhs calls and the same accuracy), or after a Newton failure with a stale
  Jacobian.  An error-test rejection with good
  Newton convergence only refactorises (RADAU5 recomputes J there too).  The
  LU factors are kept, and the step size left unchanged, while the proposed
  change h_new/h lies in [``_QUOT1``, ``_QUOT2``] = [0.9, 1.5] (RADAU5:
  [1, 1.2]; on pecfin's runs [1, 1.2] takes 5 % fewer steps but as many rhs
  calls, and more LUs).  A linear problem uses a single Jacobian.
* **Step size.**  Gustafsson's predictive controller [G]_ (RADAU5 default),
  safety factor depending on the Newton iterations, 1/5 <= h_new/h <= 8;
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
``solve`` and the ``solve_batch`` kernel are compiled once for all rhs and
cached with ``cache=True`` (numba's cache directory; pecfin sets
NUMBA_CACHE_DIR before numba is imported).  ``solve``'s kernel is compiled at
import (cold cache: ~10-20 s once; warm: < 1 s), the batch kernel on its
first use (cold: ~10 s).  A new rhs costs only its own compilation (~0.2 s).
``solve`` and ``solve_batch`` are Python functions that check and convert
their arguments; the rhs must return a C-contiguous float64 array
(``np.empty``, arithmetic on such arrays: fine; a slice such as ``y[::2]``:
not).  From ``@njit`` code call ``_radau5`` itself, as ``pecfin.batch`` does.
The core and its helpers use fast-math flags that keep NaN and inf semantics
(contraction, reciprocals, reassociation), since failures are detected by them.

References
----------
.. [HW] E. Hairer, G. Wanner, *Solving Ordinary Differential Equations II.
   Stiff and Differential-Algebraic Problems*, 2nd ed., Springer 1996,
   Sec. IV.8, and their Fortran code RADAU5.
.. [G] K. Gustafsson, "Control-theoretic techniques for stepsize selection
   in implicit Runge-Kutta methods", ACM TOMS 20 (1994) 496-517.
"""

import numpy as np
from numba import njit, prange, types

__all__ = ["solve", "solve_batch", "STATUS_MESSAGES", "STATS_FIELDS"]

STATUS_MESSAGES = {
    0: "success",
    1: "maximum number of steps reached",
    2: "step size became too small",
    3: "non-finite value in the state or its derivative",
}
STATS_FIELDS = ("n_steps", "n_rejected", "n_rhs", "n_jac", "n_lu")

# --- Radau IIA(5) constants ------------------------------------------------
_S6 = 6.0 ** 0.5
_C1 = (4.0 - _S6) / 10.0
_C2 = (4.0 + _S6) / 10.0
_C1M1 = _C1 - 1.0
_C2M1 = _C2 - 1.0
_C1MC2 = _C1 - _C2
_INV_C1, _INV_C2, _INV_C1M1, _INV_C2M1, _INV_C1MC2 = (1.0 / _C1, 1.0 / _C2, 1.0 / _C1M1,
                                                      1.0 / _C2M1, 1.0 / _C1MC2)
# error estimator weights (Hairer's DD1..DD3)
_DD1 = -(13.0 + 7.0 * _S6) / 3.0
_DD2 = (-13.0 + 7.0 * _S6) / 3.0
_DD3 = -1.0 / 3.0
# eigenvalues of A^-1: gamma (real) and alpha -/+ i beta
_MU_R = 3.0 + 3.0 ** (2.0 / 3.0) - 3.0 ** (1.0 / 3.0)
_ALPH = 3.0 + 0.5 * (3.0 ** (1.0 / 3.0) - 3.0 ** (2.0 / 3.0))
_BETA = 0.5 * (3.0 ** (5.0 / 6.0) + 3.0 ** (7.0 / 6.0))
# T^-1 A^-1 T = [[gamma, 0, 0], [0, alpha, beta], [0, -beta, alpha]]
_T11, _T12, _T13 = 0.09443876248897524, -0.14125529502095421, 0.03002919410514742
_T21, _T22, _T23 = 0.25021312296533332, 0.20412935229379994, -0.38294211275726192
_T31, _T32 = 1.0, 1.0  # _T33 = 0
_TI11, _TI12, _TI13 = 4.17871859155190428, 0.32768282076106237, 0.52337644549944951
_TI21, _TI22, _TI23 = -4.17871859155190428, -0.32768282076106237, 0.47662355450055044
_TI31, _TI32, _TI33 = 0.50287263494578682, -2.57192694985560522, 0.59603920482822492

# --- control parameters (RADAU5 defaults unless noted) ----------------------
_EPS = 2.220446049250313e-16
_NIT = 7          # max Newton iterations
_SAFE = 0.9
_FACL = 5.0       # h_new >= h / _FACL
_FACR = 0.125     # h_new <= h / _FACR
_THET = 0.3       # recompute J after a step whose Newton rate theta exceeded this (RADAU5: 0.001)
_QUOT1 = 0.9      # keep h and LU if h_new/h in [_QUOT1, _QUOT2]
_QUOT2 = 1.5      # (RADAU5: 1.2)
_HMIN_REL = 1e-14
# fast-math flags that keep NaN and inf semantics (failures are detected by them): FMA
# contraction, reciprocals, reassociation, signed zeros ignored
_FASTMATH = {"contract", "arcp", "reassoc", "nsz"}


# --- small dense LU with partial pivoting (real or complex) -----------------
@njit(cache=True, fastmath=_FASTMATH)
def _lu_factor(a, piv):
    """In-place LU with row pivoting (LAPACK getrf convention). 0 if regular."""
    n = a.shape[0]
    info = 0
    for k in range(n):
        m = k
        amax = abs(a[k, k])
        for i in range(k + 1, n):
            v = abs(a[i, k])
            if v > amax:
                amax = v
                m = i
        piv[k] = m
        if amax == 0.0:
            info = k + 1
            continue
        if m != k:
            for j in range(n):
                tmp = a[k, j]
                a[k, j] = a[m, j]
                a[m, j] = tmp
        inv = 1.0 / a[k, k]
        for i in range(k + 1, n):
            lik = a[i, k] * inv
            a[i, k] = lik
            if lik != 0.0:
                for j in range(k + 1, n):
                    a[i, j] -= lik * a[k, j]
    return info


@njit(cache=True, fastmath=_FASTMATH, inline="always")  # no reference counting of its arrays
def _lu_solve(a, piv, b):
    """Solve a x = b in place (b overwritten) with factors from _lu_factor."""
    n = a.shape[0]
    for k in range(n):
        m = piv[k]
        if m != k:
            tmp = b[k]
            b[k] = b[m]
            b[m] = tmp
    for i in range(n):
        s = b[i]
        for j in range(i):
            s -= a[i, j] * b[j]
        b[i] = s
    for i in range(n - 1, -1, -1):
        s = b[i]
        for j in range(i + 1, n):
            s -= a[i, j] * b[j]
        b[i] = s / a[i, i]


@njit(cache=True, fastmath=_FASTMATH, inline="always")  # no reference counting of its arrays
def _all_finite(v):
    for i in range(v.shape[0]):
        if not np.isfinite(v[i]):
            return False
    return True


@njit(cache=True)
def _rms(v, scal):
    s = 0.0
    n = v.shape[0]
    for i in range(n):
        q = v[i] / scal[i]
        s += q * q
    return np.sqrt(s / n)


@njit(cache=True, fastmath=_FASTMATH, inline="always")  # no reference counting of its arrays
def _rms_scaled(v, iscal):
    """RMS of v_i * iscal_i (iscal: inverse error scales)."""
    s = 0.0
    n = v.shape[0]
    for i in range(n):
        q = v[i] * iscal[i]
        s += q * q
    return np.sqrt(s / n)


@njit(cache=True, fastmath=_FASTMATH, inline="always")
def _shifted(jac, idx, fac1, mc, e1, e2):
    """e1 = fac1 I - J[idx, idx] and e2 = mc I - J[idx, idx]."""
    for a in range(idx.shape[0]):
        for b in range(idx.shape[0]):
            e1[a, b] = -jac[idx[a], idx[b]]
            e2[a, b] = -jac[idx[a], idx[b]]
        e1[a, a] += fac1
        e2[a, a] += mc


@njit(cache=True, fastmath=_FASTMATH)
def _build_matrices(jac, h, e1, e2, q1, q2, core, pos, vloc, quad):
    """The reduced iteration matrices for c = gamma/h (real: e1, q1) and c = (alpha - i beta)/h
    (complex: e2, q2); see :func:`_structured_solve`."""
    fac1 = _MU_R / h
    mc = complex(_ALPH / h, -_BETA / h)
    _shifted(jac, core, fac1, mc, e1, e2)
    for a in range(core.shape[0]):
        for k in range(pos.shape[0]):           # J_CP x_P with x_P = (b_P + x_V) / c
            jk = jac[core[a], pos[k]]
            e1[a, vloc[k]] -= jk / fac1
            e2[a, vloc[k]] -= jk / mc
    _shifted(jac, quad, fac1, mc, q1, q2)


@njit(cache=True, fastmath=_FASTMATH, inline="always")  # no reference counting of its arrays
def _structured_solve(c, e, piv, qm, qpiv, jac, b, xr, xq, core, pos, vel, quad):
    """Solve (c I - J) x = b in place (b real or complex) by block elimination.

    The state splits into positions P with y_P' = y_V exactly (V, their velocities, are part
    of the core C), quadratures Q that no core or position derivative depends on, and the
    core C. Then x_P = (b_P + x_V) / c, the core solves the reduced system
    (c I - J_CC - J_CP E_V / c) x_C = b_C + J_CP b_P / c (factors ``e``), and the
    quadratures (c I - J_QQ) x_Q = b_Q + J_QC x_C + J_QP x_P (factors ``qm``). With no
    structure C is the whole state and this is the plain LU solve.
    """
    m = core.shape[0]
    npos = pos.shape[0]
    ci = 1.0 / c
    for a in range(m):
        s = b[core[a]]
        for k in range(npos):
            s += jac[core[a], pos[k]] * b[pos[k]] * ci
        xr[a] = s
    _lu_solve(e, piv, xr)
    nq = quad.shape[0]
    for a in range(nq):
        s = b[quad[a]]
        for j in range(m):
            s += jac[quad[a], core[j]] * xr[j]
        xq[a] = s
    for a in range(m):
        b[core[a]] = xr[a]
    for k in range(npos):
        x = (b[pos[k]] + b[vel[k]]) * ci
        b[pos[k]] = x
        for a in range(nq):
            xq[a] += jac[quad[a], pos[k]] * x
    _lu_solve(qm, qpiv, xq)
    for a in range(nq):
        b[quad[a]] = xq[a]


@njit(cache=True)
def _split_structure(struct, n):
    """Decode ``struct`` (see :func:`solve`): core, pos, vel, the position of each vel in the
    core, quad, and the Jacobian columns to difference (all but the inert ones)."""
    npos = nq = ni = 0
    if struct.shape[0] > 0:
        npos, nq, ni = struct[0], struct[1], struct[2]
    pos = struct[3:3 + npos].copy()
    vel = struct[3 + npos:3 + 2 * npos].copy()
    quad = struct[3 + 2 * npos:3 + 2 * npos + nq].copy()
    inert = struct[3 + 2 * npos + nq:3 + 2 * npos + nq + ni]
    kind = np.zeros(n, dtype=np.int64)
    for k in range(npos):
        kind[pos[k]] = 1
    for k in range(nq):
        kind[quad[k]] = 2
    core = np.empty(n - npos - nq, dtype=np.int64)
    loc = np.full(n, -1, dtype=np.int64)
    m = 0
    for i in range(n):
        if kind[i] == 0:
            core[m] = i
            loc[i] = m
            m += 1
    vloc = np.empty(npos, dtype=np.int64)
    for k in range(npos):
        vloc[k] = loc[vel[k]]
    cols = np.ones(n, dtype=np.bool_)
    for k in range(ni):
        cols[inert[k]] = False
    return core, pos, vel, vloc, quad, cols


@njit(cache=True)
def _fd_jacobian(rhs, t, y, f0, p, jac, cols):
    """Forward differences over the columns in ``cols`` (the others stay as they are: zero);
    returns the number of rhs calls."""
    n = y.shape[0]
    calls = 0
    for j in range(n):
        if not cols[j]:
            continue
        ysafe = y[j]
        delt = np.sqrt(_EPS * max(1e-5, abs(ysafe)))
        y[j] = ysafe + delt
        delt = y[j] - ysafe
        fj = rhs(t, y, p)
        calls += 1
        y[j] = ysafe
        for i in range(n):
            jac[i, j] = (fj[i] - f0[i]) / delt
    return calls


@njit(cache=True)
def _initial_step(rhs, t0, y0, f0, p, t_span, atol, rtol):
    """Hairer-Norsett-Wanner I, II.4 starting step, error order 3."""
    n = y0.shape[0]
    scal = np.empty(n)
    for i in range(n):
        scal[i] = atol[i] + rtol * abs(y0[i])
    d0 = _rms(y0, scal)
    d1 = _rms(f0, scal)
    if d0 < 1e-5 or d1 < 1e-5:
        h0 = 1e-6
    else:
        h0 = 0.01 * d0 / d1
    h0 = min(h0, t_span)
    y1 = np.empty(n)
    for i in range(n):
        y1[i] = y0[i] + h0 * f0[i]
    f1 = rhs(t0 + h0, y1, p)
    df = np.empty(n)
    for i in range(n):
        df[i] = f1[i] - f0[i]
    d2 = _rms(df, scal) / h0
    if not np.isfinite(d2):
        return h0 * 0.01
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = max(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / max(d1, d2)) ** 0.25
    return min(100.0 * h0, h1, t_span)


# The rhs is passed to the core as a first-class function (a C function
# pointer) of one fixed signature, so the core is compiled once, cached to disk
# and shared by every rhs; only the small ``solve`` wrappers are compiled per rhs.
@njit(cache=True)
def _next_boundary(t_stops, istop, t, t_end, tol):
    """The next step boundary after t: the first stop beyond t + tol that lies before
    t_end - tol, else t_end; returns (index of that stop, boundary)."""
    nstops = t_stops.shape[0]
    while istop < nstops and t_stops[istop] <= t + tol:
        istop += 1
    if istop < nstops and t_stops[istop] < t_end - tol:
        return istop, t_stops[istop]
    return istop, t_end


RHS_SIGNATURE = types.float64[::1](types.float64, types.float64[::1], types.float64[::1])
_RHS_TYPE = types.FunctionType(RHS_SIGNATURE)
_CORE_SIGNATURE = types.Tuple((types.int64, types.float64, types.float64[::1]))(
    _RHS_TYPE, types.float64, types.float64[::1], types.float64[::1], types.float64[::1],
    types.float64, types.float64[::1], types.float64, types.int64, types.float64[::1],
    types.int64[::1], types.float64[:, ::1], types.int64[::1])


@njit(_CORE_SIGNATURE, cache=True, fastmath=_FASTMATH)
def _radau5(rhs, t0, y0, t_out, p, rtol, atol, h0, max_steps, t_stops, struct, y_out, stats):
    """Core integrator; fills y_out (pre-filled with NaN) and stats in place.

    Returns (status, t_last, y_last).
    """
    n = y0.shape[0]
    nout = t_out.shape[0]
    t_end = t_out[nout - 1]
    span = t_end - t0

    # tolerances used as given (RADAU5's transformation 0.1*rtol**(2/3) is
    # deliberately not applied: with it the global error is ~10-20 x rtol)
    rtol_t = rtol
    atol_t = np.empty(n)
    for i in range(n):
        atol_t[i] = atol[i]
    fnewt = max(10.0 * _EPS / rtol_t, 0.03)  # RADAU5: min(0.03, sqrt(rtol))
    cfac = _SAFE * (1 + 2 * _NIT)

    y = np.empty(n)
    for i in range(n):
        y[i] = y0[i]
    t = t0

    kout = 0
    while kout < nout and t_out[kout] <= t0:
        for i in range(n):
            y_out[kout, i] = y[i]
        kout += 1

    f0 = rhs(t, y, p)
    stats[2] += 1
    if not (_all_finite(f0) and _all_finite(y)):
        return 3, t, y
    if kout >= nout or span <= 0.0:
        return 0, t, y

    if h0 > 0.0:
        h = min(h0, span)
    else:
        h = _initial_step(rhs, t0, y, f0, p, span, atol_t, rtol_t)
        stats[2] += 1

    # step boundaries: the sorted t_stops inside (t0, t_end), then t_end
    hmin_base = _HMIN_REL * abs(span)
    btol = 100.0 * hmin_base   # a step ending this close to a boundary is stretched onto it
    istop, tb = _next_boundary(t_stops, 0, t, t_end, btol)
    land = False
    nonfinite = False   # last failures came from non-finite rhs values
    landed = False      # since landing on a stop, no step accepted yet
    h_prop = h          # step proposed before clipping to a stop
    h_stop_hint = np.inf  # first accepted step after the previous stop (x growth)
    if t + h >= tb - btol:
        h = tb - t
        land = True

    # work arrays
    core, pos, vel, vloc, quad, cols = _split_structure(struct, n)
    m = core.shape[0]
    nq = quad.shape[0]
    jac = np.zeros((n, n))
    e1 = np.empty((m, m))
    e2 = np.empty((m, m), dtype=np.complex128)
    eq1 = np.empty((nq, nq))
    eq2 = np.empty((nq, nq), dtype=np.complex128)
    piv1 = np.empty(m, dtype=np.int64)
    piv2 = np.empty(m, dtype=np.int64)
    qpiv1 = np.empty(nq, dtype=np.int64)
    qpiv2 = np.empty(nq, dtype=np.int64)
    xr1 = np.empty(m)
    xr2 = np.empty(m, dtype=np.complex128)
    xq1 = np.empty(nq)
    xq2 = np.empty(nq, dtype=np.complex128)
    z1 = np.zeros(n)
    z2 = np.zeros(n)
    z3 = np.zeros(n)
    w1 = np.zeros(n)
    w2 = np.zeros(n)
    w3 = np.zeros(n)
    ys1 = np.empty(n)
    ys2 = np.empty(n)
    ys3 = np.empty(n)
    r1 = np.empty(n)
    rc = np.empty(n, dtype=np.complex128)
    cont1 = np.zeros(n)
    cont2 = np.zeros(n)
    cont3 = np.zeros(n)
    iscal = np.empty(n)
    errv = np.empty(n)
    f2 = np.empty(n)
    ynew = np.empty(n)

    for i in range(n):
        iscal[i] = 1.0 / (atol_t[i] + rtol_t * abs(y[i]))   # inverse error scales

    need_jac = True
    need_lu = True
    caljac = False
    first = True
    reject = False
    naccpt = 0
    hold = h
    hacc = h
    erracc = 1e-2
    faccon = 1.0
    theta = _THET

    while True:
        if need_jac:
            stats[2] += _fd_jacobian(rhs, t, y, f0, p, jac, cols)
            stats[3] += 1
            caljac = True
            need_jac = False
            need_lu = True
            if not _all_finite(jac.ravel()):
                return 3, t, y
        if need_lu:
            _build_matrices(jac, h, e1, e2, eq1, eq2, core, pos, vloc, quad)
            info1 = _lu_factor(e1, piv1) + _lu_factor(eq1, qpiv1)
            info2 = _lu_factor(e2, piv2) + _lu_factor(eq2, qpiv2)
            stats[4] += 1
            need_lu = False
            if info1 != 0 or info2 != 0:
                # singular iteration matrix: halve the step
                h *= 0.5
                land = False
                reject = True
                need_lu = True
                if abs(h) < max(hmin_base, _HMIN_REL * abs(t)) or 0.1 * abs(h) <= abs(t) * _EPS:
                    return (3 if nonfinite else 2), t, y
                continue

        # --- attempt a step of size h -----------------------------------
        if stats[0] + stats[1] >= max_steps:
            return 1, t, y
        if abs(h) < max(hmin_base, _HMIN_REL * abs(t)) or 0.1 * abs(h) <= abs(t) * _EPS:
            # the step collapsed; say why if it was non-finite rhs values
            return (3 if nonfinite else 2), t, y

        if land:
            t_new = tb
        else:
            t_new = t + h

        # starting values
        if first:
            for i in range(n):
                z1[i] = 0.0
                z2[i] = 0.0
                z3[i] = 0.0
                w1[i] = 0.0
                w2[i] = 0.0
                w3[i] = 0.0
        else:
            c3q = h / hold
            c1q = _C1 * c3q
            c2q = _C2 * c3q
            for i in range(n):
                ak1 = cont1[i]
                ak2 = cont2[i]
                ak3 = cont3[i]
                a = c1q * (ak1 + (c1q - _C2M1) * (ak2 + (c1q - _C1M1) * ak3))
                b = c2q * (ak1 + (c2q - _C2M1) * (ak2 + (c2q - _C1M1) * ak3))
                c = c3q * (ak1 + (c3q - _C2M1) * (ak2 + (c3q - _C1M1) * ak3))
                z1[i] = a
                z2[i] = b
                z3[i] = c
                w1[i] = _TI11 * a + _TI12 * b + _TI13 * c
                w2[i] = _TI21 * a + _TI22 * b + _TI23 * c
                w3[i] = _TI31 * a + _TI32 * b + _TI33 * c

        # simplified Newton iteration
        fac1 = _MU_R / h
        mc = complex(_ALPH / h, -_BETA / h)
        faccon = max(faccon, _EPS) ** 0.8
        theta = _THET
        newt = 0
        dynold = 1.0
        thqold = 1.0
        newton_ok = False
        hfail = 0.5  # step factor on Newton failure
        while True:
            if newt >= _NIT:
                break
            for i in range(n):
                ys1[i] = y[i] + z1[i]
                ys2[i] = y[i] + z2[i]
                ys3[i] = y[i] + z3[i]
            a1 = rhs(t + _C1 * h, ys1, p)
            a2 = rhs(t + _C2 * h, ys2, p)
            a3 = rhs(t + h, ys3, p)
            stats[2] += 3
            if not (_all_finite(a1) and _all_finite(a2) and _all_finite(a3)):
                nonfinite = True
                break
            for i in range(n):
                g1 = _TI11 * a1[i] + _TI12 * a2[i] + _TI13 * a3[i]
                g2 = _TI21 * a1[i] + _TI22 * a2[i] + _TI23 * a3[i]
                g3 = _TI31 * a1[i] + _TI32 * a2[i] + _TI33 * a3[i]
                r1[i] = g1 - fac1 * w1[i]
                rc[i] = complex(g2, g3) - mc * complex(w2[i], w3[i])
            _structured_solve(fac1, e1, piv1, eq1, qpiv1, jac, r1, xr1, xq1, core, pos, vel, quad)
            _structured_solve(mc, e2, piv2, eq2, qpiv2, jac, rc, xr2, xq2, core, pos, vel, quad)
            newt += 1
            dyno = 0.0
            for i in range(n):
                s = iscal[i]
                q1 = r1[i] * s
                q2 = rc[i].real * s
                q3 = rc[i].imag * s
                dyno += q1 * q1 + q2 * q2 + q3 * q3
            dyno = np.sqrt(dyno / (3 * n))
            if not np.isfinite(dyno):
                nonfinite = True
                break
            if newt > 1 and newt < _NIT:
                thq = dyno / dynold
                if newt == 2:
                    theta = thq
                else:
                    theta = np.sqrt(thq * thqold)
                thqold = thq
                if theta < 0.99:
                    faccon = theta / (1.0 - theta)
                    dyth = faccon * dyno * theta ** (_NIT - 1 - newt) / fnewt
                    if dyth >= 1.0:
                        qnewt = max(1e-4, min(20.0, dyth))
                        hfail = 0.8 * qnewt ** (-1.0 / (4.0 + _NIT - 1 - newt))
                        break
                else:
                    break
            dynold = max(dyno, _EPS)
            for i in range(n):
                f1i = w1[i] + r1[i]
                f2i = w2[i] + rc[i].real
                f3i = w3[i] + rc[i].imag
                w1[i] = f1i
                w2[i] = f2i
                w3[i] = f3i
                z1[i] = _T11 * f1i + _T12 * f2i + _T13 * f3i
                z2[i] = _T21 * f1i + _T22 * f2i + _T23 * f3i
                z3[i] = _T31 * f1i + _T32 * f2i
            if faccon * dyno <= fnewt:
                newton_ok = True
                break

        if not newton_ok:
            stats[1] += 1
            h *= hfail
            reject = True
            land = False
            if caljac:
                need_lu = True
            else:
                need_jac = True
            continue

        # --- error estimate -------------------------------------------------
        hee1 = _DD1 / h
        hee2 = _DD2 / h
        hee3 = _DD3 / h
        for i in range(n):
            f2[i] = hee1 * z1[i] + hee2 * z2[i] + hee3 * z3[i]
            errv[i] = f2[i] + f0[i]
        _structured_solve(fac1, e1, piv1, eq1, qpiv1, jac, errv, xr1, xq1, core, pos, vel, quad)
        err = max(_rms_scaled(errv, iscal), 1e-10)
        if err >= 1.0 and (first or reject or landed):
            for i in range(n):
                ys1[i] = y[i] + errv[i]
            fe = rhs(t, ys1, p)
            stats[2] += 1
            for i in range(n):
                errv[i] = fe[i] + f2[i]
            _structured_solve(fac1, e1, piv1, eq1, qpiv1, jac, errv, xr1, xq1, core, pos, vel,
                              quad)
            err = max(_rms_scaled(errv, iscal), 1e-10)
        if not np.isfinite(err):
            err = 1e10

        fac = min(_SAFE, cfac / (newt + 2 * _NIT))
        quot = max(_FACR, min(_FACL, err ** 0.25 / fac))
        hnew = h / quot

        if err < 1.0:
            # --- step accepted ------------------------------------------
            first = False
            nonfinite = False
            naccpt += 1
            stats[0] += 1
            if naccpt > 1 and not (reject or landed):
                facgus = (hacc / h) * (err * err / erracc) ** 0.25 / _SAFE
                facgus = max(_FACR, min(_FACL, facgus))
                quot = max(quot, facgus)
                hnew = h / quot
            hacc = h
            erracc = max(1e-2, err)
            if landed:
                h_stop_hint = h * min(2.0, max(1.0, hnew / h))
            for i in range(n):
                ynew[i] = y[i] + z3[i]
            if not _all_finite(ynew):
                return 3, t, y
            hold = h
            t = t_new
            for i in range(n):
                y[i] = ynew[i]
                z1i = z1[i]
                z2i = z2[i]
                z3i = z3[i]
                c1 = (z2i - z3i) * _INV_C2M1
                ak = (z1i - z2i) * _INV_C1MC2
                acont3 = z1i * _INV_C1
                acont3 = (ak - acont3) * _INV_C2
                c2 = (ak - c1) * _INV_C1M1
                cont1[i] = c1
                cont2[i] = c2
                cont3[i] = c2 - acont3
            # dense output for the outputs in (t - hold, t]
            while kout < nout and t_out[kout] <= t:
                s = (t_out[kout] - t) / hold
                if s >= 0.0:
                    for i in range(n):
                        y_out[kout, i] = y[i]
                else:
                    for i in range(n):
                        y_out[kout, i] = y[i] + s * (cont1[i] + (s - _C2M1) * (
                            cont2[i] + (s - _C1M1) * cont3[i]))
                kout += 1
            for i in range(n):
                iscal[i] = 1.0 / (atol_t[i] + rtol_t * abs(y[i]))
            caljac = False
            if land:
                if t >= t_end:
                    return 0, t, y
                # landed on a stop: continue with the step size before clipping
                istop, tb = _next_boundary(t_stops, istop, t, t_end, btol)
                hnew = max(hnew, h_prop)
                hnew = min(hnew, h_stop_hint)
                land = False
                landed = True
            else:
                landed = False
            f0 = rhs(t, y, p)
            stats[2] += 1
            if not _all_finite(f0):
                return 3, t, y
            if reject:
                hnew = min(hnew, h)
            reject = False
            if t + hnew >= tb - btol:
                h_prop = hnew
                h = tb - t
                land = True
            else:
                qt = hnew / h
                if theta <= _THET and _QUOT1 <= qt <= _QUOT2 and t + h < tb - btol:
                    continue  # keep h, Jacobian and LU
                h = hnew
            if theta <= _THET:
                need_lu = True
            else:
                need_jac = True
        else:
            # --- step rejected --------------------------------------------
            stats[1] += 1
            reject = True
            land = False
            if first:
                h *= 0.1
            else:
                h = hnew
            if caljac or theta <= _THET:
                need_lu = True
            else:
                need_jac = True


def _check_structure(struct, n):
    """The structure array of :func:`solve`, checked: int64, indices in range, positions,
    velocities and quadratures disjoint."""
    if struct is None:
        return np.empty(0, dtype=np.int64)
    s = np.ascontiguousarray(struct, dtype=np.int64).reshape(-1)
    if s.size == 0:
        return s
    if s.size < 3 or np.any(s[:3] < 0) or s.size != 3 + 2 * s[0] + s[1] + s[2]:
        raise ValueError("struct must be [n_pos, n_quad, n_inert, pos..., vel..., quad..., "
                         "inert...]")
    idx = s[3:]
    if np.any(idx < 0) or np.any(idx >= n):
        raise ValueError(f"struct indices must lie in [0, {n})")
    parts = s[3:3 + 2 * s[0] + s[1]]
    if np.unique(parts).size != parts.size:
        raise ValueError("struct: positions, velocities and quadratures must be distinct states")
    return s


def _check_inputs(t0, t_out, rtol, atolv):
    if t_out.shape[0] < 1:
        raise ValueError("t_out must hold at least one time")
    if not (rtol > 0.0):
        raise ValueError("rtol must be > 0")
    if not (t_out[0] >= t0):
        raise ValueError("t_out[0] must be >= t0")
    if np.any(np.diff(t_out) < 0.0) or np.any(np.isnan(t_out)):
        raise ValueError("t_out must be non-decreasing")
    if not np.all(atolv >= 0.0):
        raise ValueError("atol must be >= 0")


def _arrays(t0, y0, t_out, rtol, atol, t_stops, struct, n):
    """The compiled kernels' argument arrays, checked."""
    t_out = np.ascontiguousarray(t_out, dtype=np.float64).reshape(-1)
    atolv = np.array(np.broadcast_to(np.asarray(atol, dtype=np.float64), (n,)))  # writable
    _check_inputs(float(t0), t_out, float(rtol), atolv)
    stops = np.empty(0) if t_stops is None else np.sort(
        np.asarray(t_stops, dtype=np.float64).reshape(-1))
    return t_out, atolv, stops, _check_structure(struct, n)


_F64 = types.float64
_I64 = types.int64
_A1 = types.float64[::1]
_A2 = types.float64[:, ::1]
_IA1 = types.int64[::1]


@njit((_RHS_TYPE, _F64, _A1, _A1, _A1, _F64, _A1, _F64, _I64, _A1, _IA1), cache=True)
def _solve_kernel(rhs, t0, y0, t_out, p, rtol, atol, h0, max_steps, t_stops, struct):
    y_out = np.full((t_out.shape[0], y0.shape[0]), np.nan)
    stats = np.zeros(5, dtype=np.int64)
    status, t_last, y_last = _radau5(rhs, t0, y0.copy(), t_out, p, rtol, atol, h0,
                                     max_steps, t_stops, struct, y_out, stats)
    return status, y_out, stats, t_last, y_last.copy()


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
        the Newton systems small (see :func:`_structured_solve`): ``y[pos[k]]' =
        y[vel[k]]`` exactly; no derivative outside ``quad`` depends on the
        ``quad`` states; nothing depends on the ``inert`` states (their Jacobian
        columns are zero and are not differenced).  Omit it for a dense system.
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
    stats : int64[5]
        (n_steps accepted, n_rejected (error test + Newton failures), n_rhs
        calls (Jacobian columns included), n_jac evaluations, n_lu
        factorisations (each = one real + one complex LU)); see STATS_FIELDS.
    t_last : float
        ``t_out[-1]`` on success, else the time of the failure (the last
        accepted point).
    y_last : float64[n]
        The state at ``t_last`` (a copy).
    """
    y0 = np.ascontiguousarray(y0, dtype=np.float64).reshape(-1)
    t_out, atolv, stops, s = _arrays(t0, y0, t_out, rtol, atol, t_stops, struct, y0.shape[0])
    return _solve_kernel(rhs, float(t0), y0, t_out, np.ascontiguousarray(p, dtype=np.float64),
                         float(rtol), atolv, float(h0), int(max_steps), stops, s)


def _batch_kernel_py(rhs, t0, y0, t_out, p, rtol, atol, h0, max_steps, t_stops, struct):
    nb = y0.shape[0]
    n = y0.shape[1]
    nout = t_out.shape[0]
    status = np.zeros(nb, dtype=np.int64)
    y_out = np.full((nb, nout, n), np.nan)
    stats = np.zeros((nb, 5), dtype=np.int64)
    t_last = np.empty(nb)
    y_last = np.empty((nb, n))
    for b in prange(nb):
        st, tl, yl = _radau5(rhs, t0, y0[b].copy(), t_out, p[b].copy(), rtol, atol, h0,
                             max_steps, t_stops, struct, y_out[b], stats[b])
        status[b] = st
        t_last[b] = tl
        for i in range(n):
            y_last[b, i] = yl[i]
    return status, y_out, stats, t_last, y_last


_BATCH_SIGNATURE = (_RHS_TYPE, _F64, _A2, _A1, _A2, _F64, _A1, _F64, _I64, _A1, _IA1)
# compiled (or loaded from the cache) on the first solve_batch call, not at import
_batch_kernel = njit(parallel=True, cache=True)(_batch_kernel_py)


def solve_batch(rhs, t0, y0, t_out, p, rtol, atol, h0, max_steps, t_stops=None, struct=None):
    """Run ``solve`` on many independent problems in parallel (``numba.prange``).

    A Python function around a compiled, cached ``parallel=True`` kernel.  ``y0`` is a 2-D
    array [B, n] (or 1-D [n], used for every problem) and ``p`` a 2-D array [B, k]: row b is
    one problem; ``t0``, ``t_out``, ``rtol``, ``atol`` (scalar or [n]), ``h0``,
    ``max_steps``, ``t_stops`` and ``struct`` are shared.  Threads: numba's
    (``numba.set_num_threads``).

    Returns ``(status int64[B], y_out float64[B, m, n], stats int64[B, 5],
    t_last float64[B], y_last float64[B, n])``; row b is exactly what
    ``solve(rhs, t0, y0[b], t_out, p[b], rtol, atol, h0, max_steps, t_stops, struct)``
    returns.
    """
    p = np.ascontiguousarray(p, dtype=np.float64)
    if p.ndim != 2:
        raise ValueError("p must be a 2-D array [B, k]")
    y0 = np.asarray(y0, dtype=np.float64)
    if y0.ndim == 1:
        y0 = np.broadcast_to(y0, (p.shape[0], y0.shape[0]))
    y0 = np.ascontiguousarray(y0)
    if y0.ndim != 2 or y0.shape[0] != p.shape[0]:
        raise ValueError("y0 must be [n] or [B, n] with B = len(p)")
    t_out, atolv, stops, s = _arrays(t0, y0[0], t_out, rtol, atol, t_stops, struct, y0.shape[1])
    if not _batch_kernel.signatures:
        _batch_kernel.compile(_BATCH_SIGNATURE)
        _batch_kernel.disable_compile()
    return _batch_kernel(rhs, float(t0), y0, t_out, p, float(rtol), atolv, float(h0),
                         int(max_steps), stops, s)
