"""Identify model parameters from measured steady speeds and turns (paper Sec. III-A).

The paper fitted C_D, C_L and C_M to the forward speed at 1.5 Hz and the turning periods at
1.25 and 1.5 Hz (MODEL.md 8). :func:`fit` does the same for any numeric config fields by
weighted nonlinear least squares (:func:`scipy.optimize.least_squares`, method ``trf``),
minimising

    sum_i ((observed_i - model_i(p)) / std_i)^2 ,

and reports estimates with standard errors, confidence intervals, residuals and the
condition of the problem, warning when the data cannot determine a parameter.

Conventions (see docs/fit.md):

* Fit variables. A parameter whose allowed range is non-negative (``lo >= 0``, e.g. C_D,
  C_L, C_M) and whose start is positive is fitted as ``log(value)``: it stays positive, its
  standard error is the relative standard error, and its interval
  ``exp(log p +- q se)`` is asymmetric and positive. Other parameters are fitted as they
  are. Bounds are the field's allowed range (:func:`pecfin.field_info`).
* Jacobian. Forward differences with step ``diff_step`` (default 1e-2) in the fit variable:
  a 1 % change of a log-space parameter, ``1e-2 |p|`` of a linear one (backward at an upper
  bound or where the forward point fails). The steady metrics come from simulations judged
  steady with a settle tolerance and from an adaptive integrator, so the model may be noisy
  at up to ~1e-4 relative; the finite-difference error is then ~ noise / step = 1e-2 of
  the derivative, while truncation of a smooth model costs ~ step / 2 = 0.5 %. scipy's
  default step (~1.5e-8) would difference pure noise.
* Model noise. Unless given (``model_noise`` or a ``noise`` attribute of the model), the
  noise is measured once at the start: one extra evaluation at a relative step of 1e-7 in
  every variable, minus its linear prediction. It sets the level below which a
  finite-difference column cannot be told from noise (see Identifiability).
* Covariance. ``covariance="known"`` (default): the stated std are the measurement errors,
  so Cov = (J^T W J)^-1 with W = diag(1/std^2) and J the Jacobian at the estimate; the
  intervals use the normal quantile. This is the only choice when there are as many data
  points as parameters (the paper's three and three: no residual degrees of freedom).
  ``covariance="scaled"`` (needs more points than parameters) multiplies it by
  chi^2 / (m - n) and uses Student's t with m - n degrees of freedom.
* Identifiability. The weighted Jacobian (columns per relative parameter change) is
  decomposed, J_w = U S V^T. A singular value below max(``rank_rtol`` (1e-6) x the largest,
  the noise level 4 sqrt(2) noise |p/std| / diff_step) marks a direction the data do not
  determine; the parameters with |V_jk| >= 0.25 in it are reported NOT IDENTIFIABLE and
  get infinite standard errors (the covariance is the pseudo-inverse over the determined
  directions). A parameter whose relative standard error exceeds ``rse_limit`` (0.5: the
  95 % interval spans more than a factor e^(1.96 x 0.5) = 2.7 either side) is reported
  POORLY DETERMINED.
* Optimiser. Directions undetermined at the start are not moved (the fit runs in the
  subspace of the determined ones); a vanishing Tikhonov term (1e-6 x the largest singular
  value, towards the start) keeps it from wandering along directions that lose their
  support on the way. It stops when the Gauss-Newton step still to go is below
  ``step_tol`` (0.05) standard errors for every parameter, by scipy's tolerances, or after
  ``max_nfev`` evaluations. Failed evaluations (:class:`~pecfin.SimulationError`, a metric
  not steady) reject the trial point (trf shrinks its trust region) and are reported.
"""
from __future__ import annotations

import csv
import inspect
import json
import math
import os
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from pecfin.model.config import Config, field_info, numeric_fields
from pecfin.errors import ConfigError, PecfinError, SimulationError

#: Short names of the paper's coefficients.
ALIASES = {"C_D": "coefficients.drag", "C_L": "coefficients.lift",
           "C_M": "coefficients.yaw_damping"}
_SHORT = {v: k for k, v in ALIASES.items()}

#: The columns a data file must have.
COLUMNS = ("mode", "frequency_hz", "quantity", "value", "std")
MODES = ("forward", "turn-left", "turn-right")
#: quantity -> (unit, modes it applies to)
QUANTITIES = {"speed_m_s": ("m/s", ("forward",)),
              "turn_period_s": ("s", ("turn-left", "turn-right")),
              "turn_radius_m": ("m", ("turn-left", "turn-right"))}

#: Default limits (documented in docs/fit.md).
DIFF_STEP = 1e-2
RANK_RTOL = 1e-6
RSE_LIMIT = 0.5
STEP_TOL = 0.05
NULL_COMPONENT = 0.25
RIDGE_RTOL = 1e-6
NOISE_MARGIN = 4.0
NOISE_PROBE = 1e-7


class FitError(PecfinError):
    """The fit could not be carried out (e.g. the model fails at the starting values)."""


class ModelEvaluationError(PecfinError):
    """A model evaluation gave no value (a metric not steady); the fit rejects that point."""


# --- data ---------------------------------------------------------------------------------

@dataclass(frozen=True)
class DataRow:
    """One measurement: ``value`` +- ``std`` of ``quantity`` in ``mode`` at ``frequency_hz``."""
    mode: str
    frequency_hz: float
    quantity: str
    value: float
    std: float
    source: str = ""          # "file.csv row 3 (line 5)"

    @property
    def unit(self) -> str:
        return QUANTITIES[self.quantity][0]


def _number(text, where, col, allowed):
    try:
        x = float(text)
    except (TypeError, ValueError):
        raise ConfigError(f"{where}, column '{col}'", text, allowed) from None
    if not math.isfinite(x):
        raise ConfigError(f"{where}, column '{col}'", text, allowed)
    return x


