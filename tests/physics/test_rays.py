"""The fin flexible in two directions on the compiled path (docs/model.md §12.8): the exact
reduction to today's chain, the linearised structure against the plate's (Eqs. P1-P8), the
conservation laws, mirror symmetry and bad input."""
import numpy as np
import pytest
import scipy.linalg

import pecfin
from invariants import check_mirror, random_states, rays_invariants
from pecfin.errors import ConfigError
from pecfin.physics import layout as L
from pecfin.physics import plate as P
from pecfin.physics.dynamics import evaluate, jacobian

BASE = pecfin.preset("aim2013").replace({"fins.joint_rule": "consistent"})
TWO = BASE.replace({"fins.kind": "two_direction", "plate.rays": 4})
TIGHT = dict(rtol=1e-10, atol=1e-13)


@pytest.mark.parametrize("m", [2, 3, 5])
@pytest.mark.parametrize("n", [1, 4])
def test_the_straight_chord_is_the_chain_on_random_states(m, n):
    """plate.chord_rigid (a constraint: the rays share the chain's angles): the state
    derivative and every diagnostic equal the chain's to 1e-12 on random states, the strips'
    blade elements, inertia shares (the sectional added mass's rigid heave) and joint shares
    summing to the chain's."""
    chain = pecfin.build_model(BASE.replace({"fins.segments": n}))
    rigid = pecfin.build_model(TWO.replace({"fins.segments": n, "plate.rays": m,
                                            "plate.chord_rigid": True}))
    rng = np.random.default_rng(7 + m + n)
    for y, sv in random_states(chain, rng, 5):
        t = float(rng.uniform(0, 2))
        d1, g1 = evaluate(t, y, chain.p, sv)
        d2, g2 = evaluate(t, y, rigid.p, sv)
        np.testing.assert_allclose(d2, d1, rtol=0, atol=1e-12 * np.max(np.abs(d1)))
        np.testing.assert_allclose(g2, g1, rtol=0, atol=1e-12 * np.max(np.abs(g1)))


def _linearised(cfg):
    """Natural frequencies [rad/s] of the compiled fin held at rest (tow mode at zero speed,
    servo held, no damping), from the eigenvalues of the rhs's Jacobian: the left fin's."""
    cfg = cfg.replace({"simulation.tow_speed": 0.0, "actuation.pectoral": "held",
                       "actuation.idle_angle": 0.0, "fins.damping": 0.0})
    model = pecfin.build_model(cfg, energy=False)
    y = model.initial_state()
    J = jacobian(0.0, y, model.p, model.servo(0.0))
    lay = model.layout
    th, om = lay.angles("left"), lay.rates("left")
    A = np.block([[J[th, th], J[th, om]], [J[om, th], J[om, om]]])
    lam = np.linalg.eigvals(A)
    return np.sort(np.abs(lam.imag[lam.imag > 0]))


@pytest.mark.parametrize("fluid", [0.0, 998.0])
def test_the_compiled_fin_has_the_plates_natural_frequencies(fluid):
    """Linearised at rest, the compiled fin's frequencies are those of the plate's K and M
    (Eqs. P4-P8, :mod:`pecfin.physics.plate`, checked against Leissa in tests/physics/
    test_plate.py), in vacuum and with the sectional added mass, to the Jacobian's
    finite-difference error."""
    cfg = TWO.replace({"plate.rays": 5, "fins.segments": 4, "fluid.density": fluid})
    got = _linearised(cfg)
    fin = cfg.fins
    R = pecfin.model.plate_values.plate_rigidities(cfg)
    K = P.stiffness_matrix(5, 4, fin.span, fin.chord, R)
    rho_h = fin.mass / (fin.span * fin.chord)
    A = P.added_mass(5, fin.chord, fluid) if fluid else None
    M = P.mass_matrix(5, 4, fin.span, fin.chord, rho_h, A)
    want = np.sqrt(scipy.linalg.eigh(K, M, eigvals_only=True))
    assert got.size == want.size == 20
    np.testing.assert_allclose(got, want, rtol=1e-5)
    if fluid:                                   # the water lowers the first bending mode 7x
        assert 5.0 < _linearised(cfg.replace({"fluid.density": 0.0}))[0] / got[0] < 9.0


