"""The compiled Radau IIA(5) core: one adaptive integration from t0 to t_out[-1].

:func:`radau5` is the stepping loop of [HW] Sec. IV.8 (RADAU5's RADCOR) around the stages in
:mod:`pecfin.solve.radau.stages`. It stays one function because what remains is the step
control itself - when to refresh the Jacobian and the LU factors, when to keep h, how a step
lands on a stop, what a rejection does - a state machine over a dozen flags and step sizes
that is one decision read best in one place; every numerical stage is a small inlined
helper. The rhs comes in as a first-class function (a C function pointer) of the fixed
signature :data:`RHS_SIGNATURE`, so this core is compiled once, cached to disk and shared by
every rhs.
"""
import numpy as np
from numba import njit, types

from pecfin._jit import FASTMATH
from pecfin.solve.radau.linalg import all_finite, factorize, split_structure
from pecfin.solve.radau.stages import (collocation, dense_output, error_estimate, fd_jacobian,
                                       initial_step, newton, next_boundary, predictive_quotient,
                                       starting_values, step_quotient, too_small)
from pecfin.solve.radau.tableau import ALPHA, BETA, EPS, GAMMA, HMIN_REL, QUOT1, QUOT2, THET

RHS_SIGNATURE = types.float64[::1](types.float64, types.float64[::1], types.float64[::1])
RHS_TYPE = types.FunctionType(RHS_SIGNATURE)
CORE_SIGNATURE = types.Tuple((types.int64, types.float64, types.float64[::1]))(
    RHS_TYPE, types.float64, types.float64[::1], types.float64[::1], types.float64[::1],
    types.float64, types.float64[::1], types.float64, types.int64, types.float64[::1],
    types.int64[::1], types.float64[:, ::1], types.int64[::1])


