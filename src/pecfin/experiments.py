"""The paper's experiments (Sec. III; MODEL.md 8): one steady point, and grids of them.

``run_point`` simulates from rest, in chunks, until the metrics of its mode are steady.
"""
from __future__ import annotations

from .config import Config
from .metrics import summary
from .simulate import concatenate, simulate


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
