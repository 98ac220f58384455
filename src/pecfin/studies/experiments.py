"""The paper's experiments (Sec. III; MODEL.md 8): one steady point, grids of them, the
paper's three claims checked with numbers, local sensitivities, and ``pecfin reproduce``.

``run_point`` simulates from rest, in chunks, until the metrics of its mode are steady.
``reproduce`` runs forward swimming (Fig. 6) and turning with one fin beating (Figs. 7, 8)
over a frequency grid for both formulations and writes the figures, results.csv and
report.md (:mod:`pecfin.report`).
"""
from __future__ import annotations

import math
import os
import sys
import time
from dataclasses import dataclass, field

import numpy as np

from pecfin.model.config import Config, field_info
from pecfin.errors import ConfigError, SimulationError
from pecfin.solve.metrics import summary
from pecfin.analysis.points import run_point
from pecfin.model.build import build_model
from pecfin.model.presets import PRESETS


# --- the paper's three experiments over a frequency grid (``pecfin reproduce``) ------------------

#: the default frequency grid [Hz]: 0.5 to 2.0 in steps of 0.25 (the range of Figs. 6-8)
DEFAULT_FREQUENCIES = (0.5, 0.75, 1.0, 1.25, 1.5, 1.75, 2.0)
FORMULATIONS = ("coupled", "paper")
#: the experiments run by ``reproduce``: forward (Fig. 6) and one fin beating (Figs. 7, 8).
#: ``turn-right`` is the mirror image of ``turn-left`` (checked once, see ``reproduce``).
EXPERIMENT_MODES = ("forward", "turn-left")
#: the columns of results.csv (SI units; empty where not applicable or not steady)
CSV_COLUMNS = ("mode", "frequency_hz", "formulation", "speed_m_s", "turn_period_s", "turn_radius_m")
#: the frequency [Hz] where the paper fitted its coefficients: sensitivities and the drag check
REFERENCE_FREQUENCY = 1.5
#: the printed coefficient triple (paper Sec. III-A; preset ``aim2013-printed``)
PRINTED = dict(PRESETS["aim2013-printed"][1])


def quantities_of(mode: str) -> tuple[str, ...]:
    """The measured quantities of an experiment mode."""
    return ("speed_m_s",) if mode == "forward" else ("turn_period_s", "turn_radius_m")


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


def measure(config: Config, mode: str, frequency: float, formulation: str | None = None, *,
            forces: bool = False, **kw) -> dict:
    """One experiment as a row: :func:`run_point`, with a failed run recorded, not raised.

    Keys: the :data:`CSV_COLUMNS`, ``time_to_0_5m_s`` (forward), ``status`` ('steady', 'not
    steady' or 'failed'), ``notes``, ``simulated_s``, ``wall_s`` and, with ``forces`` and a
    steady forward run, ``forces``: cycle averages over the last whole cycle (see
    :func:`cycle_forces`). Extra keywords go to :func:`run_point`.
    """
    formulation = formulation or config.simulation.formulation
    row = {"mode": mode, "frequency_hz": float(frequency), "formulation": formulation,
           "speed_m_s": None, "turn_period_s": None, "turn_radius_m": None,
           "time_to_0_5m_s": None, "status": "steady", "notes": [], "simulated_s": 0.0,
           "wall_s": 0.0}
    start = time.perf_counter()
    try:
        m, res = run_point(config, mode, frequency, formulation, **kw)
    except SimulationError as exc:
        row["status"] = "failed"
        row["notes"] = [f"simulation failed: {exc}"]
    else:
        for q in quantities_of(mode) + (("time_to_0_5m_s",) if mode == "forward" else ()):
            row[q] = m.get(q)
        row["notes"] = list(m["notes"])
        row["simulated_s"] = float(res.t[-1])
        if any(row[q] is None for q in quantities_of(mode)):
            row["status"] = "not steady"
        elif forces and mode == "forward":
            row["forces"] = cycle_forces(res)
    row["wall_s"] = time.perf_counter() - start
    return row


def run_points(configs, **kw) -> list[dict]:
    """Steady metrics of many configurations at once: :func:`pecfin.solve.batch.run_batch`."""
    from pecfin.analysis.points import run_batch
    return run_batch(configs, **kw)


