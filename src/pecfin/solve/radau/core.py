"""The compiled Radau IIA(5) core: an adaptive integration from t0 to t_out[-1], resumable.

:func:`radau5_start` sets a run up in a workspace (:mod:`~pecfin.solve.radau.workspace`: all
of a run's state in arrays the caller owns); :func:`radau5_advance` then steps it for at most
``n_steps`` attempted steps or until ``t >= t_until`` and returns, its state saved in the
workspace, so that the next call continues exactly where it stopped: a run in chunks is
bitwise the run in one call (tests/solve/test_integrator.py). Returning to Python between chunks
lets signal handlers (Ctrl-C) run and wall-time budgets be checked; :func:`radau5` is the
whole run in one call, for compiled callers.

:func:`radau5_advance` is the stepping loop of [HW] Sec. IV.8 (RADAU5's RADCOR): Jacobian and LU
refresh, starting values, the simplified Newton iteration, the error estimate, acceptance
with the collocation polynomial and the dense output, the step-size decision. It is one
algorithm and one function, read best whole, and it is 330 lines because its array stages
cannot leave it without a cost: numba's IR inliner binds every array argument of an inlined
helper to a new variable, a reference-count increment and decrement per argument and call
that its refcount pruning does not remove across loops. Written as inline helpers, the
starting values, Newton residuals, norm and update, error estimate, polynomial and dense
output cost ~0.5 us a step: 4 % on the 60 s swim, 40 % on a 4-state chain (bitwise the
same results). So those stages stay in the loop, each under a comment; what takes only
scalars is a helper (the Newton rate control, the step-size proposal, the collapse test in
:mod:`~pecfin.solve.radau.control`, the collocation polynomial below), and so are the
linear algebra (:mod:`~pecfin.solve.radau.linalg`) and the tableau
(:mod:`~pecfin.solve.radau.tableau`).

The rhs comes in as a first-class function (a C function pointer) of the fixed signature
:data:`RHS_SIGNATURE`, so this core is compiled once, cached to disk and shared by every rhs.
"""
import numpy as np
from numba import njit, types

from pecfin._jit import SOLVER_FASTMATH as FASTMATH
from pecfin.solve.radau.control import (initial_step, newton_rate, next_boundary,
                                        predictive_quotient, step_quotient, too_small)
from pecfin.solve.radau.linalg import (all_finite, build_matrices, couple_groups, factor,
                                       fd_jacobian, group_bounds, lu_factor, newton_solve,
                                       rms_scaled, split_structure)
from pecfin.solve.radau.workspace import (
    F_BTOL, F_ERRACC, F_FACCON, F_FNEWT, F_H, F_HACC, F_HMIN, F_HNEWT, F_HOLD, F_HPROP, F_HSTOP,
    F_RTOL, F_T, F_TB, F_TEND, F_THETA, I_CALJAC, I_FIRST, I_ISTOP, I_KOUT, I_LAND, I_LANDED,
    I_NACCPT, I_NEED_JAC, I_NEED_LU, I_NONFINITE, I_REJECT, I_STALE, I_STATUS, NFW, NIW, NVEC,
    RUNNING, V_ATOL, V_CONT1, V_CONT2, V_CONT3, V_F0, V_ISCAL, V_Y, core_sizes)
from pecfin.solve.radau.tableau import (
    HNEWT_GROWTH, ALPHA, BETA, C1, C1M1, C2, C2M1, DD1, DD2, DD3, EPS, GAMMA, HMIN_REL, INV_C1,
    INV_C1M1, INV_C1MC2, INV_C2, INV_C2M1, NIT, QUOT1, QUOT2, T11, T12, T13, T21, T22, T23, T31,
    T32, THET, TI11, TI12, TI13, TI21, TI22, TI23, TI31, TI32, TI33)

