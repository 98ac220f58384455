"""The fastest and the most efficient pectoral-fin design of the aim2013 robot at each
fin-beat frequency, against the paper's design.

At each frequency (0.5, 1, 1.5 and 2 Hz) ``pecfin.studies.optimize`` searches the fin's bending
stiffness EI, the stroke's start and end angles and the recovery ratio (the recovery stroke
is ``ratio`` times slower) for

* the fastest steady forward speed, and
* the least cost of transport among designs at least as fast as the paper's,

within the servo's top speed (``actuation.servo_max_rate``), every evaluation a steady
orbit (docs/model.md §8). Prints a Markdown table and writes ``design_study.json``.

    python examples/design_study.py --quick     # 2 Hz only, one short local run
    python examples/design_study.py             # 0.5 to 2 Hz, two starts each
"""
from __future__ import annotations

import argparse
import json

import pecfin
from pecfin.analysis.points import run_batch
from pecfin.studies.optimize import optimize

VARY = ("fins.bending_stiffness=7.8e-6:2.5e-3,actuation.power_start=-80:-5,"
        "actuation.power_end=5:80,actuation.recovery_ratio=1.5:10")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="2 Hz only, one short local run")
    args = ap.parse_args(argv)
    freqs = (2.0,) if args.quick else (0.5, 1.0, 1.5, 2.0)
    starts, maxiter = (1, 6) if args.quick else (2, 15)
    base = pecfin.preset("aim2013")
    rows = []

    def design(o):
        v = o.values
        return (f"EI {v['fins.bending_stiffness']:.2g}, {v['actuation.power_start']:.0f} to "
                f"{v['actuation.power_end']:.0f} deg, ratio {v['actuation.recovery_ratio']:.2g}"
                + ("" if o.feasible else " (not feasible)"))
    print("| f [Hz] | paper: speed [mm/s], CoT | fastest design | its speed [mm/s], CoT | "
          "cheapest design (>= paper's speed) | its speed [mm/s], CoT |")
    print("|---|---|---|---|---|---|", flush=True)
    for f in freqs:
        cfg = base.replace({"actuation.frequency": f})
        paper = run_batch([cfg])[0]
        rate = cfg.actuation.servo_max_rate
        fast = optimize(cfg, "speed", VARY, max_stroke_rate=rate, starts=starts,
                        maxiter=maxiter, scan_points=0)
        cheap = optimize(cfg, "cost", VARY, max_stroke_rate=rate, min_speed=paper["speed_m_s"],
                         starts=starts, maxiter=maxiter, scan_points=0)
        rows.append({"frequency_hz": f, "paper": paper, "fastest": fast, "cheapest": cheap})
        p, a, b = paper, fast, cheap
        print(f"| {f:g} | {1e3 * p['speed_m_s']:.1f}, {p['cost_of_transport']:.4f} "
              f"| {design(a)} | {1e3 * a.metrics['speed_m_s']:.1f}, "
              f"{a.metrics['cost_of_transport']:.4f} | {design(b)} | "
              f"{1e3 * b.metrics['speed_m_s']:.1f}, {b.metrics['cost_of_transport']:.4f} |",
              flush=True)
    with open("design_study.json", "w", encoding="utf-8") as fh:
        json.dump([{"frequency_hz": r["frequency_hz"],
                    "paper": {k: r["paper"][k] for k in ("speed_m_s", "cost_of_transport")},
                    **{k: {"values": r[k].values, "active": r[k].active,
                           "speed_m_s": r[k].metrics["speed_m_s"],
                           "cost_of_transport": r[k].metrics["cost_of_transport"]}
                       for k in ("fastest", "cheapest")}} for r in rows], fh, indent=1)


if __name__ == "__main__":
    main()