def _row(mode, frequency, formulation, m) -> dict:
    """A :func:`measure` row from the metrics of :func:`pecfin.solve.batch.run_batch`."""
    row = {"mode": mode, "frequency_hz": float(frequency), "formulation": formulation,
           "speed_m_s": None, "turn_period_s": None, "turn_radius_m": None,
           "time_to_0_5m_s": None, "status": "steady", "notes": list(m.get("notes", [])),
           "simulated_s": float("nan"), "wall_s": 0.0}
    if m.get("error"):
        row["status"], row["notes"] = "failed", [f"simulation failed: {m['error']}"]
        return row
    for q in quantities_of(mode) + (("time_to_0_5m_s",) if mode == "forward" else ()):
        row[q] = m.get(q)
    if any(row[q] is None for q in quantities_of(mode)):
        row["status"] = "not steady"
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


def _bar(progress, total, desc):
    from tqdm import tqdm
    return tqdm(total=total, desc=desc, unit="run", file=sys.stderr, disable=not progress,
                dynamic_ncols=True, leave=True)


class _NoBar:
    def update(self, n=1):
        pass

    def set_postfix_str(self, s):
        pass

    def close(self):
        pass


def run_grid(config: Config, frequencies=None, formulations=FORMULATIONS,
             modes=EXPERIMENT_MODES, *, forces_at=(), bar=None, progress=False) -> list[dict]:
    """Rows of :func:`measure` for every mode, formulation and frequency (in that order).
    ``forces_at``: frequencies whose forward rows also get ``forces``."""
    frequencies = parse_frequencies(frequencies)
    own = bar is None
    if own:
        bar = _bar(progress, len(modes) * len(formulations) * len(frequencies), "grid")
    rows = []
    points = [(mode, form, f) for mode in modes for form in formulations for f in frequencies]
    forced = [any(abs(f - g) < 1e-9 for g in forces_at) for _, _, f in points]
    # every point without force diagnostics in one compiled, parallel batch (pecfin.solve.batch);
    # its metrics equal run_point's
    todo = [i for i, fz in enumerate(forced) if not fz]
    batched = dict(zip(todo, run_points(
        [config.replace({"actuation.mode": points[i][0], "actuation.frequency": points[i][2],
                         "simulation.formulation": points[i][1]}) for i in todo],
        output_rate=config.simulation.output_rate))) if todo else {}
    try:
        for i, (mode, form, f) in enumerate(points):
            bar.set_postfix_str(f"{config.name}: {mode} {form} {f:g} Hz")
            rows.append(_row(mode, f, form, batched[i]) if i in batched
                        else measure(config, mode, f, form, forces=forced[i]))
            bar.update(1)
    finally:
        if own:
            bar.close()
    return rows


# --- the paper's three claims -------------------------------------------------------------------

#: thresholds of the radius claim: "small" = at most this many body lengths at every frequency
SMALL_RADIUS_BODY_LENGTHS = 1.0
#: "nearly independent of frequency" = coefficient of variation (std/mean) at most this
FLAT_RADIUS_CV = 0.15
#: the paper's tank was 2 ft wide: a turning circle of radius above ~0.3 m would not fit
TANK_HALF_WIDTH_M = 0.3048

CLAIMS = {
    "speed_rises": "forward speed rises with frequency (Fig. 6)",
    "period_falls": "turning period falls with frequency (Fig. 7)",
    "radius_small_flat": "turning radius is small and nearly independent of frequency (Fig. 8)",
}


@dataclass
class Claim:
    """One of the paper's claims checked on one formulation's rows.

    ``verdict``: 'holds', 'partly' (e.g. rises overall but not monotonically; or small but
    not flat), 'does not hold', or 'undetermined' (fewer than two steady points).
    ``numbers``: the values behind it (SI units).
    """
    key: str
    formulation: str
    verdict: str
    detail: str
    numbers: dict = field(default_factory=dict)

    @property
    def statement(self) -> str:
        return CLAIMS[self.key]

    @property
    def holds(self) -> bool | None:
        return None if self.verdict == "undetermined" else self.verdict == "holds"


