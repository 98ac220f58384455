"""Steady metrics of one configuration or of many: ``steady``, ``run_point`` and ``run_batch``.

By default (``simulation.steady_method = "orbit"``) the steady swimming is solved directly as
the periodic orbit of the stroke-cycle map (:mod:`pecfin.analysis.orbit`, docs/model.md §8);
where that solver does not converge, and with ``steady_method = "run"``, the run starts from
rest and is extended until the metrics of its mode are steady (:mod:`pecfin.solve.steady`),
one configuration through :func:`pecfin.simulate`, many through the compiled batch kernel
(:mod:`pecfin.solve.batch`).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pecfin.analysis.orbit import (Orbit, cycle_run, from_rest_until,
                                   orbit_tolerances, solve_orbits)
from pecfin.model.build import build_model
from pecfin.model.config import Config
from pecfin.physics.actuation import SERVO_STROKES, cycle_period
from pecfin.physics.layout import PART, part_offsets
from pecfin.solve.batch import integrate_cycles
from pecfin.solve.metrics import summary
from pecfin.solve.result import SimulationResult, concatenate
from pecfin.solve.simulate import simulate
from pecfin.solve import steady as policy

#: the distance [m] of the paper's stopwatch (docs/model.md §8)
TIMED_DISTANCE = 0.5
#: simulate() keywords the orbit solver honours (through the config); any other keyword
#: (a profile, an initial velocity, a start state, ...) asks for a run from rest
_ORBIT_KEYWORDS = {"rtol": "simulation.rtol", "atol": "simulation.atol"}


@dataclass
class SteadyState:
    """Steady swimming of one configuration (:func:`steady`).

    ``metrics``: the steady metrics (:func:`pecfin.solve.metrics.summary`'s keys and
    ``notes``); ``result``: one cycle of the orbit on the output grid, simulated when first
    asked for (or the whole run until steady);
    ``method``: 'orbit' or 'run'; ``orbit``: the solver's orbit, Floquet multipliers and
    convergence report (None if it was not tried); ``simulated_s``: simulated time in all [s].
    """
    metrics: dict
    method: str
    orbit: Orbit | None
    simulated_s: float
    _result: object = None                  # a SimulationResult, or a function making it

    @property
    def result(self) -> SimulationResult:
        """The run behind the metrics: one cycle of the orbit on the output grid (simulated
        on first use), or the run until steady."""
        if callable(self._result):
            self._result = self._result()
        return self._result

    @property
    def multipliers(self) -> np.ndarray | None:
        """Floquet multipliers of the slow (body) modes, if the orbit solver ran."""
        return None if self.orbit is None else self.orbit.multipliers

    @property
    def report(self):
        """The orbit solver's :class:`~pecfin.analysis.orbit.OrbitReport`, if it ran."""
        return None if self.orbit is None else self.orbit.report


def _periodic(model) -> bool:
    """Every part is driven by the strokes or held: the forcing repeats every cycle."""
    return model.profile is None and all(model.p[a + PART.servo] in (0, SERVO_STROKES)
                                         for a in part_offsets(model.p))


def _fallback_note(orbit: Orbit) -> str:
    return (f"orbit solver did not converge ({orbit.report.message}): run from rest until "
            "steady instead")


