"""Closed-loop control (pecfin.control): the heading autopilot against the open-loop turn it
must beat, mirror symmetry, the square way-point course, a cross current, a controller that
raises."""
import math

import numpy as np
import pytest

import pecfin
from pecfin.control import (PID, ControllerError, HeadingHold, Simulator, Tank,
                            WaypointFollower, differential, run_closed_loop)

CFG = pecfin.preset("aim2013").replace({"simulation.duration": 60.0})
DT = 0.05


@pytest.fixture(scope="module")
def sim():
    return Simulator(CFG)


def _open_loop_t90(sim):
    """Time to turn 90 deg from rest at full differential command (u = +1: the right fin beats
    alone at full amplitude, the left holds its start angle)."""
    a = CFG.actuation
    cmd = differential(1.0, a.frequency, math.radians(a.power_start), math.radians(a.power_end))
    sim.reset()
    while sim.psi < math.pi / 2:
        sim.step(DT, cmd)
        assert sim.time < 60.0, "the open-loop turn never reached 90 deg"
    return sim.time


def _step_response(sim, target):
    sim.reset()
    return run_closed_loop(sim, HeadingHold(CFG, target), 40.0, DT)


def test_heading_step_settles_within_twice_the_open_loop_turn(sim):
    t90 = _open_loop_t90(sim)
    res = _step_response(sim, math.pi / 2)
    err = np.degrees(res.column("psi")) - 90.0
    outside = np.flatnonzero(np.abs(err) > 5.0)
    settle = res.t[outside[-1] + 1] if outside.size else 0.0
    overshoot = max(err.max(), 0.0) / 90.0
    assert settle <= 2.0 * t90, (settle, t90)
    assert overshoot < 0.15, overshoot


def test_the_closed_loop_is_mirror_symmetric(sim):
    left = _step_response(sim, math.pi / 2)
    right = _step_response(sim, -math.pi / 2)
    np.testing.assert_allclose(left.column("psi"), -right.column("psi"), atol=1e-9)
    np.testing.assert_allclose(left.column("Y"), -right.column("Y"), atol=1e-9)
    np.testing.assert_allclose(left.column("X"), right.column("X"), atol=1e-9)


def test_square_course_passes_every_waypoint_within_a_body_length(sim):
    tank = Tank(-0.5, 1.0, -0.5, 1.0)
    wp = [(0.4, 0.0), (0.4, 0.4), (0.0, 0.4), (0.0, 0.0)]
    sim.reset()
    follower = WaypointFollower(CFG, wp, tank=tank)
    res = run_closed_loop(sim, follower, 400.0, DT, tank=tank)
    assert res.ended == "done"
    assert np.all(follower.los.closest <= CFG.body.length), follower.los.closest


def test_heading_holds_against_a_cross_current():
    cfg = CFG.replace({"fluid.current_y": 0.01})       # 1 cm/s across the course
    s = Simulator(cfg)
    res = run_closed_loop(s, HeadingHold(cfg, 0.0), 60.0, DT)
    late = res.t > 20.0
    assert np.max(np.abs(np.degrees(res.column("psi")[late]))) < 5.0
    assert res.column("Y")[-1] > 0.1                    # the current did carry it sideways


def test_a_controller_that_raises_leaves_the_simulator_at_the_control_time(sim):
    sim.reset()
    sim.step(DT)

    def bad(s, dt):
        raise ZeroDivisionError("oops")

    with pytest.raises(ControllerError, match="ZeroDivisionError: oops") as err:
        run_closed_loop(sim, bad, 1.0, DT)
    assert err.value.t == sim.time == pytest.approx(DT)


def test_pid_saturates_and_does_not_wind_up():
    pid = PID(1.0, 1.0, 0.0, -1.0, 1.0)
    for _ in range(1000):                  # a long saturation: no integral builds up
        assert pid.update(5.0, 0.0, 0.1) == 1.0
    assert pid.integral == 0.0
    assert pid.update(-0.5, 0.0, 0.1) < 0.0     # the output turns at once
