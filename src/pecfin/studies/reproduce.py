"""``pecfin reproduce``, the computation: the grid of Figs. 6-8 for each formulation, the
paper's claims on it, the turn-right mirror check, the printed coefficient triple and why it
stalls the robot (docs/model.md D10), and the sensitivities. Writing the figures and the report
is the app's (:func:`pecfin.app.reproduce.reproduce`)."""
from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass, field

from pecfin.errors import ConfigError, Interrupted
from pecfin.model.build import build_model
from pecfin.model.config import Config
from pecfin.model.presets import PRESETS
from pecfin.studies.claims import Claim, check_claims
from pecfin.studies.data import load_records
from pecfin.studies.experiments import (EXPERIMENT_MODES, REFERENCE_FREQUENCY, measure,
                                        parse_formulations, parse_frequencies, progress_bar,
                                        run_grid)
from pecfin.studies.sensitivity import SENSITIVITY_PARAMETERS, SensitivityTable, sensitivities
from pecfin.vocabulary import FORMULATIONS

#: the printed coefficient triple (paper Sec. III-A; preset ``aim2013-printed``)
PRINTED = dict(PRESETS["aim2013-printed"][1])


def uses_printed(config: Config) -> bool:
    """Whether ``config`` already has the printed C_D, C_L, C_M."""
    return all(math.isclose(config.get(k), v, rel_tol=1e-12) for k, v in PRINTED.items())


def drag_check(config: Config, default_row: dict, printed_row: dict | None = None) -> dict:
    """Why the printed triple stalls the robot: at the default coefficients' steady speed U at
    the reference frequency, the body drag 1/2 rho U^2 S_A C_D with the printed C_D against
    the fins' mean and peak thrust over a cycle (``default_row['forces']``, from
    :func:`measure` with ``forces=True``); the speed at which the printed drag would balance
    that mean thrust; the drag-area C_D S_A; and the linear relaxation time m_x/(rho S_A C_D U)."""
    rho, area = config.fluid.density, config.coefficients.area
    cd, cd_p = config.coefficients.drag, PRINTED["coefficients.drag"]
    m_x = build_model(config).derived["m_x [kg]"]
    U = default_row["speed_m_s"]
    fc = default_row.get("forces") or {}
    out = {"frequency_hz": default_row["frequency_hz"], "formulation": default_row["formulation"],
           "U_m_s": U, "C_D": cd, "C_D_printed": cd_p, "S_A_m2": area,
           "drag_area_m2": cd * area, "drag_area_printed_m2": cd_p * area,
           "S_A_equivalent_m2": area * cd / cd_p}
    if U:
        q = 0.5 * rho * U * U * area
        out.update(drag_default_N=q * cd, drag_printed_N=q * cd_p,
                   tau_default_s=m_x / (rho * area * cd * U),
                   tau_printed_at_U_s=m_x / (rho * area * cd_p * U))
    if fc:
        T = fc["thrust_mean_N"]
        out.update(thrust_mean_N=T, thrust_peak_N=fc["thrust_peak_N"],
                   body_drag_mean_N=fc["body_drag_mean_N"])
        if U:
            out.update(printed_drag_over_thrust=out["drag_printed_N"] / T if T > 0 else math.inf,
                       printed_drag_over_peak=out["drag_printed_N"] / fc["thrust_peak_N"])
        if T > 0:
            out["U_balance_printed_m_s"] = math.sqrt(2 * T / (rho * area * cd_p))
    if printed_row is not None and printed_row.get("speed_m_s"):
        Up = printed_row["speed_m_s"]
        out.update(U_printed_m_s=Up, tau_printed_s=m_x / (rho * area * cd_p * Up))
        pf = printed_row.get("forces") or {}
        if pf:
            out.update(printed_u_min=pf["u_min"], printed_u_max=pf["u_max"],
                       printed_thrust_mean_N=pf["thrust_mean_N"],
                       printed_thrust_peak_N=pf["thrust_peak_N"])
    return out