def steady(config: Config, mode: str | None = None, frequency: float | None = None,
           formulation: str | None = None, *, min_cycles: int = 15, max_cycles: int = 120,
           timed: bool = True, **kw) -> SteadyState:
    """Steady swimming of one experiment: metrics, orbit, Floquet multipliers, report.

    Parameters
    ----------
    config : Config
        The robot; ``simulation.steady_method`` chooses the orbit solver ('orbit') or the run
        until steady ('run'), ``simulation.steady_rtol`` the orbit solver's tolerance.
    mode, frequency, formulation : str, float [Hz], str, optional
        Override the config's ``actuation.mode``, ``actuation.frequency`` and
        ``simulation.formulation``.
    min_cycles, max_cycles : int
        The run until steady's policy (:class:`pecfin.solve.steady.SteadyPolicy`).
    timed : bool
        Forward runs also get ``time_to_0_5m_s``, which needs a run from rest to 0.5 m
        (the orbit solver starts from its end).
    **kw
        Passed to :func:`pecfin.simulate`; ``rtol`` and ``atol`` go to the orbit solver
        through the config, any other keyword means a run until steady.

    Returns
    -------
    SteadyState
    """
    over = {"actuation.mode": mode, "actuation.frequency": frequency,
            "simulation.formulation": formulation}
    cfg = config.replace({k: v for k, v in over.items() if v is not None})
    orbit_kw = {k: v for k, v in kw.items() if k in _ORBIT_KEYWORDS and v is not None}
    other = {k: v for k, v in kw.items() if k not in _ORBIT_KEYWORDS}
    cfg_o = cfg.replace({_ORBIT_KEYWORDS[k]: v for k, v in orbit_kw.items()})
    model = build_model(cfg_o)
    if cfg.simulation.steady_method == "run" or other or cfg.simulation.solver != "radau5" \
            or not _periodic(model):
        met, res = _run_point(cfg, min_cycles, max_cycles, **kw)
        return SteadyState(met, "run", None, float(res.t[-1]), res)
    rtol, atol = orbit_tolerances(cfg_o.simulation)
    t_half, start, cycles = None, [None], 0
    if timed and cfg.actuation.mode == "forward":
        times, ends = from_rest_until([model], TIMED_DISTANCE, cfg.simulation.output_rate,
                                      max_cycles)
        t_half, start = times[0], ends
        cycles = int(np.ceil(t_half / model.cycle)) + 1 if t_half else max_cycles
    orbit, = solve_orbits([model], cfg.simulation.steady_rtol, starts=start)
    simulated = (cycles + orbit.report.cycles) * model.cycle
    if not orbit.report.converged:
        met, res = _run_point(cfg, min_cycles, max_cycles, **kw)
        met["notes"] = [_fallback_note(orbit)] + list(met["notes"])
        return SteadyState(met, "run", orbit, simulated + float(res.t[-1]), res)

    def dense():
        return simulate(cfg_o, duration=model.cycle, state0=orbit.state, t0=0.0, rtol=rtol,
                        atol=atol)
    met = orbit.metrics()
    if timed and cfg.actuation.mode == "forward":
        met = {"speed_m_s": met.pop("speed_m_s"), "time_to_0_5m_s": t_half, **met}
    return SteadyState(met, "orbit", orbit, simulated, dense)


def run_point(config: Config, mode: str, frequency: float, formulation: str | None = None,
              *, min_cycles: int = 15, max_cycles: int = 120, **kw):
    """Steady metrics of one experiment and a run behind them: ``(metrics, result)``.

    Parameters
    ----------
    config : Config
        The robot (``simulation.steady_method``: 'orbit', the default, or 'run').
    mode : str
        'forward', 'turn-left' or 'turn-right'.
    frequency : float
        Power-stroke frequency [Hz].
    formulation : str, optional
        'coupled' or 'paper' (default: the config's).
    min_cycles, max_cycles : int
        The run until steady (``steady_method = "run"``, or where the orbit solver does not
        converge): ``min_cycles`` stroke cycles (at least 60 s), extended by as much again
        until the metrics are steady or ``max_cycles`` is reached; the notes of ``metrics``
        then say what did not settle.
    **kw
        Passed to :func:`pecfin.simulate` (see :func:`steady`).

    Returns
    -------
    (dict, SimulationResult)
        The metrics, and one cycle of the orbit (or the run until steady).
    """
    s = steady(config, mode, frequency, formulation, min_cycles=min_cycles,
               max_cycles=max_cycles, **kw)
    return s.metrics, s.result


def _run_point(cfg: Config, min_cycles: int, max_cycles: int, **kw):
    """Run from rest until steady (docs/model.md §8): ``(metrics, result)``."""
    cycle = cycle_period(cfg.actuation.frequency, cfg.actuation.recovery_ratio)

    def start(durations):
        return [simulate(cfg, duration=durations[0], **kw)]

    def extend(_, durations, results):
        res = results[0]
        more = simulate(cfg, duration=durations[0], state0=res.state[-1], t0=res.t[-1], **kw)
        return [concatenate(res, more)]

    metrics, results = policy.until_steady([cycle], start, extend, lambda i, r: summary(r),
                                           policy.SteadyPolicy(min_cycles, max_cycles))
    return metrics[0], results[0]


