"""Steady metrics of one configuration or of many: ``run_point`` and ``run_batch``.

Both simulate from rest and extend the run until the metrics of its mode are steady
(:mod:`pecfin.solve.steady`), one configuration through :func:`pecfin.simulate`, many
through the compiled batch kernel (:mod:`pecfin.solve.batch`).
"""
from __future__ import annotations

import re
import time
from typing import Any, Iterable, Sequence, cast

import numpy as np

from pecfin.errors import Interrupted, SimulationError
from pecfin.model.build import Model, build_model
from pecfin.model.config import Config
from pecfin.model.docfields import fill_fields
from pecfin.solve.batch import integrate_cycles
from pecfin.solve.metrics import summary
from pecfin.solve.result import SimulationResult, concatenate
from pecfin.solve.simulate import STATUS_CAUSES, simulate
from pecfin.solve import steady


@fill_fields
def run_point(config: Config, mode: str, frequency: float, formulation: str | None = None,
              *, min_cycles: int = 15, max_cycles: int = 120,
              **kw: Any) -> tuple[dict[str, Any], SimulationResult]:
    """Steady metrics of one experiment, and the run behind them: simulate from rest until
    the metrics of ``mode`` are steady (docs/model.md §8, :mod:`pecfin.solve.steady`).

    Runs ``min_cycles`` stroke cycles (at least 60 s), extended by as much again until the
    metrics are steady or ``max_cycles`` is reached; the notes of ``metrics`` then say what
    did not settle. The whole point may take ``simulation.point_max_wall`` seconds of wall
    time (or ``max_wall`` if given), else it ends with a SimulationError saying why it is
    slow.

    Parameters
    ----------
    config : Config
        The robot.
    mode : str
        {field:actuation.mode}
    frequency : float
        {field:actuation.frequency}
    formulation : str, optional
        {field:simulation.formulation} Default: the config's.
    min_cycles : int, default 15
        Stroke cycles of the first run (at least 60 s of simulated time).
    max_cycles : int, default 120
        Most stroke cycles before giving up on steadiness.
    **kw
        Further keywords of :func:`pecfin.simulate` (``rtol``, ``profile``, ...);
        ``max_wall`` [s] is the budget of the whole point.

    Returns
    -------
    metrics : dict
        As :meth:`SimulationResult.metrics <pecfin.solve.result.SimulationResult.metrics>`.
    result : SimulationResult
        The whole run, every extension joined.

    Raises
    ------
    ConfigError, SimulationError
        As :func:`pecfin.simulate`; SimulationError also when the point's wall-time budget
        is used up.

    Examples
    --------
    >>> import pecfin
    >>> metrics, res = pecfin.run_point(pecfin.preset(), "turn-left", 1.5)  # doctest: +SKIP
    >>> metrics["turn_period_s"], metrics["turn_radius_m"]  # doctest: +SKIP
    """
    cfg = config.replace({"actuation.mode": mode, "actuation.frequency": frequency,
                          **({"simulation.formulation": formulation} if formulation else {})})
    cycle = (1.0 + cfg.actuation.recovery_ratio) / (2.0 * frequency)
    given = kw.pop("max_wall", None)
    budget, budget_name = ((given, "max_wall") if given is not None else
                           (cfg.simulation.point_max_wall, "simulation.point_max_wall"))
    began = time.perf_counter()

    def remaining() -> float:
        return max(budget - (time.perf_counter() - began), 1e-3)

    def start(durations: Sequence[float]) -> list[SimulationResult]:
        return [simulate(cfg, duration=durations[0], max_wall=remaining(), **kw)]

    def extend(_: Any, durations: Sequence[float],
               results: list[SimulationResult]) -> list[SimulationResult]:
        res = results[0]
        more = simulate(cfg, duration=durations[0], state0=res.state[-1], t0=res.t[-1],
                        max_wall=remaining(), **kw)
        return [concatenate(res, more)]

    try:
        metrics, results = steady.until_steady([cycle], start, extend, lambda i, r: summary(r),
                                               steady.SteadyPolicy(min_cycles, max_cycles))
    except SimulationError as exc:
        if exc.cause is None or not exc.cause.startswith("wall-time budget max_wall"):
            raise
        cause = re.sub(r"max_wall = \S+ s", f"{budget_name} = {budget:g} s (the whole point)",
                       exc.cause, count=1)
        raise SimulationError(str(exc).replace(exc.cause, cause), t=exc.t, state=exc.state,
                              cause=cause) from None
    return metrics[0], results[0]