def _series(rows, formulation, mode, quantity):
    pts = sorted((r["frequency_hz"], r[quantity]) for r in rows
                 if r["formulation"] == formulation and r["mode"] == mode)
    steady = [(f, y) for f, y in pts if y is not None]
    return pts, np.array([f for f, _ in steady]), np.array([y for _, y in steady], float)


def _fmt(x, unit, scale=1.0, digits=3):
    return f"{x * scale:.{digits}g} {unit}"


def _trend_claim(key, rows, formulation, mode, quantity, sign, unit, scale):
    word = "rises" if sign > 0 else "falls"
    pts, f, y = _series(rows, formulation, mode, quantity)
    missing = len(pts) - f.size
    miss = f"; {missing} of {len(pts)} points not steady or failed, left out" if missing else ""
    if f.size < 2:
        return Claim(key, formulation, "undetermined",
                     f"fewer than two steady points ({f.size} of {len(pts)})", {"n": int(f.size)})
    d = np.diff(y)
    monotone = bool(np.all(sign * d > 0))
    net = sign * (y[-1] - y[0]) > 0
    numbers = {"f_lo": float(f[0]), "f_hi": float(f[-1]), "y_lo": float(y[0]), "y_hi": float(y[-1]),
               "ratio": float(y[-1] / y[0]) if y[0] else math.inf, "change": float(y[-1] - y[0]),
               "monotone": monotone, "n": int(f.size), "missing": int(missing)}
    span = (f"from {_fmt(y[0], unit, scale)} at {f[0]:g} Hz to {_fmt(y[-1], unit, scale)} at "
            f"{f[-1]:g} Hz (x{numbers['ratio']:.3g}, {y[-1] * scale - y[0] * scale:+.3g} {unit})")
    if monotone:
        return Claim(key, formulation, "holds", f"{word} monotonically {span}{miss}", numbers)
    breaks = [f"{f[i]:g}-{f[i + 1]:g} Hz" for i in np.nonzero(sign * d <= 0)[0]]
    if net:
        return Claim(key, formulation, "partly",
                     f"{word} overall {span} but not monotonically (not between "
                     f"{', '.join(breaks)}){miss}", numbers)
    return Claim(key, formulation, "does not hold",
                 f"does not {word[:-1]}: {span}{miss}", numbers)


def _radius_claim(rows, formulation, body_length, small, max_cv):
    key = "radius_small_flat"
    pts, f, y = _series(rows, formulation, "turn-left", "turn_radius_m")
    missing = len(pts) - f.size
    miss = f"; {missing} of {len(pts)} points not steady or failed, left out" if missing else ""
    if f.size < 2:
        return Claim(key, formulation, "undetermined",
                     f"fewer than two steady points ({f.size} of {len(pts)})", {"n": int(f.size)})
    mean, cv = float(y.mean()), float(y.std() / y.mean())
    numbers = {"r_min": float(y.min()), "r_max": float(y.max()), "r_mean": mean,
               "max_over_min": float(y.max() / y.min()), "cv": cv,
               "max_body_lengths": float(y.max() / body_length), "body_length": body_length,
               "n": int(f.size), "missing": int(missing)}
    is_small = y.max() <= small * body_length
    is_flat = cv <= max_cv
    numbers["change"] = float(y[-1] / y[0] - 1.0)
    detail = (f"R from {_fmt(y.min(), 'cm', 100)} to {_fmt(y.max(), 'cm', 100)} (mean "
              f"{_fmt(mean, 'cm', 100)}; {100 * numbers['change']:+.3g} % from {f[0]:g} to "
              f"{f[-1]:g} Hz), at most {numbers['max_body_lengths']:.2f} body lengths "
              f"(L = {_fmt(body_length, 'cm', 100)}; small means <= {small:g} L: "
              f"{'yes' if is_small else 'no'}); max/min = {numbers['max_over_min']:.3g}, coefficient "
              f"of variation {100 * cv:.3g} % (nearly independent means <= {100 * max_cv:g} %: "
              f"{'yes' if is_flat else 'no'}); the circle fits the paper's 2 ft tank: "
              f"{'yes' if y.max() < TANK_HALF_WIDTH_M else 'no'}{miss}")
    verdict = "holds" if is_small and is_flat else "partly" if is_small or is_flat else "does not hold"
    numbers.update(small=bool(is_small), flat=bool(is_flat))
    return Claim(key, formulation, verdict, detail, numbers)


