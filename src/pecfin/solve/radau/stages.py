"""The stages of one Radau IIA(5) step, as small compiled helpers of the core
(:mod:`pecfin.solve.radau.core`): starting values, the simplified Newton iteration, the error
estimate, the step-size proposal, the collocation polynomial and the dense output; and the
start-up pieces (initial step, finite-difference Jacobian, step boundaries).

The stage helpers are ``inline="always"``: numba inlines them into the core at its IR level,
so the core compiles to the same code as when it was written out in one piece (the results
are bitwise those of that version, the speed the same). They take their arrays one by one,
as the core holds them (a tuple of arrays would cost reference counting at each unpacking). They follow [HW] Sec. IV.8 and
RADAU5's RADCOR; the module docstring of :mod:`pecfin.solve.radau` lists where they differ.
"""
import numpy as np
from numba import njit

from pecfin._jit import FASTMATH
from pecfin.solve.radau.linalg import all_finite, rms, rms_scaled, structured_solve
from pecfin.solve.radau.tableau import (
    C1, C1M1, C2, C2M1, DD1, DD2, DD3, EPS, FACL, FACR, HMIN_REL, INV_C1, INV_C1M1, INV_C1MC2,
    INV_C2, INV_C2M1, NIT, SAFE, T11, T12, T13, T21, T22, T23, T31, T32, THET, TI11, TI12,
    TI13, TI21, TI22, TI23, TI31, TI32, TI33)

_INLINE = dict(cache=True, fastmath=FASTMATH, inline="always")


# --- start-up and step boundaries ------------------------------------------------------------
@njit(cache=True)
def initial_step(rhs, t0, y0, f0, p, t_span, atol, rtol):
    """Hairer-Norsett-Wanner I, II.4 starting step, error order 3."""
    n = y0.shape[0]
    scal = np.empty(n)
    for i in range(n):
        scal[i] = atol[i] + rtol * abs(y0[i])
    d0 = rms(y0, scal)
    d1 = rms(f0, scal)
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
    d2 = rms(df, scal) / h0
    if not np.isfinite(d2):
        return h0 * 0.01
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = max(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / max(d1, d2)) ** 0.25
    return min(100.0 * h0, h1, t_span)


@njit(cache=True)
def fd_jacobian(rhs, t, y, f0, p, jac, cols):
    """Forward differences over the columns in ``cols`` (the others stay as they are: zero);
    returns the number of rhs calls."""
    n = y.shape[0]
    calls = 0
    for j in range(n):
        if not cols[j]:
            continue
        ysafe = y[j]
        delt = np.sqrt(EPS * max(1e-5, abs(ysafe)))
        y[j] = ysafe + delt
        delt = y[j] - ysafe
        fj = rhs(t, y, p)
        calls += 1
        y[j] = ysafe
        for i in range(n):
            jac[i, j] = (fj[i] - f0[i]) / delt
    return calls


@njit(cache=True)
def next_boundary(t_stops, istop, t, t_end, tol):
    """The next step boundary after t: the first stop beyond t + tol that lies before
    t_end - tol, else t_end; returns (index of that stop, boundary)."""
    nstops = t_stops.shape[0]
    while istop < nstops and t_stops[istop] <= t + tol:
        istop += 1
    if istop < nstops and t_stops[istop] < t_end - tol:
        return istop, t_stops[istop]
    return istop, t_end


@njit(**_INLINE)
def too_small(h, t, hmin_base):
    """The step has collapsed: below the minimum step or the rounding level of t."""
    return abs(h) < max(hmin_base, HMIN_REL * abs(t)) or 0.1 * abs(h) <= abs(t) * EPS


# --- the collocation polynomial --------------------------------------------------------------
@njit(**_INLINE)
def _poly(s, a1, a2, a3):
    """The collocation polynomial's increment at s (in units of the step, from its end) in
    Newton form on the nodes 0, c2 - 1, c1 - 1."""
    return s * (a1 + (s - C2M1) * (a2 + (s - C1M1) * a3))


