"""Figures of one run: trajectory of C, body speed and fin angles (matplotlib, Agg)."""
from __future__ import annotations

import numpy as np


def plot_run(result, path) -> None:
    """Three panels: the path of C [m], the speed |(u, v)| [m/s], the fin angles [deg]."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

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
