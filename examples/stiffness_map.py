"""Which fin stiffness gives the fastest robot at each fin-beat frequency?

Two maps of the steady forward speed of the aim2013 robot:

1. over the fin's bending stiffness EI (``fins.bending_stiffness``, 0.1x to 10x the
   default 7.8e-5 N m^2, every joint) and the frequency (0.5 to 2.0 Hz);
2. the same over the stiffness of joint 1 only (``fins.root_stiffness_scale``, a multiplier
   on the root joint's K_S: a passive flexible joint between servo arm and fin).

Drawn as heat maps (``stiffness_map.png``) with the fastest stiffness of each frequency
marked, and printed as a table. The T-RO 2016 follow-up of the AIM 2013 paper reports for
the flexible joint that "for low fin-beat frequencies, longer or more flexible joints lead
to higher speeds, and the trend is reversed at high fin-beat frequencies"; the script says
whether the model shows that.

    python examples/stiffness_map.py --quick        # 3 x 3 points per map
    python examples/stiffness_map.py                # 9 x 7 per map, resumable
    python examples/stiffness_map.py --scheduler tcp://HOST:8786

The sweeps are checkpointed next to their NetCDF files: rerun the same command after an
interruption and only the missing points are computed (``--fresh`` starts over).
"""
from __future__ import annotations

import argparse
import os

import numpy as np

import pecfin
from pecfin.studies.sweep import csv_path, journal_path, sweep

EI0 = 7.8e-5  # N m^2, the aim2013 default


def grids(quick: bool):
    if quick:
        scale = np.array([0.1, 1.0, 10.0])
        freq = np.array([0.5, 1.25, 2.0])
    else:
        scale = np.geomspace(0.1, 10.0, 9)
        freq = np.linspace(0.5, 2.0, 7)
    return scale, freq


def run_maps(out_dir, quick, workers=None, scheduler=None, fresh=False):
    """Both sweeps (resumed if a journal is there; ``fresh`` deletes earlier results first);
    returns the two Datasets."""
    cfg = pecfin.preset("aim2013")
    scale, freq = grids(quick)
    tag = "_quick" if quick else ""
    maps = {}
    for key, field, values in [("EI", "fins.bending_stiffness", EI0 * scale),
                               ("root", "fins.root_stiffness_scale", scale)]:
        out = os.path.join(out_dir, f"stiffness_map_{key}{tag}.nc")
        if fresh:
            for path in (out, str(journal_path(out)), str(csv_path(out))):
                if os.path.exists(path):
                    os.remove(path)
        maps[key] = sweep(cfg, "forward", {field: values, "actuation.frequency": freq},
                          out=out, resume=True, workers=workers, scheduler=scheduler, csv=True)
        print(f"wrote {out}")
    return maps


def best_per_frequency(ds, field):
    """For each frequency: the stiffness with the highest speed and that speed (NaN if none)."""
    speed = ds["speed_m_s"].transpose(field, "actuation.frequency").values
    stiff = ds[field].values
    out = []
    for j, f in enumerate(ds["actuation.frequency"].values):
        col = speed[:, j]
        if np.all(np.isnan(col)):
            out.append((f, np.nan, np.nan))
        else:
            i = int(np.nanargmax(col))
            out.append((f, stiff[i], col[i]))
    return out


def _edges(v, log):
    v = np.log10(v) if log else np.asarray(v, float)
    mid = 0.5 * (v[1:] + v[:-1])
    e = np.concatenate([[v[0] - (mid[0] - v[0])], mid, [v[-1] + (v[-1] - mid[-1])]])
    return 10 ** e if log else e


