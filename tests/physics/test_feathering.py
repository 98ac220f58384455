"""The rigid plate on a passive feathering joint (docs/model.md §10): limits, symmetry,
conservation laws, the contact model and bad input."""
import math

import numpy as np
import pytest

import pecfin
from invariants import check_mirror
from pecfin.physics import layout as L
from pecfin.physics.dynamics import evaluate
from pecfin.physics.feathering import plate_state

#: the [feathering] defaults' stiff strip (K_phi = 2.7e-3 N m/rad, limit 80 deg): the loads and
#: angles these tests were written for (tro2016 itself is far softer, docs/model.md §10.7)
TRO = pecfin.preset("tro2016-strip")
RIGID = pecfin.preset("rigid-plate")
TIGHT = dict(rtol=1e-10, atol=1e-13)


def _cycle_mean(res, name, cycles=1):
    """Mean of a diagnostic over the last ``cycles`` whole cycles (uniform samples, both ends)."""
    d = res.diagnostics[name]
    sel = res.t >= res.t[-1] - cycles * res.cycle - 1e-9
    return float(np.trapezoid(d[sel], res.t[sel]) / (res.t[sel][-1] - res.t[sel][0]))


def _tow(cfg, speed, frequency=1.0, cycles=4, **kw):
    cfg = cfg.replace({"simulation.tow_speed": speed, "simulation.output_rate": 400.0})
    T = (1.0 + cfg.actuation.recovery_ratio) / (2.0 * frequency)
    return pecfin.simulate(cfg, frequency=frequency, duration=cycles * T, **kw)


def _invariants(res):
    """(T + V, Px, Py, H): kinetic energy with the added masses plus the joints' and contacts'
    stored energy, and the robot's linear momentum (inertial axes) and angular momentum about
    the origin."""
    p = res.model.p
    out = []
    for s, sv in zip(res.state, res.servo):
        u, v, r = s[L.U], s[L.V], s[L.R]
        mx, my, iz, yr = p[L.ROBOT.m_x], p[L.ROBOT.m_y], p[L.ROBOT.I_z], p[L.ROBOT.Y_rdot]
        px, py, hz = mx * u, my * v + yr * r, yr * v + iz * r
        E = 0.5 * (u * px + v * py + r * hz)
        for i, a in enumerate(L.part_offsets(p)):
            T, qx, qy, qz, V = plate_state(s, p, a, sv[2 * i], sv[2 * i + 1])
            E += T + V
            px, py, hz = px + qx, py + qy, hz + qz
        c, sn = math.cos(s[L.PSI]), math.sin(s[L.PSI])
        Px, Py = c * px - sn * py, sn * px + c * py
        out.append((E, Px, Py, hz + s[L.X] * Py - s[L.Y] * Px))
    return np.array(out)


def test_a_broadside_plate_towed_feels_the_blade_element_drag():
    """Servo still at theta = 0, body towed at U: every element meets the flow at the plate's
    angle phi, so the two plates' force is 2 x 1.7 rho c S U^2 cos(phi) along the tilted normal
    (Eqs. 15, 17; no tangential force below 45 deg): -cos^2 phi in x, +cos phi sin phi up."""
    U, phi = 0.05, math.radians(30.0)
    m = pecfin.build_model(TRO.replace({"simulation.tow_speed": U}))
    y = m.initial_state()
    y[m.layout.angles()] = phi
    _, d = evaluate(0.0, y, m.p, np.zeros(4))
    c, S, rho = TRO.fins.chord, TRO.fins.span, TRO.fluid.density
    F = 2 * 1.7 * rho * c * S * U * U
    names = list(L.DIAGNOSTICS)
    np.testing.assert_allclose(d[names.index("fin_fx")], -F * math.cos(phi) ** 2, rtol=1e-12)
    np.testing.assert_allclose(d[names.index("fin_fz")], F * math.cos(phi) * math.sin(phi),
                               rtol=1e-12)
    assert abs(d[names.index("fin_fy")]) < 1e-15 and abs(d[names.index("fin_mz")]) < 1e-15


def test_tow_mode_holds_the_body():
    res = _tow(TRO, 0.03, cycles=2)
    """The body's velocity stays what was prescribed (to the integrator's round-off)."""
    assert np.max(np.abs(res.u - 0.03)) < 1e-15
    assert np.max(np.abs(res.v)) < 1e-15 and np.max(np.abs(res.r)) < 1e-15
    np.testing.assert_allclose(res.X, 0.03 * res.t, rtol=1e-9)