def make_row(mode, frequency_hz, quantity, value, std, where="data") -> DataRow:
    """A validated :class:`DataRow`; ``where`` names the row in error messages."""
    mode = str(mode).strip() if mode is not None else ""
    if mode not in MODES:
        raise ConfigError(f"{where}, column 'mode'", mode, f"one of {', '.join(MODES)}")
    f = _number(frequency_hz, where, "frequency_hz",
                "a power-stroke frequency in Hz, 0 < f <= 20")
    if not 0.0 < f <= 20.0:
        raise ConfigError(f"{where}, column 'frequency_hz'", frequency_hz,
                          "a power-stroke frequency in Hz, 0 < f <= 20")
    quantity = str(quantity).strip() if quantity is not None else ""
    if quantity not in QUANTITIES:
        raise ConfigError(f"{where}, column 'quantity'", quantity,
                          f"one of {', '.join(QUANTITIES)}")
    unit, modes = QUANTITIES[quantity]
    if mode not in modes:
        raise ConfigError(f"{where}, column 'quantity'", quantity,
                          f"{quantity} is measured in mode {' or '.join(modes)}, not {mode}")
    v = _number(value, where, "value", f"a finite number in {unit}")
    if v <= 0.0:
        raise ConfigError(f"{where}, column 'value'", value,
                          f"a positive {quantity} in {unit} (speeds, periods and radii are "
                          "magnitudes)")
    s = _number(std, where, "std", f"a standard deviation > 0 in {unit}")
    if s <= 0.0:
        raise ConfigError(f"{where}, column 'std'", std,
                          f"a standard deviation > 0 in {unit} (the weights are 1/std^2)")
    return DataRow(mode, f, quantity, v, s, where)