def check_claims(rows, body_length: float, formulations=None, *,
                 small_radius: float = SMALL_RADIUS_BODY_LENGTHS,
                 max_cv: float = FLAT_RADIUS_CV) -> list[Claim]:
    """The paper's three claims (Sec. III-B) checked on the steady rows of each formulation:
    speed rises with frequency, period falls with it, radius is small (at most
    ``small_radius`` body lengths) and nearly independent of frequency (coefficient of
    variation at most ``max_cv``). Points that are not steady are left out (and counted)."""
    if formulations is None:
        formulations = tuple(dict.fromkeys(r["formulation"] for r in rows))
    out = []
    for form in formulations:
        out.append(_trend_claim("speed_rises", rows, form, "forward", "speed_m_s", +1, "cm/s", 100))
        out.append(_trend_claim("period_falls", rows, form, "turn-left", "turn_period_s", -1, "s", 1))
        out.append(_radius_claim(rows, form, body_length, small_radius, max_cv))
    return out


# --- local sensitivities ------------------------------------------------------------------------

#: positive scale parameters: normalised sensitivity d ln y / d ln p, steps p (1 +- SCALE_STEP)
SCALE_PARAMETERS = ("fins.bending_stiffness", "fins.damping", "fins.mass", "coefficients.drag",
                    "coefficients.lift", "coefficients.yaw_damping", "added_mass.surge",
                    "added_mass.sway", "added_mass.yaw")
#: angles and positions (may be zero or change sign): d ln y / d p per stated unit.
#: name -> (central-difference step in config units, size of the stated unit in config units,
#: the stated unit)
OFFSET_PARAMETERS = {"actuation.power_start": (2.0, 1.0, "deg"),
                     "actuation.power_end": (2.0, 1.0, "deg"),
                     "actuation.idle_angle": (2.0, 1.0, "deg"),
                     "fins.root_x": (0.005, 0.01, "cm")}
SENSITIVITY_PARAMETERS = SCALE_PARAMETERS + tuple(OFFSET_PARAMETERS)
SCALE_STEP = 0.1
SENSITIVITY_QUANTITIES = ("speed_m_s", "turn_period_s", "turn_radius_m")
#: stroke cycles simulated before judging steadiness in sensitivity runs (run_point's
#: min_cycles): longer than the grid's, so the residual transient is far below the differences
SENSITIVITY_MIN_CYCLES = 30


def explicit_added_mass(config: Config) -> Config:
    """``config`` with ``added_mass.surge``, ``.sway``, ``.yaw`` set to the values it derives
    (same physics; lets them be varied directly)."""
    d = build_model(config).derived
    return config.replace({"added_mass.surge": d["m_ax [kg]"], "added_mass.sway": d["m_ay [kg]"],
                           "added_mass.yaw": d["I_az [kg m^2]"]})


@dataclass
class SensitivityTable:
    """Local sensitivities of the steady metrics at one frequency and formulation.

    Each row: ``parameter``, ``kind`` ('log': d ln y / d ln p; 'per unit': d ln y / d p times
    one stated ``unit``), ``value`` (base value in config units), ``step`` (text), one entry per
    quantity (None if a run failed or was not steady) and ``notes``. ``base`` holds the
    metrics of the unperturbed config.
    """
    frequency: float
    formulation: str
    base: dict
    rows: list
    quantities: tuple = SENSITIVITY_QUANTITIES
    scale_step: float = SCALE_STEP
    notes: list = field(default_factory=list)
    wall_s: float = 0.0

    def __iter__(self):
        return iter(self.rows)

    def __len__(self):
        return len(self.rows)

    def __getitem__(self, key):
        if isinstance(key, int):
            return self.rows[key]
        for r in self.rows:
            if r["parameter"] == key:
                return r
        raise KeyError(key)