def run_batch(configs, *, duration=None, chunk: int = 256, until_steady: bool = True,
              min_cycles: int = 15, max_cycles: int = 120, output_rate=None) -> list[dict]:
    """Steady metrics of many configurations (each with its own mode and frequency).

    Parameters
    ----------
    configs : sequence of Config
        Each with its own mode, frequency and ``simulation.steady_method``.
    duration : float, optional
        Every run has this fixed length [s] from rest (no orbit solver, no extension).
    chunk : int
        Configurations built and integrated together (memory stays flat in N).
    until_steady : bool
        Run until steady: extend the runs (by ``max(60 s, min_cycles)`` cycles at a time, up
        to ``max_cycles``) while the metrics are not steady; False: one first run.
    min_cycles, max_cycles : int
        The run until steady's policy (also where the orbit solver does not converge).
    output_rate : float, optional
        Samples per second [Hz]; forward runs then also get ``time_to_0_5m_s`` (from a run
        from rest to 0.5 m), as single runs do. Without it only cycle starts are kept.

    Returns
    -------
    list of dict
        One metrics dict per config, in order (``error`` set where the run failed; the notes
        say where the orbit is unstable or the orbit solver fell back to a run).
    """
    configs = list(configs)
    pol = policy.SteadyPolicy(min_cycles, max_cycles if until_steady else 0, duration=duration)
    out: list[dict | None] = [None] * len(configs)
    for begin in range(0, len(configs), chunk):
        idx = list(range(begin, min(begin + chunk, len(configs))))
        models = [build_model(configs[i]) for i in idx]
        groups: dict[tuple, list[int]] = {}
        for j, m in enumerate(models):
            s = m.config.simulation             # one tolerance set per kernel call
            orbit = (s.steady_method == "orbit" and duration is None and until_steady
                     and _periodic(m))
            key = (m.layout, s.rtol, s.atol, s.fin_rate_scale, orbit,
                   s.steady_rtol if orbit else None)
            groups.setdefault(key, []).append(j)
        for key, members in groups.items():
            ms = [models[j] for j in members]
            run = _orbit_group if key[4] else _run_group
            for j, met in zip(members, run(ms, pol, output_rate)):
                out[idx[j]] = met
    return out


def _orbit_group(models, pol, output_rate):
    """Metrics of models solved by the orbit solver (forward ones first timed over 0.5 m if
    ``output_rate``); those it does not converge on run until steady."""
    sim = models[0].config.simulation
    starts = [None] * len(models)
    t_half = {}
    timed = [i for i, m in enumerate(models) if output_rate and m.config.actuation.mode == "forward"]
    if timed:
        times, ends = from_rest_until([models[i] for i in timed], TIMED_DISTANCE, output_rate,
                                      pol.max_cycles or 120)
        for i, t, e in zip(timed, times, ends):
            t_half[i], starts[i] = t, e
    orbits = solve_orbits(models, sim.steady_rtol, starts=starts)
    out: list = [None] * len(models)
    bad = [i for i, o in enumerate(orbits) if not o.report.converged]
    for i, o in enumerate(orbits):
        if o.report.converged:
            met = o.metrics()
            if i in t_half:
                met = {"speed_m_s": met.pop("speed_m_s"), "time_to_0_5m_s": t_half[i], **met}
            out[i] = met
    if bad:
        for i, met in zip(bad, _run_group([models[i] for i in bad], pol, output_rate)):
            met["notes"] = [_fallback_note(orbits[i])] + list(met.get("notes", []))
            out[i] = met
    return out


def _run_group(models, pol, output_rate):
    def runs(ms, results):
        return [cycle_run(m, t, s, st) for m, (t, s, st) in zip(ms, results)]

    def start(durations):
        return runs(models, integrate_cycles(models, durations, output_rate=output_rate))

    def extend(idx, durations, prev):
        ms = [models[i] for i in idx]
        more = integrate_cycles(ms, durations, states0=[r.state[-1] for r in prev],
                                t0s=[r.t[-1] for r in prev], output_rate=output_rate)
        return [cycle_run(m, np.concatenate([r.t, t[1:]]), np.vstack([r.state, s[1:]]), st)
                for m, r, (t, s, st) in zip(ms, prev, more)]

    def measure(_, r):
        if r.status != 0 or not np.all(np.isfinite(r.state)):
            return {"error": f"simulation failed (solver status {r.status})", "notes": []}
        return summary(r, from_rest=bool(output_rate))    # time to 0.5 m needs a grid

    metrics, _ = policy.until_steady([m.cycle for m in models], start, extend, measure, pol)
    return metrics


def configs_for(base: Config, mode: str, frequencies, formulation=None) -> list[Config]:
    """The config of each frequency, for one mode (and formulation)."""
    extra = {"simulation.formulation": formulation} if formulation else {}
    return [base.replace({"actuation.mode": mode, "actuation.frequency": float(f), **extra})
            for f in frequencies]