def load_data(path) -> list[DataRow]:
    """Read a data CSV (columns ``mode, frequency_hz, quantity, value, std``; docs/fit.md).

    Lines starting with ``#`` and blank lines are skipped; other columns are ignored. Raises
    :class:`~pecfin.ConfigError` naming the file, row and column of the first problem.
    """
    path = str(path)
    try:
        with open(path, newline="", encoding="utf-8") as fh:
            lines = fh.read().splitlines()
    except FileNotFoundError:
        raise ConfigError("data", path, "an existing CSV file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError("data", path, f"a readable UTF-8 CSV file ({exc})") from None
    numbered = [(i + 1, ln) for i, ln in enumerate(lines)
                if ln.strip() and not ln.lstrip().startswith("#")]
    if not numbered:
        raise ConfigError(f"{path}", None, "a header line naming the columns "
                          + ", ".join(COLUMNS) + ", then one line per measurement")
    reader = csv.reader([ln for _, ln in numbered], skipinitialspace=True)
    parsed = list(reader)
    header_line, header = numbered[0][0], [h.strip() for h in parsed[0]]
    for col in COLUMNS:
        if col not in header:
            raise ConfigError(f"{path} header (line {header_line}), column '{col}'", None,
                              "missing: the header must name the columns "
                              + ", ".join(COLUMNS) + f" (found: {', '.join(header)})")
    dup = sorted({h for h in header if header.count(h) > 1 and h in COLUMNS})
    if dup:
        raise ConfigError(f"{path} header (line {header_line}), column '{dup[0]}'", None,
                          "each column may appear once")
    idx = {c: header.index(c) for c in COLUMNS}
    rows = []
    for k, ((line, _), cells) in enumerate(zip(numbered[1:], parsed[1:]), start=1):
        where = f"{path} row {k} (line {line})"
        if len(cells) != len(header):
            col = header[len(cells)] if len(cells) < len(header) else f"#{len(cells)}"
            raise ConfigError(f"{where}, column '{col}'", ",".join(cells),
                              f"{len(header)} comma-separated values as in the header, "
                              f"found {len(cells)}")
        vals = {c: cells[i].strip() for c, i in idx.items()}
        rows.append(make_row(vals["mode"], vals["frequency_hz"], vals["quantity"],
                             vals["value"], vals["std"], where))
    if not rows:
        raise ConfigError(f"{path}", None, "at least one data row after the header")
    return rows


def write_data(path, rows: Sequence[DataRow], comment: str | None = None) -> None:
    """Write rows in the format :func:`load_data` reads (``comment`` lines first)."""
    with open(path, "w", encoding="utf-8", newline="") as fh:
        for line in (comment or "").splitlines():
            fh.write(f"# {line}\n")
        w = csv.writer(fh)
        w.writerow(COLUMNS)
        for r in rows:
            w.writerow([r.mode, repr(float(r.frequency_hz)), r.quantity, repr(float(r.value)),
                        repr(float(r.std))])


def _as_rows(data) -> list[DataRow]:
    if isinstance(data, (str, os.PathLike)):
        return load_data(data)
    rows = []
    for k, r in enumerate(data, start=1):
        if isinstance(r, DataRow):
            rows.append(r)
        elif isinstance(r, dict):
            missing = [c for c in COLUMNS if c not in r]
            if missing:
                raise ConfigError(f"data row {k}, column '{missing[0]}'", None, "missing")
            rows.append(make_row(*(r[c] for c in COLUMNS), where=f"data row {k}"))
        else:
            rows.append(make_row(*r, where=f"data row {k}"))
    if not rows:
        raise ConfigError("data", [], "at least one data row")
    return rows


# --- parameters ---------------------------------------------------------------------------

def parse_params(spec) -> list[str]:
    """Dotted field names from ``"C_D,C_L,C_M"`` or a sequence; aliases C_D, C_L, C_M."""
    if isinstance(spec, str):
        items = [s.strip() for s in spec.split(",") if s.strip()]
    else:
        items = [str(s).strip() for s in spec]
    if not items:
        raise ConfigError("params", spec, "at least one parameter, e.g. C_D,C_M")
    out = []
    allowed = numeric_fields()
    for s in items:
        name = ALIASES.get(s, s)
        field_info(name)  # raises a ConfigError for unknown sections or keys
        if name not in allowed:
            raise ConfigError("params", s, "a numeric config field (pecfin.numeric_fields())")
        if name in out:
            raise ConfigError("params", s, "each parameter once")
        out.append(name)
    return out


def label(name: str) -> str:
    """``C_D (coefficients.drag)`` for aliased fields, else the dotted name."""
    return f"{_SHORT[name]} ({name})" if name in _SHORT else name


def _short(name):
    return _SHORT.get(name, name)


@dataclass(frozen=True)
class _Space:
    """How one parameter maps to its fit variable and the variable's bounds."""
    name: str
    log: bool
    lb: float
    ub: float
    scale: float      # typical size, for relative steps of linear variables

    def to_x(self, value):
        return math.log(value) if self.log else float(value)

    def to_value(self, x):
        if self.log:
            return math.exp(x) if x < 709.0 else math.inf   # inf: rejected by the config
        return float(x)


def _space(name: str, config: Config) -> _Space:
    info = field_info(name)
    value = config.get(name)
    if value is None:
        raise ConfigError(name, None, "has no value in the config (computed when omitted): "
                          "give it a starting value to fit it")
    if isinstance(value, bool) or not isinstance(value, float):
        raise ConfigError(name, value, "a real-valued field: integer fields cannot be fitted "
                          "by least squares")
    lo, hi = info["lo"], info["hi"]
    if lo is not None and lo >= 0.0 and value > 0.0:
        lb = math.log(lo) if lo > 0.0 else -np.inf
        ub = math.log(hi) if hi is not None else np.inf
        return _Space(name, True, lb, ub, 1.0)
    lb = -np.inf if lo is None else float(lo)
    ub = np.inf if hi is None else float(hi)
    scale = abs(value) if value != 0.0 else (
        (ub - lb) if math.isfinite(ub - lb) and ub > lb else 1.0)
    return _Space(name, False, lb, ub, scale)


# --- the real model -----------------------------------------------------------------------

class PecfinModel:
    """``model(config, rows) -> predictions``: the steady metrics of pecfin's simulations.

    Rows are grouped by (mode, frequency) so that each experiment is simulated once per
    evaluation (:func:`pecfin.studies.experiments.run_point`). ``run_kwargs`` go to ``run_point``.
    A metric that does not settle raises :class:`ModelEvaluationError`; a diverging run
    raises :class:`~pecfin.SimulationError`.
    """

    def __init__(self, formulation: str | None = None, **run_kwargs):
        self.formulation = formulation
        self.run_kwargs = run_kwargs
        self.n_simulations = 0

    def __call__(self, config: Config, rows: Sequence[DataRow]) -> np.ndarray:
        from pecfin.analysis.points import run_point
        groups: dict[tuple, list[int]] = {}
        for i, r in enumerate(rows):
            groups.setdefault((r.mode, float(r.frequency_hz)), []).append(i)
        out = np.full(len(rows), np.nan)
        for (mode, f), idx in groups.items():
            self.n_simulations += 1
            metrics, _ = run_point(config, mode, f, self.formulation, **self.run_kwargs)
            for i in idx:
                q = rows[i].quantity
                v = metrics.get(q)
                if v is None:
                    notes = "; ".join(metrics.get("notes") or []) or "no value"
                    raise ModelEvaluationError(f"{mode} at {f:g} Hz: {q} not steady ({notes})")
                out[i] = v
        return out


# --- the result ---------------------------------------------------------------------------

@dataclass
class FitResult:
    """Estimates, uncertainties and diagnostics of one fit (all dicts keyed by dotted name).

    ``covariance`` is in the parameters' own units (delta method for log-space ones);
    ``covariance_fit_space`` in the fit variables (log p or p). ``jacobian`` is
    d(prediction)/d(fit variable), unweighted, at the estimate; ``singular_values`` and
    ``singular_vectors`` (columns: right singular vectors, over ``params``) belong to the
    weighted Jacobian per relative parameter change; directions with singular values up to
    ``threshold`` count as undetermined. ``residuals`` = observed - fitted.
    """
    params: list
    log_space: list
    start: dict
    estimates: dict
    stderr: dict
    rel_stderr: dict
    ci_low: dict
    ci_high: dict
    confidence: float
    covariance: np.ndarray
    covariance_fit_space: np.ndarray
    covariance_kind: str
    data: list
    observed: np.ndarray
    std: np.ndarray
    predicted: np.ndarray
    initial_predicted: np.ndarray
    residuals: np.ndarray
    normalised_residuals: np.ndarray
    jacobian: np.ndarray
    weighted_jacobian: np.ndarray
    singular_values: np.ndarray
    singular_vectors: np.ndarray
    condition: float
    threshold: float
    model_noise: float
    model_noise_source: str
    chi2: float
    dof: int
    warnings: list
    unidentifiable: list
    poorly_determined: list
    fitted_config: Config
    n_model_runs: int
    n_failed_runs: int
    n_simulations: int | None
    success: bool
    message: str
    failures: list = field(default_factory=list)

    # ----------------------------------------------------------------------------------
    def correlation(self) -> np.ndarray:
        c = self.covariance_fit_space
        d = np.sqrt(np.diag(c))
        with np.errstate(invalid="ignore", divide="ignore"):
            r = c / np.outer(d, d)
        r[~np.isfinite(r)] = np.nan
        return r

    def report(self) -> str:
        """Plain-text report: estimates, data and residuals, condition, warnings."""
        n, m = len(self.params), len(self.data)
        pct = f"{100 * self.confidence:g} %"
        L = [f"pecfin fit of {n} parameter{'s' * (n != 1)} to {m} data point"
             f"{'s' * (m != 1)} (config '{self.fitted_config.name}', formulation "
             f"{self.fitted_config.simulation.formulation})"]
        if self.covariance_kind == "known-sigma":
            L.append("Covariance: known sigma, (J^T W J)^-1 with W = 1/std^2 from the stated "
                     f"std ({self.dof} residual degrees of freedom); {pct} intervals from the "
                     "normal quantile.")
        else:
            L.append(f"Covariance: residual-scaled, chi^2/{self.dof} x (J^T W J)^-1; {pct} "
                     f"intervals from Student's t with {self.dof} degrees of freedom.")
        L.append("Log-space parameters: std.err by the delta method (p x se of log p), "
                 "interval exp(log p +- q se).")
        L.append("")
        head = (f"{'parameter':<32} {'start':>11} {'estimate':>11} {'std.err':>10} "
                f"{'rel.err':>9}  {pct + ' interval':<25} {'space':>5}")
        L += [head, "-" * len(head)]
        for name, lg in zip(self.params, self.log_space):
            rse = self.rel_stderr[name]
            rse_s = "" if rse is None else ("inf" if not math.isfinite(rse) else f"{100 * rse:.3g}%")
            ci = f"[{self.ci_low[name]:.4g}, {self.ci_high[name]:.4g}]"
            L.append(f"{label(name):<32} {self.start[name]:>11.5g} {self.estimates[name]:>11.5g} "
                     f"{self.stderr[name]:>10.3g} {rse_s:>9}  {ci:<25} {'log' if lg else 'lin':>5}")
        L.append("")
        head = (f"{'mode':<10} {'f [Hz]':>6}  {'quantity':<14} {'observed':>10} {'std':>10} "
                f"{'initial':>10} {'fitted':>10} {'residual':>11} {'norm.':>8}")
        L += ["Data (observed - fitted = residual; norm. = residual / std)", head,
              "-" * len(head)]
        for r, p0, p, e, z in zip(self.data, self.initial_predicted, self.predicted,
                                  self.residuals, self.normalised_residuals):
            L.append(f"{r.mode:<10} {r.frequency_hz:>6.4g}  {r.quantity:<14} {r.value:>10.5g} "
                     f"{r.std:>10.4g} {p0:>10.5g} {p:>10.5g} {e:>11.4g} {z:>8.3g}")
        L.append(f"chi^2 = sum(norm.^2) = {self.chi2:.4g} with {self.dof} degrees of freedom"
                 + (f" (p = {_chi2_sf(self.chi2, self.dof):.3g})" if self.dof > 0 else ""))
        L.append("")
        sv = ", ".join(f"{s:.4g}" for s in self.singular_values)
        L.append("Condition: singular values of the weighted Jacobian (per relative parameter "
                 f"change): {sv}; condition number {self.condition:.4g}; directions with "
                 f"singular values up to {self.threshold:.3g} count as undetermined (model "
                 f"noise {self.model_noise:.2g} relative, {self.model_noise_source})")
        if n > 1:
            k = int(np.argmin(self.singular_values))
            L.append(f"Weakest direction (singular value {self.singular_values[k]:.4g}): "
                     + _direction(self.singular_vectors[:, k], self.params, self.log_space))
            corr = self.correlation()
            L.append("Correlation of the fit variables:")
            for i, name in enumerate(self.params):
                L.append(f"  {_short(name):<26}" + "".join(f"{c:>8.3f}" for c in corr[i]))
        L.append("")
        sims = "" if self.n_simulations is None else f" ({self.n_simulations} simulations)"
        L.append(f"Model evaluations: {self.n_model_runs}{sims}, {self.n_failed_runs} failed; "
                 f"optimiser: {self.message}")
        if self.warnings:
            L.append("")
            L.append("WARNINGS")
            L += [f"  - {w}" for w in self.warnings]
        return "\n".join(L) + "\n"

    def to_dict(self) -> dict:
        """Plain numbers for JSON."""
        def f(x):
            return None if x is None or not math.isfinite(x) else float(x)
        return {
            "params": self.params, "log_space": self.log_space,
            "start": self.start, "estimates": self.estimates,
            "stderr": {k: f(v) for k, v in self.stderr.items()},
            "rel_stderr": {k: (None if v is None else f(v)) for k, v in self.rel_stderr.items()},
            "ci_low": {k: f(v) for k, v in self.ci_low.items()},
            "ci_high": {k: f(v) for k, v in self.ci_high.items()},
            "confidence": self.confidence, "covariance_kind": self.covariance_kind,
            "covariance": [[f(c) for c in row] for row in self.covariance],
            "data": [dict(mode=r.mode, frequency_hz=r.frequency_hz, quantity=r.quantity,
                          value=r.value, std=r.std) for r in self.data],
            "predicted": self.predicted.tolist(), "residuals": self.residuals.tolist(),
            "normalised_residuals": self.normalised_residuals.tolist(),
            "singular_values": self.singular_values.tolist(), "condition": f(self.condition),
            "chi2": self.chi2, "dof": self.dof, "warnings": self.warnings,
            "unidentifiable": self.unidentifiable, "poorly_determined": self.poorly_determined,
            "threshold": f(self.threshold), "model_noise": self.model_noise,
            "model_noise_source": self.model_noise_source,
            "n_model_runs": self.n_model_runs, "n_failed_runs": self.n_failed_runs,
            "n_simulations": self.n_simulations, "success": self.success,
            "message": self.message,
        }

    def plot(self, path) -> None:
        """PNG of data (+- std) versus the model at the start and at the estimate."""
        import matplotlib
        if "matplotlib.pyplot" not in sys.modules:
            matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        qs = [q for q in QUANTITIES if any(r.quantity == q for r in self.data)]
        fig, axes = plt.subplots(1, len(qs), figsize=(4.6 * len(qs), 3.8), squeeze=False)
        colours = {"forward": "C0", "turn-left": "C1", "turn-right": "C2"}
        for ax, q in zip(axes[0], qs):
            for mode in MODES:
                idx = [i for i, r in enumerate(self.data) if r.quantity == q and r.mode == mode]
                if not idx:
                    continue
                fr = np.array([self.data[i].frequency_hz for i in idx])
                o = np.argsort(fr, kind="stable")
                idx, fr = [idx[i] for i in o], fr[o]
                c = colours[mode]
                ax.errorbar(fr, self.observed[idx], yerr=self.std[idx], fmt="o", color=c,
                            capsize=3, label=f"{mode} data +- std")
                ax.plot(fr, self.initial_predicted[idx], "x", color=c, alpha=0.6,
                        label=f"{mode} model at start")
                ax.plot(fr, self.predicted[idx], "s--", color=c, mfc="none",
                        label=f"{mode} fitted model")
            ax.set_xlabel("power-stroke frequency [Hz]")
            ax.set_ylabel(f"{q} [{QUANTITIES[q][0]}]")
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7)
        est = ", ".join(f"{_short(k)} = {v:.4g}" for k, v in self.estimates.items())
        fig.suptitle(f"pecfin fit: {est}", fontsize=9)
        fig.tight_layout()
        fig.savefig(path, dpi=120)
        plt.close(fig)


