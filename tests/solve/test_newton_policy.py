"""The Radau core's Newton policy on the refined fin (pecfin.solve.radau.control.newton_rate):
the convergence verdict waits for the third iteration, so that a second increment as large as
the first (the extrapolated start corrected, then a transient of the stale Jacobian's error)
does not reject a step whose iteration converges."""
import numpy as np

import pecfin
from pecfin.model.build import build_model
from pecfin.physics import layout as L
from pecfin.physics.dynamics import rhs
from pecfin.solve.radau import STATS_FIELDS, Integrator
from pecfin.solve.radau.control import newton_rate
from pecfin.solve.radau.tableau import NEWT_VERDICT, NIT
from pecfin.solve.simulate import (absolute_tolerances, max_steps_for, output_times,
                                   stroke_switch_times)

FNEWT = 0.03


def test_second_iteration_verdict_is_deferred():
    """A non-contracting second iteration neither ends the iteration nor counts as converged;
    the third iteration's rate is then estimated alone and judged as RADAU5 judges it."""
    assert NEWT_VERDICT == 3 < NIT
    # iteration 2 looks divergent (theta = 1.2): go on, faccon large, estimate restarted
    give_up, theta, thqold, faccon, _ = newton_rate(2, 1.2, 1.0, 1.0, 0.3, 1e-3, 0.5, FNEWT)
    assert not give_up and thqold < 0.0 and faccon * 1.2 > FNEWT
    # iteration 2 predicts no convergence in time (theta = 0.8): go on
    give_up, theta, thqold, faccon, _ = newton_rate(2, 0.8, 1.0, 1.0, 0.3, 1e-3, 0.5, FNEWT)
    assert not give_up and thqold < 0.0 and faccon * 0.8 > FNEWT
    # iteration 3 after a deferral: the rate is its own (0.05), not the mean with 1.2
    give_up, theta, thqold, faccon, _ = newton_rate(3, 0.06, 1.2, -1.0, 1.2, 99.0, 0.5, FNEWT)
    assert not give_up and theta == 0.06 / 1.2 and thqold == theta
    # without a deferral, iteration 3 uses the geometric mean, as RADAU5
    give_up, theta, _, _, _ = newton_rate(3, 0.02, 0.1, 0.2, 0.2, 0.25, 0.5, FNEWT)
    assert not give_up and abs(theta - np.sqrt(0.2 * 0.2)) < 1e-15
    # a divergent third iteration ends it, a step factor below 1 with a slow one
    assert newton_rate(3, 1.5, 1.0, -1.0, 1.2, 99.0, 0.5, FNEWT)[0]
    give_up, _, _, _, hfail = newton_rate(3, 50.0, 55.0, 0.9, 0.9, 9.0, 0.5, FNEWT)
    assert give_up and 0.0 < hfail < 1.0


def _swim(n, duration, rtol, atol):
    cfg = pecfin.preset("aim2013").replace({"fins.segments": n, "fins.joint_rule": "consistent",
                                            "simulation.rtol": rtol, "simulation.atol": atol})
    sim, m = cfg.simulation, build_model(cfg)
    t_out = output_times(0.0, duration, sim.output_rate, m.cycle)
    run = Integrator(rhs, 0.0, m.initial_state(), t_out, m.p, sim.rtol,
                     absolute_tolerances(sim, m.layout), 0.0, max_steps_for(duration),
                     stroke_switch_times(m, 0.0, duration), m.newton_structure())
    run.advance()
    status, out, stats, _, _ = run.result()
    assert status == 0
    return out, dict(zip(STATS_FIELDS, stats.tolist())), m.layout


def test_refined_fin_steps_are_not_limited_by_newton_failures():
    """aim2013 at n = 12 (consistent rule), two stroke cycles from rest: one Jacobian serves
    the run, few steps fail in Newton (with RADAU5's verdict at the second iteration 16 of 175
    attempts did, with 8 Jacobians), and the fin angles and body velocities agree with an
    rtol = 1e-8 run to within rtol = 1e-4 of their range."""
    out, st, lay = _swim(12, 4.0, 1e-4, 1e-6)
    ref, _, _ = _swim(12, 4.0, 1e-8, 1e-10)
    assert st["n_jac"] == 1
    assert st["n_rejected_newton"] <= 0.02 * (st["n_steps"] + st["n_rejected"])
    for sl in (lay.angles(), slice(L.U, L.R + 1)):  # fin angles [rad]; u, v [m/s], r [rad/s]
        err = np.max(np.abs(out[:, sl] - ref[:, sl])) / np.max(np.abs(ref[:, sl]))
        assert err < 1e-4, (sl, err)
