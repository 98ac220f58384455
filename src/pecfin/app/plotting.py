"""Figures (matplotlib, Agg): one run, a fit against its data, and Figs. 6-8 of ``pecfin
reproduce``. They only draw what the studies computed."""
from __future__ import annotations

import os
import sys

import numpy as np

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
LABEL = {"coupled": "model, coupled formulation (docs/model.md D7)",
         "paper": "model, paper formulation (docs/model.md D8)"}


def _pyplot(keep_backend=False):
    """pyplot on the Agg backend (``keep_backend``: unless pyplot is already in use)."""
    import matplotlib
    if not keep_backend or "matplotlib.pyplot" not in sys.modules:
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def plot_run(result, path) -> None:
    """Three panels: the path of C [m], the speed |(u, v)| [m/s], the fin angles [deg]."""
    plt = _pyplot()
    fig, ax = plt.subplots(1, 3, figsize=(13, 4), constrained_layout=True)
    ax[0].plot(result.X, result.Y, lw=1)
    ax[0].set_aspect("equal", adjustable="datalim")
    ax[0].set(xlabel="X [m]", ylabel="Y [m]", title="trajectory of C")
    ax[1].plot(result.t, np.hypot(result.u, result.v), lw=1)
    ax[1].set(xlabel="t [s]", ylabel="speed [m/s]", title="body speed")
    for side, style in (("left", "-"), ("right", "--")):
        th = np.degrees(result.fin_angles(side))
        for i in range(th.shape[1]):
            ax[2].plot(result.t, th[:, i], style, lw=0.8, label=f"{side} {i + 1}")
    span = min(result.t[-1], 3 * result.cycle)
    ax[2].set_xlim(result.t[-1] - span, result.t[-1])
    ax[2].set(xlabel="t [s]", ylabel="segment angle [deg]", title="fin angles (last cycles)")
    if result.model.fins:
        ax[2].legend(fontsize=7, ncol=2)
    fig.suptitle(f"pecfin {result.version}: {result.mode}, {result.frequency:g} Hz, "
                 f"{result.formulation}")
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_fit(result, path) -> None:
    """PNG of a :class:`~pecfin.studies.fit.FitResult`: data (+- std) versus the model at the
    start and at the estimate, one panel per measured quantity."""
    plt = _pyplot(keep_backend=True)
    qs = [q for q in QUANTITIES if any(r.quantity == q for r in result.data)]
    fig, axes = plt.subplots(1, len(qs), figsize=(4.6 * len(qs), 3.8), squeeze=False)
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
    fig.suptitle(f"pecfin fit: {est}", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_figures(res, out_dir) -> dict:
    """Figs. 6-8 of a :class:`~pecfin.studies.reproduce.ReproduceResult`: each formulation
    on the same axes against frequency, measured points (if any) with error bars. Returns
    quantity -> path."""
    plt = _pyplot()
    paths = {}
    L = res.config.body.length
    for q, (fname, mode, ylabel, scale, title) in FIGURES.items():
        fig, ax = plt.subplots(figsize=(6.4, 4.4), constrained_layout=True)
        for form in res.formulations:
            pts = sorted((r["frequency_hz"], r[q]) for r in res.rows
                         if r["formulation"] == form and r["mode"] == mode)
            f = np.array([p[0] for p in pts])
            y = np.array([np.nan if p[1] is None else p[1] * scale for p in pts])
            ax.plot(f, y, label=LABEL.get(form, form), **STYLE.get(form, {}))
        if res.data:
            meas = [d for d in res.data if d["quantity"] == q]
            if meas:
                ax.errorbar([d["frequency_hz"] for d in meas], [d["value"] * scale for d in meas],
                            yerr=[0.0 if d["std"] is None else d["std"] * scale for d in meas],
                            fmt="k^", ms=6, capsize=3, ls="none", zorder=5,
                            label="measured (--data)")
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
        path = os.path.join(out_dir, fname)
        fig.savefig(path, dpi=120)
        plt.close(fig)
        paths[q] = path
    return paths


def plot_optimum(result, path) -> None:
    """PNG of an :class:`~pecfin.studies.optimize.Optimum`: the objective along each variable
    through the optimum (the others held there), the optimum marked, one panel per variable.

    Parameters
    ----------
    result : Optimum
        What :func:`pecfin.studies.optimize.optimize` returned (with ``scans``).
    path : str or Path
        The PNG to write.
    """
    from pecfin.studies.optimize import OBJECTIVES
    plt = _pyplot(keep_backend=True)
    names = list(result.scans)
    fig, axes = plt.subplots(1, max(len(names), 1), figsize=(4.0 * max(len(names), 1), 3.4),
                             squeeze=False)
    for ax, name in zip(axes[0], names):
        v, f = result.scans[name]
        ax.plot(v, f, ".-", color="C0")
        ax.axvline(result.values[name], color="C3", ls="--", lw=1)
        ax.plot([result.values[name]], [result.objective], "o", color="C3", label="optimum")
        if next(var for var in result.variables if var.name == name).log:
            ax.set_xscale("log")
        ax.set_xlabel(name)
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel(OBJECTIVES[result.objective_name][1])
    axes[0][0].legend(fontsize=7)
    fig.suptitle(f"pecfin optimize: {result.objective_name}", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
