"""Where the time of a 60 s forward swim goes, by segments per fin n (docs/model.md, "Cost in n").

One 60 s swim of ``aim2013`` at 1.5 Hz (``fins.joint_rule = "consistent"``, as
benchmarks/chain_scaling.py) with the default tolerances gives the integrator's
counts (accepted and rejected steps, right-hand-side calls, Jacobians, LU pairs). Each kind of
work is then timed alone, in compiled loops of the same process, on the Jacobian of a state
of that run: one right-hand side, one LU pair (the two shifted Newton matrices built,
coupled by fin and factorised, with their quadrature blocks), one pair of Newton solves (real
and complex). Count times cost gives each share; what is left (the per-step vector work, the
error estimate's arithmetic, dense output) is the rest. The Newton iterations are the
integrator's count (n_newton), each with 3 right-hand sides, a real and a complex solve,
and every step adds one real solve for its error estimate. The shares are therefore estimates: timed alone,
in a hot cache, a kind of work can cost a little less or more than inside the run.

Usage: python benchmarks/cost_breakdown.py [n ...]   (default: 3 6 12 24 48)
"""
import sys
import time

import numpy as np
from numba import njit

import pecfin
from pecfin.model.build import build_model
from pecfin.physics.dynamics import rhs
from pecfin.solve.radau import solve
from pecfin.solve.radau.linalg import (build_matrices, couple_groups, factor, fd_jacobian,
                                       group_bounds, lu_factor, newton_solve, split_structure)
from pecfin.solve.radau.tableau import ALPHA, BETA, GAMMA
from pecfin.solve.simulate import absolute_tolerances, stroke_switch_times

from chain_scaling import chain_config

#: the step size at which the Newton matrices are built for timing [s] (the power stroke's)
H = 0.01


@njit
def _rhs_loop(f, y, p, k):
    s = 0.0
    for _ in range(k):
        s += f(0.37, y, p)[3]
    return s


@njit
def _lu_loop(J, e1, e2, q1, q2, core, pos, vloc, quad, gstart, piv1, piv2, qp1, qp2, k):
    s = 0
    for _ in range(k):
        build_matrices(J, H, e1, e2, q1, q2, core, pos, vloc, quad)
        couple_groups(e1, e2, gstart)
        s += (factor(e1, piv1, gstart) + lu_factor(q1, qp1) + factor(e2, piv2, gstart)
              + lu_factor(q2, qp2))
    return s


@njit
def _solve_loop(c, e, piv, q, qp, J, b, core, pos, vel, quad, gstart, k):
    xr = np.empty(core.shape[0], b.dtype)
    xq = np.empty(quad.shape[0], b.dtype)
    x = b.copy()
    for _ in range(k):
        x[:] = b
        newton_solve(c, e, piv, q, qp, J, x, xr, xq, core, pos, vel, quad, gstart)
    return x[0]


def _per_call(f, *args, k):
    f(*args, 2)
    t = time.perf_counter()
    f(*args, k)
    return (time.perf_counter() - t) / k


