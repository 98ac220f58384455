"""Step control of the Radau IIA(5) core (:mod:`pecfin.solve.radau.core`): the starting step,
the step boundaries (stops), the Newton convergence-rate control, the step-size proposal and
the collapse test.

The inline helpers take and return scalars only: inlined into the core at numba's IR level,
under its fast-math flags, they compile to the same code as written out (array arguments
would not: see :mod:`~pecfin.solve.radau.core`). ``initial_step`` and ``next_boundary`` are
ordinary compiled calls (once a run, once a stop). They follow [HW] Sec. IV.8 and RADAU5's
RADCOR; the docstring of :mod:`pecfin.solve.radau` lists where they differ, and the
references.
"""
import numpy as np
from numba import njit

from pecfin._jit import SOLVER_FASTMATH as FASTMATH
from pecfin.solve.radau.linalg import rms
from pecfin.solve.radau.tableau import EPS, FACL, FACR, HMIN_REL, NEWT_VERDICT, NIT, SAFE
from pecfin.solve.radau.workspace import (F_BTOL, F_H, F_HPROP, F_T, F_TB, F_TEND, I_ISTOP,
                                          I_LAND, I_LANDED, I_NEED_LU, V_F0, V_Y)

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


# --- Newton convergence and step size --------------------------------------------------------
@njit(**_INLINE)
def newton_rate(newt, dyno, dynold, thqold, theta, faccon, hfail, fnewt):
    """Hairer's convergence control after iteration ``newt`` (increment norms dyno, dynold):
    the rate theta, faccon = theta / (1 - theta), and whether the iteration diverges or will
    not reach ``fnewt`` within NIT iterations (then retry with h * hfail). A verdict before
    iteration NEWT_VERDICT is deferred (see the tableau): the iteration goes on, not counted
    as converged, and the rate estimate starts anew at the next iteration (thqold < 0 marks
    it). Returns (give_up, theta, thqold, faccon, hfail)."""
    if newt > 1 and newt < NIT:
        thq = dyno / dynold
        if newt == 2 or thqold < 0.0:
            theta = thq
        else:
            theta = np.sqrt(thq * thqold)
        thqold = thq
        if theta < 0.99:
            faccon = theta / (1.0 - theta)
            dyth = faccon * dyno * theta ** (NIT - 1 - newt) / fnewt
            if dyth >= 1.0:
                if newt < NEWT_VERDICT:
                    return False, theta, -1.0, faccon, hfail
                qnewt = max(1e-4, min(20.0, dyth))
                hfail = 0.8 * qnewt ** (-1.0 / (4.0 + NIT - 1 - newt))
                return True, theta, thqold, faccon, hfail
        elif newt < NEWT_VERDICT:
            return False, theta, -1.0, 99.0, hfail    # faccon as for theta = 0.99
        else:
            return True, theta, thqold, faccon, hfail
    return False, theta, thqold, faccon, hfail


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


def resume_run(rhs, p, stops, fw, iw, vec):
    """Continue the run in workspace (fw, iw, vec) after its problem changed at its time (p edited,
    the stops ahead ``stops``): f(t, y) and the next boundary recomputed, the step size kept
    (:meth:`~pecfin.solve.radau.integrator.Integrator.resume`)."""
    t = fw[F_T]
    vec[V_F0] = rhs(t, vec[V_Y], p)
    istop, tb = next_boundary(stops, 0, t, fw[F_TEND], fw[F_BTOL])
    iw[I_ISTOP] = istop
    fw[F_TB] = tb
    h_free = fw[F_HPROP] if iw[I_LAND] else fw[F_H]     # the step before any clipping
    h_old = fw[F_H]
    if t + h_free >= tb - fw[F_BTOL]:
        fw[F_HPROP] = h_free
        fw[F_H] = tb - t
        iw[I_LAND] = 1
    else:
        fw[F_H] = h_free
        iw[I_LAND] = 0
    if fw[F_H] != h_old:
        iw[I_NEED_LU] = 1
    iw[I_LANDED] = 1          # the rhs changed here: refine the first error estimate, as at a stop
