"""The model a fit calls by default: pecfin's simulations, one per (mode, frequency)."""
from __future__ import annotations

from typing import Sequence

import numpy as np

from pecfin.errors import PecfinError
from pecfin.model.config import Config
from pecfin.studies.data import DataRow


class ModelEvaluationError(PecfinError):
    """A model evaluation gave no value (a metric not steady); the fit rejects that point."""


class PecfinModel:
    """``model(config, rows) -> predictions``: the steady metrics of pecfin's simulations.

    Rows are grouped by (mode, frequency) so that each experiment is simulated once per
    evaluation (:func:`pecfin.analysis.points.run_point`). ``run_kwargs`` go to ``run_point``.
    A metric that does not settle raises :class:`ModelEvaluationError`; a diverging run
    raises :class:`~pecfin.SimulationError`.
    """

    def __init__(self, formulation: str | None = None, **run_kwargs):
        self.formulation = formulation
        self.run_kwargs = run_kwargs
        self.n_simulations = 0

    def __call__(self, config: Config, rows: Sequence[DataRow]) -> np.ndarray:
        from pecfin.analysis.points import run_point
        groups: dict[tuple, list[int]] = {}
        for i, r in enumerate(rows):
            groups.setdefault((r.mode, float(r.frequency_hz)), []).append(i)
        out = np.full(len(rows), np.nan)
        for (mode, f), idx in groups.items():
            self.n_simulations += 1
            metrics, _ = run_point(config, mode, f, self.formulation, **self.run_kwargs)
            for i in idx:
                q = rows[i].quantity
                v = metrics.get(q)
                if v is None:
                    notes = "; ".join(metrics.get("notes") or []) or "no value"
                    raise ModelEvaluationError(f"{mode} at {f:g} Hz: {q} not steady ({notes})")
                out[i] = v
        return out