def _perturbed(config, name, rel_step):
    """(kind, unit label, unit size, base value, [(x, config) for the minus and plus sides],
    notes). A side whose config is invalid falls back to the base (one-sided difference)."""
    x0 = config.get(name)
    notes = []
    if name in OFFSET_PARAMETERS:
        h, unit_size, unit = OFFSET_PARAMETERS[name]
        kind, xs = "per unit", (x0 - h, x0 + h)
    else:
        kind, unit_size, unit = "log", None, "-"
        if x0 is None or x0 <= 0:
            return kind, unit, unit_size, x0, None, [f"{name} = {x0}: no normalised sensitivity "
                                                      "of a parameter that is zero"]
        xs = (x0 * (1 - rel_step), x0 * (1 + rel_step))
    sides = []
    for x in xs:
        try:
            sides.append((x, config.replace({name: x})))
        except ConfigError as exc:
            notes.append(f"{name} = {x:g} not allowed ({exc.allowed}): one-sided difference")
            sides.append((x0, config))
    if sides[0][1] is config and sides[1][1] is config:
        return kind, unit, unit_size, x0, None, notes
    return kind, unit, unit_size, x0, sides, notes


def sensitivities(config: Config, frequency: float = REFERENCE_FREQUENCY,
                  formulation: str = "coupled", *, parameters=None, quantities=None,
                  rel_step: float = SCALE_STEP, min_cycles: int = SENSITIVITY_MIN_CYCLES,
                  progress: bool = False, bar=None) -> SensitivityTable:
    """Local sensitivities of forward speed, turning period and turning radius at
    ``frequency`` by central differences.

    Positive scale parameters (:data:`SCALE_PARAMETERS`): the normalised
    d ln y / d ln p = [ln y(p(1+h)) - ln y(p(1-h))] / [ln(1+h) - ln(1-h)], h = ``rel_step``
    (default 10 %). Angles and positions (:data:`OFFSET_PARAMETERS`, which can be zero or
    change sign): d ln y / d p = [ln y(p+dp) - ln y(p-dp)] / (2 dp) per stated unit (the
    fractional change of y per degree or per cm), dp = 2 deg or 0.5 cm. The added masses are
    first set explicitly to their derived values (:func:`explicit_added_mass`). Speed comes
    from ``forward`` runs, period and radius from ``turn-left`` runs; ``quantities`` restricts
    which (and so which runs are made). A failed or unsteady run leaves its cell None.
    """
    parameters = tuple(parameters or SENSITIVITY_PARAMETERS)
    quantities = tuple(quantities or SENSITIVITY_QUANTITIES)
    for q in quantities:
        if q not in SENSITIVITY_QUANTITIES:
            raise ConfigError("quantities", q, f"one of {', '.join(SENSITIVITY_QUANTITIES)}")
    for name in parameters:
        if name not in SENSITIVITY_PARAMETERS:
            config.get(name)   # unknown names raise here
            raise ConfigError("parameters", name, "a scale parameter (" + ", ".join(SCALE_PARAMETERS)
                              + ") or an angle/position (" + ", ".join(OFFSET_PARAMETERS) + ")")
    modes = [m for m in EXPERIMENT_MODES if set(quantities_of(m)) & set(quantities)]
    base_cfg = explicit_added_mass(config)
    own = bar is None
    if own:
        bar = _bar(progress, len(modes) * (1 + 2 * len(parameters)), "sensitivities")
    start = time.perf_counter()
    table_notes = []

    # every run of the table in one batch (pecfin.solve.batch: parallel, equal to run_point)
    perturbed = {name: _perturbed(base_cfg, name, rel_step) for name in parameters}
    jobs = [(base_cfg, mode) for mode in modes]
    for name in parameters:
        for _, c in perturbed[name][4] or ():
            if c is not base_cfg:
                jobs += [(c, mode) for mode in modes]
    found = run_points([c.replace({"actuation.mode": m, "actuation.frequency": float(frequency),
                                   "simulation.formulation": formulation}) for c, m in jobs],
                       min_cycles=min_cycles)
    done = {(id(c), m): _row(m, frequency, formulation, met) for (c, m), met in zip(jobs, found)}

    def run(cfg, mode, label):
        bar.set_postfix_str(f"{label} {mode}")
        bar.update(1)
        return done[(id(cfg), mode)]

    try:
        base = {}
        for mode in modes:
            row = run(base_cfg, mode, "base")
            base.update({q: row[q] for q in quantities_of(mode) if q in quantities})
            if row["status"] != "steady":
                table_notes.append(f"base {mode} run {row['status']}: " + "; ".join(row["notes"]))
        rows = []
        for name in parameters:
            kind, unit, unit_size, x0, sides, notes = perturbed[name]
            out = {"parameter": name, "kind": kind, "unit": unit, "value": x0,
                   "value_unit": field_info(name)["unit"],
                   "step": (f"+-{100 * rel_step:g} %" if kind == "log" else
                            f"+-{OFFSET_PARAMETERS[name][0] / unit_size:g} {unit}"),
                   **{q: None for q in quantities}, "notes": notes}
            if sides is None:
                bar.update(2 * len(modes))
                rows.append(out)
                continue
            (xm, cm), (xp, cp) = sides
            dx = (math.log(xp) - math.log(xm)) if kind == "log" else (xp - xm) / unit_size
            for mode in modes:
                ym = run(cm, mode, f"{name} = {xm:.4g}") if cm is not base_cfg else None
                yp = run(cp, mode, f"{name} = {xp:.4g}") if cp is not base_cfg else None
                for q in quantities_of(mode):
                    if q not in quantities:
                        continue
                    lo = base[q] if ym is None else ym[q]
                    hi = base[q] if yp is None else yp[q]
                    if lo is None or hi is None or lo <= 0 or hi <= 0:
                        out["notes"].append(f"{q}: a perturbed or base run was not steady or failed")
                        continue
                    out[q] = (math.log(hi) - math.log(lo)) / dx
            rows.append(out)
    finally:
        if own:
            bar.close()
    return SensitivityTable(float(frequency), formulation, base, rows, quantities, rel_step,
                            table_notes, time.perf_counter() - start)


