"""The straightforward baseline of benchmarks/run.py, run in its own process.

The same model's right-hand side as vectorised NumPy (``pecfin.reference``, with numba
disabled, so array operations over segments and blade elements), integrated by
``scipy.integrate.solve_ivp(method="BDF", rtol=1e-6)``. Prints one JSON object.

    NUMBA_DISABLE_JIT=1 python benchmarks/baseline.py --duration 60
"""
import argparse
import json
import os
import sys
import time

import numpy as np


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--duration", type=float, default=60.0)
    ap.add_argument("--frequency", type=float, default=1.5)
    ap.add_argument("--mode", default="forward")
    ap.add_argument("--rtol", type=float, default=1e-6)
    args = ap.parse_args(argv)
    if os.environ.get("NUMBA_DISABLE_JIT") != "1":
        sys.exit("run with NUMBA_DISABLE_JIT=1: the baseline is plain NumPy")
    from scipy.integrate import solve_ivp

    import pecfin
    from pecfin.physics.reference import rhs_reference
    cfg = pecfin.preset("aim2013").replace({"actuation.mode": args.mode,
                                            "actuation.frequency": args.frequency})
    model = pecfin.build_model(cfg)
    y0 = model.initial_state()
    p = model.p
    tc = model.cycle
    t_eval = np.arange(0.0, args.duration + 1e-9, tc)
    start = time.perf_counter()
    sol = solve_ivp(lambda t, y: rhs_reference(t, y, p), (0.0, args.duration), y0,
                    method="BDF", rtol=args.rtol, t_eval=t_eval)
    wall = time.perf_counter() - start
    X, Y = sol.y[0], sol.y[1]
    speed = float(np.hypot(X[-1] - X[-2], Y[-1] - Y[-2]) / tc)
    print(json.dumps({"wall_s": wall, "nfev": int(sol.nfev), "status": int(sol.status),
                      "duration_s": args.duration, "last_cycle_speed_m_s": speed}))


if __name__ == "__main__":
    main()