def test_locked_plate_is_a_one_segment_chain_with_a_rigid_root():
    """At phi = 0 the plate's elements move as a rigid one-segment chain's do: the same fluid
    force, moment and power at any state (the chain's segment at the servo's angle and rate)."""
    chain = pecfin.preset("aim2013").replace({"fins.segments": 1,
                                              "fins.quadrature_points": 12})
    plate = RIGID
    mc, mp = pecfin.build_model(chain), pecfin.build_model(plate)
    rng = np.random.default_rng(3)
    idx = [L.DIAGNOSTICS.index(k) for k in ("fin_fx", "fin_fy", "fin_mz", "p_water")]
    for _ in range(10):
        body = rng.normal(scale=[1, 1, 3, 0.05, 0.02, 0.5])
        servo = rng.normal(scale=[0.5, 2.0, 0.5, 2.0])
        yc, yp = mc.initial_state(), mp.initial_state()
        yc[:6], yp[:6] = body, body
        yc[mc.layout.angles()] = servo[::2]
        yc[mc.layout.rates()] = servo[1::2]
        dc = evaluate(0.3, yc, mc.p, servo)[1]
        dp = evaluate(0.3, yp, mp.p, servo)[1]
        np.testing.assert_allclose(dp[idx], dc[idx], rtol=1e-12, atol=1e-15)


def test_infinite_joint_stiffness_is_the_locked_joint():
    """The towed plate's mean thrust tends to the locked plate's as K_phi grows, at first
    order in 1/K_phi (the joint's deflection is the feathering moment over K_phi)."""
    cfg = RIGID.replace({"actuation.recovery_ratio": 1.0})
    locked = _cycle_mean(_tow(cfg, 0.02), "fin_fx")
    errs = []
    for K in (0.1, 1.0, 10.0):
        free = cfg.replace({"feathering.locked": False, "feathering.stiffness": K})
        errs.append(abs(_cycle_mean(_tow(free, 0.02), "fin_fx") - locked))
    assert errs[0] > 4 * errs[1] > 16 * errs[2]
    assert errs[2] < 0.01 * abs(locked) + 1e-7


def test_without_the_stopper_a_symmetric_stroke_gives_no_thrust():
    """Stopper removed (the joint feathers both ways to +-limit), power_start = -power_end,
    recovery ratio 1, at rest in the water: half a cycle later every force is mirrored, so the
    cycle's mean thrust vanishes; with the stopper it does not."""
    free = TRO.replace({"feathering.stopper": False})
    res = _tow(free, 0.0, frequency=1.5, cycles=8)
    amp = np.max(np.abs(res.diagnostics["fin_fx"]))
    assert abs(_cycle_mean(res, "fin_fx")) < 2e-4 * amp
    with_stopper = _cycle_mean(_tow(TRO, 0.0, frequency=1.5, cycles=8), "fin_fx")
    assert with_stopper > 0.01 * amp


def test_a_hinge_at_the_centre_of_pressure_feels_no_feathering_moment():
    """Hinge and centre of pressure at mid-chord (so also the plate's mass and added mass
    centred on the hinge line): no moment turns the plate, which stays broadside."""
    cfg = TRO.replace({"feathering.stopper": False, "feathering.hinge_position": 0.5,
                       "feathering.pressure_centre": 0.5})
    res = pecfin.simulate(cfg, frequency=1.5, duration=2.0)
    assert np.max(np.abs(res.fin_angles("left"))) < 1e-12


@pytest.mark.parametrize("frequency", [0.5, 2.5])
def test_the_stopper_and_limit_are_penetrated_by_less_than_half_a_degree(frequency):
    """The stated tolerance of the default contact (docs/model.md §10.3): 0.5 deg, at the
    slowest and the fastest stroke of the study."""
    soft = TRO.replace({"feathering.joint_modulus": 2e5})      # reaches the limit
    for cfg in (TRO, soft):
        res = pecfin.simulate(cfg, frequency=frequency, duration=4.0 / frequency)
        phi = np.concatenate([res.fin_angles("left"), res.fin_angles("right")])
        limit = math.radians(cfg.feathering.limit)
        assert np.min(phi) < 0.0 and -np.min(phi) < math.radians(0.5)
        assert np.max(phi) - limit < math.radians(0.5)
        assert np.max(phi) > (limit if cfg is soft and frequency > 2 else math.radians(1.0))


def test_metrics_converge_as_the_contact_stiffens():
    """The towed mean thrust's change from k to 4k shrinks as k grows."""
    vals = [_cycle_mean(_tow(TRO.replace({"feathering.contact_stiffness": k}), 0.01,
                             frequency=1.5, cycles=6), "fin_fx") for k in (0.5, 2.0, 8.0, 32.0)]
    d = np.abs(np.diff(vals))
    assert d[0] > d[1] > d[2]
    assert d[2] < 0.01 * abs(vals[-1])


@pytest.mark.parametrize("mode", ["forward", "turn-left"])
def test_vacuum_momentum_is_conserved_with_feathering(mode):
    """rho = 0, C_M = 0: the robot's horizontal momentum and its angular momentum about z stay
    zero from rest while the plates row and feather (the planar body's vertical, roll and
    pitch constraints exert no horizontal force and no yaw moment)."""
    cfg = TRO.replace({"fluid.density": 0.0, "coefficients.yaw_damping": 0.0,
                       "fins.mass": 0.02, "feathering.stiffness": 1e-3,
                       "feathering.hinge_position": 0.0})
    res = pecfin.simulate(cfg, mode=mode, frequency=1.5, duration=3.0, **TIGHT)
    inv = _invariants(res)
    phi = np.concatenate([res.fin_angles("left"), res.fin_angles("right")])
    scale = 0.02 * 0.045 * np.max(np.abs(res.servo[:, 1::2]))
    assert np.max(np.abs(phi)) > 0.05                  # inertia alone feathers the plate
    assert np.max(np.abs(inv[:, 1:3])) < 1e-8 * scale
    assert np.max(np.abs(inv[:, 3])) < 1e-8 * scale * 0.15
    assert np.max(np.abs(res.X - res.X[0])) > 1e-4