@fill_fields
def run_batch(configs: Iterable[Config], *, duration: float | None = None, chunk: int = 256,
              until_steady: bool = True, min_cycles: int = 15, max_cycles: int = 120,
              output_rate: float | None = None) -> list[dict[str, Any]]:
    """Steady metrics of many configurations, each with its own mode and frequency, in one
    compiled parallel batch (all cores; :mod:`pecfin.solve.batch`).

    Like :func:`run_point` for each: from rest, ``max(60 s, min_cycles)`` cycles, extended by
    the same again while the metrics are not steady, up to ``max_cycles``. Only the states
    at the cycle starts are kept, so memory stays flat in the number of configurations.
    Each run may use ``simulation.point_max_wall`` seconds of one core.

    Parameters
    ----------
    configs : iterable of Config
        The configurations (mode and frequency from their ``actuation`` section).
    duration : float, optional
        {field:simulation.duration} Every run then has this fixed length (not until steady).
    chunk : int, default 256
        Configurations integrated per batch call (bounds the memory).
    until_steady : bool, default True
        Extend the runs whose metrics are not steady yet; False: one run of ``min_cycles``.
    min_cycles : int, default 15
        Stroke cycles of the first run (at least 60 s).
    max_cycles : int, default 120
        Most stroke cycles before giving up on steadiness.
    output_rate : float, optional
        {field:simulation.output_rate} Keeps a grid as well as the cycle starts, so forward
        runs also get ``time_to_0_5m_s``. None: the cycle starts only.

    Returns
    -------
    list of dict
        One metrics dict per config, in order (as :func:`run_point`'s, without
        ``time_to_0_5m_s`` unless ``output_rate``); where a run failed, ``error`` says why.

    Raises
    ------
    Interrupted
        On Ctrl-C, with the metrics finished by then in ``.partial`` (None for the rest).

    Examples
    --------
    >>> import pecfin
    >>> from pecfin.analysis.points import configs_for
    >>> cfgs = configs_for(pecfin.preset(), "forward", [1.0, 2.0])
    >>> [m["speed_m_s"] for m in pecfin.run_batch(cfgs)]  # doctest: +SKIP
    """
    configs = list(configs)
    policy = steady.SteadyPolicy(min_cycles, max_cycles if until_steady else 0,
                                 duration=duration)
    out: list[dict[str, Any] | None] = [None] * len(configs)
    try:
        for begin in range(0, len(configs), chunk):
            idx = list(range(begin, min(begin + chunk, len(configs))))
            models = [build_model(configs[i]) for i in idx]
            groups: dict[tuple[Any, ...], list[int]] = {}
            for j, m in enumerate(models):
                s = m.config.simulation             # one tolerance set per kernel call
                groups.setdefault((m.layout, s.rtol, s.atol, s.fin_rate_scale), []).append(j)
            for members in groups.values():
                ms = [models[j] for j in members]
                for j, met in zip(members, _run_group(ms, policy, output_rate)):
                    out[idx[j]] = met
    except KeyboardInterrupt:
        done = sum(m is not None for m in out)
        raise Interrupted(f"run_batch interrupted: {done} of {len(out)} configurations "
                          f"finished (in .partial)", partial=out) from None
    return cast("list[dict[str, Any]]", out)          # every entry was filled


class _CycleRun(SimulationResult):
    """A batch run's states (at the cycle starts, or on a grid) and the solver's status."""
    status: int = 0
    cause: str | None = None


def _run_group(models: list[Model], policy: steady.SteadyPolicy,
               output_rate: float | None) -> list[dict[str, Any]]:
    def runs(ms: list[Model], results: list[Any]) -> list[_CycleRun]:
        return [_result(m, r.t, r.states, r.status, r.cause) for m, r in zip(ms, results)]

    def start(durations: Sequence[float]) -> list[_CycleRun]:
        return runs(models, integrate_cycles(models, durations, output_rate=output_rate))

    def extend(idx: Sequence[int], durations: Sequence[float],
               prev: list[_CycleRun]) -> list[_CycleRun]:
        ms = [models[i] for i in idx]
        more = integrate_cycles(ms, durations, states0=[r.state[-1] for r in prev],
                                t0s=[r.t[-1] for r in prev], output_rate=output_rate)
        return [_result(m, np.concatenate([r.t, c.t[1:]]), np.vstack([r.state, c.states[1:]]),
                        c.status, c.cause) for m, r, c in zip(ms, prev, more)]

    def measure(_: Any, r: _CycleRun) -> dict[str, Any]:
        if r.status != 0 or not np.all(np.isfinite(r.state)):
            why = r.cause or STATUS_CAUSES.get(r.status, f"solver status {r.status}")
            return {"error": f"simulation failed: {why}", "notes": []}
        met = summary(r)
        if not output_rate:
            met.pop("time_to_0_5m_s", None)        # needs more than the cycle starts
        return met

    metrics, _ = steady.until_steady([m.cycle for m in models], start, extend, measure, policy)
    return cast("list[dict[str, Any]]", metrics)


def _result(model: Model, t: np.ndarray, state: np.ndarray, status: int,
            cause: str | None = None) -> _CycleRun:
    r = _CycleRun(t=t, state=state, model=model, wall_s=0.0, solver="radau5")
    r.status, r.cause = int(status), cause
    return r


@fill_fields
def configs_for(base: Config, mode: str, frequencies: Iterable[float],
                formulation: str | None = None) -> list[Config]:
    """One config per frequency, for one mode (and formulation): the inputs of
    :func:`run_batch` for a frequency scan.

    Parameters
    ----------
    base : Config
        The robot.
    mode : str
        {field:actuation.mode}
    frequencies : iterable of float
        Power-stroke frequencies [Hz], each set as ``actuation.frequency``.
    formulation : str, optional
        {field:simulation.formulation} Default: the base config's.

    Returns
    -------
    list of Config
    """
    extra = {"simulation.formulation": formulation} if formulation else {}
    return [base.replace({"actuation.mode": mode, "actuation.frequency": float(f), **extra})
            for f in frequencies]
