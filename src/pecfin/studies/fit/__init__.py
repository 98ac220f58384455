"""Identify model parameters from measured steady speeds and turns (paper Sec. III-A).

The paper fitted C_D, C_L and C_M to the forward speed at 1.5 Hz and the turning periods at
1.25 and 1.5 Hz (docs/model.md §8). :func:`fit` does the same for any numeric config fields by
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
  the noise level 4 sqrt(2) noise ``|p/std|`` / diff_step) marks a direction the data do not
  determine; the parameters with ``|V_jk| >= 0.25`` in it are reported NOT IDENTIFIABLE and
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

The package: :mod:`~pecfin.studies.data` (the measurements, read and written once for every
study), :mod:`.params` (names and fit variables), :mod:`.model` (the simulations as a model),
:mod:`.problem` (residuals and Jacobian), :mod:`.estimate` (:func:`fit`) and :mod:`.result`
(:class:`FitResult`). The command line ``pecfin fit`` and the figure are in :mod:`pecfin.app`.
"""
from pecfin.studies.data import COLUMNS, DataRow, load_data, make_row, write_data
from pecfin.studies.fit.estimate import (COVARIANCES, DIFF_STEP, NOISE_MARGIN, NULL_COMPONENT,
                                         RANK_RTOL, RIDGE_RTOL, RSE_LIMIT, STEP_TOL, fit)
from pecfin.studies.fit.model import ModelEvaluationError, PecfinModel
from pecfin.studies.fit.params import ALIASES, label, parse_params
from pecfin.studies.fit.problem import NOISE_PROBE, FitError
from pecfin.studies.fit.result import FitResult

__all__ = ["fit", "FitResult", "FitError", "ModelEvaluationError", "PecfinModel", "DataRow",
           "make_row", "load_data", "write_data", "parse_params", "label", "ALIASES", "COLUMNS",
           "COVARIANCES", "DIFF_STEP", "RANK_RTOL", "RSE_LIMIT", "STEP_TOL", "NULL_COMPONENT",
           "RIDGE_RTOL", "NOISE_MARGIN", "NOISE_PROBE"]
