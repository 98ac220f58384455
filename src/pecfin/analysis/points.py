"""Steady metrics of one configuration or of many: ``run_point`` and ``run_batch``.

Both simulate from rest and extend the run until the metrics of its mode are steady
(:mod:`pecfin.solve.metrics`), one configuration through :func:`pecfin.simulate`, many
through the compiled batch kernel (:mod:`pecfin.solve.batch`).
"""
from __future__ import annotations

import numpy as np

from pecfin.model.build import build_model
from pecfin.model.config import Config
from pecfin.solve.batch import integrate_cycles
from pecfin.solve.metrics import summary
from pecfin.solve.result import SimulationResult, concatenate
from pecfin.solve.simulate import simulate


def run_point(config: Config, mode: str, frequency: float, formulation: str | None = None,
              *, min_cycles: int = 15, max_cycles: int = 120, **kw):
    """Steady metrics of one experiment and the run behind them: ``(metrics, result)``.

    Starts with ``min_cycles`` stroke cycles (at least 60 s) and extends the same run by as
    much again until the metrics are steady or ``max_cycles`` is reached; the notes of
    ``metrics`` then say what did not settle. Extra keywords go to :func:`simulate`.
    """
    cfg = config.replace({"actuation.mode": mode, "actuation.frequency": frequency,
                          **({"simulation.formulation": formulation} if formulation else {})})
    cycle = (1.0 + cfg.actuation.recovery_ratio) / (2.0 * frequency)
    chunk = max(60.0, min_cycles * cycle)
    res = simulate(cfg, duration=chunk, **kw)
    while True:
        m = summary(res)
        if not m["notes"] or res.t[-1] >= max_cycles * cycle - 1e-9:
            return m, res
        more = simulate(cfg, duration=min(chunk, max_cycles * cycle - res.t[-1]),
                        state0=res.state[-1], t0=res.t[-1], **kw)
        res = concatenate(res, more)


def run_batch(configs, *, duration=None, chunk: int = 256, until_steady: bool = True,
              min_cycles: int = 15, max_cycles: int = 120, output_rate=None) -> list[dict]:
    """Steady metrics of many configurations (each with its own mode and frequency).

    Like :func:`pecfin.studies.experiments.run_point` for each: from rest, ``max(60 s, min_cycles)``
    cycles, extended by the same again while the metrics are not steady (``until_steady``),
    up to ``max_cycles``. With ``duration`` every run has that fixed length. Only the cycle
    starts are kept, unless ``output_rate`` [Hz] asks for a grid (then forward runs also get
    ``time_to_0_5m_s``, as single runs do). Returns one metrics dict per config, in order
    (``error`` set where the run failed).
    """
    configs = list(configs)
    out: list[dict | None] = [None] * len(configs)
    for start in range(0, len(configs), chunk):
        idx = list(range(start, min(start + chunk, len(configs))))
        models = [build_model(configs[i]) for i in idx]
        groups: dict[tuple, list[int]] = {}
        for j, m in enumerate(models):
            s = m.config.simulation             # one tolerance set per kernel call
            groups.setdefault((m.layout, s.rtol, s.atol, s.fin_rate_scale), []).append(j)
        for members in groups.values():
            ms = [models[j] for j in members]
            for j, met in zip(members, _run_group(ms, duration, until_steady, min_cycles,
                                                  max_cycles, output_rate)):
                out[idx[j]] = met
    return out


def _run_group(models, duration, until_steady, min_cycles, max_cycles, output_rate):
    chunks = [duration if duration is not None else max(60.0, min_cycles * m.cycle)
              for m in models]
    res = integrate_cycles(models, chunks, output_rate=output_rate)
    done = [None] * len(models)
    hist = [(t, s) for t, s, _ in res]
    status = [st for _, _, st in res]
    while True:
        again = []
        for i, m in enumerate(models):
            if done[i] is not None:
                continue
            t, s = hist[i]
            if status[i] != 0 or not np.all(np.isfinite(s)):
                done[i] = {"error": f"simulation failed (solver status {status[i]})", "notes": []}
                continue
            r = SimulationResult(t=t, state=s, model=m, wall_s=0.0, solver="radau5")
            met = summary(r)
            if not output_rate:
                met.pop("time_to_0_5m_s", None)        # needs more than the cycle starts
            if met["notes"] and until_steady and duration is None \
                    and t[-1] < max_cycles * m.cycle - 1e-9:
                again.append(i)
            else:
                done[i] = met
        if not again:
            return done
        more = integrate_cycles([models[i] for i in again],
                                [min(chunks[i], max_cycles * models[i].cycle - hist[i][0][-1])
                                 for i in again],
                                states0=[hist[i][1][-1] for i in again],
                                t0s=[hist[i][0][-1] for i in again], output_rate=output_rate)
        for i, (t, s, st) in zip(again, more):
            hist[i] = (np.concatenate([hist[i][0], t[1:]]), np.vstack([hist[i][1], s[1:]]))
            status[i] = st


def configs_for(base: Config, mode: str, frequencies, formulation=None) -> list[Config]:
    """The config of each frequency, for one mode (and formulation)."""
    extra = {"simulation.formulation": formulation} if formulation else {}
    return [base.replace({"actuation.mode": mode, "actuation.frequency": float(f), **extra})
            for f in frequencies]