RHS_SIGNATURE = types.float64[::1](types.float64, types.float64[::1], types.float64[::1])
RHS_TYPE = types.FunctionType(RHS_SIGNATURE)
_F64, _I64 = types.float64, types.int64
_A1, _A2, _IA1 = types.float64[::1], types.float64[:, ::1], types.int64[::1]
_C2, _IA2 = types.complex128[:, ::1], types.int64[:, ::1]
#: the workspace's arrays, in order (see :mod:`~pecfin.solve.radau.workspace`)
WORKSPACE_TYPES = (_A1, _IA1, _A2, _A2, _A2, _A2, _C2, _C2, _IA2, _IA2)
START_SIGNATURE = _I64(RHS_TYPE, _F64, _A1, _A1, _A1, _F64, _A1, _F64, _A1, _IA1,
                       *WORKSPACE_TYPES, _A2, _IA1)
ADVANCE_SIGNATURE = _I64(RHS_TYPE, _A1, _A1, _I64, _A1, _IA1, *WORKSPACE_TYPES, _A2, _IA1,
                         _I64, _F64)
CORE_SIGNATURE = types.Tuple((_I64, _F64, _A1))(
    RHS_TYPE, _F64, _A1, _A1, _A1, _F64, _A1, _F64, _I64, _A1, _IA1, _A2, _IA1)


@njit(cache=True, fastmath=FASTMATH, inline="always")
def collocation_increment(s, a1, a2, a3):
    """The collocation polynomial's increment at s (in units of the step, from its end) in
    Newton form on the nodes 0, c2 - 1, c1 - 1."""
    return s * (a1 + (s - C2M1) * (a2 + (s - C1M1) * a3))


@njit(START_SIGNATURE, cache=True, fastmath=FASTMATH)
def radau5_start(rhs, t0, y0, t_out, p, rtol, atol, h0, t_stops, struct,
                 fw, iw, vec, jac, e1, eq1, e2, eq2, piv, qpiv, y_out, stats):
    """Set a run up in the workspace (fw ... qpiv, zeroed): the outputs at t0, f(t0, y0), the
    first step and boundary. Returns iw[I_STATUS]: RUNNING, or the final status if the run
    ended already (0: nothing to integrate, 3: non-finite y0 or f(t0, y0))."""
    n = y0.shape[0]
    nout = t_out.shape[0]
    t_end = t_out[nout - 1]
    span = t_end - t0

    # tolerances used as given (RADAU5's transformation 0.1*rtol**(2/3) is
    # deliberately not applied: with it the global error is ~10-20 x rtol)
    atol_t = vec[V_ATOL]
    for i in range(n):
        atol_t[i] = atol[i]
    fw[F_RTOL] = rtol
    fw[F_FNEWT] = max(10.0 * EPS / rtol, 0.03)  # RADAU5: min(0.03, sqrt(rtol))
    fw[F_TEND] = t_end

    y = vec[V_Y]
    for i in range(n):
        y[i] = y0[i]
    t = t0
    fw[F_T] = t

    kout = 0
    while kout < nout and t_out[kout] <= t0:
        for i in range(n):
            y_out[kout, i] = y[i]
        kout += 1
    iw[I_KOUT] = kout

    f0 = rhs(t, y, p)
    stats[2] += 1
    for i in range(n):
        vec[V_F0, i] = f0[i]
    iw[I_STATUS] = RUNNING
    if not (all_finite(f0) and all_finite(y)):
        iw[I_STATUS] = 3
    elif kout >= nout or span <= 0.0:
        iw[I_STATUS] = 0
    if iw[I_STATUS] != RUNNING:
        return iw[I_STATUS]

    if h0 > 0.0:
        h = min(h0, span)
    else:
        h = initial_step(rhs, t0, y, f0, p, span, atol_t, rtol)
        stats[2] += 1

    # step boundaries: the sorted t_stops inside (t0, t_end), then t_end
    hmin_base = HMIN_REL * abs(span)
    btol = 100.0 * hmin_base   # a step ending this close to a boundary is stretched onto it
    istop, tb = next_boundary(t_stops, 0, t, t_end, btol)
    fw[F_HMIN] = hmin_base
    fw[F_BTOL] = btol
    iw[I_ISTOP] = istop
    fw[F_TB] = tb
    iw[I_NONFINITE] = 0   # last failures came from non-finite rhs values
    iw[I_LANDED] = 0      # since landing on a stop, no step accepted yet
    fw[F_HPROP] = h       # step proposed before clipping to a stop
    fw[F_HSTOP] = np.inf  # first accepted step after the previous stop (x growth)
    fw[F_HNEWT] = np.inf  # the step the Newton iteration last failed at (x growth)
    iw[I_LAND] = 0
    if t + h >= tb - btol:
        h = tb - t
        iw[I_LAND] = 1
    fw[F_H] = h

    for i in range(n):
        vec[V_ISCAL, i] = 1.0 / (atol_t[i] + rtol * abs(y[i]))   # inverse error scales
    iw[I_NEED_JAC] = 1
    iw[I_NEED_LU] = 1
    iw[I_CALJAC] = 0
    iw[I_FIRST] = 1
    iw[I_REJECT] = 0
    iw[I_NACCPT] = 0
    fw[F_HOLD] = h
    fw[F_HACC] = h
    fw[F_ERRACC] = 1e-2
    fw[F_FACCON] = 1.0
    fw[F_THETA] = THET
    return RUNNING