# --- the printed coefficient triple (MODEL.md D10) ----------------------------------------------

def uses_printed(config: Config) -> bool:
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


# --- reproduce ----------------------------------------------------------------------------------

@dataclass
class ReproduceResult:
    """What :func:`reproduce` computed and wrote.

    ``rows``: one dict per point (see :func:`measure`); ``claims``: :class:`Claim` per claim and
    formulation; ``paths``: name -> written file (empty without ``out_dir``);
    ``sensitivity``: :class:`SensitivityTable` or None; ``printed``: dict with ``rows``,
    ``config`` and ``drag`` (see :func:`drag_check`) or None; ``mirror``: the turn-right check.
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


def reproduce(config: Config, out_dir=None, frequencies=None, formulations=FORMULATIONS,
              data=None, progress: bool = True, sensitivity=True, printed=True,
              *, command: str = "") -> ReproduceResult:
    """Run the paper's three experiments (Figs. 6-8) over ``frequencies`` (default 0.5 to 2.0 Hz
    in steps of 0.25 Hz) for each formulation, check the paper's claims, and - with ``out_dir``
    - write the figures, results.csv and report.md there.

    ``data``: a CSV file (or rows of :func:`pecfin.app.report.load_data`) of measured points
    drawn beside the model. ``sensitivity``: True (all of :data:`SENSITIVITY_PARAMETERS` at
    1.5 Hz with the first formulation), False, or a sequence of parameter names. ``printed``:
    True (the printed triple over the same grid), False, or a sequence of frequencies.
    Every point is :func:`run_point` from rest until steady; a failed or unsteady point is
    recorded with an empty value and a note, and the rest goes on.
    """
    from pecfin.app import report as rep

    start = time.perf_counter()
    frequencies = parse_frequencies(frequencies)
    formulations = parse_formulations(formulations)
    if not isinstance(config, Config):
        raise ConfigError("config", type(config).__name__, "a pecfin Config")
    loader = ""
    if isinstance(data, (str, os.PathLike)):
        data, loader = rep.load_data(data), rep.data_loader()[1]
    elif data is not None:
        data = list(data)
    ref = _reference(frequencies)
    printed_freqs = () if printed is False else (frequencies if printed is True
                                                  else parse_frequencies(printed))
    already_printed = uses_printed(config)
    sens_params = (() if sensitivity is False else SENSITIVITY_PARAMETERS if sensitivity is True
                   else tuple(sensitivity))
    n_modes = len(EXPERIMENT_MODES)
    total = (n_modes * len(formulations) * len(frequencies) + 1
             + (0 if already_printed else n_modes * len(formulations) * len(printed_freqs))
             + (n_modes * (1 + 2 * len(sens_params)) if sens_params else 0))
    bar = _bar(progress, total, "pecfin reproduce")
    notes = []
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
        sens = None
        if sens_params:
            sens = sensitivities(config, REFERENCE_FREQUENCY, formulations[0],
                                 parameters=sens_params, bar=bar)
    finally:
        bar.close()
    claims = check_claims(rows, config.body.length, formulations)
    for r in rows:
        if r["status"] != "steady":
            notes.append(f"{r['mode']} {r['formulation']} {r['frequency_hz']:g} Hz: {r['status']}: "
                         + "; ".join(r["notes"]))
    res = ReproduceResult(config=config, frequencies=frequencies, formulations=formulations,
                          rows=rows, claims=claims, sensitivity=sens, printed=printed_out,
                          mirror=mirror, data=data, data_loader=loader, notes=notes,
                          command=command)
    res.wall_s = time.perf_counter() - start
    if out_dir is not None:
        res.paths = rep.write_all(res, out_dir)
    return res


# --- command line (hooked by pecfin.app.cli as ``pecfin reproduce``) ---------------------------------

def add_cli_arguments(parser) -> None:
    """Options of ``pecfin reproduce`` (``--preset``/``--config`` are the CLI's)."""
    parser.add_argument("--out", default="pecfin-reproduce", metavar="DIR",
                        help="directory for the figures, results.csv and report.md "
                             "(default: ./pecfin-reproduce)")
    parser.add_argument("--data", default=None, metavar="FILE",
                        help="measured points to draw beside the model: CSV with columns mode, "
                             "frequency_hz, quantity, value, std (quantity: speed_m_s, "
                             "turn_period_s or turn_radius_m)")
    parser.add_argument("--frequencies", default=None, metavar="SPEC",
                        help="power-stroke frequencies in Hz: START:STOP:STEP or a comma list "
                             "(default 0.5:2.0:0.25)")
    parser.add_argument("--formulations", default="coupled,paper", metavar="LIST",
                        help="comma list of coupled, paper (default both)")
    parser.add_argument("--no-sensitivity", action="store_true",
                        help="skip the sensitivity table at 1.5 Hz (saves "
                             f"{len(EXPERIMENT_MODES) * (1 + 2 * len(SENSITIVITY_PARAMETERS))} runs)")
    parser.add_argument("--no-printed", action="store_true",
                        help="skip the runs with the paper's printed C_D, C_L, C_M")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")


def cli_main(args, config: Config) -> int:
    """``pecfin reproduce``: run, write DIR, print where and the claims' verdicts."""
    argv = ["pecfin reproduce"]
    if getattr(args, "config", None):
        argv.append(f"--config {args.config}")
    elif getattr(args, "preset", None):
        argv.append(f"--preset {args.preset}")
    for opt in ("frequencies", "formulations", "data", "out"):
        v = getattr(args, opt, None)
        if v is not None:
            argv.append(f"--{opt} {v}")
    for opt in ("no_sensitivity", "no_printed"):
        if getattr(args, opt, False):
            argv.append("--" + opt.replace("_", "-"))
    res = reproduce(config, out_dir=getattr(args, "out", None) or "pecfin-reproduce",
                    frequencies=parse_frequencies(getattr(args, "frequencies", None)),
                    formulations=parse_formulations(getattr(args, "formulations", None)),
                    data=getattr(args, "data", None),
                    progress=not getattr(args, "no_progress", False),
                    sensitivity=not getattr(args, "no_sensitivity", False),
                    printed=not getattr(args, "no_printed", False), command=" ".join(argv))
    n_bad = sum(r["status"] != "steady" for r in res.rows)
    print(f"pecfin reproduce: config '{config.name}', {len(res.frequencies)} frequencies x "
          f"{len(res.formulations)} formulations x {len(EXPERIMENT_MODES)} experiments in "
          f"{res.wall_s:.1f} s" + (f"; {n_bad} points not steady or failed" if n_bad else ""))
    for c in res.claims:
        print(f"  {c.formulation:8s} {c.statement}: {c.verdict.upper()}")
    print(f"  wrote {res.paths.get('report', '')} (and {len(res.paths) - 1} more files in "
          f"{os.path.dirname(res.paths.get('report', '')) or '.'})")
    return 0
