"""Cost of one 60 s forward swim by segments per fin n (issue 29, speed).

``aim2013`` with ``fins.segments = n`` and ``fins.joint_rule = "consistent"`` (the second-order
chain, docs/model.md D12), 1.5 Hz, default tolerances, integrated as ``pecfin.simulate`` does
(the compiled Radau IIA on the compiled right-hand side, the model's stops, Newton structure
and absolute tolerances). Per n: the integrator's counts (accepted steps, rejected steps split
into Newton failures and error-test failures where the integrator counts them apart, rhs calls,
Jacobians, LU pairs), the best wall time of ``repeat`` runs, the multiple of real time, the
speed U, and the log-log slope of the wall time from n = 6 to the largest n.

    python benchmarks/chain_scaling.py                    # the table, this checkout
    python benchmarks/chain_scaling.py --before OLD/src   # and another checkout's src, alternating
    python benchmarks/chain_scaling.py --json --n 3 24    # one JSON line
    python benchmarks/run.py --chain [--before OLD/src]   # the same from run.py

With ``--before`` each n runs in turn in a process of each version (``rounds`` times, the
best wall time kept), so that both see the same load; the ratios are then what to compare.
"""
import argparse
import json
import math
import os
import subprocess
import sys
import time

NS = (3, 6, 12, 24, 48)
HERE = os.path.dirname(os.path.abspath(__file__))


def chain_config(n):
    """aim2013 with n segments per fin and the consistent joint rule."""
    import pecfin
    return pecfin.preset("aim2013").replace({"fins.segments": n,
                                             "fins.joint_rule": "consistent"})


def integrate(cfg, T=60.0, repeat=3):
    """One T-second swim of ``cfg`` integrated as ``pecfin.simulate`` runs it (the compiled
    Radau IIA on the compiled rhs, the model's stops, Newton structure and absolute
    tolerances), ``repeat`` times after a warm-up: (best wall time [s], the integrator's
    counts by ``STATS_FIELDS``, the SimulationResult of the last run)."""
    from pecfin.model.build import build_model
    from pecfin.physics.dynamics import rhs
    from pecfin.solve import radau
    from pecfin.solve.result import SimulationResult
    from pecfin.solve.simulate import (absolute_tolerances, max_steps_for, output_times,
                                       stroke_switch_times)

    sim = cfg.simulation
    m = build_model(cfg)
    y0 = m.initial_state()
    t_out = output_times(0.0, T, sim.output_rate, m.cycle)
    args = (m.p, sim.rtol, absolute_tolerances(sim, m.layout), 0.0, max_steps_for(T),
            stroke_switch_times(m, 0.0, T), m.newton_structure())
    radau.Integrator(rhs, 0.0, y0, t_out[:2], *args).advance()  # compile / load, warm up
    wall = math.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        run = radau.Integrator(rhs, 0.0, y0, t_out, *args)      # as pecfin.simulate runs it
        run.advance()
        wall = min(wall, time.perf_counter() - t0)
    status, out, stats, _, _ = run.result()
    if status != 0:
        raise RuntimeError(f"{cfg.name}: solver status {status}")
    counts = dict(zip(radau.STATS_FIELDS, (int(v) for v in stats)))
    res = SimulationResult(t=t_out, state=out, model=m, wall_s=wall, solver="radau5",
                           n_steps=counts["n_steps"], n_rhs=counts["n_rhs"])
    return wall, counts, res


def swim(n, T=60.0, repeat=3):
    """One T-second swim at n segments per fin, ``repeat`` times: the counts, the best wall
    time, the multiple of real time and the speed U [cm/s]."""
    wall, counts, res = integrate(chain_config(n), T, repeat)
    speed = res.metrics()["speed_m_s"]          # None for a swim too short to measure it
    return {"n": n, "wall_s": wall, "x_real_time": T / wall, **counts,
            "speed_cm_s": math.nan if speed is None else 100.0 * speed,
            "load": os.getloadavg()[0]}


def study(ns=NS, T=60.0, repeat=None):
    """:func:`swim` for each n (``repeat`` runs each; default 3 up to n = 24, then 1)."""
    return [swim(n, T, repeat or (3 if n <= 24 else 1)) for n in ns]