@njit(ADVANCE_SIGNATURE, cache=True, fastmath=FASTMATH)
def radau5_advance(rhs, t_out, p, max_steps, t_stops, struct,
                   fw, iw, vec, jac, e1, eq1, e2, eq2, piv, qpiv, y_out, stats,
                   n_steps, t_until):
    """Continue the run in the workspace for at most ``n_steps`` attempted steps (accepted or
    rejected) or until t >= ``t_until``, filling y_out and stats in place (the arguments as in
    :func:`pecfin.solve.radau.solve`, the same on every call of a run). Returns
    iw[I_STATUS]: RUNNING if paused, else the run's final status."""
    if iw[I_STATUS] != RUNNING:
        return iw[I_STATUS]
    n = vec.shape[1]
    nout = t_out.shape[0]
    # the saved state
    t = fw[F_T]
    h = fw[F_H]
    hold = fw[F_HOLD]
    hacc = fw[F_HACC]
    erracc = fw[F_ERRACC]
    faccon = fw[F_FACCON]
    theta = fw[F_THETA]
    h_prop = fw[F_HPROP]
    h_stop_hint = fw[F_HSTOP]
    h_newton = fw[F_HNEWT]
    tb = fw[F_TB]
    t_end = fw[F_TEND]
    fnewt = fw[F_FNEWT]
    hmin_base = fw[F_HMIN]
    btol = fw[F_BTOL]
    rtol = fw[F_RTOL]
    kout = iw[I_KOUT]
    istop = iw[I_ISTOP]
    need_jac = iw[I_NEED_JAC] != 0
    need_lu = iw[I_NEED_LU] != 0
    caljac = iw[I_CALJAC] != 0
    stale_failed = iw[I_STALE] != 0
    first = iw[I_FIRST] != 0
    reject = iw[I_REJECT] != 0
    land = iw[I_LAND] != 0
    nonfinite = iw[I_NONFINITE] != 0
    landed = iw[I_LANDED] != 0
    naccpt = iw[I_NACCPT]
    y = vec[V_Y]
    f0 = vec[V_F0]
    atol_t = vec[V_ATOL]
    iscal = vec[V_ISCAL]
    cont1 = vec[V_CONT1]
    cont2 = vec[V_CONT2]
    cont3 = vec[V_CONT3]
    piv1 = piv[0]
    piv2 = piv[1]
    qpiv1 = qpiv[0]
    qpiv2 = qpiv[1]

    # the Newton systems' structure and the per-step scratch arrays
    core, pos, vel, vloc, quad, cols = split_structure(struct, n)
    gstart = group_bounds(struct, n)
    m = core.shape[0]
    nq = quad.shape[0]
    c16 = np.complex128
    xr1, xq1, xr2, xq2 = np.empty(m), np.empty(nq), np.empty(m, dtype=c16), np.empty(nq, dtype=c16)
    z1, z2, z3 = np.zeros(n), np.zeros(n), np.zeros(n)            # stage increments z
    w1, w2, w3 = np.zeros(n), np.zeros(n), np.zeros(n)            # w = T^-1 z
    ys1, ys2, ys3 = np.empty(n), np.empty(n), np.empty(n)         # stage states y + z
    r1, rc = np.empty(n), np.empty(n, dtype=c16)                  # Newton residuals
    errv, f2, ynew = np.empty(n), np.empty(n), np.empty(n)

    attempted0 = stats[0] + stats[1]
    status = RUNNING
    while True:
        if stats[0] + stats[1] - attempted0 >= n_steps or t >= t_until:
            break   # pause: status stays RUNNING
        if need_jac:
            stats[2] += fd_jacobian(rhs, t, y, f0, p, jac, cols)
            stats[3] += 1
            caljac = True
            stale_failed = False
            need_jac = False
            need_lu = True
            if not all_finite(jac.ravel()):
                status = 3
                break
        if need_lu:
            build_matrices(jac, h, e1, e2, eq1, eq2, core, pos, vloc, quad)
            couple_groups(e1, e2, gstart)
            info1 = factor(e1, piv1, gstart) + lu_factor(eq1, qpiv1)
            info2 = factor(e2, piv2, gstart) + lu_factor(eq2, qpiv2)
            stats[4] += 1
            need_lu = False
            if info1 != 0 or info2 != 0:
                # singular iteration matrix: halve the step
                h *= 0.5
                land = False
                reject = True
                need_lu = True
                if too_small(h, t, hmin_base):
                    status = 3 if nonfinite else 2
                    break
                continue

        # --- attempt a step of size h -----------------------------------
        if stats[0] + stats[1] >= max_steps:
            status = 1
            break
        if too_small(h, t, hmin_base):
            # the step collapsed; say why if it was non-finite rhs values
            status = 3 if nonfinite else 2
            break
        t_new = tb if land else t + h

        # starting values: zero on the first step, else the last polynomial extrapolated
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
            c1q = C1 * c3q
            c2q = C2 * c3q
            for i in range(n):
                ak1 = cont1[i]
                ak2 = cont2[i]
                ak3 = cont3[i]
                a = collocation_increment(c1q, ak1, ak2, ak3)
                b = collocation_increment(c2q, ak1, ak2, ak3)
                c = collocation_increment(c3q, ak1, ak2, ak3)
                z1[i] = a
                z2[i] = b
                z3[i] = c
                w1[i] = TI11 * a + TI12 * b + TI13 * c
                w2[i] = TI21 * a + TI22 * b + TI23 * c
                w3[i] = TI31 * a + TI32 * b + TI33 * c
        fac1 = GAMMA / h
        mc = complex(ALPHA / h, -BETA / h)
        # simplified Newton iteration: two solves (real and complex shift) an iteration
        faccon = max(faccon, EPS) ** 0.8
        theta = THET
        newt = 0
        dynold = 1.0
        thqold = 1.0
        hfail = 0.5  # step factor on Newton failure
        newton_ok = False
        while newt < NIT:
            for i in range(n):
                ys1[i] = y[i] + z1[i]
                ys2[i] = y[i] + z2[i]
                ys3[i] = y[i] + z3[i]
            a1 = rhs(t + C1 * h, ys1, p)
            a2 = rhs(t + C2 * h, ys2, p)
            a3 = rhs(t + h, ys3, p)
            stats[2] += 3
            if not (all_finite(a1) and all_finite(a2) and all_finite(a3)):
                nonfinite = True
                break
            for i in range(n):      # the residuals in w = T^-1 z, real and complex shift
                g1 = TI11 * a1[i] + TI12 * a2[i] + TI13 * a3[i]
                g2 = TI21 * a1[i] + TI22 * a2[i] + TI23 * a3[i]
                g3 = TI31 * a1[i] + TI32 * a2[i] + TI33 * a3[i]
                r1[i] = g1 - fac1 * w1[i]
                rc[i] = complex(g2, g3) - mc * complex(w2[i], w3[i])
            newton_solve(fac1, e1, piv1, eq1, qpiv1, jac, r1, xr1, xq1, core, pos, vel, quad,
                         gstart)
            newton_solve(mc, e2, piv2, eq2, qpiv2, jac, rc, xr2, xq2, core, pos, vel, quad,
                         gstart)
            newt += 1
            stats[6] += 1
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
            give_up, theta, thqold, faccon, hfail = newton_rate(newt, dyno, dynold, thqold,
                                                                theta, faccon, hfail, fnewt)
            if give_up:
                break
            dynold = max(dyno, EPS)
            for i in range(n):      # w += increment, z = T w
                f1i = w1[i] + r1[i]
                f2i = w2[i] + rc[i].real
                f3i = w3[i] + rc[i].imag
                w1[i] = f1i
                w2[i] = f2i
                w3[i] = f3i
                z1[i] = T11 * f1i + T12 * f2i + T13 * f3i
                z2[i] = T21 * f1i + T22 * f2i + T23 * f3i
                z3[i] = T31 * f1i + T32 * f2i
            if faccon * dyno <= fnewt:
                newton_ok = True
                break
        if not newton_ok:
            stats[1] += 1
            stats[5] += 1       # of which Newton failures (the rest: the error test)
            if not nonfinite:
                h_newton = h
            h *= hfail
            reject = True
            land = False
            if caljac or not stale_failed:
                need_lu = True
                stale_failed = not caljac
            else:
                need_jac = True
            continue

        # error estimate: the embedded order-3 error filtered through (gamma/h I - J)^-1,
        # refined once with an rhs call at y + err on the first step, after a rejection or
        # a stop
        hee1 = DD1 / h
        hee2 = DD2 / h
        hee3 = DD3 / h
        for i in range(n):
            f2[i] = hee1 * z1[i] + hee2 * z2[i] + hee3 * z3[i]
            errv[i] = f2[i] + f0[i]
        newton_solve(fac1, e1, piv1, eq1, qpiv1, jac, errv, xr1, xq1, core, pos, vel, quad,
                     gstart)
        err = max(rms_scaled(errv, iscal), 1e-10)
        if err >= 1.0 and (first or reject or landed):
            for i in range(n):
                ys1[i] = y[i] + errv[i]
            fe = rhs(t, ys1, p)
            stats[2] += 1
            for i in range(n):
                errv[i] = fe[i] + f2[i]
            newton_solve(fac1, e1, piv1, eq1, qpiv1, jac, errv, xr1, xq1, core, pos, vel,
                             quad, gstart)
            err = max(rms_scaled(errv, iscal), 1e-10)
        if not np.isfinite(err):
            err = 1e10
        quot = step_quotient(err, newt)

        if err < 1.0:
            # --- step accepted ------------------------------------------
            first = False
            nonfinite = False
            naccpt += 1
            stats[0] += 1
            if naccpt > 1 and not (reject or landed):
                quot = max(quot, predictive_quotient(h, err, hacc, erracc))
            hnew = min(h / quot, h_newton)
            h_newton *= HNEWT_GROWTH
            hacc = h
            erracc = max(1e-2, err)
            if landed:
                h_stop_hint = h * min(2.0, max(1.0, hnew / h))
            for i in range(n):
                ynew[i] = y[i] + z3[i]
            if not all_finite(ynew):
                status = 3
                break
            hold = h
            t = t_new
            for i in range(n):
                y[i] = ynew[i]
                # the collocation polynomial: divided differences through 0, z1, z2, z3 at
                # the nodes 0, c1, c2, 1 (from the step's end)
                z1i = z1[i]
                z2i = z2[i]
                z3i = z3[i]
                c1 = (z2i - z3i) * INV_C2M1
                ak = (z1i - z2i) * INV_C1MC2
                acont3 = z1i * INV_C1
                acont3 = (ak - acont3) * INV_C2
                c2 = (ak - c1) * INV_C1M1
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
                        y_out[kout, i] = y[i] + collocation_increment(s, cont1[i], cont2[i],
                                                                      cont3[i])
                kout += 1
            for i in range(n):
                iscal[i] = 1.0 / (atol_t[i] + rtol * abs(y[i]))
            caljac = False
            stale_failed = False
            if land:
                if t >= t_end:
                    status = 0
                    break
                # landed on a stop: continue with the step size before clipping
                istop, tb = next_boundary(t_stops, istop, t, t_end, btol)
                hnew = max(hnew, h_prop)
                hnew = min(hnew, h_stop_hint)
                land = False
                landed = True
            else:
                landed = False
            f0 = rhs(t, y, p)
            stats[2] += 1
            if not all_finite(f0):
                status = 3
                break
            if reject:
                hnew = min(hnew, h)
            reject = False
            if t + hnew >= tb - btol:
                h_prop = hnew
                h = tb - t
                land = True
            else:
                qt = hnew / h
                if theta <= THET and QUOT1 <= qt <= QUOT2 and t + h < tb - btol:
                    continue  # keep h, Jacobian and LU
                h = hnew
            if theta <= THET:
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
                h = h / quot
            if caljac or theta <= THET:
                need_lu = True
            else:
                need_jac = True

    # save the state
    fw[F_T] = t
    fw[F_H] = h
    fw[F_HOLD] = hold
    fw[F_HACC] = hacc
    fw[F_ERRACC] = erracc
    fw[F_FACCON] = faccon
    fw[F_THETA] = theta
    fw[F_HPROP] = h_prop
    fw[F_HSTOP] = h_stop_hint
    fw[F_HNEWT] = h_newton
    fw[F_TB] = tb
    iw[I_KOUT] = kout
    iw[I_ISTOP] = istop
    iw[I_NEED_JAC] = need_jac
    iw[I_NEED_LU] = need_lu
    iw[I_CALJAC] = caljac
    iw[I_STALE] = stale_failed
    iw[I_FIRST] = first
    iw[I_REJECT] = reject
    iw[I_LAND] = land
    iw[I_NONFINITE] = nonfinite
    iw[I_LANDED] = landed
    iw[I_NACCPT] = naccpt
    iw[I_STATUS] = status
    for i in range(n):
        vec[V_F0, i] = f0[i]
    return status