@njit(**_INLINE)
def collocation(z1, z2, z3, cont1, cont2, cont3):
    """Coefficients ``cont`` of the accepted step's collocation polynomial from its stages z
    (divided differences through 0, z1, z2, z3 at the nodes 0, c1, c2, 1 from the end)."""
    for i in range(z1.shape[0]):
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


@njit(**_INLINE)
def dense_output(t, hold, y, cont1, cont2, cont3, t_out, kout, y_out):
    """Fill the outputs in (t - hold, t] from the last step's polynomial; returns the index
    of the next output."""
    n = y.shape[0]
    while kout < t_out.shape[0] and t_out[kout] <= t:
        s = (t_out[kout] - t) / hold
        if s >= 0.0:
            for i in range(n):
                y_out[kout, i] = y[i]
        else:
            for i in range(n):
                y_out[kout, i] = y[i] + _poly(s, cont1[i], cont2[i], cont3[i])
        kout += 1
    return kout


@njit(**_INLINE)
def starting_values(first, h, hold, cont1, cont2, cont3, z1, z2, z3, w1, w2, w3):
    """Newton's starting stages z (and w = T^-1 z): zero on the first step, else the previous
    step's collocation polynomial extrapolated to the new nodes."""
    n = z1.shape[0]
    if first:
        for i in range(n):
            z1[i] = 0.0
            z2[i] = 0.0
            z3[i] = 0.0
            w1[i] = 0.0
            w2[i] = 0.0
            w3[i] = 0.0
        return
    c3q = h / hold
    c1q = C1 * c3q
    c2q = C2 * c3q
    for i in range(n):
        ak1 = cont1[i]
        ak2 = cont2[i]
        ak3 = cont3[i]
        a = _poly(c1q, ak1, ak2, ak3)
        b = _poly(c2q, ak1, ak2, ak3)
        c = _poly(c3q, ak1, ak2, ak3)
        z1[i] = a
        z2[i] = b
        z3[i] = c
        w1[i] = TI11 * a + TI12 * b + TI13 * c
        w2[i] = TI21 * a + TI22 * b + TI23 * c
        w3[i] = TI31 * a + TI32 * b + TI33 * c


# --- Newton iteration, error estimate, step size ---------------------------------------------
@njit(**_INLINE)
def newton_residuals(rhs, t, h, y, p, stats, z1, z2, z3, w1, w2, w3, ys1, ys2, ys3, r1, rc,
                     fac1, mc):
    """The right-hand sides of one simplified Newton iteration in the transformed variables
    w = T^-1 z: r1 (real shift) and rc (complex shift) from the rhs at the three stages.
    False if an rhs value is not finite."""
    n = y.shape[0]
    for i in range(n):
        ys1[i] = y[i] + z1[i]
        ys2[i] = y[i] + z2[i]
        ys3[i] = y[i] + z3[i]
    a1 = rhs(t + C1 * h, ys1, p)
    a2 = rhs(t + C2 * h, ys2, p)
    a3 = rhs(t + h, ys3, p)
    stats[2] += 3
    if not (all_finite(a1) and all_finite(a2) and all_finite(a3)):
        return False
    for i in range(n):
        g1 = TI11 * a1[i] + TI12 * a2[i] + TI13 * a3[i]
        g2 = TI21 * a1[i] + TI22 * a2[i] + TI23 * a3[i]
        g3 = TI31 * a1[i] + TI32 * a2[i] + TI33 * a3[i]
        r1[i] = g1 - fac1 * w1[i]
        rc[i] = complex(g2, g3) - mc * complex(w2[i], w3[i])
    return True


@njit(**_INLINE)
def newton_norm(r1, rc, iscal):
    """Scaled RMS of the Newton increment (r1, rc solved) over its 3 n components."""
    n = r1.shape[0]
    dyno = 0.0
    for i in range(n):
        s = iscal[i]
        q1 = r1[i] * s
        q2 = rc[i].real * s
        q3 = rc[i].imag * s
        dyno += q1 * q1 + q2 * q2 + q3 * q3
    return np.sqrt(dyno / (3 * n))


