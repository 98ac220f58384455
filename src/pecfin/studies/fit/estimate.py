"""The fit: weighted nonlinear least squares over the fit variables, then the covariance,
the identifiability checks and the warnings (conventions: :mod:`pecfin.studies.fit`)."""
from __future__ import annotations

import inspect
import math
import numbers
import os
from dataclasses import dataclass
from typing import Any, Callable, Sequence

import numpy as np

from pecfin.errors import ConfigError
from pecfin.model.config import Config
from pecfin.model.docfields import fill_fields
from pecfin.studies.data import DataRow, as_rows
from pecfin.studies.fit.model import PecfinModel
from pecfin.studies.fit.params import ALIASES, direction, label, parse_params, short, space_of
from pecfin.studies.fit.problem import FitError, Problem, measure_noise, singular_directions
from pecfin.studies.fit.result import FitResult, chi2_sf

#: Default limits (documented in docs/fit.md).
DIFF_STEP = 1e-2
RANK_RTOL = 1e-6
RSE_LIMIT = 0.5
STEP_TOL = 0.05
NULL_COMPONENT = 0.25
RIDGE_RTOL = 1e-6
NOISE_MARGIN = 4.0
#: the covariance choices: from the stated std, or scaled by the residual variance
COVARIANCES = ("known", "scaled")


@dataclass
class _Stopped:
    """What least_squares would return, when there is nothing to optimise."""
    x: np.ndarray
    status: int
    message: str
    nfev: int
    active_mask: np.ndarray