@dataclass
class ReproduceResult:
    """What :func:`reproduce` computed (and :func:`pecfin.app.reproduce.reproduce` wrote).

    ``rows``: one dict per point (see :func:`measure`); ``claims``: :class:`Claim` per claim and
    formulation; ``paths``: name -> written file (empty until written);
    ``sensitivity``: :class:`SensitivityTable` or None; ``printed``: dict with ``rows``,
    ``config`` and ``drag`` (see :func:`drag_check`) or None; ``mirror``: the turn-right check;
    ``inertia``: :func:`paper_inertia_readings` (when the paper formulation is run).
    """
    config: Config
    frequencies: tuple
    formulations: tuple
    rows: list
    claims: list
    paths: dict = field(default_factory=dict)
    sensitivity: SensitivityTable | None = None
    printed: dict | None = None
    mirror: dict | None = None
    inertia: list | None = None
    data: list | None = None
    data_loader: str = ""
    notes: list = field(default_factory=list)
    wall_s: float = 0.0
    command: str = ""

    def claim(self, key: str, formulation: str) -> Claim:
        for c in self.claims:
            if c.key == key and c.formulation == formulation:
                return c
        raise KeyError((key, formulation))


def _reference(frequencies):
    return min(frequencies, key=lambda f: (abs(f - REFERENCE_FREQUENCY), -f))


def _mirror_check(config, frequency, formulation, left_row, bar):
    """turn-right at one frequency against turn-left: same period and radius, if the model is
    mirror-symmetric."""
    bar.set_postfix_str(f"mirror check: turn-right {formulation} {frequency:g} Hz")
    right = measure(config, "turn-right", frequency, formulation)
    bar.update(1)
    out = {"frequency_hz": frequency, "formulation": formulation, "left": left_row, "right": right}
    for q in ("turn_period_s", "turn_radius_m"):
        a, b = left_row[q], right[q]
        out[q] = None if a is None or b is None else abs(b - a) / abs(a)
    return out


def paper_inertia_readings(config: Config, frequency: float, bar) -> list[dict]:
    """The paper formulation's two readings of the segment inertia (docs/model.md §5.4,
    ``fins.paper_segment_inertia``) side by side at one frequency: steady speed, turning
    period and radius, with the config's fin added mass and with Eq. (27)'s (the masses of
    the paper's printed reading)."""
    out = []
    for am in dict.fromkeys((config.fins.added_mass_model, "eq27")):
        row = {"added_mass_model": am, "frequency_hz": frequency}
        for reading in ("lumped", "structural"):
            cfg = config.replace({"fins.added_mass_model": am,
                                  "fins.paper_segment_inertia": reading})
            for mode in EXPERIMENT_MODES:
                bar.set_postfix_str(f"segment inertia: {reading}, {am}, {mode}")
                m = measure(cfg, mode, frequency, "paper")
                bar.update(1)
                for q in ("speed_m_s", "turn_period_s", "turn_radius_m"):
                    if m[q] is not None:
                        row[f"{q} ({reading})"] = m[q]
        out.append(row)
    return out