def slope(rows, key="wall_s", lo=6):
    """Log-log slope of ``key`` against n from n = ``lo`` to the largest n (None if < 2 rows)."""
    big = [r for r in rows if r["n"] >= lo]
    if len(big) < 2:
        return None
    a, b = big[0], big[-1]
    return math.log(b[key] / a[key]) / math.log(b["n"] / a["n"])


def _rejections(r):
    """'all' or 'Newton/error' rejections (older integrators count them together)."""
    if "n_rejected_newton" in r:
        return f"{r['n_rejected_newton']}/{r['n_rejected'] - r['n_rejected_newton']}"
    return f"{r['n_rejected']}"


def print_study(rows, T=60.0, label="this version"):
    print(f"one {T:.0f} s forward swim (aim2013, fins.joint_rule consistent, 1.5 Hz), {label}")
    print(f"{'n':>3s} {'wall [ms]':>10s} {'x real':>7s} {'accepted':>8s} {'rej N/err':>10s} "
          f"{'rhs':>7s} {'jac':>5s} {'LU':>5s} {'U [cm/s]':>9s} {'load':>5s}")
    for r in rows:
        print(f"{r['n']:3d} {1e3 * r['wall_s']:10.1f} {r['x_real_time']:7.0f} "
              f"{r['n_steps']:8d} {_rejections(r):>10s} {r['n_rhs']:7d} {r['n_jac']:5d} "
              f"{r['n_lu']:5d} {r['speed_cm_s']:9.4f} {r['load']:5.1f}")
    s = slope(rows)
    if s is not None:
        print(f"  log-log slope of the wall time, n = 6..{rows[-1]['n']}: {s:.2f}")


def _in_process(src, ns, T, repeat):
    """The study run by the package in ``src`` in a fresh process (its JSON rows)."""
    cmd = [sys.executable, os.path.join(HERE, "chain_scaling.py"), "--json", "--duration",
           str(T), "--n", *map(str, ns)] + (["--repeat", str(repeat)] if repeat else [])
    out = subprocess.run(cmd, capture_output=True, text=True, check=True,
                         env={**os.environ, "PYTHONPATH": src})
    return json.loads(out.stdout.strip().splitlines()[-1])


def versus(before_src, ns=NS, T=60.0, repeat=None, rounds=2):
    """The study by another checkout's ``src`` and by this one, alternating processes per n
    (``rounds`` times; the best wall time of each kept). Returns (before rows, after rows)."""
    here = os.path.join(os.path.dirname(HERE), "src")
    before, after = [], []
    for n in ns:
        best = {}
        for _ in range(rounds):
            for key, src in (("before", before_src), ("after", here)):
                r, = _in_process(src, [n], T, repeat)
                if key not in best or r["wall_s"] < best[key]["wall_s"]:
                    best[key] = r
        before.append(best["before"])
        after.append(best["after"])
    return before, after


def print_versus(before, after, before_src, T=60.0):
    print_study(before, T, f"before: {before_src}")
    print_study(after, T, "after: this version (alternating processes with before)")
    print(f"{'n':>3s} {'speed-up':>8s} {'U after / before - 1':>21s}")
    for a, b in zip(before, after):
        print(f"{a['n']:3d} {a['wall_s'] / b['wall_s']:8.2f} "
              f"{b['speed_cm_s'] / a['speed_cm_s'] - 1:21.1e}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, nargs="+", default=list(NS), help="segments per fin")
    ap.add_argument("--duration", type=float, default=60.0, help="simulated time [s]")
    ap.add_argument("--repeat", type=int, default=None, help="runs per n (best kept)")
    ap.add_argument("--before", metavar="SRC", help="also the package in SRC, alternating")
    ap.add_argument("--rounds", type=int, default=2, help="with --before: rounds per n")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    if args.before:
        before, after = versus(args.before, args.n, args.duration, args.repeat, args.rounds)
        if args.json:
            print(json.dumps({"before": before, "after": after}))
        else:
            print_versus(before, after, args.before, args.duration)
        return
    rows = study(args.n, args.duration, args.repeat)
    print(json.dumps(rows)) if args.json else print_study(rows, args.duration)


if __name__ == "__main__":
    main()
