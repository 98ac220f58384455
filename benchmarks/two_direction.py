"""Cost of a 60 s forward swim of the fin flexible in two directions beside the chain, in one
run (issue 29, speed; docs/model.md §12.9).

``aim2013`` on the consistent joint rule at 1.5 Hz, integrated as ``pecfin.simulate`` does: the
chain at n = 3, 6 and 30 (the last with as many bodies as the converged fin), then the fin
flexible in two directions at m rays x n segments. Per design: bodies per fin, the integrator's
counts, the best wall time of ``repeat`` runs, the multiple of real time and the cost per body
and attempted step, and the ratio of that cost to the n = 3 chain's measured in the same run.

    python benchmarks/two_direction.py [--json] [--repeat 3]
    python benchmarks/run.py --two-direction
"""
import argparse
import json
import sys

from chain_scaling import integrate

#: (label, fins.kind, rays m, segments n)
DESIGNS = (("chain", "chain", 1, 3), ("chain", "chain", 1, 6), ("chain", "chain", 1, 30),
           ("two directions", "two_direction", 3, 3),
           ("two directions", "two_direction", 5, 6),
           ("two directions", "two_direction", 5, 12))


def swim(kind, m, n, T=60.0, repeat=3):
    """One T-second swim of the design (:func:`chain_scaling.integrate`), ``repeat`` times:
    counts, best wall time, cost per body and attempted step."""
    import pecfin
    cfg = pecfin.preset("aim2013").replace({"fins.joint_rule": "consistent", "fins.kind": kind,
                                            "plate.rays": m, "fins.segments": n})
    wall, counts, _ = integrate(cfg, T, repeat)
    bodies = m * n
    attempted = counts["n_steps"] + counts["n_rejected"]
    return {"kind": kind, "rays": m, "segments": n, "bodies_per_fin": bodies, "wall_s": wall,
            "x_real_time": T / wall, "ns_per_body_step": 1e9 * wall / (attempted * 2 * bodies),
            **counts}


def study(T=60.0, repeat=3):
    """:func:`swim` of every design of :data:`DESIGNS`, with the cost ratio to the first."""
    rows = [swim(kind, m, n, T, repeat) for _, kind, m, n in DESIGNS]
    for r in rows:
        r["cost_vs_chain_n3"] = r["ns_per_body_step"] / rows[0]["ns_per_body_step"]
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)
    rows = study(repeat=args.repeat)
    if args.json:
        print(json.dumps(rows))
        return 0
    print("one 60 s forward swim (aim2013, consistent joint rule, 1.5 Hz), both fins")
    print(f"{'design':>16s} {'m x n':>6s} {'bodies':>6s} {'wall [ms]':>10s} {'x real':>7s} "
          f"{'steps':>6s} {'rej':>4s} {'rhs':>6s} {'jac':>4s} {'LU':>5s} "
          f"{'ns/body-step':>12s} {'vs chain n=3':>12s}")
    for (label, *_), r in zip(DESIGNS, rows):
        print(f"{label:>16s} {r['rays']:>2d} x {r['segments']:<2d} {r['bodies_per_fin']:6d} "
              f"{1e3 * r['wall_s']:10.1f} {r['x_real_time']:7.0f} {r['n_steps']:6d} "
              f"{r['n_rejected']:4d} {r['n_rhs']:6d} {r['n_jac']:4d} {r['n_lu']:5d} "
              f"{r['ns_per_body_step']:12.0f} {r['cost_vs_chain_n3']:12.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
