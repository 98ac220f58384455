"""The least-squares problem over the fit variables: weighted residuals, a cached
finite-difference Jacobian, the model's noise and the directions the data determine."""
from __future__ import annotations

import math

import numpy as np

from pecfin.errors import ConfigError, PecfinError, SimulationError
from pecfin.model.config import Config
from pecfin.studies.fit.model import ModelEvaluationError
from pecfin.studies.fit.params import label, short

#: relative step of the one extra evaluation that measures the model's noise
NOISE_PROBE = 1e-7


class FitError(PecfinError):
    """The fit could not be carried out (e.g. the model fails at the starting values)."""


def measure_noise(prob, x0, p0, J0, scale0):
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


def singular_directions(Jr, floor, rank_rtol):
    """SVD of the weighted Jacobian per relative change (m x n): singular values padded to
    n, right singular vectors (columns), which are determined (above max(rank_rtol x largest,
    floor)), and that threshold."""
    n = Jr.shape[1]
    _, sv, Vt = np.linalg.svd(Jr, full_matrices=True)
    s = np.zeros(n)
    s[:sv.size] = sv
    thr = max(rank_rtol * (s.max() if n else 0.0), floor)
    return s, Vt.T, s > thr, thr


class Problem:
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
        vals = ", ".join(f"{short(s.name)} = {s.to_value(xi):.6g}"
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
