"""pecfin's speed, measured against a straightforward baseline in the same run.

    python benchmarks/run.py            # the table
    python benchmarks/run.py --json     # one JSON object
    python benchmarks/run.py --quick    # shorter baseline and smaller batches
    python benchmarks/run.py --segments # only the table by segments per fin, new vs dense
    python benchmarks/run.py --segments --before ../old/src   # and against another checkout
    python benchmarks/run.py --steady   # only the steady figures: orbit solver vs run until steady
    python benchmarks/run.py --caudal   # only the caudal-fin robots vs the two-fin robot
    python benchmarks/run.py --chain    # only the cost by segments per fin (chain_scaling.py)
    python benchmarks/run.py --chain --before ../old/src   # and against another checkout
    python benchmarks/run.py --two-direction   # the two-direction fin beside the chain

Baseline: the same equations as vectorised NumPy (pecfin.physics.reference with numba disabled)
integrated by scipy's solve_ivp(method="BDF", rtol=1e-6), in a subprocess
(benchmarks/baseline.py). Fast path: pecfin.solve.simulate at its defaults (compiled right-hand
side, compiled Radau IIA). Compile time is measured in a fresh process with an empty cache.
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

from control_speed import control_loops, print_control

HERE = os.path.dirname(os.path.abspath(__file__))


def _sub(code, env=None):
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env={**os.environ, **(env or {})}, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def baseline(duration):
    out = subprocess.run([sys.executable, os.path.join(HERE, "baseline.py"), "--duration",
                          str(duration)], capture_output=True, text=True, check=True,
                         env={**os.environ, "NUMBA_DISABLE_JIT": "1"})
    return json.loads(out.stdout.strip().splitlines()[-1])


def compile_time():
    """Import + first 60 s simulation in a fresh process with an empty numba cache."""
    code = ("import time, json; t = time.perf_counter(); import pecfin; "
            "r = pecfin.simulate(duration=60.0); "
            "print(json.dumps({'first_run_s': time.perf_counter() - t, 'sim_s': r.wall_s}))")
    with tempfile.TemporaryDirectory() as d:
        cold = _sub(code, {"NUMBA_CACHE_DIR": d})
        warm = _sub(code, {"NUMBA_CACHE_DIR": d})
    return cold, warm


def time_split(cfg, T, repeat=7):
    """Where one run's time goes: the same run again with every right-hand side evaluated twice
    (same steps); the difference is the RHS's share, the rest is the integrator's."""
    import numpy as np
    from numba import njit

    from pecfin.physics.dynamics import rhs
    from pecfin.solve.radau import solve
    from pecfin.model.build import build_model
    from pecfin.solve.simulate import absolute_tolerances, output_times, stroke_switch_times

    @njit
    def rhs_twice(t, y, p):
        a = rhs(t, y, p)
        b = rhs(t, y, p)
        a[0] += 0.0 * b[0]
        return a

    m = build_model(cfg)
    y0 = m.initial_state()
    t_out = output_times(0.0, T, cfg.simulation.output_rate, m.cycle)
    args = (m.p, cfg.simulation.rtol, absolute_tolerances(cfg.simulation, m.layout), 0.0,
            10 ** 7, stroke_switch_times(m, 0.0, T), m.layout.newton_structure())
    wall = {}
    for f in (rhs, rhs_twice):
        solve(f, 0.0, y0, t_out[:2], *args)
    for _ in range(repeat):
        for f in (rhs, rhs_twice):
            t = time.perf_counter()
            out = solve(f, 0.0, y0, t_out, *args)
            wall[f] = min(wall.get(f, np.inf), time.perf_counter() - t)
    n_rhs = int(out[2][2])
    t_rhs = wall[rhs_twice] - wall[rhs]
    return {"total_s": wall[rhs], "rhs_s": t_rhs, "integrator_s": wall[rhs] - t_rhs,
            "rhs_calls": n_rhs, "rhs_us_per_call": 1e6 * t_rhs / n_rhs,
            "steps": int(out[2][0]), "rejected": int(out[2][1]), "lu": int(out[2][4]),
            "jacobians": int(out[2][3])}


def segments_table(T=60.0, ns=(3, 6, 12, 24, 48), repeat=3):
    """One T-second forward swim (aim2013, 1.5 Hz) for each n: today's defaults (the chains'
    O(n) recursion, 12 blade elements per fin) against the dense path of pecfin 0.2 (mass
    matrix + Cholesky, 4 elements per segment), both in this run; with the step counts and
    where the time goes (right-hand side against the integrator's linear algebra)."""
    import pecfin

    cfg0 = pecfin.preset("aim2013")
    rows = []
    for n in ns:
        new = cfg0.replace({"fins.segments": n})
        old = new.replace({"simulation.chain_algorithm": "dense", "fins.quadrature_points": 4})
        row = {"n": n}
        for key, cfg in (("new", new), ("dense", old)):
            pecfin.simulate(cfg, duration=1.0)          # compile, warm up
            k = repeat if (key == "new" or n <= 12) else 1
            wall = best(lambda: pecfin.simulate(cfg, duration=T), repeat=k)
            sp = time_split(cfg, T, repeat=k)
            row[key] = {"wall_s": wall, "x_real_time": T / wall, "steps": sp["steps"],
                        "rejected": sp["rejected"], "rhs_calls": sp["rhs_calls"],
                        "jacobians": sp["jacobians"], "lu": sp["lu"],
                        "rhs_us_per_call": sp["rhs_us_per_call"],
                        "rhs_share": sp["rhs_s"] / sp["total_s"],
                        "speed_cm_s": 100 * pecfin.simulate(cfg, duration=T)
                        .metrics()["speed_m_s"]}
        rows.append(row)
    return rows


_SWIM = """
import json, sys, time
import pecfin
n, T, k = int(sys.argv[1]), float(sys.argv[2]), int(sys.argv[3])
cfg = pecfin.preset("aim2013").replace({"fins.segments": n})
pecfin.simulate(cfg, duration=1.0)
walls = []
for _ in range(k):
    t = time.perf_counter()
    r = pecfin.simulate(cfg, duration=T)
    walls.append(time.perf_counter() - t)
print(json.dumps({"wall_s": min(walls), "speed_cm_s": 100 * r.metrics()["speed_m_s"]}))
"""


def versus_before(before_src, T=60.0, ns=(3, 6, 12, 24, 48), repeat=3, rounds=2):
    """The same 60 s swims (today's defaults) by this version and by another checkout's
    ``src`` (e.g. a worktree of the commit before a change), each in its own process, the two
    alternating ``rounds`` times per n so that both see the same load; the best of all."""
    here = os.path.join(os.path.dirname(HERE), "src")
    rows = []
    for n in ns:
        k = repeat if n <= 24 else 1
        row = {"n": n, "load": os.getloadavg()[0]}
        for _ in range(rounds):
            for key, src in (("before", before_src), ("after", here)):
                out = subprocess.run([sys.executable, "-c", _SWIM, str(n), str(T), str(k)],
                                     capture_output=True, text=True, check=True,
                                     env={**os.environ, "PYTHONPATH": src})
                r = json.loads(out.stdout.strip().splitlines()[-1])
                if key not in row or r["wall_s"] < row[key]["wall_s"]:
                    row[key] = r
        rows.append(row)
    return rows


def _print_slopes(rows, keys):
    """The log-log slope of the wall time from n = 6 to the largest n, for each of ``keys``."""
    import math
    big = [r for r in rows if r["n"] >= 6]
    if len(big) < 2:
        return
    for key in keys:
        x = [math.log(r["n"]) for r in big]
        y = [math.log(r[key]["wall_s"]) for r in big]
        print(f"  log-log slope of the wall time, n = {big[0]['n']}..{big[-1]['n']}, "
              f"{key}: {(y[-1] - y[0]) / (x[-1] - x[0]):.2f}")


def print_versus_before(rows, before_src, T=60.0):
    print(f"one {T:.0f} s forward swim (aim2013, 1.5 Hz, today's defaults): this version "
          f"against {before_src}, alternating processes")
    print(f"{'n':>3s} {'before [ms]':>11s} {'x real':>7s} {'after [ms]':>10s} {'x real':>7s} "
          f"{'speed-up':>8s} {'U before':>9s} {'U after':>9s} {'load':>5s}")
    for r in rows:
        a, b = r["before"], r["after"]
        print(f"{r['n']:3d} {1e3 * a['wall_s']:11.1f} {T / a['wall_s']:7.0f} "
              f"{1e3 * b['wall_s']:10.1f} {T / b['wall_s']:7.0f} "
              f"{a['wall_s'] / b['wall_s']:8.2f} {a['speed_cm_s']:9.4f} {b['speed_cm_s']:9.4f} "
              f"{r['load']:5.1f}")
    _print_slopes(rows, ("before", "after"))


def print_segments_table(rows, T=60.0):
    print(f"one {T:.0f} s forward swim (aim2013, 1.5 Hz) by segments per fin n: this version "
          "(O(n) recursion, 12 elements per fin) vs the dense path (4 per segment), same run")
    print(f"{'n':>3s} {'new [ms]':>9s} {'x real':>7s} {'dense [ms]':>10s} {'x real':>7s} "
          f"{'ratio':>6s} {'steps':>6s} {'rej':>5s} {'RHS calls':>9s} {'jac':>5s} {'LU':>5s} "
          f"{'us/RHS':>7s} {'RHS %':>5s} {'U [cm/s]':>9s}")
    for r in rows:
        a, b = r["new"], r["dense"]
        print(f"{r['n']:3d} {1e3 * a['wall_s']:9.1f} {a['x_real_time']:7.0f} "
              f"{1e3 * b['wall_s']:10.1f} {b['x_real_time']:7.0f} "
              f"{b['wall_s'] / a['wall_s']:6.2f} {a['steps']:6d} {a['rejected']:5d} "
              f"{a['rhs_calls']:9d} {a['jacobians']:5d} {a['lu']:5d} "
              f"{a['rhs_us_per_call']:7.2f} {100 * a['rhs_share']:5.0f} {a['speed_cm_s']:9.4f}")
    _print_slopes(rows, ("new", "dense"))


def best(f, repeat=5):
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        f()
        times.append(time.perf_counter() - t)
    return min(times)


def caudal_bench(T=60.0, repeat=15):
    """The three-fin robot (aim2013-caudal: pectoral fins and the flexible tail, Lighthill's
    reactive force) and the tail alone against the two-fin aim2013, one 60 s swim at 1.5 Hz
    each, best of ``repeat``, measured in turn in the same process (issue 14: >= 1000x)."""
    import pecfin
    cfgs = {"two-fin aim2013": pecfin.preset("aim2013"),
            "three-fin aim2013-caudal": pecfin.preset("aim2013-caudal"),
            "tail alone aim2013-tail": pecfin.preset("aim2013-tail"),
            "rigid tail alone": pecfin.preset("aim2013-tail").replace({"caudal.kind": "rigid"})}
    out = {}
    for name, cfg in cfgs.items():
        pecfin.simulate(cfg, duration=2.0, progress=False)          # warm up (compile)
        wall = best(lambda: pecfin.simulate(cfg, duration=T, progress=False), repeat=repeat)
        res = pecfin.simulate(cfg, duration=T, progress=False)
        out[name] = {"wall_s": wall, "x_real_time": T / wall, "steps": res.n_steps}
    return out


def print_caudal(c):
    print(f"{'caudal fin (issue 14), one 60 s swim, 1.5 Hz':44s} {'wall [s]':>10s} "
          f"{'x real time':>12s} {'steps':>7s}")
    for name, v in c.items():
        print(f"  {name:42s} {v['wall_s']:10.4f} {v['x_real_time']:12.0f} {v['steps']:7d}")
    two = c["two-fin aim2013"]["wall_s"]
    print(f"  three-fin / two-fin wall time: {c['three-fin aim2013-caudal']['wall_s'] / two:.2f} "
          "(goal: three-fin >= 1000x real time)")


def steady_bench(cfg, quick):
    """The orbit solver against the run until steady, side by side: one point at 1.5 Hz
    (forward: pecfin.run_point with its time to 0.5 m, and the orbit alone; turn), the grid of
    pecfin reproduce, and a batch of designs to steady."""
    import numpy as np

    from pecfin.analysis import orbit as O
    from pecfin.analysis.points import run_batch, run_point, steady
    from pecfin.model.build import build_model
    from pecfin.solve.batch import integrate_cycles
    from pecfin.solve.metrics import summary
    from pecfin.studies.experiments import run_grid

    run_cfg = cfg.replace({"simulation.steady_method": "run"})
    cycles, rtol = (100, 1e-8) if quick else (300, 1e-9)
    keys = {"forward": "speed_m_s", "turn-left": "turn_radius_m"}
    points = {}
    for mode, key in keys.items():
        c = cfg.replace({"actuation.mode": mode, "actuation.frequency": 1.5})
        m = build_model(c)
        (t, s, _), = integrate_cycles([m], [cycles * m.cycle], rtol=rtol, atol=rtol * 1e-3)
        ref = summary(O.cycle_run(m, t, s), from_rest=False)[key]
        cases = {f"{mode} (run_point)": (lambda: run_point(run_cfg, mode, 1.5)[0],
                                         lambda: run_point(cfg, mode, 1.5)[0])}
        if mode == "forward":
            cases["forward (steady, no t(0.5 m))"] = (
                lambda: run_point(run_cfg, mode, 1.5)[0],
                lambda: steady(cfg, mode, 1.5, timed=False).metrics)
        for label, (old, new) in cases.items():
            a, b = old(), new()
            points[label] = {"run_s": best(old, 9), "orbit_s": best(new, 9),
                             "err_run": abs(a[key] / ref - 1), "err_orbit": abs(b[key] / ref - 1)}
    run_grid(cfg)                                           # warm-up
    grid = {"points": 28, "orbit_s": best(lambda: run_grid(cfg), 3),
            "run_s": best(lambda: run_grid(run_cfg), 3)}
    N = 1000 if quick else 10000
    N_run = N // 10
    rng = np.random.default_rng(1)
    f = rng.uniform(0.75, 2.0, N)
    ei = 7.8e-5 * 10 ** rng.uniform(-0.5, 0.5, N)
    ang = rng.uniform(30.0, 60.0, N)
    configs = [cfg.replace({"actuation.frequency": float(f[i]), "fins.bending_stiffness": float(ei[i]),
                            "actuation.power_end": float(ang[i])}) for i in range(N)]
    t0 = time.perf_counter()
    out = run_batch(configs)
    t_orbit = time.perf_counter() - t0
    t0 = time.perf_counter()
    run_out = run_batch([c.replace({"simulation.steady_method": "run"}) for c in configs[:N_run]])
    t_run = time.perf_counter() - t0
    t0 = time.perf_counter()
    alone = run_batch(configs[:N_run], continuation=False)     # each design from rest
    t_alone = time.perf_counter() - t0
    fallback = sum(1 for o in out if any("did not converge" in n for n in o.get("notes", [])))
    diff = max(abs(a["speed_m_s"] / b["speed_m_s"] - 1) for a, b in zip(out, alone))
    diff_run = max(abs(a["speed_m_s"] / b["speed_m_s"] - 1) for a, b in zip(out, run_out)
                   if b.get("speed_m_s"))
    return {"load": os.getloadavg()[0], "ref": f"{cycles} cycles at rtol {rtol:g}",
            "points": points, "grid": grid,
            "batch": {"N": N, "orbit_s": t_orbit, "N_run": N_run, "run_s": t_run,
                      "alone_s": t_alone, "fallback": fallback,
                      "speed_vs_alone": diff, "speed_vs_run": diff_run},
            "load_end": os.getloadavg()[0]}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--segments", action="store_true",
                    help="only the table by segments per fin (new vs dense path)")
    ap.add_argument("--chain", action="store_true",
                    help="only the cost of a 60 s swim by segments per fin, consistent joint "
                         "rule (benchmarks/chain_scaling.py)")
    ap.add_argument("--two-direction", action="store_true",
                    help="only the fin flexible in two directions beside the chain, cost per "
                         "body and step (benchmarks/two_direction.py)")
    ap.add_argument("--before", metavar="SRC",
                    help="with --segments or --chain: also time today's defaults against the package in "
                         "SRC (another checkout's src directory), alternating processes")
    ap.add_argument("--control", action="store_true",
                    help="only the closed-loop and vector-environment figures")
    ap.add_argument("--steady", action="store_true",
                    help="only the steady figures (orbit solver vs run until steady)")
    ap.add_argument("--caudal", action="store_true",
                    help="only the caudal-fin robots against the two-fin robot")
    args = ap.parse_args(argv)
    if args.steady:
        import pecfin
        st = steady_bench(pecfin.preset("aim2013"), args.quick)
        print(json.dumps(st)) if args.json else print_steady(st)
        return
    if args.caudal:
        c = caudal_bench()
        print(json.dumps(c)) if args.json else print_caudal(c)
        return
    if args.two_direction:
        import two_direction
        two_direction.main(["--json"] if args.json else [])
        return
    if args.chain:
        import chain_scaling
        chain_scaling.main((["--json"] if args.json else [])
                           + (["--before", args.before] if args.before else []))
        return
    if args.segments:
        rows = segments_table()
        before = versus_before(args.before) if args.before else None
        if args.json:
            print(json.dumps({"segments": rows, "versus_before": before}) if before
                  else json.dumps(rows))
        else:
            print_segments_table(rows)
            if before:
                print_versus_before(before, args.before)
        return
    if args.control:
        c = control_loops()
        print(json.dumps(c)) if args.json else print_control(c)
        return
    import numpy as np

    import pecfin
    from pecfin.analysis.points import run_batch
    from pecfin.analysis.points import run_point

    T = 60.0
    cfg = pecfin.preset("aim2013")
    base = baseline(20.0 if args.quick else T)
    base_60 = base["wall_s"] * T / base["duration_s"]

    pecfin.simulate(cfg, duration=2.0)                       # warm up
    fast = best(lambda: pecfin.simulate(cfg, duration=T), repeat=15)
    res = pecfin.simulate(cfg, duration=T)
    split = time_split(cfg, T)
    cold, warm = compile_time()

    # the passive feathering joint (docs/model.md §10) against the flexible chain, same run:
    # 60 s swims at 1.5 Hz, and the steps per stroke cycle the stopper's contact costs
    feather_cfg = pecfin.preset("tro2016")
    pecfin.simulate(feather_cfg, duration=2.0)                # warm up (compile)
    feather = best(lambda: pecfin.simulate(feather_cfg, duration=T), repeat=15)
    chain_again = best(lambda: pecfin.simulate(cfg, duration=T), repeat=15)
    fres = pecfin.simulate(feather_cfg, duration=T)
    feathering = {"wall_s_60s": feather, "realtime_factor": T / feather,
                  "chain_wall_s_60s": chain_again, "chain_realtime_factor": T / chain_again,
                  "steps_per_cycle": fres.n_steps / (T / fres.cycle),
                  "chain_steps_per_cycle": res.n_steps / (T / res.cycle)}
    caudal = caudal_bench(T, repeat=5 if args.quick else 15)   # the tail (docs/model.md §11)

    # accuracy of the defaults against rtol = 1e-9: at 1.5 Hz, and the worst case over
    # 0.5-2 Hz in both formulations (steady metrics, from rest until steady)
    acc = {}
    for mode, key in (("forward", "speed_m_s"), ("turn-left", "turn_period_s"),
                      ("turn-left", "turn_radius_m")):
        a, _ = run_point(cfg, mode, 1.5)
        b, _ = run_point(cfg, mode, 1.5, rtol=1e-9, atol=1e-12)
        acc[f"{mode} {key}"] = abs(a[key] / b[key] - 1)
    grid = [cfg.replace({"actuation.mode": m, "actuation.frequency": f,
                         "simulation.formulation": form})
            for form in ("coupled", "paper") for m in ("forward", "turn-left")
            for f in (0.5, 1.0, 1.5, 2.0)]
    fast_m = run_batch(grid)
    tight_m = run_batch([c.replace({"simulation.rtol": 1e-9, "simulation.atol": 1e-12})
                         for c in grid])
    for key in ("speed_m_s", "turn_period_s", "turn_radius_m"):
        acc[f"worst {key}, 0.5-2 Hz, both"] = max(abs(a[key] / b[key] - 1)
                                                  for a, b in zip(fast_m, tight_m)
                                                  if b.get(key) is not None)

    # batches: frequency x stiffness x stroke-angle grids, 30 s swims
    sizes = [10, 100, 1000] if args.quick else [10, 100, 1000, 10000]
    rng = np.random.default_rng(0)
    batch = {}
    for N in sizes:
        f = rng.uniform(0.75, 2.0, N)
        ei = 7.8e-5 * 10 ** rng.uniform(-0.5, 0.5, N)
        ang = rng.uniform(30.0, 60.0, N)
        t = time.perf_counter()
        configs = [cfg.replace({"actuation.frequency": float(f[i]),
                                "fins.bending_stiffness": float(ei[i]),
                                "actuation.power_end": float(ang[i])}) for i in range(N)]
        t_build = time.perf_counter() - t
        if N == sizes[0]:
            run_batch(configs[:2], duration=30.0)           # compile
        t = time.perf_counter()
        out = run_batch(configs, duration=30.0)
        t_run = time.perf_counter() - t
        ok = sum(1 for o in out if o.get("speed_m_s") is not None or not o.get("error"))
        batch[N] = {"configs_per_s": N / (t_run + t_build), "run_s": t_run, "build_s": t_build,
                    "realtime_per_core": N * 30.0 / t_run / (os.cpu_count() or 1), "ok": ok}

    # by segments per fin: the O(n) recursion against the dense path, same run
    seg_rows = (segments_table(T, ns=(3, 6, 12), repeat=1) if args.quick
                else segments_table(T))

    # reproduce: the full default grid, both formulations (computation, after warm-up)
    from pecfin.app.reproduce import reproduce
    with tempfile.TemporaryDirectory() as d:
        reproduce(cfg, out_dir=d, sensitivity=False, printed=False)
        t = time.perf_counter()
        reproduce(cfg, out_dir=d, sensitivity=False, printed=False)
        rep = time.perf_counter() - t

    control = control_loops()
    steady = steady_bench(cfg, args.quick)

    out = {
        "control": control,
        "steady": steady,
        "baseline_wall_s_60s": base_60, "fast_wall_s_60s": fast,
        "realtime_factor": T / fast, "speedup_vs_baseline": base_60 / fast,
        "steps": res.n_steps, "rhs_calls": res.n_rhs,
        "compile_cold_s": cold["first_run_s"], "first_run_warm_cache_s": warm["first_run_s"],
        "accuracy_vs_rtol_1e-9": acc,
        "batch": batch, "batch_configs_per_s": batch[sizes[-1]]["configs_per_s"],
        "reproduce_wall_s": rep, "cores": os.cpu_count(), "time_split": split,
        "batch_vs_single_per_core": batch[sizes[-1]]["realtime_per_core"] / (T / fast),
        "segments": seg_rows,
        "feathering": feathering,
        "caudal": caudal,
    }
    if args.json:
        print(json.dumps(out))
        return
    print(f"pecfin {pecfin.__version__} benchmarks on {os.cpu_count()} cores")
    print(f"{'one 60 s forward swim (aim2013, 1.5 Hz)':44s} {'wall [s]':>10s} {'x real time':>12s}")
    print(f"{'  baseline: NumPy RHS + solve_ivp BDF 1e-6':44s} {base_60:10.3f} {T / base_60:12.1f}"
          + ("  (from a 20 s run)" if args.quick else ""))
    print(f"{'  pecfin (compiled RHS + Radau IIA, rtol 1e-4)':44s} {fast:10.4f} {T / fast:12.0f}")
    print(f"  speed-up vs baseline: {base_60 / fast:.0f}x   ({res.n_steps} steps, {res.n_rhs} RHS calls)")
    print(f"  compile: {cold['first_run_s']:.1f} s on an empty cache; first run with a warm "
          f"cache {warm['first_run_s']:.2f} s (import included)")
    sp = split
    print(f"  where the time goes: RHS {sp['rhs_s'] * 1e3:.1f} ms "
          f"({100 * sp['rhs_s'] / sp['total_s']:.0f} %, {sp['rhs_calls']} calls x "
          f"{sp['rhs_us_per_call']:.2f} us), integrator {sp['integrator_s'] * 1e3:.1f} ms "
          f"({1e6 * sp['integrator_s'] / sp['steps']:.1f} us per step: Newton solves, "
          f"{sp['lu']} LU pairs, {sp['jacobians']} Jacobian(s), error estimates, dense output)")
    fe = feathering
    print(f"{'  passive-joint robot (tro2016, 1.5 Hz)':44s} {fe['wall_s_60s']:10.4f} "
          f"{fe['realtime_factor']:12.0f}")
    print(f"  against the flexible chain in the same run: {fe['chain_realtime_factor']:.0f}x real "
          f"time; steps per stroke cycle {fe['steps_per_cycle']:.0f} (passive joint, stopper "
          f"contact) vs {fe['chain_steps_per_cycle']:.0f} (chain)")
    print_caudal(out["caudal"])
    print("accuracy of the defaults vs rtol 1e-9 (relative; 1.5 Hz unless said):")
    for k, v in acc.items():
        print(f"  {k:36s} {v:.2e}")
    print(f"{'batch of 30 s swims':20s} {'N':>6s} {'configs/s':>10s} {'run [s]':>8s} "
          f"{'build [s]':>9s} {'x real time per core':>21s}")
    for N, b in batch.items():
        print(f"{'':20s} {N:6d} {b['configs_per_s']:10.1f} {b['run_s']:8.2f} {b['build_s']:9.2f} "
              f"{b['realtime_per_core']:21.0f}")
    print(f"  batch per core / single run: {out['batch_vs_single_per_core']:.2f} (the batch runs "
          f"0.75-2 Hz, the single run 1.5 Hz)")
    print(f"pecfin reproduce, full default grid, both formulations, after warm-up: {rep:.2f} s")
    print_segments_table(seg_rows, T)
    print_control(control)
    print_steady(steady)