@njit(**_INLINE)
def newton_rate(newt, dyno, dynold, thqold, theta, faccon, hfail, fnewt):
    """Hairer's convergence control after iteration ``newt`` (increment norms dyno, dynold):
    the rate theta, faccon = theta / (1 - theta), and whether the iteration diverges or will
    not reach ``fnewt`` within NIT iterations (then retry with h * hfail).
    Returns (give_up, theta, thqold, faccon, hfail)."""
    if newt > 1 and newt < NIT:
        thq = dyno / dynold
        if newt == 2:
            theta = thq
        else:
            theta = np.sqrt(thq * thqold)
        thqold = thq
        if theta < 0.99:
            faccon = theta / (1.0 - theta)
            dyth = faccon * dyno * theta ** (NIT - 1 - newt) / fnewt
            if dyth >= 1.0:
                qnewt = max(1e-4, min(20.0, dyth))
                hfail = 0.8 * qnewt ** (-1.0 / (4.0 + NIT - 1 - newt))
                return True, theta, thqold, faccon, hfail
        else:
            return True, theta, thqold, faccon, hfail
    return False, theta, thqold, faccon, hfail


@njit(**_INLINE)
def newton_update(r1, rc, w1, w2, w3, z1, z2, z3):
    """w += the increment (r1, rc), z = T w."""
    for i in range(r1.shape[0]):
        f1i = w1[i] + r1[i]
        f2i = w2[i] + rc[i].real
        f3i = w3[i] + rc[i].imag
        w1[i] = f1i
        w2[i] = f2i
        w3[i] = f3i
        z1[i] = T11 * f1i + T12 * f2i + T13 * f3i
        z2[i] = T21 * f1i + T22 * f2i + T23 * f3i
        z3[i] = T31 * f1i + T32 * f2i


@njit(**_INLINE)
def error_estimate(rhs, t, h, y, p, f0, iscal, refine, stats, z1, z2, z3, f2, errv, ys,
                   fac1, e1, piv1, eq1, qpiv1, xr1, xq1, jac, core, pos, vel, quad):
    """Hairer's embedded order-3 error, filtered through (gamma/h I - J)^-1, as a scaled RMS
    (1e10 if not finite). With ``refine`` (first step, after a rejection or a stop) an error
    >= 1 is refined once with an extra rhs call at y + err."""
    n = y.shape[0]
    hee1 = DD1 / h
    hee2 = DD2 / h
    hee3 = DD3 / h
    for i in range(n):
        f2[i] = hee1 * z1[i] + hee2 * z2[i] + hee3 * z3[i]
        errv[i] = f2[i] + f0[i]
    structured_solve(fac1, e1, piv1, eq1, qpiv1, jac, errv, xr1, xq1, core, pos, vel, quad)
    err = max(rms_scaled(errv, iscal), 1e-10)
    if err >= 1.0 and refine:
        for i in range(n):
            ys[i] = y[i] + errv[i]
        fe = rhs(t, ys, p)
        stats[2] += 1
        for i in range(n):
            errv[i] = fe[i] + f2[i]
        structured_solve(fac1, e1, piv1, eq1, qpiv1, jac, errv, xr1, xq1, core, pos, vel,
                         quad)
        err = max(rms_scaled(errv, iscal), 1e-10)
    if not np.isfinite(err):
        err = 1e10
    return err


@njit(**_INLINE)
def step_quotient(err, newt):
    """h / h_new from the error (order 4 in err, safety factor lower after many Newton
    iterations), limited to [FACR, FACL]."""
    fac = min(SAFE, SAFE * (1 + 2 * NIT) / (newt + 2 * NIT))
    return max(FACR, min(FACL, err ** 0.25 / fac))


@njit(**_INLINE)
def predictive_quotient(h, err, hacc, erracc):
    """Gustafsson's predictive h / h_new from this and the last accepted step."""
    facgus = (hacc / h) * (err * err / erracc) ** 0.25 / SAFE
    return max(FACR, min(FACL, facgus))