@pytest.mark.parametrize("mode", ["forward", "turn-left"])
def test_vacuum_momentum_is_conserved_with_two_direction_fins(mode):
    """rho = 0, C_M = 0, heavy fins: the robot's momentum and angular momentum stay zero from
    rest while the rays bend apart (the Poisson coupling stiffens the inner rays; the plate's
    energy depends on the shape alone)."""
    cfg = TWO.replace({"fluid.density": 0.0, "coefficients.yaw_damping": 0.0,
                       "fins.mass": 0.02, "plate.poisson": 0.45, "plate.twist_rigidity": 1e-7})
    res = pecfin.simulate(cfg, mode=mode, frequency=1.5, duration=2.0, **TIGHT)
    inv = np.array([rays_invariants(s, sv, res.model.p) for s, sv in zip(res.state, res.servo)])
    th = res.state[:, res.model.layout.angles()].reshape(len(res.t), 2, 4, -1)
    assert np.max(np.abs(th[:, :, 0] - th[:, :, 1])) > 1e-3  # the rays do move apart
    scale = 0.02 * cfg.fins.span * np.max(np.abs(res.state[:, res.model.layout.rates()]))
    assert np.max(np.abs(inv[:, 1:3])) < 1e-8 * scale
    assert np.max(np.abs(inv[:, 3])) < 1e-8 * scale * cfg.body.length
    assert np.max(np.abs(res.X - res.X[0])) > 1e-5


@pytest.mark.parametrize("cfg", [TWO, TWO.replace({"actuation.mode": "turn-right",
                                                   "plate.modulus_ratio": 0.1,
                                                   "plate.poisson": 0.3})])
def test_energy_balance_with_two_direction_fins(cfg):
    """W_servo = E_diss + W_water + Delta(T + V), T with every added mass and V with the
    plate's chordwise and twist energy (its reaction on the servo arm in W_servo)."""
    res = pecfin.simulate(cfg, frequency=2.0, duration=2.0, **TIGHT)
    p = res.model.p
    E0 = rays_invariants(res.state[0], res.servo[0], p)[0]
    E1 = rays_invariants(res.state[-1], res.servo[-1], p)[0]
    e = {k: v[-1] for k, v in res.energy.items()}
    residual = e["W_servo"] - e["E_diss"] - e["W_water"] - (E1 - E0)
    assert e["W_servo"] > 0 and abs(residual) < 1e-7 * e["W_servo"]


def test_turns_mirror_and_forward_swimming_stays_straight():
    left = check_mirror(TWO, duration=2.0, **TIGHT)
    assert np.max(np.abs(left.psi)) > 1e-3


def test_a_symmetric_chord_cups_without_net_lift():
    """Forward swimming: the rays' shape is symmetric about mid-chord, so the tilted strips'
    vertical forces cancel; without the Poisson coupling what moves the rays apart is the
    sectional added mass (heavier mid-chord), and the soft chord cups more than the stiff."""
    def cupping(ratio):
        res = pecfin.simulate(TWO.replace({"plate.modulus_ratio": ratio, "plate.poisson": 0.0}),
                              duration=2.0)
        th = res.state[:, res.model.layout.angles("left")].reshape(len(res.t), 4, -1)
        assert np.max(np.abs(res.diagnostics["fin_fz"])) < 1e-9
        np.testing.assert_allclose(th[:, 0], th[:, 3], atol=1e-9)   # edges alike
        return np.max(np.abs(th[:, 0] - th[:, 1]))
    assert cupping(0.01) > 5.0 * cupping(1.0) > 0.0


@pytest.mark.parametrize("upd, field", [
    ({"plate.rays": 0}, "plate.rays"),
    ({"simulation.formulation": "paper"}, "simulation.formulation"),
    ({"fins.added_mass_model": "eq27"}, "fins.added_mass_model"),
    ({"plate.rays": 20, "fins.segments": 20}, "plate.rays"),
    ({"plate.poisson": 0.45, "plate.modulus_ratio": 10.0}, "plate.poisson"),
    ({"plate.twist_rigidity": 0.0}, "plate.twist_rigidity"),
])
def test_bad_two_direction_input_is_one_config_error(upd, field):
    with pytest.raises(ConfigError) as err:
        TWO.replace(upd)
    assert err.value.field == field


def test_two_direction_config_round_trips_through_toml(tmp_path):
    cfg = TWO.replace({"plate.modulus_ratio": 0.2, "plate.twist_rigidity": 1e-4})
    path = tmp_path / "fin.toml"
    path.write_text(cfg.to_toml())
    back = pecfin.load_config(path)
    assert back.plate == cfg.plate and back.fins.kind == "two_direction"
    m = pecfin.build_model(back)
    assert m.layout.segments[:2] == (4 * 3, 4 * 3)
    assert m.derived["plate D66 [N m]"] == 1e-4