def _chi2_sf(x, dof):
    from scipy.stats import chi2
    return float(chi2.sf(x, dof))


def _direction(v, params, log_space):
    terms = sorted(zip(v, params, log_space), key=lambda t: -abs(t[0]))
    return " ".join(f"{c:+.3f} {'dlog ' if lg else 'd'}{_short(p)}"
                    + ("" if lg else "/|p|") for c, p, lg in terms if abs(c) >= 5e-4)


# --- the fit ------------------------------------------------------------------------------

@dataclass
class _Stopped:
    """What least_squares would return, when there is nothing to optimise."""
    x: np.ndarray
    status: int
    message: str
    nfev: int
    active_mask: np.ndarray


def _measure_noise(prob, x0, p0, J0, scale0):
    """Relative noise sigma of the model's outputs: one evaluation at a relative step of
    NOISE_PROBE in every fit variable, minus its linear prediction J0 dx, RMS over the rows,
    over sqrt(2) (the difference of two noisy values)."""
    dx = NOISE_PROBE * scale0
    dx = np.where(x0 + dx <= prob.ub, dx, -dx)
    p1 = prob.predict(x0 + dx, note=f" (noise probe, relative step {NOISE_PROBE:g})")
    if isinstance(p1, str):
        raise FitError(f"the model fails next to the starting values {p1}")
    rel = (p1 - p0 - J0 @ dx) / np.maximum(np.abs(p0), 1e-300)
    return float(np.sqrt(np.mean(rel ** 2)) / math.sqrt(2.0))


