"""Steady metrics of one configuration or of many: ``run_point`` and ``run_batch``.

Both simulate from rest and extend the run until the metrics of its mode are steady
(:mod:`pecfin.solve.steady`), one configuration through :func:`pecfin.simulate`, many
through the compiled batch kernel (:mod:`pecfin.solve.batch`).
"""
from __future__ import annotations

import re
import time

import numpy as np

from pecfin.errors import Interrupted, SimulationError
from pecfin.model.build import build_model
from pecfin.model.config import Config
from pecfin.solve.batch import integrate_cycles
from pecfin.solve.metrics import summary
from pecfin.solve.result import SimulationResult, concatenate
from pecfin.solve.simulate import STATUS_CAUSES, simulate
from pecfin.solve import steady


def run_point(config: Config, mode: str, frequency: float, formulation: str | None = None,
              *, min_cycles: int = 15, max_cycles: int = 120, **kw):
    """Steady metrics of one experiment and the run behind them: ``(metrics, result)``.

    Runs until steady (:mod:`pecfin.solve.steady`): ``min_cycles`` stroke cycles (at least
    60 s), extended by as much again until the metrics are steady or ``max_cycles`` is
    reached; the notes of ``metrics`` then say what did not settle. The whole point may take
    ``simulation.point_max_wall`` seconds of wall time (or ``max_wall`` if given), else it
    ends with a SimulationError saying why it is slow. Extra keywords go to
    :func:`pecfin.simulate`.
    """
    cfg = config.replace({"actuation.mode": mode, "actuation.frequency": frequency,
                          **({"simulation.formulation": formulation} if formulation else {})})
    cycle = (1.0 + cfg.actuation.recovery_ratio) / (2.0 * frequency)
    given = kw.pop("max_wall", None)
    budget, budget_name = ((given, "max_wall") if given is not None else
                           (cfg.simulation.point_max_wall, "simulation.point_max_wall"))
    began = time.perf_counter()

    def remaining():
        return max(budget - (time.perf_counter() - began), 1e-3)

    def start(durations):
        return [simulate(cfg, duration=durations[0], max_wall=remaining(), **kw)]

    def extend(_, durations, results):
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


def run_batch(configs, *, duration=None, chunk: int = 256, until_steady: bool = True,
              min_cycles: int = 15, max_cycles: int = 120, output_rate=None) -> list[dict]:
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
    out: list[dict | None] = [None] * len(configs)
    try:
        for begin in range(0, len(configs), chunk):
            idx = list(range(begin, min(begin + chunk, len(configs))))
            models = [build_model(configs[i]) for i in idx]
            groups: dict[tuple, list[int]] = {}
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
    return out


class _CycleRun(SimulationResult):
    """A batch run's states (at the cycle starts, or on a grid) and the solver's status."""
    status: int = 0
    cause: str | None = None


def _run_group(models, policy, output_rate):
    def runs(ms, results):
        return [_result(m, r.t, r.states, r.status, r.cause) for m, r in zip(ms, results)]

    def start(durations):
        return runs(models, integrate_cycles(models, durations, output_rate=output_rate))

    def extend(idx, durations, prev):
        ms = [models[i] for i in idx]
        more = integrate_cycles(ms, durations, states0=[r.state[-1] for r in prev],
                                t0s=[r.t[-1] for r in prev], output_rate=output_rate)
        return [_result(m, np.concatenate([r.t, c.t[1:]]), np.vstack([r.state, c.states[1:]]),
                        c.status, c.cause) for m, r, c in zip(ms, prev, more)]

    def measure(_, r):
        if r.status != 0 or not np.all(np.isfinite(r.state)):
            why = r.cause or STATUS_CAUSES.get(r.status, f"solver status {r.status}")
            return {"error": f"simulation failed: {why}", "notes": []}
        met = summary(r)
        if not output_rate:
            met.pop("time_to_0_5m_s", None)        # needs more than the cycle starts
        return met

    metrics, _ = steady.until_steady([m.cycle for m in models], start, extend, measure, policy)
    return metrics


def _result(model, t, state, status, cause=None):
    r = _CycleRun(t=t, state=state, model=model, wall_s=0.0, solver="radau5")
    r.status, r.cause = int(status), cause
    return r


def configs_for(base: Config, mode: str, frequencies, formulation=None) -> list[Config]:
    """The config of each frequency, for one mode (and formulation)."""
    extra = {"simulation.formulation": formulation} if formulation else {}
    return [base.replace({"actuation.mode": mode, "actuation.frequency": float(f), **extra})
            for f in frequencies]
