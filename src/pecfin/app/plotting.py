"""Figures: one run, a fin's shapes through a stroke, a fit against its data, the optimiser's
scans and Figs. 6-8 of ``pecfin reproduce``. They only draw what the studies computed, on the
``ax=``/``fig=`` given (else a new pyplot figure: :func:`pecfin.figures.subplots`), return the
:class:`matplotlib.figure.Figure` (saved too when given a path) and never change the user's
backend; the commands pass :func:`~pecfin.figures.agg_figure` figures (no pyplot)."""
from __future__ import annotations

import os
from typing import TYPE_CHECKING, Any

import numpy as np

from pecfin.figures import agg_figure, interpolate, plot_doc, save_figure, subplots
from pecfin.studies.fit.params import short
from pecfin.vocabulary import MODE_NAMES, QUANTITIES

#: the figures of ``pecfin reproduce``: quantity -> (file, mode, y label, scale from SI, title)
FIGURES = {"speed_m_s": ("fig6_forward_speed.png", "forward", "forward speed [cm/s]", 100.0,
                         "Fig. 6: forward speed (both fins beating)"),
           "turn_period_s": ("fig7_turning_period.png", "turn-left", "turning period [s]", 1.0,
                             "Fig. 7: steady turning period (one fin beating)"),
           "turn_radius_m": ("fig8_turning_radius.png", "turn-left", "turning radius [cm]", 100.0,
                             "Fig. 8: steady turning radius (one fin beating)")}
STYLE = {"coupled": dict(color="tab:blue", marker="o", ls="-"),
         "paper": dict(color="tab:orange", marker="s", ls="--")}
if TYPE_CHECKING:
    from matplotlib.figure import Figure

#: plot_fin_shapes' own parameters (numpydoc)
FIN_SHAPES = """part : str, optional
    Which part (default: the one whose servo moves most).
snapshots : int
    Shapes drawn, evenly spaced over the cycle.
cycle : float, optional
    Length of the cycle shown [s] (default: the stroke cycle T_c).
"""

LABEL = {"coupled": "model, coupled formulation (docs/model.md D7)",
         "paper": "model, paper formulation (docs/model.md D8)"}


@plot_doc("SimulationResult", "sequence of 4 matplotlib.axes.Axes (2 x 2)", name="result")
def plot_run(result: Any, path: Any = None, *, ax: Any = None, fig: Figure | None = None
             ) -> Figure:
    """Four panels: the path of C [m], the speed |(u, v)| [m/s], the segment angles [deg] and
    the bending, each fin's tip angle minus its servo angle [deg], over the last cycles.
    """
    own = ax is None
    fig, ax = subplots(ax, fig, (2, 2), figsize=(12, 7.5))
    ax = ax.ravel()
    ax[0].plot(result.X, result.Y, lw=1)
    ax[0].set_aspect("equal", adjustable="datalim")
    ax[0].set(xlabel="X [m]", ylabel="Y [m]", title="trajectory of C")
    ax[1].plot(result.t, np.hypot(result.u, result.v), lw=1)
    ax[1].set(xlabel="t [s]", ylabel="speed [m/s]", title="body speed")
    span = min(result.t[-1] - result.t[0], 3 * result.cycle)
    styles = {"left": "-", "right": "--"}
    for k, side in enumerate(result.parts):
        th = np.degrees(result.fin_angles(side))
        if not th.shape[1]:
            continue
        style = styles.get(side, ":")
        colour = f"C{k}"
        for i in range(th.shape[1]):
            ax[2].plot(result.t, th[:, i], style, color=colour, lw=0.8,
                       alpha=0.4 + 0.6 * (i + 1) / th.shape[1], label=f"{side} {i + 1}")
        servo = np.degrees(result.servo[:, 2 * k])
        ax[3].plot(result.t, th[:, -1] - servo, style, color=colour, lw=1,
                   label=f"{side}: tip - servo")
        ax[3].plot(result.t, th[:, 0] - servo, style, color=colour, lw=0.6, alpha=0.5,
                   label=f"{side}: root segment - servo")
    for a in ax[2:]:
        a.set_xlim(result.t[-1] - span, result.t[-1])
        if a.get_legend_handles_labels()[0]:
            a.legend(fontsize=7, ncol=2)
    ax[2].set(xlabel="t [s]", ylabel="segment angle [deg]", title="fin angles (last cycles)")
    ax[3].axhline(0.0, color="0.5", lw=0.5)
    ax[3].set(xlabel="t [s]", ylabel="angle relative to the servo arm [deg]",
              title="bending: segment angle minus servo angle")
    if own:
        fig.suptitle(f"pecfin {result.version}: {result.mode}, {result.frequency:g} Hz, "
                     f"{result.formulation}")
    return save_figure(fig, path)


