"""Many configurations at once: the integrator's parallel batch over them.

Each configuration is integrated by :class:`pecfin.solve.radau.BatchIntegrator` (what
:func:`~pecfin.solve.radau.solve_batch` runs), the same compiled Radau IIA core as
:func:`pecfin.simulate` (so results agree with single runs), but only the states at the cycle
starts are kept: exactly what the stroboscopic metrics need. The batch advances in chunks of
about CHUNK_WALL seconds, returning to Python in between, so Ctrl-C stops it within a second. The caller
(:func:`pecfin.analysis.points.run_batch`) processes the batch in chunks, so memory stays flat
in N. Threads: numba's (``numba.set_num_threads``), all cores by default.
"""
from __future__ import annotations

import dataclasses
import math
import time
from typing import NamedTuple, Sequence

import numba
import numpy as np

from pecfin.model.build import Model
from pecfin.physics.dynamics import rhs
from pecfin.solve.radau import BatchIntegrator
from pecfin.solve.radau.workspace import RUNNING
from pecfin.solve.radau.integrator import first_chunk, next_chunk
from pecfin.solve.simulate import (MAX_STEPS, absolute_tolerances, output_times,
                                   stroke_switch_times)


class CycleRun(NamedTuple):
    """One model's run in a batch: output times [s], states there, the solver's status and,
    if the run was stopped for using up its wall-time budget, why (else None)."""
    t: np.ndarray
    states: np.ndarray
    status: int
    cause: str | None = None


def integrate_cycles(models: Sequence[Model], durations: Sequence[float],
                     states0: Sequence[np.ndarray] | None = None,
                     t0s: Sequence[float] | None = None, rtol: float | None = None,
                     atol: float | None = None, output_rate: float | None = None,
                     ) -> list[CycleRun]:
    """Integrate models (all with the same state layout) and return their states at every cycle
    start in [t0, t0 + duration] (and on a grid at ``output_rate`` [Hz] if given).

    Each run may use ``simulation.point_max_wall`` seconds of one core (its share of every
    chunk's wall time while it runs); a run over budget is stopped and the others go on."""
    B = len(models)
    t0s = np.zeros(B) if t0s is None else np.asarray(t0s, float)
    y0 = np.array([m.initial_state() if states0 is None else states0[i]
                   for i, m in enumerate(models)], dtype=float)
    times, stops = [], []
    for m, t0, d in zip(models, t0s, durations):
        tc = m.cycle
        if output_rate:
            times.append(output_times(t0, d, output_rate, tc))
            stops.append(stroke_switch_times(m, t0, t0 + d))
            continue
        k = np.arange(math.ceil(t0 / tc - 1e-9), math.floor((t0 + d) / tc + 1e-9) + 1)
        t = np.union1d(k * tc, [t0, t0 + d])
        times.append(t[(t >= t0) & (t <= t0 + d)])
        stops.append(stroke_switch_times(m, t0, t0 + d))
    sim = models[0].config.simulation
    over = {k: v for k, v in (("rtol", rtol), ("atol", atol)) if v is not None}
    sim = dataclasses.replace(sim, **over) if over else sim
    layout = models[0].layout
    atol = absolute_tolerances(sim, layout)
    run = BatchIntegrator(rhs, t0s, y0, times, [m.p for m in models], float(sim.rtol), atol,
                          0.0, MAX_STEPS, stops,
                          layout.newton_structure(any(m.has_current for m in models)))
    # the problems share the threads: a first chunk of about a single run's
    threads = numba.get_num_threads()
    steps = max(1, first_chunk(y0.shape[1]) * threads // B)
    used = np.zeros(B)          # core-seconds each run has had, and may have:
    budget = np.array([m.config.simulation.point_max_wall for m in models])
    causes: list[str | None] = [None] * B
    while True:     # chunks: Python runs (signal handlers) between them
        running = run.status == RUNNING
        c0 = time.perf_counter()
        if run.advance(steps) == 0:
            break
        wall = time.perf_counter() - c0
        used[running] += wall * min(threads, running.sum()) / running.sum()
        for b in np.flatnonzero((used > budget) & (run.status == RUNNING)):
            causes[b] = _over_budget(run, b, t0s[b], durations[b], used[b], budget[b])
            run.stop(b)
        # a problem still running took all its steps: calibrate the per-problem budget
        steps = next_chunk(steps, wall)
    status, y_out = run.status, run.y_out
    return [CycleRun(t, y_out[i, :t.size], int(status[i]), causes[i])
            for i, t in enumerate(times)]


def _over_budget(run, b, t0, duration, used, budget) -> str:
    """Why run ``b`` of a batch was stopped: how far it got, and what each step costs."""
    attempts = max(int(run.stats[b, 0] + run.stats[b, 1]), 1)
    reached = float(run.t[b]) - t0
    return (f"wall-time budget simulation.point_max_wall = {budget:g} s used up at "
            f"{reached:.4g} of {duration:.4g} s simulated; step size {run.h[b]:.3g} s, "
            f"{1e3 * used / attempts:.3g} ms per step: the point would take about "
            f"{used * duration / max(reached, 1e-12):.3g} s")
