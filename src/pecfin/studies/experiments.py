"""The paper's experiments over a frequency grid (Sec. III; docs/model.md §8): one steady point
as a row (:func:`measure`), many at once (:func:`run_points`), and the grid of modes,
formulations and frequencies (:func:`run_grid`) that ``pecfin reproduce`` draws.
"""
from __future__ import annotations

import math
import sys
import time

import numpy as np

from pecfin.analysis.points import run_point
from pecfin.errors import ConfigError, Interrupted, SimulationError
from pecfin.model.config import Config, field_info
from pecfin.vocabulary import FORMULATIONS, QUANTITIES, quantities_of

#: the default frequency grid [Hz]: 0.5 to 2.0 in steps of 0.25 (the range of Figs. 6-8)
DEFAULT_FREQUENCIES = (0.5, 0.75, 1.0, 1.25, 1.5, 1.75, 2.0)
#: the experiments run by ``reproduce``: forward (Fig. 6) and one fin beating (Figs. 7, 8).
#: ``turn-right`` is the mirror image of ``turn-left`` (checked once, see ``reproduce``).
EXPERIMENT_MODES = ("forward", "turn-left")
#: the columns of results.csv (SI units; empty where not applicable or not steady)
CSV_COLUMNS = ("mode", "frequency_hz", "formulation") + tuple(QUANTITIES)
#: the frequency [Hz] where the paper fitted its coefficients: sensitivities and the drag check
REFERENCE_FREQUENCY = 1.5


def parse_frequencies(spec=None) -> tuple[float, ...]:
    """Frequencies [Hz] from ``None`` (the default grid), ``"START:STOP:STEP"`` (STOP included),
    a comma list ``"0.5,1,1.5"`` or a sequence of numbers; sorted, duplicates removed."""
    if spec is None:
        return DEFAULT_FREQUENCIES
    expected = "START:STOP:STEP (Hz, STOP included) or a comma list of frequencies in Hz"
    try:
        if isinstance(spec, str):
            text = spec.strip()
            if ":" in text:
                a, b, h = (float(x) for x in text.split(":"))
                if not (h > 0 and b >= a and math.isfinite(a) and math.isfinite(b)):
                    raise ConfigError("frequencies", spec, "STEP > 0 and STOP >= START")
                n = int(math.floor((b - a) / h + 1e-9))
                if n > 10000:
                    raise ConfigError("frequencies", spec, "at most 10000 points")
                values = [a + i * h for i in range(n + 1)]
            else:
                values = [float(x) for x in text.split(",") if x.strip()]
        else:
            values = [float(x) for x in spec]
    except (TypeError, ValueError) as exc:
        if isinstance(exc, ConfigError):
            raise
        raise ConfigError("frequencies", spec, expected) from None
    values = sorted({round(v, 9) for v in values})
    if not values:
        raise ConfigError("frequencies", spec, expected)
    hi = field_info("actuation.frequency")["hi"]
    for v in values:
        if not (0.0 < v <= hi):
            raise ConfigError("frequencies", v, f"each frequency in (0, {hi:g}] Hz")
    return tuple(values)


def parse_formulations(spec=None) -> tuple[str, ...]:
    """Formulations from ``None`` (both), ``"coupled,paper"`` or a sequence of names."""
    if spec is None:
        return FORMULATIONS
    names = [s.strip() for s in spec.split(",")] if isinstance(spec, str) else list(spec)
    names = [s for s in names if s]
    bad = [s for s in names if s not in FORMULATIONS]
    if bad or not names:
        raise ConfigError("formulations", spec, f"a comma list of {', '.join(FORMULATIONS)}")
    return tuple(dict.fromkeys(names))


def _row(mode, frequency, formulation, **values) -> dict:
    """A row of the grid before its run: every quantity empty, status 'steady'."""
    row = {"mode": mode, "frequency_hz": float(frequency), "formulation": formulation,
           "speed_m_s": None, "turn_period_s": None, "turn_radius_m": None,
           "time_to_0_5m_s": None, "status": "steady", "notes": [], "simulated_s": 0.0,
           "wall_s": 0.0}
    row.update(values)
    return row


def _take_metrics(row, m) -> None:
    """Copy the quantities of the row's mode from the metrics ``m``; 'not steady' if one is
    missing."""
    mode = row["mode"]
    for q in quantities_of(mode) + (("time_to_0_5m_s",) if mode == "forward" else ()):
        row[q] = m.get(q)
    if any(row[q] is None for q in quantities_of(mode)):
        row["status"] = "not steady"