@plot_doc("SimulationResult", "sequence of 2 matplotlib.axes.Axes (3 for a fin flexible in two "
          "directions)", name="result", extra=FIN_SHAPES)
def plot_fin_shapes(result: Any, path: Any = None, *, part: str | None = None,
                    snapshots: int = 12, cycle: float | None = None, ax: Any = None,
                    fig: Figure | None = None) -> Figure:
    """The shape of one fin through its last whole stroke cycle: snapshots in the body frame
    around its root (left), and the same shapes in the servo arm's axes (right: the
    deflection from a rigid fin at the servo angle, which the left panel's scale hides). A fin
    flexible in two directions gets a third panel, its chord at the tip seen along the span
    (each ray from the chord's mean line: the cupping, :func:`~pecfin.solve.geometry.chord_section`).
    """
    from pecfin.solve import geometry
    from pecfin.errors import ConfigError
    if not result.parts:
        raise ConfigError("part", part, "a robot with at least one fin or appendage")
    if part is None:
        moves = [np.ptp(result.servo[:, 2 * i]) for i in range(len(result.parts))]
        part = result.parts[int(np.argmax(moves))]
    if part not in result.parts:
        raise ConfigError("part", part, f"one of {', '.join(result.parts)}")
    if not (isinstance(snapshots, (int, np.integer)) and 2 <= snapshots <= 200):
        raise ConfigError("snapshots", snapshots, "a whole number from 2 to 200")
    k = result.parts.index(part)
    T = float(result.cycle if cycle is None else cycle)
    t1 = float(result.t[-1])
    t0 = max(float(result.t[0]), t1 - T)
    times = np.linspace(t0, t1, snapshots, endpoint=False)
    state = interpolate(times, result.t, result.state)
    servo = interpolate(times, result.t, result.servo)
    pts = geometry.chain_points(result.model, state, part)            # (snapshots, n+1, 2)
    sw = geometry.bending(result.model, state, servo, part)
    root = np.array(geometry.mount(result.model, part))
    span = geometry.span_length(result.model, part)
    from matplotlib import colormaps
    cmap = colormaps["viridis"]
    own = ax is None
    rays = geometry.ray_angles(result.model, result.state[-1], part).shape[-2] > 1
    fig, ax = subplots(ax, fig, (1, 3) if rays else (1, 2), figsize=(16 if rays else 11, 4.8))
    phase = (times - t0) / T
    for j in range(snapshots):            # body axes drawn with y to the left, x up
        c = cmap(phase[j])
        rigid = root + span * np.outer([0.0, 1.0], geometry.span_axis(result.model, part,
                                                                       servo[j, 2 * k]))
        ax[0].plot(rigid[:, 1], rigid[:, 0], ":", color=c, lw=0.8)
        ax[0].plot(pts[j, :, 1], pts[j, :, 0], "-o", color=c, lw=1.5, ms=3)
        ax[1].plot(sw[j, :, 0] * 1000.0, sw[j, :, 1] * 1000.0, "-o", color=c, lw=1.5, ms=3)
        if rays:
            sec = geometry.chord_section(result.model, state[j], part)
            ax[2].plot(sec[:, 1] * 1000.0, sec[:, 0] * 1000.0, "-o", color=c, lw=1.5, ms=3)
    hull = geometry.hull_outline(result.config)
    ax[0].fill(hull[:, 1], hull[:, 0], facecolor="0.9", edgecolor="0.4", lw=0.8, zorder=0)
    ax[0].set_xlim(root[1] + 1.25 * span, root[1] - 1.25 * span)
    ax[0].set_ylim(root[0] - 1.25 * span, root[0] + 1.25 * span)
    ax[0].set_aspect("equal", adjustable="box")
    ax[0].set(xlabel="y [m] (body axes; port on the left)", ylabel="x [m] (forward)",
              title=f"fin '{part}' in the body frame (dotted: rigid fin at the servo angle)")
    ax[1].axhline(0.0, color="0.5", lw=0.5)
    ax[1].set(xlabel="distance along the servo arm [mm]",
              ylabel="deflection from the servo arm [mm] (+: tip aft)",
              title="the same shapes relative to the servo arm")
    if rays:
        ax[2].axvline(0.0, color="0.5", lw=0.5)
        ax[2].set(xlabel="tip of each ray from the chord's mean line [mm] (+: aft)",
                  ylabel="height above mid-chord [mm]",
                  title="the chord at the tip, along the span (cupping)")
    sm = _scalar_mappable(cmap)
    fig.colorbar(sm, ax=ax, label=f"phase in the cycle from t = {t0:.3g} s (T = {T:.3g} s)")
    if own:
        fig.suptitle(f"pecfin {result.version}: {result.mode}, {result.frequency:g} Hz, "
                     f"{result.formulation}: fin shapes through one stroke cycle")
    return save_figure(fig, path)