@fill_fields
def fit(config: Config, data: str | os.PathLike[str] | Sequence[Any],
        params: str | Sequence[str] = ("C_D", "C_L", "C_M"), *,
        formulation: str | None = None,
        model: Callable[[Config, list[DataRow]], Sequence[float]] | None = None,
        start: dict[str, float] | None = None, covariance: str = "known",
        confidence: float = 0.95, diff_step: float = DIFF_STEP, max_nfev: int = 30,
        step_tol: float = STEP_TOL, rse_limit: float = RSE_LIMIT, rank_rtol: float = RANK_RTOL,
        model_noise: float | None = None, progress: Callable[[str], None] | None = None,
        **run_kwargs: Any) -> FitResult:
    """Fit ``params`` of ``config`` to measured steady metrics by weighted nonlinear least
    squares, as the paper fitted C_D, C_L, C_M (docs/model.md §8, docs/fit.md).

    Minimises sum_i ((observed_i - model_i(p)) / std_i)^2 with scipy's ``least_squares``
    (trust-region reflective, within each field's allowed range) and reports estimates with
    standard errors, confidence intervals, residuals and the parameters the data cannot
    determine. See :mod:`pecfin.studies.fit` for the fit variables (log space for
    non-negative fields), the finite-difference step and the identifiability limits.

    Parameters
    ----------
    config : Config
        The base configuration; its values are the starting values.
    data : str, path-like or sequence
        A CSV file (columns ``mode, frequency_hz, quantity, value, std``; :func:`load_data`)
        or a sequence of :class:`DataRow` (or dicts or tuples with those columns).
    params : str or sequence of str, default ("C_D", "C_L", "C_M")
        Dotted numeric fields, or the aliases C_D, C_L, C_M (``ALIASES``); a list or a
        comma-separated string.
    formulation : str, optional
        {field:simulation.formulation} Set before fitting.
    model : callable, optional
        ``model(config, rows) -> predictions`` instead of the simulations (default:
        :class:`~pecfin.studies.fit.PecfinModel`, which runs :func:`pecfin.run_point`).
    start : dict of str to float, optional
        Starting values (name -> value) instead of the config's.
    covariance : {"known", "scaled"}, default "known"
        "known": from the stated std (the only choice with as many points as parameters);
        "scaled": by chi^2 / (m - n), with Student's t intervals.
    confidence : float, default 0.95
        Level of the intervals, in (0, 1).
    diff_step : float, default 1e-2
        Forward-difference step in the fit variables, in (0, 1).
    max_nfev : int, default 30
        Most model evaluations of the optimiser (the Jacobian's not counted).
    step_tol : float, default 0.05
        Stop when the Gauss-Newton step still to go is below this many standard errors for
        every parameter.
    rse_limit : float, default 0.5
        Relative standard error beyond which a parameter is reported POORLY DETERMINED.
    rank_rtol : float, default 1e-6
        Singular values below this times the largest mark undetermined directions.
    model_noise : float, optional
        Relative noise of the model's outputs, in [0, 1) (default: the model's ``noise``
        attribute, else measured by one extra evaluation).
    progress : callable, optional
        ``progress(message)``, called after every model evaluation.
    **run_kwargs
        Options of :func:`pecfin.run_point` for the default model (``rtol``, ...).

    Returns
    -------
    FitResult
        Estimates, uncertainties, diagnostics; ``res.report()`` as text.

    Raises
    ------
    ConfigError
        For an invalid argument (all are checked before the first model run).
    FitError
        If the model fails at the starting values.

    Examples
    --------
    >>> import pecfin
    >>> res = pecfin.fit.fit(pecfin.preset(), "examples/data/synthetic_tank.csv",
    ...                      ["C_D", "C_M"])  # doctest: +SKIP
    >>> print(res.report())  # doctest: +SKIP
    """
    from scipy.optimize import least_squares
    from scipy.stats import norm, t as student_t

    if not isinstance(config, Config):
        raise ConfigError("config", type(config).__name__, "a pecfin Config")
    if covariance not in COVARIANCES:
        raise ConfigError("covariance", covariance, "'known' (stated std) or 'scaled' "
                          "(by the residual variance)")
    if not 0.0 < confidence < 1.0:
        raise ConfigError("confidence", confidence, "a level between 0 and 1, e.g. 0.95")
    if not (isinstance(diff_step, numbers.Real) and 0.0 < diff_step < 1.0):
        raise ConfigError("diff_step", diff_step, "a relative step between 0 and 1")
    # every argument is checked before the first model run
    if isinstance(max_nfev, bool) or not isinstance(max_nfev, numbers.Integral) or max_nfev < 1:
        raise ConfigError("max_nfev", max_nfev, "a whole number of model evaluations >= 1")
    if model_noise is not None and not (isinstance(model_noise, numbers.Real)
                                        and 0.0 <= model_noise < 1.0):
        raise ConfigError("model_noise", model_noise,
                          "a relative noise level in [0, 1), or None to measure it")
    for name, value in (("step_tol", step_tol), ("rse_limit", rse_limit),
                        ("rank_rtol", rank_rtol)):
        if not (isinstance(value, numbers.Real) and 0.0 < value < math.inf):
            raise ConfigError(name, value, "a positive finite number")
    rows = as_rows(data)
    names = parse_params(params)
    if formulation is not None:
        config = config.replace({"simulation.formulation": formulation})
    if start:
        config = config.replace({ALIASES.get(k, k): v for k, v in start.items()})
    spaces = [space_of(nm, config) for nm in names]
    m, n = len(rows), len(names)
    if covariance == "scaled" and m <= n:
        raise ConfigError("covariance", "scaled", f"needs more data points ({m}) than "
                          f"parameters ({n}): use 'known'")
    if model is None:
        model = PecfinModel(None, **run_kwargs)
    elif run_kwargs:
        raise ConfigError("fit", sorted(run_kwargs), "run_point options only apply to the "
                          "default model")

    prob = Problem(config, rows, spaces, model, float(diff_step), progress)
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
        noise, noise_source = measure_noise(prob, x0, p_start, Jw0 * prob.std[:, None],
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
    s0, V0, det0, _ = singular_directions(Jw0 * scale0[None, :], noise_floor(p_start), rank_rtol)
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
    s_full, V, det, thr = singular_directions(Jw * scale[None, :], floor, rank_rtol)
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
            + f" ({what}; direction {direction(v, names, [s.log for s in spaces])}). "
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
               f"{direction(V[:, k], names, [s.log for s in spaces])} (singular value "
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
    elif dof > 0 and chi2_sf(chi2, dof) < 0.01:
        warnings.append(f"chi^2 = {chi2:.3g} is large for {dof} degrees of freedom "
                        f"(p = {chi2_sf(chi2, dof):.2g}): the stated std are too small or the "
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
                             "name": f"{config.name} (fitted {', '.join(map(short, names))})"})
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

