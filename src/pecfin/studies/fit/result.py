"""The outcome of a fit: estimates, uncertainties, diagnostics, and its plain-text report.

Drawing it is the app's business: :func:`pecfin.app.plotting.plot_fit`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from pecfin.model.config import Config
from pecfin.studies.fit.params import direction, label, short


def chi2_sf(x, dof):
    """P(chi^2 with ``dof`` degrees of freedom > x)."""
    from scipy.stats import chi2
    return float(chi2.sf(x, dof))


@dataclass
class FitResult:
    """Estimates, uncertainties and diagnostics of one fit (returned by
    :func:`~pecfin.studies.fit.fit`; all dicts keyed by dotted field name).

    Attributes
    ----------
    params : list of str
        The fitted fields (dotted names), in order.
    log_space : list of bool
        Per parameter: fitted as log(value) (non-negative fields with a positive start).
    start, estimates : dict of str to float
        Starting and fitted values, in the fields' units.
    stderr, rel_stderr : dict of str to float
        Standard errors (fields' units; inf where not identifiable) and relative ones.
    ci_low, ci_high : dict of str to float
        Bounds of the ``confidence`` intervals (asymmetric for log-space parameters).
    confidence : float
        Level of the intervals (0.95).
    covariance : numpy.ndarray
        (n, n), in the parameters' own units (delta method for log-space ones).
    covariance_fit_space : numpy.ndarray
        (n, n), in the fit variables (log p or p).
    covariance_kind : str
        ``"known-sigma"`` (from the stated std) or ``"scaled"`` (by chi^2 / dof).
    data : list of DataRow
        The measurements, in order.
    observed, std : numpy.ndarray
        (m,) measured values and their standard deviations (SI units of each quantity).
    predicted, initial_predicted : numpy.ndarray
        (m,) the model at the estimate and at the start.
    residuals, normalised_residuals : numpy.ndarray
        (m,) observed - predicted, and divided by std.
    jacobian : numpy.ndarray
        (m, n) d(prediction)/d(fit variable), unweighted, at the estimate.
    weighted_jacobian : numpy.ndarray
        (m, n) the Jacobian divided by std, per relative parameter change.
    singular_values, singular_vectors : numpy.ndarray
        Of the weighted Jacobian: (n,) and (n, n), columns the right singular vectors
        over ``params``.
    condition : float
        Largest over smallest singular value.
    threshold : float
        Singular values up to this count as undetermined directions.
    model_noise : float
        Relative noise of the model's outputs used for the threshold.
    model_noise_source : str
        ``"measured"`` or ``"declared"``.
    chi2 : float
        Sum of the squared normalised residuals.
    dof : int
        Residual degrees of freedom, m - n.
    warnings : list of str
        What the report warns about (too few points, poorly determined parameters, ...).
    unidentifiable, poorly_determined : list of str
        Parameters the data cannot determine, and those with ``rel_stderr`` above the limit.
    fitted_config : Config
        The base configuration with the estimates.
    n_model_runs, n_failed_runs : int
        Model evaluations, and those that failed (the optimiser rejected the trial point).
    n_simulations : int or None
        Simulations run (None for a model that does not count them).
    success : bool
        Whether the optimiser converged.
    message : str
        Why it stopped.
    failures : list of str
        The messages of the failed evaluations.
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

    def correlation(self) -> np.ndarray:
        """The parameters' correlation matrix, from ``covariance_fit_space``.

        Returns
        -------
        numpy.ndarray
            (n, n), NaN where a standard error is infinite or zero.
        """
        c = self.covariance_fit_space
        d = np.sqrt(np.diag(c))
        with np.errstate(invalid="ignore", divide="ignore"):
            r = c / np.outer(d, d)
        r[~np.isfinite(r)] = np.nan
        return r

    def report(self) -> str:
        """The fit as plain text (``pecfin fit`` prints it and writes ``report.txt``).

        Returns
        -------
        str
            Estimates with standard errors and intervals, data and residuals, the condition
            of the problem and the warnings.
        """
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
                 + (f" (p = {chi2_sf(self.chi2, self.dof):.3g})" if self.dof > 0 else ""))
        L.append("")
        sv = ", ".join(f"{s:.4g}" for s in self.singular_values)
        L.append("Condition: singular values of the weighted Jacobian (per relative parameter "
                 f"change): {sv}; condition number {self.condition:.4g}; directions with "
                 f"singular values up to {self.threshold:.3g} count as undetermined (model "
                 f"noise {self.model_noise:.2g} relative, {self.model_noise_source})")
        if n > 1:
            k = int(np.argmin(self.singular_values))
            L.append(f"Weakest direction (singular value {self.singular_values[k]:.4g}): "
                     + direction(self.singular_vectors[:, k], self.params, self.log_space))
            corr = self.correlation()
            L.append("Correlation of the fit variables:")
            for i, name in enumerate(self.params):
                L.append(f"  {short(name):<26}" + "".join(f"{c:>8.3f}" for c in corr[i]))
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
        """The fit as plain numbers, for JSON (``fit.json``).

        Returns
        -------
        dict
            The attributes above as lists, dicts and floats (None for inf or NaN).
        """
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

