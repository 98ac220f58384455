"""Steady metrics of one configuration or of many: ``run_point`` and ``run_batch``.

Both simulate from rest and extend the run until the metrics of its mode are steady
(:mod:`pecfin.solve.steady`), one configuration through :func:`pecfin.simulate`, many
through the compiled batch kernel (:mod:`pecfin.solve.batch`).
"""
from __future__ import annotations

from typing import Any, Iterable, Sequence, cast

import numpy as np

from pecfin.model.build import Model, build_model
from pecfin.model.config import Config
from pecfin.solve.batch import integrate_cycles
from pecfin.solve.metrics import summary
from pecfin.solve.result import SimulationResult, concatenate
from pecfin.solve.simulate import simulate
from pecfin.solve import steady


def run_point(config: Config, mode: str, frequency: float, formulation: str | None = None,
              *, min_cycles: int = 15, max_cycles: int = 120,
              **kw: Any) -> tuple[dict[str, Any], SimulationResult]:
    """Steady metrics of one experiment and the run behind them: ``(metrics, result)``.

    Runs until steady (:mod:`pecfin.solve.steady`): ``min_cycles`` stroke cycles (at least
    60 s), extended by as much again until the metrics are steady or ``max_cycles`` is
    reached; the notes of ``metrics`` then say what did not settle. Extra keywords go to
    :func:`pecfin.simulate`.
    """
    cfg = config.replace({"actuation.mode": mode, "actuation.frequency": frequency,
                          **({"simulation.formulation": formulation} if formulation else {})})
    cycle = (1.0 + cfg.actuation.recovery_ratio) / (2.0 * frequency)

    def start(durations: Sequence[float]) -> list[SimulationResult]:
        return [simulate(cfg, duration=durations[0], **kw)]

    def extend(_: Any, durations: Sequence[float],
               results: list[SimulationResult]) -> list[SimulationResult]:
        res = results[0]
        more = simulate(cfg, duration=durations[0], state0=res.state[-1], t0=res.t[-1], **kw)
        return [concatenate(res, more)]

    metrics, results = steady.until_steady([cycle], start, extend, lambda i, r: summary(r),
                                           steady.SteadyPolicy(min_cycles, max_cycles))
    return metrics[0], results[0]


def run_batch(configs: Iterable[Config], *, duration: float | None = None, chunk: int = 256,
              until_steady: bool = True, min_cycles: int = 15, max_cycles: int = 120,
              output_rate: float | None = None) -> list[dict[str, Any]]:
    """Steady metrics of many configurations (each with its own mode and frequency).

    Like :func:`run_point` for each, through the compiled batch kernel: from rest,
    ``max(60 s, min_cycles)`` cycles, extended by the same again while the metrics are not
    steady (``until_steady``), up to ``max_cycles``. With ``duration`` every run has that
    fixed length. Only the cycle starts are kept, unless ``output_rate`` [Hz] asks for a grid
    (then forward runs also get ``time_to_0_5m_s``, as single runs do). Returns one metrics
    dict per config, in order (``error`` set where the run failed).
    """
    configs = list(configs)
    policy = steady.SteadyPolicy(min_cycles, max_cycles if until_steady else 0,
                                 duration=duration)
    out: list[dict[str, Any] | None] = [None] * len(configs)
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
    return cast("list[dict[str, Any]]", out)          # every entry was filled


class _CycleRun(SimulationResult):
    """A batch run's states (at the cycle starts, or on a grid) and the solver's status."""
    status: int = 0


def _run_group(models: list[Model], policy: steady.SteadyPolicy,
               output_rate: float | None) -> list[dict[str, Any]]:
    def runs(ms: list[Model], results: list[Any]) -> list[_CycleRun]:
        return [_result(m, t, s, st) for m, (t, s, st) in zip(ms, results)]

    def start(durations: Sequence[float]) -> list[_CycleRun]:
        return runs(models, integrate_cycles(models, durations, output_rate=output_rate))

    def extend(idx: Sequence[int], durations: Sequence[float],
               prev: list[_CycleRun]) -> list[_CycleRun]:
        ms = [models[i] for i in idx]
        more = integrate_cycles(ms, durations, states0=[r.state[-1] for r in prev],
                                t0s=[r.t[-1] for r in prev], output_rate=output_rate)
        return [_result(m, np.concatenate([r.t, t[1:]]), np.vstack([r.state, s[1:]]), st)
                for m, r, (t, s, st) in zip(ms, prev, more)]

    def measure(_: Any, r: _CycleRun) -> dict[str, Any]:
        if r.status != 0 or not np.all(np.isfinite(r.state)):
            return {"error": f"simulation failed (solver status {r.status})", "notes": []}
        met = summary(r)
        if not output_rate:
            met.pop("time_to_0_5m_s", None)        # needs more than the cycle starts
        return met

    metrics, _ = steady.until_steady([m.cycle for m in models], start, extend, measure, policy)
    return cast("list[dict[str, Any]]", metrics)


def _result(model: Model, t: np.ndarray, state: np.ndarray, status: int) -> _CycleRun:
    r = _CycleRun(t=t, state=state, model=model, wall_s=0.0, solver="radau5")
    r.status = int(status)
    return r


def configs_for(base: Config, mode: str, frequencies: Iterable[float],
                formulation: str | None = None) -> list[Config]:
    """The config of each frequency, for one mode (and formulation)."""
    extra = {"simulation.formulation": formulation} if formulation else {}
    return [base.replace({"actuation.mode": mode, "actuation.frequency": float(f), **extra})
            for f in frequencies]