def reproduce(config: Config, frequencies=None, formulations=FORMULATIONS, data=None,
              progress: bool = True, sensitivity=True, printed=True,
              *, command: str = "") -> ReproduceResult:
    """Run the paper's three experiments (Figs. 6-8) over ``frequencies`` (default 0.5 to 2.0 Hz
    in steps of 0.25 Hz) for each formulation and check the paper's claims; nothing is written.

    ``data``: a CSV file (or rows of :func:`pecfin.studies.data.load_records`) of measured
    points drawn beside the model. ``sensitivity``: True (all of :data:`SENSITIVITY_PARAMETERS` at
    1.5 Hz with the first formulation), False, or a sequence of parameter names. ``printed``:
    True (the printed triple over the same grid), False, or a sequence of frequencies.
    Every point is :func:`run_point` from rest until steady; a failed or unsteady point is
    recorded with an empty value and a note, and the rest goes on.
    """
    start = time.perf_counter()
    frequencies = parse_frequencies(frequencies)
    formulations = parse_formulations(formulations)
    if not isinstance(config, Config):
        raise ConfigError("config", type(config).__name__, "a pecfin Config")
    loader = "pecfin.studies.data.load_data" if isinstance(data, (str, os.PathLike)) else ""
    if data is not None:
        data = load_records(data)
    ref = _reference(frequencies)
    printed_freqs = () if printed is False else (frequencies if printed is True
                                                  else parse_frequencies(printed))
    already_printed = uses_printed(config)
    sens_params = (() if sensitivity is False else SENSITIVITY_PARAMETERS if sensitivity is True
                   else tuple(sensitivity))
    n_modes = len(EXPERIMENT_MODES)
    total = (n_modes * len(formulations) * len(frequencies) + 1
             + (0 if already_printed else n_modes * len(formulations) * len(printed_freqs))
             + (n_modes * (1 + 2 * len(sens_params)) if sens_params else 0)
             + (4 * n_modes * (1 if config.fins.added_mass_model == "eq27" else 2)
                if "paper" in formulations else 0))
    bar = progress_bar(progress, total, "pecfin reproduce")
    notes = []
    rows: list[dict] = []
    try:
        rows = run_grid(config, frequencies, formulations, forces_at=(ref,), bar=bar)
        left = next(r for r in rows if r["mode"] == "turn-left" and r["formulation"] == formulations[0]
                    and abs(r["frequency_hz"] - ref) < 1e-9)
        mirror = _mirror_check(config, ref, formulations[0], left, bar)
        printed_out = None
        if printed_freqs:
            if already_printed:
                p_rows = [r for r in rows if any(abs(r["frequency_hz"] - f) < 1e-9 for f in printed_freqs)]
                p_cfg = config
            else:
                p_cfg = config.replace({**PRINTED, "name": f"{config.name} with the printed C_D, C_L, C_M"})
                p_rows = run_grid(p_cfg, printed_freqs, formulations, forces_at=(_reference(printed_freqs),),
                                  bar=bar)
            drag = []
            if not already_printed:
                for form in formulations:
                    d_row = next(r for r in rows if r["mode"] == "forward" and r["formulation"] == form
                                 and abs(r["frequency_hz"] - ref) < 1e-9)
                    p_row = next((r for r in p_rows if r["mode"] == "forward" and r["formulation"] == form
                                  and abs(r["frequency_hz"] - ref) < 1e-9), None)
                    if d_row["speed_m_s"]:
                        drag.append(drag_check(config, d_row, p_row))
            printed_out = {"config": p_cfg, "rows": p_rows, "drag": drag,
                           "already_printed": already_printed,
                           "claims": check_claims(p_rows, config.body.length, formulations)}
        inertia = (paper_inertia_readings(config, ref, bar) if "paper" in formulations
                   else None)
        sens = None
        if sens_params:
            sens = sensitivities(config, REFERENCE_FREQUENCY, formulations[0],
                                 parameters=sens_params, bar=bar)
    except KeyboardInterrupt as exc:
        done = rows or getattr(exc, "partial", None) or []
        raise Interrupted(f"reproduce interrupted: {len(done)} points of the main grid "
                          f"finished", partial=done) from None
    finally:
        bar.close()
    claims = check_claims(rows, config.body.length, formulations)
    for r in rows:
        if r["status"] != "steady":
            notes.append(f"{r['mode']} {r['formulation']} {r['frequency_hz']:g} Hz: {r['status']}: "
                         + "; ".join(r["notes"]))
    res = ReproduceResult(config=config, frequencies=frequencies, formulations=formulations,
                          rows=rows, claims=claims, sensitivity=sens, printed=printed_out,
                          mirror=mirror, inertia=inertia, data=data, data_loader=loader, notes=notes,
                          command=command)
    res.wall_s = time.perf_counter() - start
    return res