@njit(cache=True, fastmath=FASTMATH)      # compiled on first use (solve: CORE_SIGNATURE)
def radau5(rhs, t0, y0, t_out, p, rtol, atol, h0, max_steps, t_stops, struct, y_out, stats):
    """The whole run in one call: fill y_out (pre-filled with NaN) and stats in place (the
    arguments as in :func:`pecfin.solve.radau.solve`, checked). Returns (status, t_last,
    y_last)."""
    n = y0.shape[0]
    m, nq = core_sizes(struct, n)
    fw = np.zeros(NFW)
    iw = np.zeros(NIW, dtype=np.int64)
    vec = np.zeros((NVEC, n))
    jac = np.zeros((n, n))
    e1, eq1 = np.zeros((m, m)), np.zeros((nq, nq))
    e2, eq2 = np.zeros((m, m), dtype=np.complex128), np.zeros((nq, nq), dtype=np.complex128)
    piv, qpiv = np.zeros((2, m), dtype=np.int64), np.zeros((2, nq), dtype=np.int64)
    status = radau5_start(rhs, t0, y0, t_out, p, rtol, atol, h0, t_stops, struct, fw, iw, vec,
                          jac, e1, eq1, e2, eq2, piv, qpiv, y_out, stats)
    if status == RUNNING:
        status = radau5_advance(rhs, t_out, p, max_steps, t_stops, struct, fw, iw, vec, jac,
                                e1, eq1, e2, eq2, piv, qpiv, y_out, stats,
                                np.iinfo(np.int64).max, np.inf)
    return status, fw[F_T], vec[V_Y].copy()