def plot(maps, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.4), constrained_layout=True)
    panels = [("EI", "fins.bending_stiffness", "fin bending stiffness EI [N m$^2$]"),
              ("root", "fins.root_stiffness_scale", "joint-1 stiffness / default")]
    for ax, (key, field, label) in zip(axes, panels):
        ds = maps[key]
        f, s = ds["actuation.frequency"].values, ds[field].values
        speed = 1e3 * ds["speed_m_s"].transpose(field, "actuation.frequency").values
        with np.errstate(invalid="ignore"):
            rel = speed / np.nanmax(np.where(np.isnan(speed), -np.inf, speed), axis=0)
        cmap = plt.get_cmap("viridis").copy()
        cmap.set_bad("0.8")
        m = ax.pcolormesh(_edges(f, False), _edges(s, True), np.ma.masked_invalid(rel),
                          cmap=cmap, shading="flat")
        if speed.size <= 100:  # the absolute speeds, in mm/s
            for i, sv in enumerate(s):
                for j, fv in enumerate(f):
                    if np.isfinite(speed[i, j]):
                        ax.text(fv, sv, f"{speed[i, j]:.1f}", ha="center", va="center",
                                fontsize=7, color="w" if rel[i, j] < 0.8 else "k")
        ax.set_yscale("log")
        best = best_per_frequency(ds, field)
        bf = [b[0] for b in best if np.isfinite(b[1])]
        bs = [b[1] for b in best if np.isfinite(b[1])]
        ax.plot(bf, bs, "-", color="w", lw=1)
        ax.plot(bf, bs, "o", mfc="none", mec="r", mew=2, ms=24)
        ax.set_xlabel("fin-beat frequency [Hz]")
        ax.set_ylabel(label)
        fig.colorbar(m, ax=ax, label="speed / fastest at this frequency")
    fig.suptitle("pecfin aim2013: steady forward speed [mm/s] over stiffness and frequency\n"
                 "red circles: the fastest stiffness at each frequency; colour: speed relative "
                 "to it; grey: failed or not steady", fontsize=10)
    fig.savefig(path, dpi=130)
    plt.close(fig)


def report(maps):
    lines = []
    for key, field, unit in [("EI", "fins.bending_stiffness", "N m^2"),
                             ("root", "fins.root_stiffness_scale", "x default")]:
        ds = maps[key]
        lines.append(f"\n{field}: fastest stiffness per frequency")
        for f, s, u in best_per_frequency(ds, field):
            lines.append(f"  {f:5.2f} Hz: {s:9.3g} {unit:8s} -> {1e3 * u:7.2f} mm/s"
                         if np.isfinite(s) else f"  {f:5.2f} Hz: no steady point")
        speed = ds["speed_m_s"].transpose(field, "actuation.frequency").values
        s = ds[field].values
        lo, hi = speed[:, 0], speed[:, -1]
        lines.append(f"  speed at {ds['actuation.frequency'].values[0]:g} Hz, stiffness "
                     f"{s[0]:.3g} .. {s[-1]:.3g}: " + ", ".join(f"{1e3 * x:.2f}" for x in lo) + " mm/s")
        lines.append(f"  speed at {ds['actuation.frequency'].values[-1]:g} Hz, stiffness "
                     f"{s[0]:.3g} .. {s[-1]:.3g}: " + ", ".join(f"{1e3 * x:.2f}" for x in hi) + " mm/s")
        best = best_per_frequency(ds, field)
        if np.isfinite(best[0][1]) and np.isfinite(best[-1][1]):
            (f_lo, s_lo, _), (f_hi, s_hi, _) = best[0], best[-1]
            grows = "grows" if s_hi > s_lo else "does not grow"
            lines.append(f"  -> the fastest stiffness {grows} with frequency: {s_lo:.3g} at "
                         f"{f_lo:g} Hz, {s_hi:.3g} at {f_hi:g} Hz")
            order = np.argsort(s)
            at_lo = "the most flexible" if s_lo == s[order[0]] else \
                "the stiffest" if s_lo == s[order[-1]] else "an intermediate stiffness"
            lines.append(f"     at {f_lo:g} Hz {at_lo} is fastest; speeds differ by "
                         f"{100 * (np.nanmax(lo) / np.nanmin(lo) - 1):.1f} % over the range "
                         f"(at {f_hi:g} Hz by {100 * (np.nanmax(hi) / np.nanmin(hi) - 1):.1f} %)")
        failed = int((ds["error"] != "").sum())
        if failed:
            lines.append(f"  ({failed} points failed; see the error variable)")
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="a coarse 3 x 3 grid per map")
    ap.add_argument("--out-dir", default=".", help="where the .nc, .csv and .png go")
    ap.add_argument("--workers", type=int, default=None, help="local processes (default: cores)")
    ap.add_argument("--scheduler", default=None, help="a Dask scheduler, tcp://HOST:PORT")
    ap.add_argument("--fresh", action="store_true",
                    help="delete earlier results of these maps instead of resuming them")
    args = ap.parse_args(argv)
    os.makedirs(args.out_dir, exist_ok=True)
    try:
        maps = run_maps(args.out_dir, args.quick, args.workers, args.scheduler, args.fresh)
    except pecfin.PecfinError as exc:
        raise SystemExit(f"stiffness_map: {exc}\n(rerun with --fresh to recompute the maps)")
    png = os.path.join(args.out_dir, "stiffness_map_quick.png" if args.quick else "stiffness_map.png")
    plot(maps, png)
    print(report(maps))
    print(f"\nwrote {png}")


if __name__ == "__main__":  # required: the sweep starts worker processes
    main()