def breakdown(n: int, T: float = 60.0) -> dict:
    """The counts and the time shares of one T-second forward swim at n segments per fin.

    Parameters
    ----------
    n : int
        Segments per fin.
    T : float
        Simulated time [s].
    """
    cfg = chain_config(n)
    m = build_model(cfg)
    sim = cfg.simulation
    t_out = np.linspace(0.0, T, int(T) + 1)
    stops = stroke_switch_times(m, 0.0, T)
    struct = m.newton_structure()
    atol = absolute_tolerances(sim, m.layout)
    y0 = m.initial_state()
    solve(rhs, 0.0, y0, t_out[:2] * 0.01, m.p, sim.rtol, atol, 0.0, 100000, stops, struct)
    t0 = time.perf_counter()
    _, out, stats, *_ = solve(rhs, 0.0, y0, t_out, m.p, sim.rtol, atol, 0.0, 10**7, stops,
                              struct)
    wall = time.perf_counter() - t0
    nacc, nrej, nfev, njac, nlu, nrej_newton, newton = (int(v) for v in stats)
    y = out[len(out) // 6].copy()
    N, p = y.size, m.p
    core, pos, vel, vloc, quad, cols = split_structure(struct, N)
    gstart = group_bounds(struct, N)
    J = np.zeros((N, N))
    fd_jacobian(rhs, 0.37, y, rhs(0.37, y, p), p, J, cols)
    mc, nq = core.size, quad.size
    e1, e2 = np.empty((mc, mc)), np.empty((mc, mc), complex)
    q1, q2 = np.empty((nq, nq)), np.empty((nq, nq), complex)
    piv1, piv2, qp1, qp2 = (np.empty(s, np.int64) for s in (mc, mc, nq, nq))
    t_rhs = _per_call(_rhs_loop, rhs, y, p, k=20000)
    t_lu = _per_call(_lu_loop, J, e1, e2, q1, q2, core, pos, vloc, quad, gstart, piv1, piv2,
                     qp1, qp2, k=300)
    rng = np.random.default_rng(0)
    b1 = rng.normal(size=N)
    b2 = b1 + 1j * rng.normal(size=N)
    t_real = _per_call(_solve_loop, GAMMA / H, e1, piv1, q1, qp1, J, b1, core, pos, vel, quad,
                       gstart, k=3000)
    t_complex = _per_call(_solve_loop, complex(ALPHA / H, -BETA / H), e2, piv2, q2, qp2, J, b2,
                          core, pos, vel, quad, gstart, k=3000)
    t_solve = t_real + t_complex
    jac_rhs = njac * int(cols.sum())
    solves = newton                             # Newton iterations: a real and a complex solve
    shares = {"rhs, Newton": (nfev - jac_rhs) * t_rhs, "rhs, Jacobians": jac_rhs * t_rhs,
              "LU pairs": nlu * t_lu,
              "Newton solves": solves * t_solve + (nacc + nrej) * t_real}  # + error estimates
    shares["rest"] = wall - sum(shares.values())
    return {"n": n, "wall_s": wall, "steps": nacc, "rejected": nrej,
            "rejected_newton": nrej_newton, "rhs": nfev,
            "jacobians": njac, "columns": int(cols.sum()), "lu": nlu, "solves": solves,
            "t_rhs": t_rhs, "t_lu": t_lu, "t_solve": t_solve, "shares": shares}


def main(ns) -> None:
    print("one 60 s forward swim (aim2013, 1.5 Hz, default tolerances): counts, cost of one "
          "of each, and shares of the wall time")
    print(f"{'n':>3s} {'wall':>8s} {'steps+rejN+rejE':>16s} {'rhs':>6s} {'us/rhs':>6s} {'Jac x cols':>10s} "
          f"{'LU':>5s} {'us/LU':>6s} {'solves':>6s} {'us/sol':>6s}   shares")
    for n in ns:
        r = breakdown(n)
        sh = "  ".join(f"{k} {v / r['wall_s']:.0%}" for k, v in r["shares"].items())
        rej = f"{r['steps']}+{r['rejected_newton']}+{r['rejected'] - r['rejected_newton']}"
        print(f"{n:3d} {r['wall_s'] * 1e3:6.0f}ms {rej:>16s} "
              f"{r['rhs']:6d} {r['t_rhs'] * 1e6:6.2f} {r['jacobians']:4d} x {r['columns']:<3d} "
              f"{r['lu']:5d} {r['t_lu'] * 1e6:6.0f} {r['solves']:6.0f} {r['t_solve'] * 1e6:6.1f}"
              f"   {sh}", flush=True)


if __name__ == "__main__":
    main([int(a) for a in sys.argv[1:]] or [3, 6, 12, 24, 48])