def test_the_tools_take_the_fin_without_special_cases():
    """The steady orbit (its speed against a run until steady), the batch (against one run),
    the closed loop (the heading autopilot turns it to 30 deg) and a sweep over the modulus
    ratio (against one point) run the fin as they run a chain, through the config alone."""
    import math
    from pecfin.analysis.points import run_batch, run_point, steady
    from pecfin.control import HeadingHold, Simulator, run_closed_loop
    cfg = TWO.replace({"plate.rays": 3, "actuation.frequency": 1.5})
    orbit = steady(cfg, "forward")
    assert orbit.method == "orbit"
    run = run_point(cfg.replace({"simulation.steady_method": "run"}), "forward", 1.5)[0]
    assert orbit.metrics["speed_m_s"] == pytest.approx(run["speed_m_s"], rel=2e-3)
    batch = run_batch([cfg.replace({"simulation.steady_method": "run"})])[0]
    assert batch["speed_m_s"] == pytest.approx(run["speed_m_s"], rel=1e-6)
    loop = run_closed_loop(Simulator(cfg), HeadingHold(cfg, math.radians(30.0)), duration=40.0)
    assert abs(loop.column("psi")[-1] - math.radians(30.0)) < math.radians(3.0)
    from pecfin.studies.sweep import sweep
    ds = sweep(cfg, "forward", {"plate.modulus_ratio": [0.1, 1.0]}, workers=1, progress=False)
    one = run_point(cfg.replace({"plate.modulus_ratio": 0.1}), "forward", 1.5)[0]
    assert float(ds["speed_m_s"][0]) == pytest.approx(one["speed_m_s"], rel=1e-9)


@pytest.mark.parametrize("m, n", [(3, 1), (4, 3), (5, 6)])
def test_the_kernels_chordwise_force_is_the_plates_stiffness(m, n):
    """physics/rays.py: plate_coupling applies K_chord + K_twist of physics/plate.py (Eqs.
    P5-P6) in O(m n) without forming it: its forces on random angles equal -K vartheta to
    round-off, and the servo's reaction is -1^T K vartheta."""
    from pecfin.physics import chain as C
    from pecfin.physics.rays import plate_coupling
    cfg = TWO.replace({"plate.rays": m, "fins.segments": n, "plate.modulus_ratio": 0.3,
                       "plate.poisson": 0.35})
    model = pecfin.build_model(cfg)
    p, a = model.p, L.part_offsets(model.p)[0]
    rng = np.random.default_rng(m * 10 + n)
    y = rng.normal(size=model.n_state)
    th0, N = 0.3, m * n
    W = np.zeros((C.N_ROWS, 3 + N))
    power = plate_coupling.py_func(W, y, p, a, th0, 2.0, N, 3)
    R = pecfin.model.plate_values.plate_rigidities(cfg)
    S, c = cfg.fins.span, cfg.fins.chord
    K = P.chordwise_stiffness(m, n, S, c, R.D2, R.nu12) + P.twist_stiffness(m, n, S, c, R.D66)
    rel = y[model.layout.angles("left")] - th0
    want = -K @ rel
    np.testing.assert_allclose(W[C.QC, 3:], want, rtol=0, atol=1e-12 * np.abs(want).max())
    assert power == pytest.approx(2.0 * want.sum(), rel=1e-12, abs=1e-15)


def test_the_fin_shapes_view_shows_the_cupping():
    """result.plot('fin_shapes') on the fin gets a third panel, the chord at the tip along the
    span: one line per snapshot, each ray's tip from the chord's mean line
    (geometry.chord_section), which is symmetric about mid-chord in straight swimming and
    averages to zero with the strips' widths; a chain keeps its two panels."""
    from pecfin.app.plotting import plot_fin_shapes
    from pecfin.figures import agg_figure
    from pecfin.solve import geometry
    res = pecfin.simulate(TWO.replace({"plate.modulus_ratio": 0.01}), duration=2.0)
    fig = plot_fin_shapes(res, snapshots=5, part="left", fig=agg_figure())
    axes = [a for a in fig.axes if a.get_lines() and a.get_label() != "<colorbar>"]
    assert len(axes) == 3 and len(axes[2].get_lines()) == 5 + 1         # and the zero line
    sec = geometry.chord_section(res.model, res.state, "left")
    width = L.part_array(res.model.p, L.part_offsets(res.model.p)[0], "ray_width")
    np.testing.assert_allclose(sec[..., 1], sec[..., ::-1, 1], atol=1e-12)
    assert np.max(np.abs(sec[..., 1] @ width)) < 1e-3 * np.max(np.abs(sec[..., 1])) * width.sum()
    assert np.max(np.abs(sec[..., 1])) > 1e-5                           # the chord does cup
    chain = pecfin.simulate(BASE, duration=1.0)
    two = [a for a in plot_fin_shapes(chain, fig=agg_figure()).axes if a.get_lines()]
    assert len(two) == 2
