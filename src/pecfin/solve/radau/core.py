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
from pecfin.solve.radau.linalg import all_finite, factorize, split_structure, structured_solve
from pecfin.solve.radau.stages import (collocation, dense_output, error_estimate, fd_jacobian,
                                       initial_step, newton_norm, newton_rate, newton_residuals,
                                       newton_update, next_boundary, predictive_quotient,
                                       starting_values, step_quotient, too_small)
from pecfin.solve.radau.tableau import (ALPHA, BETA, EPS, GAMMA, HMIN_REL, NIT, QUOT1, QUOT2,
                                        THET)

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

    # work arrays: the Jacobian; per shift (real 1, complex 2) the core's and the quadratures'
    # factors, pivots and solution vectors; the stages z and w = T^-1 z, the stage states ys,
    # the residuals r1, rc; the collocation polynomial's coefficients cont
    core, pos, vel, vloc, quad, cols = split_structure(struct, n)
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
            regular = factorize(jac, h, e1, piv1, eq1, qpiv1, e2, piv2, eq2, qpiv2, core, pos,
                                vloc, quad)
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

        starting_values(first, h, hold, cont1, cont2, cont3, z1, z2, z3, w1, w2, w3)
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
            if not newton_residuals(rhs, t, h, y, p, stats, z1, z2, z3, w1, w2, w3, ys1, ys2,
                                    ys3, r1, rc, fac1, mc):
                nonfinite = True
                break
            structured_solve(fac1, e1, piv1, eq1, qpiv1, jac, r1, xr1, xq1, core, pos, vel, quad)
            structured_solve(mc, e2, piv2, eq2, qpiv2, jac, rc, xr2, xq2, core, pos, vel, quad)
            newt += 1
            dyno = newton_norm(r1, rc, iscal)
            if not np.isfinite(dyno):
                nonfinite = True
                break
            give_up, theta, thqold, faccon, hfail = newton_rate(newt, dyno, dynold, thqold,
                                                                theta, faccon, hfail, fnewt)
            if give_up:
                break
            dynold = max(dyno, EPS)
            newton_update(r1, rc, w1, w2, w3, z1, z2, z3)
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

        err = error_estimate(rhs, t, h, y, p, f0, iscal, first or reject or landed, stats,
                             z1, z2, z3, f2, errv, ys1,
                             fac1, e1, piv1, eq1, qpiv1, xr1, xq1, jac, core, pos, vel, quad)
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
            for i in range(n):
                ynew[i] = y[i] + z3[i]
            if not all_finite(ynew):
                return 3, t, y
            hold = h
            t = t_new
            for i in range(n):
                y[i] = ynew[i]
            collocation(z1, z2, z3, cont1, cont2, cont3)
            kout = dense_output(t, hold, y, cont1, cont2, cont3, t_out, kout, y_out)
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
