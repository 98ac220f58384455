"""``pecfin reproduce --study chordwise``: the fin flexible in two directions against the
spanwise-only chain (:mod:`pecfin.studies.cases.chordwise`), written as figures, a CSV and a
report (:class:`~pecfin.app.case_study.CaseStudy`)."""
from __future__ import annotations

import csv
import math
from typing import TYPE_CHECKING, Any

import numpy as np

from pecfin.app.case_study import CaseStudy, table_row as _row
from pecfin.figures import plot_doc, save_figure, subplots
from pecfin.outputs import atomic_open
from pecfin.studies.cases import chordwise as study

if TYPE_CHECKING:
    from matplotlib.figure import Figure

#: the shorter grids of ``--quick``
QUICK = dict(frequencies=(0.5, 1.5), ratios=(0.01, 1.0), ei_scales=(0.5, 2.0),
             convergence=((3, 6), (5, 6)), sweep_frequencies=(1.5,))

#: figure name -> file
FIGURES = {"figs6to8": "chordwise_figs6to8.png", "sweeps": "chordwise_sweeps.png"}


def write_csv(res: Any, path: Any) -> None:
    """One row per run: what was run, the swept field and value [SI], frequency [Hz], speed
    [m/s], cost of transport [-], turning period [s] and radius [m], chordwise rotation [rad].

    Parameters
    ----------
    res : ChordwiseResult
        The study.
    path : str
        The CSV file to write.
    """
    with atomic_open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["design", "field", "value", "frequency_hz", "speed_m_s",
                    "cost_of_transport", "turn_period_s", "turn_radius_m",
                    "chordwise_rotation_rad"])
        for name, d in res.designs.items():
            for i, f in enumerate(res.frequencies):
                w.writerow([name, "", "", f, *(f"{d[k][i]:.10g}" for k in (
                    "speed", "cot", "turn_period", "turn_radius", "rotation"))])
        for mm, nn, speed, rot in res.convergence:
            w.writerow(["two directions", "plate.rays x fins.segments", f"{mm}x{nn}",
                        study.REFERENCE, f"{speed:.10g}", "", "", "", f"{rot:.10g}"])
        for field, values, grid, scale in (("plate.modulus_ratio", res.ratios, res.ratio_grid, 1.0),
                                           ("fins.bending_stiffness", res.ei_scales, res.ei_grid,
                                            res.EI)):
            for i, f in enumerate(res.sweep_frequencies):
                for j, v in enumerate(values):
                    w.writerow(["two directions", field, f"{scale * v:.6g}", f,
                                f"{grid['speed'][i, j]:.10g}", f"{grid['cot'][i, j]:.10g}",
                                "", "", f"{grid['rotation'][i, j]:.10g}"])


@plot_doc("ChordwiseResult", "sequence of 3 matplotlib.axes.Axes")
def plot_figs(res: Any, path: Any = None, *, ax: Any = None, fig: Figure | None = None
              ) -> Figure:
    """Figs. 6-8 for both fins: forward speed, turning period and turning radius against the
    power-stroke frequency.
    """
    fig, ax = subplots(ax, fig, (1, 3), figsize=(14, 4.2))
    for name, d in res.designs.items():
        for a, key, scale in ((ax[0], "speed", 100), (ax[1], "turn_period", 1),
                              (ax[2], "turn_radius", 100)):
            a.plot(res.frequencies, scale * d[key], marker="o", label=name)
    for a, label in zip(ax, ("forward speed [cm/s] (Fig. 6)", "turning period [s] (Fig. 7)",
                             "turning radius [cm] (Fig. 8)")):
        a.set_xlabel("power-stroke frequency f [Hz]")
        a.set_ylabel(label)
        a.grid(alpha=0.3)
    ax[0].legend(fontsize=8)
    return save_figure(fig, path, dpi=110)


@plot_doc("ChordwiseResult", "sequence of 4 matplotlib.axes.Axes (2 x 2)")
def plot_sweeps(res: Any, path: Any = None, *, ax: Any = None, fig: Figure | None = None
                ) -> Figure:
    """Speed and cost of transport over the modulus ratio E2/E1 (the sheet's EI) and over EI
    (isotropic), one line per frequency.
    """
    fig, ax = subplots(ax, fig, (2, 2), figsize=(12, 8))
    for col, (values, grid, label) in enumerate((
            (res.ratios, res.ratio_grid, "chordwise/spanwise modulus ratio E2/E1"),
            (res.ei_scales, res.ei_grid, "spanwise EI / the sheet's EI"))):
        for i, f in enumerate(res.sweep_frequencies):
            ax[0, col].plot(values, 100 * grid["speed"][i], marker=".", label=f"{f:g} Hz")
            ax[1, col].plot(values, grid["cot"][i], marker=".", label=f"{f:g} Hz")
        for row, ylabel in ((0, "speed [cm/s]"), (1, "cost of transport [-]")):
            ax[row, col].set_xscale("log")
            ax[row, col].set_xlabel(label)
            ax[row, col].set_ylabel(ylabel)
            ax[row, col].grid(alpha=0.3, which="both")
        ax[0, col].legend(fontsize=7)
    return save_figure(fig, path, dpi=110)


def _mm(x: float) -> str:
    return "—" if not np.isfinite(x) else f"{1e3 * x:.3f}"


def _s(x: float) -> str:
    return "—" if not np.isfinite(x) else f"{x:.3f}"


def _pct(a: float, b: float) -> str:
    return "—" if not (np.isfinite(a) and np.isfinite(b)) else f"{100 * (b / a - 1):+.2f} %"


