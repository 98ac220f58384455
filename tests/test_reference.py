"""The compiled loop implementation and the vectorised reference agree on random states."""
import numpy as np
import pytest

import pecfin
from pecfin.physics import layout as L
from pecfin.physics.dynamics import evaluate
from pecfin.physics.reference import evaluate_reference


@pytest.mark.parametrize("formulation", ["coupled", "paper"])
@pytest.mark.parametrize("upd", [{}, {"fins.segments": 1}, {"fins.segments": 5, "fins.quadrature_points": 3},
                                 {"added_mass.lateral_method": "strip"}, {"fins.present": False}])
def test_loop_and_vectorised_implementations_agree(formulation, upd):
    cfg = pecfin.preset().replace({"simulation.formulation": formulation, **upd})
    model = pecfin.build_model(cfg)
    rng = np.random.default_rng(1)
    for _ in range(20):
        y = np.concatenate([model.initial_state(), np.zeros(L.EXTRA_ENERGY)])
        y[:L.BODY] = rng.normal(scale=[1, 1, 3, 0.05, 0.02, 0.5])
        y[L.BODY:model.n_state] = rng.normal(scale=0.6, size=model.n_state - L.BODY)
        servo = rng.normal(scale=[0.5, 2, 0.5, 2])
        a, da = evaluate(0.7, y, model.p, servo)
        b, db = evaluate_reference(0.7, y, model.p, servo)
        np.testing.assert_allclose(a, b, rtol=1e-10, atol=1e-13 * np.max(np.abs(b)))
        np.testing.assert_allclose(da, db, rtol=1e-10, atol=1e-15)