def _directions(Jr, floor, rank_rtol):
    """SVD of the weighted Jacobian per relative change (m x n): singular values padded to
    n, right singular vectors (columns), which are determined (above max(rank_rtol x largest,
    floor)), and that threshold."""
    n = Jr.shape[1]
    _, sv, Vt = np.linalg.svd(Jr, full_matrices=True)
    s = np.zeros(n)
    s[:sv.size] = sv
    thr = max(rank_rtol * (s.max() if n else 0.0), floor)
    return s, Vt.T, s > thr, thr


class _Problem:
    """Residuals and a finite-difference Jacobian over the fit variables, with a cache."""

    def __init__(self, config, rows, spaces, model, diff_step, progress):
        self.config, self.rows, self.spaces, self.model = config, rows, spaces, model
        self.obs = np.array([r.value for r in rows])
        self.std = np.array([r.std for r in rows])
        self.diff_step, self.progress = diff_step, progress
        self.lb = np.array([s.lb for s in spaces])
        self.ub = np.array([s.ub for s in spaces])
        self.cache: dict[bytes, object] = {}
        self.jac_cache: dict[bytes, np.ndarray] = {}
        self.n_runs = self.n_failed = 0
        self.failures: list[str] = []

    def config_at(self, x) -> Config:
        return self.config.replace({s.name: s.to_value(xi) for s, xi in zip(self.spaces, x)})

    def predict(self, x, note=""):
        """Predictions at x, or the reason (str) the model gave none."""
        x = np.asarray(x, float)
        key = x.tobytes()
        if key in self.cache:
            return self.cache[key]
        vals = ", ".join(f"{_short(s.name)} = {s.to_value(xi):.6g}"
                         for s, xi in zip(self.spaces, x))
        self.n_runs += 1
        try:
            pred = np.asarray(self.model(self.config_at(x), self.rows), float)
            if pred.shape != (len(self.rows),):
                raise FitError(f"the model returned shape {pred.shape}, expected "
                               f"({len(self.rows)},): one prediction per data row")
            if not np.all(np.isfinite(pred)):
                bad = [i for i in range(pred.size) if not math.isfinite(pred[i])]
                raise ModelEvaluationError(
                    "non-finite prediction for " + ", ".join(
                        f"{self.rows[i].mode} {self.rows[i].frequency_hz:g} Hz "
                        f"{self.rows[i].quantity}" for i in bad))
            out = pred
            if self.progress:
                chi2 = float(np.sum(((self.obs - pred) / self.std) ** 2))
                self.progress(f"evaluation {self.n_runs}{note}: {vals}: chi^2 = {chi2:.4g}")
        except (SimulationError, ModelEvaluationError, ConfigError) as exc:
            self.n_failed += 1
            out = f"at {vals}: {type(exc).__name__}: {exc}"
            self.failures.append(out)
            if self.progress:
                self.progress(f"evaluation {self.n_runs}: FAILED {out}")
        self.cache[key] = out
        return out

    def fun(self, x):
        p = self.predict(x)
        if isinstance(p, str):
            return np.full(len(self.rows), np.nan)   # trf shrinks its trust region
        return (p - self.obs) / self.std

    def jac(self, x, *_):
        """d(prediction)/dx by forward differences (backward at an upper bound or failure)."""
        x = np.asarray(x, float)
        key = x.tobytes()
        if key in self.jac_cache:
            return self.jac_cache[key] / self.std[:, None]
        p0 = self.predict(x)
        if isinstance(p0, str):
            raise FitError(f"the model failed at a point already accepted: {p0}")
        J = np.empty((len(self.rows), len(self.spaces)))
        for j, s in enumerate(self.spaces):
            h = self.diff_step * (1.0 if s.log else (abs(x[j]) if x[j] != 0.0 else s.scale))
            tried = []
            for sign in ((+1, -1) if x[j] + h <= self.ub[j] else (-1, +1)):
                xh = x.copy()
                xh[j] += sign * h
                if not (self.lb[j] <= xh[j] <= self.ub[j]):
                    continue
                ph = self.predict(xh)
                if not isinstance(ph, str):
                    J[:, j] = (ph - p0) / (sign * h)
                    break
                tried.append(ph)
            else:
                raise FitError(f"no finite-difference step for {label(s.name)} could be "
                               "evaluated: " + " | ".join(tried or ["both steps leave the "
                                                                    "allowed range"]))
        self.jac_cache[key] = J
        return J / self.std[:, None]


