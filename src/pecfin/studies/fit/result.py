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