def report(res: Any, command: str = "pecfin reproduce --study chordwise") -> str:
    """The study as Markdown: Figs. 6-8 side by side, the convergence, the sweeps and their
    optima, the largest chordwise rotation and the model's limits.

    Parameters
    ----------
    res : ChordwiseResult
        The study.
    command : str
        The command that made it, quoted at the top.

    Returns
    -------
    str
    """
    (n0, d0), (n1, d1) = res.designs.items()
    f = res.frequencies
    out = ["# What chordwise flexibility changes: pecfin's study", "",
           f"Made by `{command}`; the model is docs/model.md §12.8, the reading §12.9. "
           "The aim2013 sheet, consistent joint rule; every point steady (the periodic orbit, "
           f"or a run until steady); {res.wall_s:.0f} s.", "",
           "## Figs. 6-8: the two-direction fin against the spanwise chain", "",
           _row(["f [Hz]", "U chain [mm/s]", "U two [mm/s]", "change", "T_turn chain [s]",
                 "T_turn two [s]", "R chain [mm]", "R two [mm]", "CoT chain", "CoT two",
                 "largest chordwise rotation"]), _row(["---"] * 11)]
    for i, x in enumerate(f):
        out.append(_row([f"{x:g}", _mm(d0["speed"][i]), _mm(d1["speed"][i]),
                         _pct(d0["speed"][i], d1["speed"][i]), _s(d0["turn_period"][i]),
                         _s(d1["turn_period"][i]), _mm(d0["turn_radius"][i]),
                         _mm(d1["turn_radius"][i]), f"{d0['cot'][i]:.4g}", f"{d1['cot'][i]:.4g}",
                         f"{math.degrees(d1['rotation'][i]):.2f} deg"]))
    out += ["", f"Rows: {n0}; {n1}.", "",
            f"## Convergence at {study.REFERENCE:g} Hz", "",
            _row(["rays m", "segments n", "bodies per fin", "speed [mm/s]",
                  "largest chordwise rotation"]), _row(["---"] * 5)]
    for mm, nn, speed, rot in res.convergence:
        out.append(_row([str(mm), str(nn), str(mm * nn), _mm(speed),
                         f"{math.degrees(rot):.2f} deg"]))
    for title, values, grid, unit, key in (
            ("over the modulus ratio E2/E1 (the sheet's EI)", res.ratios, res.ratio_grid,
             "E2/E1", "ratio"),
            ("over EI (isotropic; multiples of the sheet's "
             f"{res.EI:.3g} N m^2)", res.ei_scales, res.ei_grid, "EI scale", "EI")):
        out += ["", f"## Speed [mm/s], cost of transport and chordwise rotation {title}", "",
                _row([unit] + [f"{x:g} Hz" for x in res.sweep_frequencies]),
                _row(["---"] * (len(res.sweep_frequencies) + 1))]
        for j, v in enumerate(values):
            out.append(_row([f"{v:g}"] + [
                f"{_mm(grid['speed'][i, j])}, {grid['cot'][i, j]:.4g}, "
                f"{math.degrees(grid['rotation'][i, j]):.1f} deg"
                for i in range(len(res.sweep_frequencies))]))
        out += [""] + [
            f"- {o['frequency']:g} Hz: fastest at {unit} = {o['fastest']:g}"
            f"{' (the grid edge: the optimum lies beyond)' if o['fastest_at_edge'] else ''}, "
            f"cheapest at {o['cheapest']:g}"
            f"{' (the grid edge)' if o['cheapest_at_edge'] else ''}" for o in res.optima[key]]
    out += ["", f"The largest chordwise rotation of every run: "
            f"{math.degrees(study.largest_rotation(res)):.2f} deg (the small-deflection model's "
            "measure, docs/model.md §12.1).", "",
            "## The limits of a blade-element model of a cupping fin", "",
            "- Each strip sees the flow normal to its own ray: no chordwise flow, no pressure "
            "communicated between strips.",
            "- The added mass is 2-D potential flow per span station: no spanwise flow, no tip "
            "relief.",
            "- The chordwise coupling is linear in the chordwise deflection: the chord's length "
            "is not conserved.",
            "- The force coefficients are the flat plate's.", "",
            "## Figures", "", f"![Figs. 6-8]({FIGURES['figs6to8']})", "",
            f"![sweeps]({FIGURES['sweeps']})", ""]
    return "\n".join(out)


def summary(res: Any) -> list[str]:
    """What ``pecfin reproduce --study chordwise`` prints: the grid, the wall time, the change
    in speed and the largest chordwise rotation.

    Parameters
    ----------
    res : ChordwiseResult
        The study.

    Returns
    -------
    list of str
    """
    (_, d0), (_, d1) = res.designs.items()
    change = 100 * (d1["speed"] / d0["speed"] - 1)
    return [f"pecfin reproduce --study chordwise: {len(res.frequencies)} frequencies in "
            f"{res.wall_s:.1f} s",
            f"  two directions against the spanwise chain: speed {np.nanmin(change):+.2f} % to "
            f"{np.nanmax(change):+.2f} %; largest chordwise rotation "
            f"{math.degrees(study.largest_rotation(res)):.2f} deg"]


#: the study as ``pecfin reproduce --study chordwise`` writes it
STUDY = CaseStudy(name="chordwise", compute=study.chordwise, quick=QUICK,
                  figures={k: (FIGURES[k], plot) for k, plot in (
                      ("figs6to8", plot_figs), ("sweeps", plot_sweeps))},
                  csv=("chordwise.csv", write_csv), report=report, summary=summary)
#: every file the study writes in its folder
FILES = STUDY.files
run = STUDY.run
cli_main = STUDY.cli_main