def fit(config: Config, data, params=("C_D", "C_L", "C_M"), *, formulation: str | None = None,
        model: Callable | None = None, start: dict | None = None, covariance: str = "known",
        confidence: float = 0.95, diff_step: float = DIFF_STEP, max_nfev: int = 30,
        step_tol: float = STEP_TOL, rse_limit: float = RSE_LIMIT, rank_rtol: float = RANK_RTOL,
        model_noise: float | None = None, progress: Callable[[str], None] | None = None,
        **run_kwargs) -> FitResult:
    """Fit ``params`` of ``config`` to ``data`` by weighted nonlinear least squares.

    ``data``: a CSV path (:func:`load_data`) or a sequence of :class:`DataRow` (or dicts /
    tuples with the CSV's columns). ``params``: dotted field names or aliases C_D, C_L,
    C_M, as a list or ``"C_D,C_M"``. Starting values are the config's, or ``start``
    (name -> value). ``formulation`` ('coupled' or 'paper') is set in the config before
    fitting. ``model(config, rows) -> predictions`` replaces the simulations (default:
    :class:`PecfinModel`, with ``run_kwargs`` passed to ``run_point``).

    ``covariance``: 'known' (default, from the stated std) or 'scaled' (by chi^2/dof; needs
    more points than parameters). ``model_noise``: relative noise of the model's outputs
    (default: the model's ``noise`` attribute, else measured by one extra evaluation).
    The optimiser stops when the Gauss-Newton step still to go is below ``step_tol``
    standard errors for every parameter, by scipy's tolerances, or after ``max_nfev``
    evaluations (not counting those of the Jacobian). ``progress(message)`` is called after
    every model evaluation. See the module docstring for the fit variables, the
    finite-difference step and the identifiability limits.
    """
    from scipy.optimize import least_squares
    from scipy.stats import norm, t as student_t

    if not isinstance(config, Config):
        raise ConfigError("config", type(config).__name__, "a pecfin Config")
    if covariance not in ("known", "scaled"):
        raise ConfigError("covariance", covariance, "'known' (stated std) or 'scaled' "
                          "(by the residual variance)")
    if not 0.0 < confidence < 1.0:
        raise ConfigError("confidence", confidence, "a level between 0 and 1, e.g. 0.95")
    if not (isinstance(diff_step, (int, float)) and 0.0 < diff_step < 1.0):
        raise ConfigError("diff_step", diff_step, "a relative step between 0 and 1")
    rows = _as_rows(data)
    names = parse_params(params)
    if formulation is not None:
        config = config.replace({"simulation.formulation": formulation})
    if start:
        config = config.replace({ALIASES.get(k, k): v for k, v in start.items()})
    spaces = [_space(nm, config) for nm in names]
    m, n = len(rows), len(names)
    if covariance == "scaled" and m <= n:
        raise ConfigError("covariance", "scaled", f"needs more data points ({m}) than "
                          f"parameters ({n}): use 'known'")
    if model is None:
        model = PecfinModel(None, **run_kwargs)
    elif run_kwargs:
        raise ConfigError("fit", sorted(run_kwargs), "run_point options only apply to the "
                          "default model")

    prob = _Problem(config, rows, spaces, model, float(diff_step), progress)
    x0 = np.array([s.to_x(config.get(s.name)) for s in spaces])
    p_start = prob.predict(x0)
    if isinstance(p_start, str):
        raise FitError(f"the model fails at the starting values {p_start}")
    warnings: list[str] = []
    if m < n:
        warnings.append(f"fewer data points ({m}) than parameters ({n}): at least {n - m} "
                        "combination(s) of parameters cannot be determined")

    scale0 = np.array([1.0 if s.log else (abs(xi) if xi != 0.0 else s.scale)
                       for s, xi in zip(spaces, x0)])
    Jw0 = prob.jac(x0)
    if model_noise is None:
        model_noise = getattr(model, "noise", None)
    if model_noise is None:
        noise, noise_source = _measure_noise(prob, x0, p_start, Jw0 * prob.std[:, None],
                                             scale0), "measured"
    else:
        noise, noise_source = float(model_noise), "declared"
    if not (math.isfinite(noise) and noise >= 0.0):
        raise ConfigError("model_noise", model_noise, "a relative noise level >= 0")

    def noise_floor(pred):
        # the singular value that noise of the model's outputs (relative sigma = noise) makes
        # of the forward differences, with a margin: NOISE_MARGIN sqrt(2) noise |p/std| / h
        return NOISE_MARGIN * math.sqrt(2.0) * noise * float(
            np.linalg.norm(pred / prob.std)) / diff_step

    # Fit variables z: relative changes from the start, x = x0 + scale0 * (Vd z), where Vd
    # spans the directions the data determine at the start (all of them, normally: Vd = I,
    # and the box bounds apply). Undetermined directions stay at the start.
    s0, V0, det0, _ = _directions(Jw0 * scale0[None, :], noise_floor(p_start), rank_rtol)
    full = bool(np.all(det0))
    Vd = np.eye(n) if full else V0[:, det0]
    B = scale0[:, None] * Vd
    r = Vd.shape[1]
    lo_in = np.nextafter(prob.lb, np.inf)
    hi_in = np.nextafter(prob.ub, -np.inf)
    # a vanishing Tikhonov term towards the start, RIDGE_RTOL x the largest singular value,
    # keeps the optimiser from wandering along directions that lose their support
    ridge = RIDGE_RTOL * (s0.max() if s0.size and s0.max() > 0 else 1.0)

    def xmap(z):
        x = x0 + B @ np.asarray(z, float)
        return x if full else np.clip(x, lo_in, hi_in)

    def fun_z(z):
        return np.concatenate([prob.fun(xmap(z)), ridge * np.asarray(z, float)])

    def jac_z(z, *_):
        return np.vstack([prob.jac(xmap(z)) @ B, ridge * np.eye(r)])

    def stop_when_close(intermediate_result):
        # Stop when the Gauss-Newton step still to go, over the determined directions, is
        # below step_tol standard errors for every parameter.
        x = xmap(intermediate_result.x)
        J, p = prob.jac_cache.get(x.tobytes()), prob.cache.get(x.tobytes())
        if J is None or p is None or isinstance(p, str):
            return
        Jz = (J / prob.std[:, None]) @ B
        U, sv_, Wt = np.linalg.svd(Jz, full_matrices=False)
        keep = sv_ > max(rank_rtol * (sv_.max() if sv_.size else 0.0), noise_floor(p))
        if not np.any(keep):
            raise StopIteration
        M = Vd @ Wt[keep].T                       # directions, in relative parameter changes
        step = (U[:, keep].T @ ((p - prob.obs) / prob.std)) / sv_[keep]
        delta, se_rel = M @ step, np.sqrt((M ** 2) @ (1.0 / sv_[keep] ** 2))
        if np.all(np.abs(delta) <= step_tol * se_rel):
            raise StopIteration

    if r == 0:
        res = _Stopped(np.zeros(0), 1, "nothing to fit: the data determine no direction at "
                       "the start", 1, np.zeros(0, int))
    else:
        kw = dict(jac=jac_z, method="trf", x_scale=1.0, ftol=1e-10, xtol=1e-10, gtol=1e-12,
                  max_nfev=max_nfev)
        if full:
            kw["bounds"] = ((prob.lb - x0) / scale0, (prob.ub - x0) / scale0)
        if "callback" in inspect.signature(least_squares).parameters:
            kw["callback"] = stop_when_close
        res = least_squares(fun_z, np.zeros(r), **kw)
    x = xmap(res.x)
    if full:
        active = np.asarray(res.active_mask, int)
    else:
        active = np.where(x <= lo_in, -1, np.where(x >= hi_in, 1, 0))
    pred = prob.predict(x)
    if isinstance(pred, str):   # cannot happen for an accepted point, but say so if it does
        raise FitError(f"the model fails at the optimiser's result {pred}")
    J = prob.jac(x) * prob.std[:, None]          # unweighted d pred / d x
    Jw = J / prob.std[:, None]
    message = res.message
    if res.status == -2:
        message = (f"converged: the remaining Gauss-Newton step is below {step_tol:g} "
                   "standard errors")
    if res.status == 0:
        warnings.append(f"the optimiser stopped after {res.nfev} evaluations (max_nfev = "
                        f"{max_nfev}) before converging: the estimates may not be the "
                        "least-squares solution")

    # --- condition and covariance -----------------------------------------------------
    scale = np.array([1.0 if s.log else (abs(xi) if xi != 0.0 else s.scale)
                      for s, xi in zip(spaces, x)])
    floor = noise_floor(pred)
    s_full, V, det, thr = _directions(Jw * scale[None, :], floor, rank_rtol)
    smax = s_full.max() if n else 0.0
    null = [k for k in range(n) if not det[k]]
    condition = float(smax / s_full.min()) if s_full.min() > 0 else math.inf
    inv = np.zeros(n)
    inv[det] = 1.0 / s_full[det] ** 2
    cov_rel = (V * inv[None, :]) @ V.T
    cov_x = cov_rel * np.outer(scale, scale)

    unident: list[str] = []
    for k in null:
        v = V[:, k]
        involved = [names[j] for j in range(n) if abs(v[j]) >= NULL_COMPONENT] or \
                   [names[int(np.argmax(np.abs(v)))]]
        for nm in involved:
            if nm not in unident:
                unident.append(nm)
        what = ("a singular value of 0" if s_full[k] == 0 else
                f"singular value {s_full[k]:.3g} < {rank_rtol:g} x largest {smax:.3g}"
                if rank_rtol * smax >= floor else
                f"singular value {s_full[k]:.3g} below {floor:.3g}, the level that model "
                f"noise of {noise:.2g} ({noise_source}, relative) produces in the finite "
                "differences")
        warnings.append(
            "NOT IDENTIFIABLE: the data do not determine "
            + " and ".join(label(nm) for nm in involved)
            + f" ({what}; direction {_direction(v, names, [s.log for s in spaces])}). "
            "Along this direction the estimates stay near their starting values and the "
            "standard errors are reported as infinite: fix these parameter(s) or add data "
            "that depend on them.")

    resid_w = (prob.obs - pred) / prob.std
    chi2 = float(np.sum(resid_w ** 2))
    dof = m - n
    q_level = 0.5 * (1.0 + confidence)
    if covariance == "scaled":
        cov_x = cov_x * (chi2 / dof)
        q = float(student_t.ppf(q_level, dof))
        kind = "residual-scaled"
    else:
        q = float(norm.ppf(q_level))
        kind = "known-sigma"
    se_x = np.sqrt(np.clip(np.diag(cov_x), 0.0, None))
    for nm in unident:
        j = names.index(nm)
        se_x[j] = math.inf
        cov_x[j, :] = cov_x[:, j] = math.nan
        cov_x[j, j] = math.inf

    est, se, rse, lo, hi, st = {}, {}, {}, {}, {}, {}
    D = np.empty(n)
    _err = np.seterr(over="ignore", invalid="ignore")
    for j, s in enumerate(spaces):
        v = s.to_value(x[j])
        est[s.name], st[s.name] = v, config.get(s.name)
        if s.log:
            D[j] = v
            se[s.name] = float(v * se_x[j]) if math.isfinite(v * se_x[j]) else math.inf
            rse[s.name] = float(se_x[j])
            with np.errstate(over="ignore"):
                lo[s.name] = float(np.exp(x[j] - q * se_x[j]))
                hi[s.name] = float(np.exp(x[j] + q * se_x[j]))
        else:
            D[j] = 1.0
            se[s.name] = float(se_x[j])
            rse[s.name] = float(se_x[j] / abs(v)) if v != 0.0 else None
            lo[s.name], hi[s.name] = float(x[j] - q * se_x[j]), float(x[j] + q * se_x[j])
    cov_p = cov_x * np.outer(D, D)
    np.seterr(**_err)

    poor = [nm for nm in names if nm not in unident and rse[nm] is not None
            and rse[nm] > rse_limit]
    if poor:
        k = int(np.argmin(s_full))
        warnings.append(
            "POORLY DETERMINED: " + ", ".join(
                f"{label(nm)} (relative standard error {100 * rse[nm]:.3g} % > "
                f"{100 * rse_limit:g} %)" for nm in poor)
            + (f"; the weakest direction of the data is "
               f"{_direction(V[:, k], names, [s.log for s in spaces])} (singular value "
               f"{s_full[k]:.3g}, condition number {condition:.3g})" if n > 1 else ""))
    for j, s in enumerate(spaces):
        if active[j] != 0:
            warnings.append(f"{label(s.name)} ended at its allowed bound "
                            f"{'lower' if active[j] < 0 else 'upper'}: its interval "
                            "is not valid")
    if kind == "residual-scaled" and dof < 5:
        warnings.append(f"the residual-scaled covariance rests on {dof} degree(s) of freedom: "
                        "the intervals (Student's t) allow for it, the std.err column alone "
                        "does not; the known-sigma covariance may be the better guide")
    if dof == 0:
        warnings.append("as many data points as parameters: no residual degrees of freedom, "
                        "so the fit says nothing about model adequacy; uncertainties come "
                        "from the stated std alone")
    elif dof > 0 and _chi2_sf(chi2, dof) < 0.01:
        warnings.append(f"chi^2 = {chi2:.3g} is large for {dof} degrees of freedom "
                        f"(p = {_chi2_sf(chi2, dof):.2g}): the stated std are too small or the "
                        "model does not fit; consider covariance='scaled'")
    big = [i for i in range(m) if abs(resid_w[i]) > 3.0]
    if big:
        warnings.append("residual(s) above 3 std: " + ", ".join(
            f"{rows[i].mode} {rows[i].frequency_hz:g} Hz {rows[i].quantity} "
            f"({resid_w[i]:+.3g} std)" for i in big)
            + ": the model cannot match these data with the fitted parameters")
    if prob.n_failed:
        warnings.append(f"{prob.n_failed} model evaluation(s) failed and were rejected as "
                        f"trial points; first: {prob.failures[0]}")

    fitted = config.replace({**{nm: est[nm] for nm in names},
                             "name": f"{config.name} (fitted {', '.join(map(_short, names))})"})
    n_sims = getattr(model, "n_simulations", None)
    return FitResult(
        params=names, log_space=[s.log for s in spaces], start=st, estimates=est, stderr=se,
        rel_stderr=rse, ci_low=lo, ci_high=hi, confidence=confidence, covariance=cov_p,
        covariance_fit_space=cov_x, covariance_kind=kind, data=rows, observed=prob.obs,
        std=prob.std, predicted=pred, initial_predicted=p_start,
        residuals=prob.obs - pred, normalised_residuals=resid_w, jacobian=J,
        weighted_jacobian=Jw, singular_values=s_full, singular_vectors=V,
        condition=condition, threshold=thr, model_noise=noise,
        model_noise_source=noise_source, chi2=chi2, dof=dof, warnings=warnings, unidentifiable=unident,
        poorly_determined=poor, fitted_config=fitted, n_model_runs=prob.n_runs,
        n_failed_runs=prob.n_failed, n_simulations=n_sims, success=res.status != 0,
        message=message, failures=list(prob.failures))


