"""Speed of pecfin.solve.radau.solve against scipy's solve_ivp (Radau, BDF).

Both integrate the same numba-compiled right-hand sides, at the same
tolerances, with the same dense output times; all ratios are measured in the
same run.  Problems:

* ``chain2``: the forced, heavily damped 2-mass spring-damper chain of the
  tests (n = 4, eigenvalues ~ -2e5, -6e3, -9, -4.5), half-cosine strokes
  (forward in T1 = 0.1 s, back in 5 T1), 10 s.
* ``fin12``: a 12-segment "fin" (n = 24): a chain of small masses with stiff
  viscous joint dampers (fastest time constants ~1e-6 s), springs, quadratic
  drag and a little trigonometry per segment (the rhs costs ~1-2 us), driven
  through a servo spring-damper by the same strokes (period 1 s), 60 s.

Usage: python benchmarks/integrator_bench.py [--quick]
"""

import sys
import time

import numpy as np
from numba import njit
from scipy.integrate import solve_ivp

from pecfin.physics.actuation import stroke as servo_stroke
from pecfin.solve.radau import solve


@njit
def stroke(t, amp, t1):
    """C1 half-cosine strokes from -amp to amp in t1 and back in 5 t1: pecfin's own servo
    profile (pecfin.physics.actuation.stroke, D11) with f = 1/(2 t1)."""
    return servo_stroke(t, 0.5 / t1, 5.0, -amp, amp)


@njit(cache=True)
def chain2_rhs(t, y, p):
    m1, c1, k1, m2, c2, k2, c3, amp, t1 = p[0], p[1], p[2], p[3], p[4], p[5], p[6], p[7], p[8]
    a, da = stroke(t, amp, t1)
    x1, v1, x2, v2 = y[0], y[1], y[2], y[3]
    f12 = k2 * (x1 - x2) + c2 * (v1 - v2)
    out = np.empty(4)
    out[0] = v1
    out[1] = (k1 * (a - x1) + c1 * (da - v1) - f12) / m1
    out[2] = v2
    out[3] = (f12 - c3 * v2) / m2
    return out


CHAIN2_P = np.array([1e-4, 10.0, 100.0, 1e-3, 10.0, 50.0, 1.0, 0.5, 0.1])
CHAIN2_Y0 = np.array([-0.5, 0.0, -0.5, 0.0])


@njit(cache=True)
def fin_rhs(t, y, p):
    """N segments: x_i' = v_i, m_i v_i' = joint forces - drag; base servo-driven."""
    nseg = y.shape[0] // 2
    m, k, c, cd, ks, cs, amp, t1 = p[0], p[1], p[2], p[3], p[4], p[5], p[6], p[7]
    a, da = stroke(t, amp, t1)
    out = np.empty(2 * nseg)
    fprev = ks * (a - y[0]) + cs * (da - y[nseg])  # servo on the first segment
    for i in range(nseg):
        x = y[i]
        v = y[nseg + i]
        if i + 1 < nseg:
            dx = y[i + 1] - x
            dv = y[nseg + i + 1] - v
            fj = k * (1.0 + 0.1 * np.sin(dx)) * dx + c * dv
        else:
            fj = 0.0
        mi = m * (1.0 + 0.5 * np.cos(0.3 * i))
        drag = cd * v * abs(v) * (1.0 + 0.2 * np.cos(x))
        out[i] = v
        out[nseg + i] = (fprev + fj - drag) / mi
        fprev = -fj
    return out


FIN_NSEG = 12
FIN_P = np.array([1e-5, 20.0, 2.0, 1e-3, 50.0, 5.0, 0.5, 1.0 / 6.0])
FIN_Y0 = np.concatenate([np.full(FIN_NSEG, -0.5), np.zeros(FIN_NSEG)])


@njit
def _rhs_loop(rhs, y0, p, n):
    acc = 0.0
    for k in range(n):
        acc += rhs(0.3 + 1e-6 * k, y0, p)[0]
    return acc


