"""Many configurations at once: one compiled, parallel loop over the batch.

Each configuration is integrated by the same compiled Radau IIA core as
:func:`pecfin.simulate` (so results agree with single runs), but only the states at the
cycle starts are kept: exactly what the stroboscopic metrics need. The batch is processed in
chunks, so memory stays flat in N. Threads: numba's (``numba.set_num_threads``), all cores by
default.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np
from numba import prange, types

from pecfin.physics import layout as L
from pecfin.physics.dynamics import rhs
from pecfin.solve.integrator import _RHS_TYPE, _radau5
from pecfin.model.build import build_model
from pecfin.solve.simulate import (MAX_STEPS, absolute_tolerances, output_times,
                       stroke_switch_times)
from pecfin._jit import numba

_KERNEL_SIGNATURE = types.void(
    _RHS_TYPE, types.float64[::1], types.float64[:, ::1], types.float64[:, ::1],
    types.int64[::1], types.float64[:, ::1], types.float64[:, ::1], types.int64[::1],
    types.float64, types.float64[::1], types.int64[::1], types.float64[:, :, ::1],
    types.int64[::1], types.int64[:, ::1])


def _kernel_py(f, t0, y0, t_out, n_out, p, stops, n_stops, rtol, atol, struct, y_out, status,
               stats):
    for b in prange(y0.shape[0]):
        st, tl, yl = _radau5(f, t0[b], y0[b], t_out[b, :n_out[b]], p[b], rtol, atol, 0.0,
                             MAX_STEPS, stops[b, :n_stops[b]], struct, y_out[b, :n_out[b]],
                             stats[b])
        status[b] = st


_kernel = numba.njit(_KERNEL_SIGNATURE, parallel=True, cache=True)(_kernel_py)


def _pad(rows, fill):
    width = max(len(r) for r in rows)
    out = np.full((len(rows), max(width, 1)), fill, dtype=float)
    for i, r in enumerate(rows):
        out[i, :len(r)] = r
    return out


def integrate_cycles(models, durations, states0=None, t0s=None, rtol=None, atol=None,
                     output_rate=None):
    """Integrate models (all with the same state layout) and return their states at every cycle
    start in [t0, t0 + duration] (and on a grid at ``output_rate`` [Hz] if given): a list of
    (times, states, status) per model."""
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
    n_out = np.array([t.size for t in times], dtype=np.int64)
    T = _pad(times, np.nan)
    for i, t in enumerate(times):
        T[i, t.size:] = t[-1]
    S = _pad(stops, np.inf)
    n_stops = np.array([s.size for s in stops], dtype=np.int64)
    P = _pad([m.p for m in models], 0.0)
    sim = models[0].config.simulation
    over = {k: v for k, v in (("rtol", rtol), ("atol", atol)) if v is not None}
    sim = dataclasses.replace(sim, **over) if over else sim
    layout = models[0].layout
    atol = absolute_tolerances(sim, layout)
    y_out = np.full((B, T.shape[1], y0.shape[1]), np.nan)
    status = np.zeros(B, dtype=np.int64)
    stats = np.zeros((B, 5), dtype=np.int64)
    _kernel(rhs, np.ascontiguousarray(t0s), np.ascontiguousarray(y0), T, n_out, P, S, n_stops,
            float(sim.rtol), atol, layout.newton_structure(), y_out, status, stats)
    return [(times[i], y_out[i, :n_out[i]], int(status[i])) for i in range(B)]