# --- command line -------------------------------------------------------------------------

def add_cli_arguments(parser) -> None:
    """Options of ``pecfin fit`` (the CLI adds --preset / --config itself)."""
    parser.add_argument("--data", required=True, metavar="FILE",
                        help="measurements CSV: mode, frequency_hz, quantity, value, std "
                             "(docs/fit.md)")
    parser.add_argument("--params", default="C_D,C_L,C_M", metavar="LIST",
                        help="comma-separated fields to fit; C_D, C_L, C_M are aliases of "
                             "coefficients.drag, .lift, .yaw_damping (default: %(default)s)")
    parser.add_argument("--out", default="pecfin-fit", metavar="DIR",
                        help="output folder: fitted.toml, report.txt, fit.json, fit.png "
                             "(default: %(default)s)")
    parser.add_argument("--formulation", choices=("coupled", "paper"), default=None,
                        help="dynamics formulation (default: the config's)")
    parser.add_argument("--covariance", choices=("known", "scaled"), default="known",
                        help="'known': from the stated std (default); 'scaled': by the "
                             "residual variance (needs more points than parameters)")
    parser.add_argument("--diff-step", type=float, default=DIFF_STEP, metavar="H",
                        help="finite-difference step in the fit variables (default: "
                             "%(default)g, 1 %% of log-space parameters)")
    parser.add_argument("--model-noise", type=float, default=None, metavar="REL",
                        help="relative noise of the simulated metrics, for the "
                             "identifiability threshold (default: measured by one extra run)")
    parser.add_argument("--max-evals", type=int, default=30, metavar="N",
                        help="most model evaluations by the optimiser, Jacobians not "
                             "counted (default: %(default)s)")