def measure(config: Config, mode: str, frequency: float, formulation: str | None = None, *,
            forces: bool = False, **kw) -> dict:
    """One experiment as a row: :func:`run_point`, with a failed run recorded, not raised.

    Keys: the :data:`CSV_COLUMNS`, ``time_to_0_5m_s`` (forward), ``status`` ('steady', 'not
    steady' or 'failed'), ``notes``, ``simulated_s``, ``wall_s`` and, with ``forces`` and a
    steady forward run, ``forces``: cycle averages over the last whole cycle (see
    :func:`cycle_forces`). Extra keywords go to :func:`run_point`.
    """
    formulation = formulation or config.simulation.formulation
    row = _row(mode, frequency, formulation)
    start = time.perf_counter()
    try:
        m, res = run_point(config, mode, frequency, formulation, **kw)
    except SimulationError as exc:
        row["status"] = "failed"
        row["notes"] = [f"simulation failed: {exc}"]
    else:
        row["notes"] = list(m["notes"])
        row["simulated_s"] = float(res.t[-1])
        _take_metrics(row, m)
        if row["status"] == "steady" and forces and mode == "forward":
            row["forces"] = cycle_forces(res)
    row["wall_s"] = time.perf_counter() - start
    return row


def run_points(configs, **kw) -> list[dict]:
    """Steady metrics of many configurations at once: :func:`pecfin.analysis.points.run_batch`."""
    from pecfin.analysis.points import run_batch
    return run_batch(configs, **kw)


def row_from_metrics(mode, frequency, formulation, m) -> dict:
    """A :func:`measure` row from the metrics of :func:`pecfin.analysis.points.run_batch`."""
    row = _row(mode, frequency, formulation, notes=list(m.get("notes", [])),
               simulated_s=float("nan"))
    if m.get("error"):
        row["status"], row["notes"] = "failed", [f"simulation failed: {m['error']}"]
        return row
    _take_metrics(row, m)
    return row


def cycle_forces(result) -> dict:
    """Averages over the last whole stroke cycle of a run [N, m/s]: ``thrust_mean_N`` (the
    fins' hydrodynamic force along x), ``thrust_peak_N``, ``body_drag_mean_N`` (minus the
    body's drag + lift force along x), and the surge speed ``u_mean``, ``u_min``, ``u_max``."""
    tc = result.cycle
    k = math.floor(result.t[-1] / tc + 1e-9)
    sel = (result.t >= (k - 1) * tc - 1e-9 * tc) & (result.t <= k * tc + 1e-9 * tc)
    t = result.t[sel]
    fin_fx = result.diagnostics["fin_fx"][sel]
    body_fx = result.diagnostics["body_fx"][sel]
    u = result.u[sel]

    def mean(y):
        return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(t)) / (t[-1] - t[0]))
    return {"thrust_mean_N": mean(fin_fx), "thrust_peak_N": float(fin_fx.max()),
            "body_drag_mean_N": -mean(body_fx), "u_mean": mean(u), "u_min": float(u.min()),
            "u_max": float(u.max())}


def progress_bar(progress, total, desc):
    """A tqdm bar of ``total`` runs on stderr (shown if ``progress``)."""
    from tqdm import tqdm
    return tqdm(total=total, desc=desc, unit="run", file=sys.stderr, disable=not progress,
                dynamic_ncols=True, leave=True)


def run_grid(config: Config, frequencies=None, formulations=FORMULATIONS,
             modes=EXPERIMENT_MODES, *, forces_at=(), bar=None, progress=False) -> list[dict]:
    """Rows of :func:`measure` for every mode, formulation and frequency (in that order).
    ``forces_at``: frequencies whose forward rows also get ``forces``."""
    frequencies = parse_frequencies(frequencies)
    own = bar is None
    if own:
        bar = progress_bar(progress, len(modes) * len(formulations) * len(frequencies), "grid")
    rows = []
    points = [(mode, form, f) for mode in modes for form in formulations for f in frequencies]
    forced = [any(abs(f - g) < 1e-9 for g in forces_at) for _, _, f in points]
    # every point without force diagnostics in one compiled, parallel batch (pecfin.solve.batch);
    # its metrics equal run_point's
    todo = [i for i, fz in enumerate(forced) if not fz]
    batched: dict[int, dict] = {}
    try:
        if todo:
            batched = dict(zip(todo, run_points(
                [config.replace({"actuation.mode": points[i][0],
                                 "actuation.frequency": points[i][2],
                                 "simulation.formulation": points[i][1]}) for i in todo],
                output_rate=config.simulation.output_rate)))
        for i, (mode, form, f) in enumerate(points):
            bar.set_postfix_str(f"{config.name}: {mode} {form} {f:g} Hz")
            rows.append(row_from_metrics(mode, f, form, batched[i]) if i in batched
                        else measure(config, mode, f, form, forces=forced[i]))
            bar.update(1)
    except KeyboardInterrupt as exc:     # keep the finished points, in grid order
        metrics = dict(zip(todo, getattr(exc, "partial", None) or [])) or batched
        done = [rows[i] if i < len(rows) else row_from_metrics(m, f, form, metrics[i])
                for i, (m, form, f) in enumerate(points)
                if i < len(rows) or metrics.get(i) is not None]
        raise Interrupted(f"grid interrupted: {len(done)} of {len(points)} points finished",
                          partial=done) from None
    finally:
        if own:
            bar.close()
    return rows