@plot_doc("ClosedLoopResult", "sequence of 2 matplotlib.axes.Axes", name="result")
def plot_closed_loop(result: Any, path: Any = None, *, ax: Any = None,
                     fig: Figure | None = None) -> Figure:
    """A :class:`~pecfin.control.loop.ClosedLoopResult`: the path of C [m] (left) and the
    heading psi with the controller's reference [deg] over time (right).
    """
    fig, ax = subplots(ax, fig, (1, 2), figsize=(11, 4.5))
    ax[0].plot(result.column("X"), result.column("Y"), lw=1, label="path of C")
    ax[0].plot(result.column("X")[:1], result.column("Y")[:1], "o", color="C0", label="start")
    ax[0].set_aspect("equal", adjustable="datalim")
    ax[0].set(xlabel="X [m]", ylabel="Y [m]", title=f"trajectory (ended: {result.ended})")
    ax[0].legend(fontsize=8)
    ax[1].plot(result.t, np.degrees(result.column("psi")), lw=1, label="heading psi")
    if np.any(np.isfinite(result.psi_ref)):
        ax[1].plot(result.t, np.degrees(result.psi_ref), "--", lw=1, label="reference psi_ref")
    ax[1].set(xlabel="t [s]", ylabel="heading psi [deg]", title="heading")
    ax[1].legend(fontsize=8)
    for a in ax:
        a.grid(alpha=0.3)
    return save_figure(fig, path)


def _scalar_mappable(cmap):
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize
    return ScalarMappable(norm=Normalize(0.0, 1.0), cmap=cmap)


