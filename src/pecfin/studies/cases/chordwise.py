"""``pecfin reproduce --study chordwise``, the computation: what the second direction of
flexibility changes (docs/model.md §12.9). The aim2013 sheet as a fin flexible along span and
chord (preset ``aim2013-two-direction``) against the spanwise-only chain of the same n, over
the paper's frequencies (Figs. 6-8: forward speed, turning period and radius); its convergence
in rays m and segments n; speed and cost of transport over the chordwise-to-spanwise modulus
ratio at the sheet's EI and over EI at the isotropic ratio; and the largest chordwise rotation
of every run (the small-deflection model's measure, §12.1). Writing it is
:mod:`pecfin.app.cases.chordwise`'s."""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

from pecfin.model.config import Config
from pecfin.model.docfields import fill_fields
from pecfin.model.presets import preset
from pecfin.analysis.points import run_point
from pecfin.solve import geometry

#: the power-stroke frequencies of Figs. 6-8 [Hz]
FREQUENCIES = (0.5, 0.75, 1.0, 1.25, 1.5, 1.75, 2.0)
#: E2/E1 of the orthotropic sweep (at the sheet's EI)
RATIOS = (0.01, 0.03, 0.1, 0.3, 1.0)
#: multiples of the sheet's EI (isotropic)
EI_SCALES = (0.25, 0.5, 1.0, 2.0, 4.0)
#: (rays m, segments n) of the convergence table, at REFERENCE Hz
CONVERGENCE = ((3, 6), (5, 6), (7, 6), (9, 6), (5, 3), (5, 12))
#: the frequency of the convergence table [Hz]
REFERENCE = 1.5
#: the sweeps' frequencies [Hz]
SWEEP_FREQUENCIES = (0.5, 1.0, 1.5, 2.0)


@dataclass
class ChordwiseResult:
    """The chordwise study (:func:`chordwise`). Speeds [m/s], periods [s], radii [m],
    rotations [rad]; grids are indexed [frequency, swept value]; a run that did not settle
    holds NaN.

    Parameters
    ----------
    rays, segments : int
        m and n of the two-direction fin.
    frequencies : tuple of float
        Figs. 6-8's power-stroke frequencies [Hz].
    designs : dict
        Design name -> {"speed", "turn_period", "turn_radius", "cot", "rotation"}: arrays
        over ``frequencies``.
    convergence : list of tuple
        (m, n, speed [m/s], rotation [rad]) at :data:`REFERENCE` Hz.
    ratios, ei_scales : tuple of float
        The swept E2/E1 and multiples of the sheet's EI.
    sweep_frequencies : tuple of float
        The sweeps' frequencies [Hz].
    ratio_grid, ei_grid : dict
        "speed", "cot", "rotation" -> arrays [frequency, swept value].
    EI : float
        The sheet's EI [N m^2].
    wall_s : float
        Wall time of the study [s].
    optima : dict
        "ratio", "EI" -> :func:`optima` of each sweep.
    """
    rays: int
    segments: int
    frequencies: tuple
    designs: dict                 # name -> {"speed", "turn_period", "turn_radius", "cot",
                                  #          "rotation"}: arrays over frequencies
    convergence: list             # (m, n, speed [m/s], rotation [rad]) at REFERENCE Hz
    ratios: tuple
    ei_scales: tuple
    sweep_frequencies: tuple
    ratio_grid: dict              # "speed", "cot", "rotation" -> [frequency, ratio]
    ei_grid: dict                 # the same over EI scales
    EI: float                     # the sheet's EI [N m^2]
    wall_s: float = 0.0
    optima: dict = field(default_factory=dict)


@fill_fields
def point(cfg: Config, mode: str, frequency: float) -> dict[str, float]:
    """One steady point (:func:`pecfin.analysis.points.run_point`: the periodic orbit, or a
    run until steady): speed and cost of transport (forward) or turning period and radius
    (turns), and the largest chordwise rotation of either fin on it.

    Parameters
    ----------
    cfg : Config
        The robot.
    mode : str
        {field:actuation.mode}
    frequency : float
        {field:actuation.frequency}

    Returns
    -------
    dict of str to float
        "speed" [m/s], "cot" [-], "turn_period" [s], "turn_radius" [m], "rotation" [rad];
        NaN where the mode gives none.
    """
    s, res = run_point(cfg, mode, frequency)
    rot = max(float(geometry.chordwise_rotation(res.model, res.state, side).max())
              for side in ("left", "right"))

    def num(key: str) -> float:
        v = s.get(key)
        return float("nan") if v is None else float(v)
    return {"speed": num("speed_m_s"), "cot": num("cost_of_transport"),
            "turn_period": num("turn_period_s"), "turn_radius": num("turn_radius_m"),
            "rotation": rot}