@pytest.mark.parametrize("cfg", [TRO, TRO.replace({"feathering.angle_of_attack": "span",
                                                  "actuation.mode": "turn-left"}), RIGID])
def test_energy_balance_with_feathering(cfg):
    """W_servo = E_diss + W_water + Delta(T + V), V including the contacts' stored energy and
    E_diss the joint's and the contacts' dissipation."""
    res = pecfin.simulate(cfg, frequency=2.0, duration=3.0, **TIGHT)
    inv = _invariants(res)
    e = {k: v[-1] for k, v in res.energy.items()}
    residual = e["W_servo"] - e["E_diss"] - e["W_water"] - (inv[-1, 0] - inv[0, 0])
    assert e["W_servo"] > 0 and abs(residual) < 1e-7 * e["W_servo"]


def test_turns_mirror_and_forward_swimming_stays_straight():
    left = check_mirror(TRO, **TIGHT)
    assert np.max(np.abs(left.psi)) > 1e-3


def test_feathering_config_round_trips_through_toml(tmp_path):
    cfg = pecfin.preset("tro2016-long").replace({"feathering.added_inertia": 2e-5,
                                                "simulation.tow_speed": 0.01})
    path = tmp_path / "tro.toml"
    cfg.save(path)
    again = pecfin.load_config(path)
    assert again.feathering == cfg.feathering
    np.testing.assert_array_equal(pecfin.build_model(again).p, pecfin.build_model(cfg).p)


@pytest.mark.parametrize("upd, field", [
    ({"feathering.joint_length": 0.0}, "feathering.joint_length"),
    ({"feathering.joint_thickness": -1e-3}, "feathering.joint_thickness"),
    ({"feathering.joint_width": 0.0}, "feathering.joint_width"),
    ({"feathering.joint_modulus": -1.0}, "feathering.joint_modulus"),
    ({"feathering.stiffness": 0.0}, "feathering.stiffness"),
    ({"feathering.damping": -1e-4}, "feathering.damping"),
    ({"feathering.limit": 95.0}, "feathering.limit"),
    ({"feathering.limit": 90.0}, "feathering.limit"),
    ({"feathering.stopper_angle": 85.0, "feathering.limit": 80.0}, "feathering.stopper_angle"),
    ({"feathering.stopper_angle": 30.0, "feathering.limit": 20.0}, "feathering.stopper_angle"),
    ({"feathering.hinge_position": 0.7}, "feathering.pressure_centre"),
    ({"feathering.contact_stiffness": 0.0}, "feathering.contact_stiffness"),
    ({"feathering.added_inertia": 1e-9}, "feathering.added_inertia"),
    ({"simulation.formulation": "paper"}, "simulation.formulation"),
])
def test_bad_feathering_input_is_one_config_error(upd, field):
    with pytest.raises(pecfin.ConfigError) as exc:
        TRO.replace(upd)
    assert exc.value.field == field
    assert "\n" not in str(exc.value)


def test_the_tro2016_joint_does_what_it_is_built_to_do():
    """docs/model.md §10.7: at 0.5, 1 and 2 Hz the tro2016 plate is feathered 60 deg by the
    recovery stroke's middle and back on the stopper by 60 % of the power stroke (held through
    80 %); the stiff strip it replaced (tro2016-strip) does neither at any of them, and no
    joint, not even a nearly free hinge, meets the stricter 30 % / 10 % timings: the plate
    cannot feather faster than its centre of pressure travels through the water."""
    from pecfin.studies.cases import joint_timing as jt
    for f, t in jt.joint_timings(pecfin.preset("tro2016")).items():
        assert t["pecfin"]["both"], (f, t)
        assert t["peak"] <= pecfin.preset("tro2016").feathering.limit + 0.5
    for f, t in jt.joint_timings(pecfin.preset("tro2016-strip")).items():
        assert not t["pecfin"]["feathered"], (f, t)
        assert t["peak"] < jt.FEATHER_ANGLE, (f, t)
    free = pecfin.preset("tro2016").replace({"feathering.stiffness": 1e-6})
    for f, t in jt.joint_timings(free).items():
        assert t["phi_at_30"] < jt.FEATHER_ANGLE and not t["issue"]["both"], (f, t)


def test_the_timing_criteria_refuse_an_asymmetric_stroke():
    from pecfin.studies.cases import joint_timing as jt
    with pytest.raises(pecfin.ConfigError, match="actuation.recovery_ratio"):
        jt.timing(pecfin.preset("tro2016").replace({"actuation.recovery_ratio": 5.0}), 1.0)