def _time(fun, repeat):
    best = np.inf
    out = None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fun()
        best = min(best, time.perf_counter() - t)
    return best, out


def bench(name, rhs, y0, p, t_end, n_out, rtol, atol, repeat_scipy, t_stops=None):
    t_out = np.linspace(0.0, t_end, n_out)
    stops = np.empty(0) if t_stops is None else t_stops
    solve(rhs, 0.0, y0, t_out, p, rtol, atol, 0.0, 10**7, stops)  # compile
    _rhs_loop(rhs, y0, p, 10)
    t_rhs, _ = _time(lambda: _rhs_loop(rhs, y0, p, 100_000), 3)
    t_rhs /= 100_000
    wall, (status, y_out, stats, _, _) = _time(
        lambda: solve(rhs, 0.0, y0, t_out, p, rtol, atol, 0.0, 10**7, stops), 5)
    ref = solve(rhs, 0.0, y0, t_out, p, rtol * 1e-4, atol * 1e-4, 0.0, 10**7, stops)[1]
    scale = np.abs(ref).max(axis=0)
    err = (np.abs(y_out - ref) / scale).max()
    print(f"\n== {name}: n={y0.size}, t_end={t_end} s, {n_out} outputs, rtol={rtol:g}, "
          f"atol={atol:g}, stops={0 if t_stops is None else len(t_stops)}, "
          f"compiled rhs {t_rhs * 1e6:.2f} us/call")
    print(f"  pecfin.solve   : {wall * 1e3:8.2f} ms  status {status}  steps {stats[0]}  "
          f"rejected {stats[1]}  rhs {stats[2]}  jac {stats[3]}  lu {stats[4]}  "
          f"max rel err {err:.1e} (vs rtol*1e-4 run)")
    print(f"    -> with a 3 us rhs: ~{(wall + stats[2] * (3e-6 - t_rhs)) * 1e3:.0f} ms "
          f"({stats[2] / max(stats[0], 1):.1f} rhs calls per step)")
    fun = lambda t, y: rhs(t, y, p)  # noqa: E731
    for method in ("Radau", "BDF"):
        w, r = _time(lambda: solve_ivp(fun, (0.0, t_end), y0, method=method, rtol=rtol,
                                       atol=atol, t_eval=t_out), repeat_scipy)
        e = (np.abs(r.y.T - ref) / scale).max() if r.success else np.nan
        print(f"  solve_ivp {method:5s}: {w * 1e3:8.1f} ms  "
              f"rhs {r.nfev}  jac {r.njev}  lu {r.nlu}  max rel err {e:.1e}  "
              f"-> pecfin is {w / wall:6.0f}x faster")


def main():
    quick = "--quick" in sys.argv
    strokes2 = np.sort(np.concatenate([np.arange(0.0, 10.0, 0.6), np.arange(0.1, 10.0, 0.6)]))
    bench("chain2", chain2_rhs, CHAIN2_Y0, CHAIN2_P, 10.0, 1001, 1e-6, 1e-6, 1 if quick else 2)
    bench("chain2 + t_stops", chain2_rhs, CHAIN2_Y0, CHAIN2_P, 10.0, 1001, 1e-6, 1e-6,
          1 if quick else 2, t_stops=strokes2)
    t_fin = 10.0 if quick else 60.0
    t1 = FIN_P[7]
    strokes = np.sort(np.concatenate([np.arange(0.0, t_fin, 6 * t1), np.arange(t1, t_fin, 6 * t1)]))
    bench("fin12", fin_rhs, FIN_Y0, FIN_P, t_fin, int(t_fin * 100) + 1, 1e-6, 1e-6, 1)
    bench("fin12 + t_stops", fin_rhs, FIN_Y0, FIN_P, t_fin, int(t_fin * 100) + 1, 1e-6, 1e-6, 1,
          t_stops=strokes)


if __name__ == "__main__":
    main()