@njit(CORE_SIGNATURE, cache=True, fastmath=FASTMATH)
def radau5(rhs, t0, y0, t_out, p, rtol, atol, h0, max_steps, t_stops, struct, y_out, stats):
    """Integrate; fill y_out (pre-filled with NaN) and stats in place (the arguments as in
    :func:`pecfin.solve.radau.solve`, checked). Returns (status, t_last, y_last)."""
    n = y0.shape[0]
    nout = t_out.shape[0]
    t_end = t_out[nout - 1]
    span = t_end - t0

    # tolerances used as given (RADAU5's transformation 0.1*rtol**(2/3) is
    # deliberately not applied: with it the global error is ~10-20 x rtol)
    atol_t = np.empty(n)
    for i in range(n):
        atol_t[i] = atol[i]
    fnewt = max(10.0 * EPS / rtol, 0.03)  # RADAU5: min(0.03, sqrt(rtol))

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
    if not (all_finite(f0) and all_finite(y)):
        return 3, t, y
    if kout >= nout or span <= 0.0:
        return 0, t, y

    if h0 > 0.0:
        h = min(h0, span)
    else:
        h = initial_step(rhs, t0, y, f0, p, span, atol_t, rtol)
        stats[2] += 1

    # step boundaries: the sorted t_stops inside (t0, t_end), then t_end
    hmin_base = HMIN_REL * abs(span)
    btol = 100.0 * hmin_base   # a step ending this close to a boundary is stretched onto it
    istop, tb = next_boundary(t_stops, 0, t, t_end, btol)
    land = False
    nonfinite = False   # last failures came from non-finite rhs values
    landed = False      # since landing on a stop, no step accepted yet
    h_prop = h          # step proposed before clipping to a stop
    h_stop_hint = np.inf  # first accepted step after the previous stop (x growth)
    if t + h >= tb - btol:
        h = tb - t
        land = True

    # work arrays: the Jacobian, per shift the factors and work vectors of its Newton system
    # (linalg's system tuples), the stages z and w = T^-1 z, the polynomial's coefficients
    core, pos, vel, vloc, quad, cols = split_structure(struct, n)
    structure = (core, pos, vel, vloc, quad)
    m = core.shape[0]
    nq = quad.shape[0]
    jac = np.zeros((n, n))
    real = (np.empty((m, m)), np.empty(m, dtype=np.int64), np.empty((nq, nq)),
            np.empty(nq, dtype=np.int64), np.empty(m), np.empty(nq))
    cplx = (np.empty((m, m), dtype=np.complex128), np.empty(m, dtype=np.int64),
            np.empty((nq, nq), dtype=np.complex128), np.empty(nq, dtype=np.int64),
            np.empty(m, dtype=np.complex128), np.empty(nq, dtype=np.complex128))
    z = (np.zeros(n), np.zeros(n), np.zeros(n))
    w = (np.zeros(n), np.zeros(n), np.zeros(n))
    cont = (np.zeros(n), np.zeros(n), np.zeros(n))
    work = (np.empty(n), np.empty(n), np.empty(n), np.empty(n),
            np.empty(n, dtype=np.complex128))   # stage states, real and complex residuals
    iscal = np.empty(n)
    errv = np.empty(n)
    f2 = np.empty(n)
    ynew = np.empty(n)

    for i in range(n):
        iscal[i] = 1.0 / (atol_t[i] + rtol * abs(y[i]))   # inverse error scales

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
    theta = THET

    while True:
        if need_jac:
            stats[2] += fd_jacobian(rhs, t, y, f0, p, jac, cols)
            stats[3] += 1
            caljac = True
            need_jac = False
            need_lu = True
            if not all_finite(jac.ravel()):
                return 3, t, y
        if need_lu:
            regular = factorize(jac, h, real, cplx, structure)
            stats[4] += 1
            need_lu = False
            if not regular:
                # singular iteration matrix: halve the step
                h *= 0.5
                land = False
                reject = True
                need_lu = True
                if too_small(h, t, hmin_base):
                    return (3 if nonfinite else 2), t, y
                continue

        # --- attempt a step of size h -----------------------------------
        if stats[0] + stats[1] >= max_steps:
            return 1, t, y
        if too_small(h, t, hmin_base):
            # the step collapsed; say why if it was non-finite rhs values
            return (3 if nonfinite else 2), t, y
        t_new = tb if land else t + h

        starting_values(first, h, hold, cont, z, w)
        fac1 = GAMMA / h
        mc = complex(ALPHA / h, -BETA / h)
        outcome, newt, theta, faccon, hfail = newton(rhs, t, h, y, p, fac1, mc, fnewt, faccon,
                                                     z, w, work, real, cplx, jac, structure,
                                                     iscal, stats)
        if outcome != 0:
            nonfinite = nonfinite or outcome == 2
            stats[1] += 1
            h *= hfail
            reject = True
            land = False
            if caljac:
                need_lu = True
            else:
                need_jac = True
            continue

        err = error_estimate(rhs, t, h, y, p, f0, z, first or reject or landed, f2, errv,
                             work[0], fac1, real, jac, structure, iscal, stats)
        quot = step_quotient(err, newt)

        if err < 1.0:
            # --- step accepted ------------------------------------------
            first = False
            nonfinite = False
            naccpt += 1
            stats[0] += 1
            if naccpt > 1 and not (reject or landed):
                quot = max(quot, predictive_quotient(h, err, hacc, erracc))
            hnew = h / quot
            hacc = h
            erracc = max(1e-2, err)
            if landed:
                h_stop_hint = h * min(2.0, max(1.0, hnew / h))
            z3 = z[2]
            for i in range(n):
                ynew[i] = y[i] + z3[i]
            if not all_finite(ynew):
                return 3, t, y
            hold = h
            t = t_new
            for i in range(n):
                y[i] = ynew[i]
            collocation(z, cont)
            kout = dense_output(t, hold, y, cont, t_out, kout, y_out)
            for i in range(n):
                iscal[i] = 1.0 / (atol_t[i] + rtol * abs(y[i]))
            caljac = False
            if land:
                if t >= t_end:
                    return 0, t, y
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