def cli_main(args, config: Config) -> int:
    """Run ``pecfin fit``: print the report, write the outputs. 0 on success, 1 if the fit
    failed, 2 for bad input."""
    def progress(msg):
        print(msg, file=sys.stderr, flush=True)
    try:
        rows = load_data(args.data)
        res = fit(config, rows, args.params, formulation=getattr(args, "formulation", None),
                  covariance=getattr(args, "covariance", "known"),
                  diff_step=getattr(args, "diff_step", DIFF_STEP),
                  max_nfev=getattr(args, "max_evals", 30),
                  model_noise=getattr(args, "model_noise", None), progress=progress)
    except ConfigError as exc:
        print(f"pecfin fit: error: {exc}", file=sys.stderr)
        return 2
    except PecfinError as exc:
        print(f"pecfin fit: failed: {exc}", file=sys.stderr)
        return 1
    out = Path(getattr(args, "out", None) or "pecfin-fit")
    out.mkdir(parents=True, exist_ok=True)
    text = res.report()
    print(text)
    (out / "report.txt").write_text(text, encoding="utf-8")
    res.fitted_config.save(out / "fitted.toml")
    with open(out / "fit.json", "w", encoding="utf-8") as fh:
        json.dump(res.to_dict(), fh, indent=2)
    res.plot(out / "fit.png")
    print(f"wrote {out / 'fitted.toml'}, {out / 'report.txt'}, {out / 'fit.json'}, "
          f"{out / 'fit.png'}")
    return 0