def print_steady(st):
    print(f"steady swimming: orbit solver (default) vs run until steady, same process, load "
          f"{st['load']:.1f} on {os.cpu_count()} cores")
    print(f"  {'steady point, 1.5 Hz':34s} {'run [s]':>9s} {'orbit [s]':>9s} {'ratio':>6s} "
          f"{'err run':>8s} {'err orbit':>9s}   (err: vs {st['ref']})")
    for k, v in st["points"].items():
        print(f"  {k:34s} {v['run_s']:9.4f} {v['orbit_s']:9.4f} {v['run_s'] / v['orbit_s']:6.1f} "
              f"{v['err_run']:8.1e} {v['err_orbit']:9.1e}")
    g = st["grid"]
    print(f"  reproduce's grid ({g['points']} points, after warm-up): run {g['run_s']:.2f} s, "
          f"orbit {g['orbit_s']:.2f} s ({g['run_s'] / g['orbit_s']:.1f}x)")
    b = st["batch"]
    print(f"  {b['N']} designs to steady: orbit {b['orbit_s']:.2f} s; run until steady "
          f"{b['run_s']:.2f} s for {b['N_run']} ({b['run_s'] * b['N'] / b['N_run']:.1f} s for "
          f"{b['N']}, {b['run_s'] * b['N'] / b['N_run'] / b['orbit_s']:.1f}x); "
          f"{b['fallback']} fell back")
    print(f"    without continuation (each design from rest): {b['alone_s']:.2f} s for "
          f"{b['N_run']} ({b['alone_s'] * b['N'] / b['N_run'] / b['orbit_s']:.1f}x the "
          f"continuation's time per design); speeds {b['speed_vs_alone']:.1e} apart at most "
          f"({b['speed_vs_run']:.1e} from the run until steady's)")
    print(f"  (load {st['load']:.1f} at the start of these lines, {st['load_end']:.1f} at the end)")


if __name__ == "__main__":
    main()