def _curves(cfg: Config, frequencies: tuple) -> dict:
    """Figs. 6-8's quantities of one design over the frequencies."""
    fwd = [point(cfg, "forward", f) for f in frequencies]
    turn = [point(cfg, "turn-left", f) for f in frequencies]
    out = {k: np.array([p[k] for p in fwd]) for k in ("speed", "cot")}
    out.update({k: np.array([p[k] for p in turn]) for k in ("turn_period", "turn_radius")})
    out["rotation"] = np.array([max(a["rotation"], b["rotation"]) for a, b in zip(fwd, turn)])
    return out


def _grid(cfg: Config, field_name: str, values: tuple, frequencies: tuple,
          scale: float = 1.0) -> dict:
    """Speed, cost of transport and chordwise rotation of forward runs over one field."""
    pts = [[point(cfg.replace({field_name: scale * v}), "forward", f) for v in values]
           for f in frequencies]
    return {k: np.array([[p[k] for p in row] for row in pts]) for k in ("speed", "cot",
                                                                       "rotation")}


def optima(values: tuple, grid: dict, frequencies: tuple) -> list[dict[str, Any]]:
    """Per frequency: the swept value of the fastest run and of the cheapest (lowest cost of
    transport), and whether each lies at the grid's edge (the optimum then beyond it).

    Parameters
    ----------
    values : tuple of float
        The swept values.
    grid : dict
        "speed" and "cot" -> arrays [frequency, value].
    frequencies : tuple of float
        The grid's frequencies [Hz].

    Returns
    -------
    list of dict
        One per frequency: "frequency", "fastest", "cheapest", "fastest_at_edge",
        "cheapest_at_edge".
    """
    out = []
    for k, f in enumerate(frequencies):
        i, j = int(np.nanargmax(grid["speed"][k])), int(np.nanargmin(grid["cot"][k]))
        out.append({"frequency": f, "fastest": values[i], "cheapest": values[j],
                    "fastest_at_edge": i in (0, len(values) - 1),
                    "cheapest_at_edge": j in (0, len(values) - 1)})
    return out


def chordwise(frequencies: Sequence[float] = FREQUENCIES, ratios: Sequence[float] = RATIOS,
              ei_scales: Sequence[float] = EI_SCALES,
              convergence: Sequence[tuple[int, int]] = CONVERGENCE,
              sweep_frequencies: Sequence[float] = SWEEP_FREQUENCIES) -> ChordwiseResult:
    """Run the study (about a minute on one core at the defaults).

    Parameters
    ----------
    frequencies : sequence of float
        Power-stroke frequencies [Hz] of Figs. 6-8.
    ratios : sequence of float
        E2/E1 of the orthotropic sweep.
    ei_scales : sequence of float
        Multiples of the sheet's EI.
    convergence : sequence of (int, int)
        (rays, segments) of the convergence table.
    sweep_frequencies : sequence of float
        The sweeps' frequencies [Hz].

    Returns
    -------
    ChordwiseResult
    """
    t0 = time.perf_counter()
    two = preset("aim2013-two-direction")
    m, n = two.plate.rays, two.fins.segments
    chain = two.replace({"fins.kind": "chain"})
    fs, sf = tuple(map(float, frequencies)), tuple(map(float, sweep_frequencies))
    designs = {f"spanwise chain (n = {n})": _curves(chain, fs),
               f"two directions (m = {m}, n = {n})": _curves(two, fs)}
    conv = []
    for mm, nn in convergence:
        p = point(two.replace({"plate.rays": mm, "fins.segments": nn}), "forward", REFERENCE)
        conv.append((mm, nn, p["speed"], p["rotation"]))
    EI = two.fins.bending_stiffness
    res = ChordwiseResult(m, n, fs, designs, conv, tuple(ratios), tuple(ei_scales), sf,
                          _grid(two, "plate.modulus_ratio", tuple(ratios), sf),
                          _grid(two, "fins.bending_stiffness", tuple(ei_scales), sf, EI), EI)
    res.optima = {"ratio": optima(res.ratios, res.ratio_grid, sf),
                  "EI": optima(res.ei_scales, res.ei_grid, sf)}
    res.wall_s = time.perf_counter() - t0
    return res


def largest_rotation(res: ChordwiseResult) -> float:
    """The largest chordwise rotation of every run of the study [rad].

    Parameters
    ----------
    res : ChordwiseResult
        The study.

    Returns
    -------
    float
    """
    vals: list[Any] = [d["rotation"] for d in res.designs.values()]
    vals += [res.ratio_grid["rotation"], res.ei_grid["rotation"],
             np.array([c[3] for c in res.convergence])]
    return float(max(np.nanmax(v) for v in vals))