@plot_doc("FitResult", "Axes or sequence of Axes (one per measured quantity)", name="result")
def plot_fit(result: Any, path: Any = None, *, ax: Any = None, fig: Figure | None = None
             ) -> Figure:
    """A :class:`~pecfin.studies.fit.FitResult`'s data (+- std) versus the model at the
    start and at the estimate, one panel per measured quantity.
    """
    qs = [q for q in QUANTITIES if any(r.quantity == q for r in result.data)]
    own = ax is None
    fig, axes = subplots(ax, fig, (1, len(qs)), figsize=(4.6 * len(qs), 3.8), squeeze=False)
    axes = np.reshape(axes, (1, len(qs)))
    colours = {mode: f"C{i}" for i, mode in enumerate(MODE_NAMES)}
    for ax, q in zip(axes[0], qs):
        for mode in MODE_NAMES:
            idx = [i for i, r in enumerate(result.data) if r.quantity == q and r.mode == mode]
            if not idx:
                continue
            fr = np.array([result.data[i].frequency_hz for i in idx])
            o = np.argsort(fr, kind="stable")
            idx, fr = [idx[i] for i in o], fr[o]
            c = colours[mode]
            ax.errorbar(fr, result.observed[idx], yerr=result.std[idx], fmt="o", color=c,
                        capsize=3, label=f"{mode} data +- std")
            ax.plot(fr, result.initial_predicted[idx], "x", color=c, alpha=0.6,
                    label=f"{mode} model at start")
            ax.plot(fr, result.predicted[idx], "s--", color=c, mfc="none",
                    label=f"{mode} fitted model")
        ax.set_xlabel("power-stroke frequency [Hz]")
        ax.set_ylabel(f"{q} [{QUANTITIES[q]}]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    est = ", ".join(f"{short(k)} = {v:.4g}" for k, v in result.estimates.items())
    if own:
        fig.suptitle(f"pecfin fit: {est}", fontsize=9)
    return save_figure(fig, path)


def plot_quantity(res: Any, quantity: str, path: Any = None, *, ax: Any = None) -> Figure:
    """One of Figs. 6-8 of a :class:`~pecfin.studies.cases.aim2013.ReproduceResult`: each
    formulation against frequency, measured points (if any) with error bars.

    Parameters
    ----------
    res : ReproduceResult
    quantity : str
        A key of :data:`FIGURES`.
    path : str or os.PathLike, optional
        Also save the figure there (PNG).
    ax : matplotlib.axes.Axes, optional
        Draw there; else on a new pyplot figure.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fname, mode, ylabel, scale, title = FIGURES[quantity]
    q = quantity
    L = res.config.body.length
    fig, ax = subplots(ax, None, figsize=(6.4, 4.4))
    for form in res.formulations:
        pts = sorted((r["frequency_hz"], r[q]) for r in res.rows
                     if r["formulation"] == form and r["mode"] == mode)
        f = np.array([p[0] for p in pts])
        y = np.array([np.nan if p[1] is None else p[1] * scale for p in pts])
        ax.plot(f, y, label=LABEL.get(form, form), **STYLE.get(form, {}))
    meas = [d for d in res.data or () if d["quantity"] == q]
    if meas:
        ax.errorbar([d["frequency_hz"] for d in meas], [d["value"] * scale for d in meas],
                    yerr=[0.0 if d["std"] is None else d["std"] * scale for d in meas],
                    fmt="k^", ms=6, capsize=3, ls="none", zorder=5, label="measured (--data)")
    if q == "turn_radius_m":
        ax.set_ylim(0, max(ax.get_ylim()[1], 1.2 * L * scale))
        ax.axhline(L * scale, color="0.5", ls=":", lw=1)
        ax.text(ax.get_xlim()[0], L * scale, f" body length L = {L * 100:g} cm", va="bottom",
                color="0.4", fontsize=8)
    if q == "turn_period_s":
        ax.set_ylim(bottom=0)
    ax.set(xlabel="power-stroke frequency f [Hz]", ylabel=ylabel,
           title=f"{title}\nconfig '{res.config.name}'")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return save_figure(fig, path)


def reproduce_figures(res: Any, *, ax: Any = None) -> dict[str, Figure]:
    """Figs. 6-8 of a :class:`~pecfin.studies.cases.aim2013.ReproduceResult`
    (:func:`plot_quantity` for each key of :data:`FIGURES`).

    Parameters
    ----------
    res : ReproduceResult
    ax : sequence of 3 matplotlib.axes.Axes, optional
        Draw there, in the order of :data:`FIGURES`; else on three new pyplot figures.

    Returns
    -------
    dict: quantity -> matplotlib.figure.Figure (keys of :data:`FIGURES`).
    """
    axes = [None] * len(FIGURES) if ax is None else list(np.ravel(np.asarray(ax, dtype=object)))
    if len(axes) != len(FIGURES):
        from pecfin.errors import ConfigError
        raise ConfigError("ax", f"{len(axes)} axes", f"{len(FIGURES)} matplotlib Axes")
    return {q: plot_quantity(res, q, ax=a) for q, a in zip(FIGURES, axes)}


def plot_figures(res: Any, out_dir: Any) -> dict[str, str]:
    """Write Figs. 6-8 (:func:`plot_quantity`, on Agg figures: no pyplot) into ``out_dir``
    under the names of :data:`FIGURES`.

    Parameters
    ----------
    res : ReproduceResult
    out_dir : str or os.PathLike

    Returns
    -------
    dict: quantity -> path.
    """
    paths = {}
    for q, (fname, *_) in FIGURES.items():
        paths[q] = os.path.join(out_dir, fname)
        fig = agg_figure(figsize=(6.4, 4.4), layout="constrained")
        plot_quantity(res, q, paths[q], ax=fig.subplots())
    return paths


#: the optimiser's objective -> (factor from the objective to what is drawn, its label)
OPTIMUM_AXIS = {"speed": (-1.0, "steady forward speed [m/s]"),
                "cost": (1.0, "cost of transport P/(m g U) [-]"),
                "radius": (1.0, "squared relative radius error ((R - R*)/R*)^2 [-]")}


@plot_doc("Optimum", "Axes or sequence of Axes (one per variable)", name="result")
def plot_optimum(result: Any, path: Any = None, *, ax: Any = None,
                 fig: Figure | None = None) -> Figure:
    """An :class:`~pecfin.studies.optimize.Optimum`: what the objective reads (the speed
    itself for ``speed``, which minimises its negative) along each variable through the
    optimum (the others held there), the optimum marked, one panel per variable.
    """
    from pecfin.model.config import field_info
    names = list(result.scans)
    n = max(len(names), 1)
    own = ax is None
    fig, axes = subplots(ax, fig, (1, n), figsize=(4.0 * n, 3.4), squeeze=False)
    axes = np.reshape(axes, (1, n))
    sign, ylabel = OPTIMUM_AXIS[result.objective_name]
    for ax, name in zip(axes[0], names):
        v, f = result.scans[name]
        ax.plot(v, sign * np.asarray(f, float), ".-", color="C0")
        ax.axvline(result.values[name], color="C3", ls="--", lw=1)
        ax.plot([result.values[name]], [sign * result.objective], "o", color="C3",
                label="optimum")
        if next(var for var in result.variables if var.name == name).log:
            ax.set_xscale("log")
        unit = field_info(name).get("unit", "")
        ax.set_xlabel(f"{name} [{unit}]" if unit else name)
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel(ylabel)
    axes[0][0].legend(fontsize=7)
    if own:
        fig.suptitle(f"pecfin optimize: {result.objective_name}", fontsize=9)
    return save_figure(fig, path, dpi=120)
