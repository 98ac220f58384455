"""Physics of the core model: analytic solutions, conservation, symmetry, special cases."""
import math

import numpy as np
import pytest

import pecfin
from invariants import linear_chain, momenta_and_centre_of_mass, stored_energy
from pecfin.physics import layout as L
from pecfin.physics.dynamics import evaluate, rhs
from pecfin.physics.hydro.blade_element import segment_fluid_forces
from pecfin.physics.joints import joint_torque
from pecfin.physics.reference import chain_geometry, mass_matrix_and_energy, twist_jacobian
from pecfin.solve.metrics import per_cycle

BASE = pecfin.preset("aim2013")


def test_eq19_angle_of_attack_rigid_fin_surging_body():
    """Eq. (19): for one rigid plate and a body surging at V_c, tan(alpha) = |(gammadot s -
    V_c sin gamma) / (V_c cos gamma)|, with s the element's distance from the root."""
    Vc, l = 0.07, 0.045
    for theta, thd in [(0.3, 2.0), (-0.7, -1.3), (1.1, 0.4), (0.05, 5.0)]:
        th = np.array([theta])
        e1x, e1y, e2x, e2y, px, py, S, C = chain_geometry(th, 1.0, l, 0.02, 0.033, 0.0, 1.0)
        J1, J2, Jw = twist_jacobian(e1x, e1y, e2x, e2y, px, py, S, C, 1.0, 3, 4, True)
        nu = np.array([Vc, 0.0, 0.0, thd])
        a1, a2, w = J1 @ nu, J2 @ nu, Jw @ nu
        gamma, gammadot = theta + math.pi / 2, thd        # docs/model.md §1: gamma = theta + pi/2
        for s in (0.005, 0.02, 0.045):
            w1, w2 = a1[0], a2[0] + s * w[0]
            alpha = math.atan2(abs(w2), abs(w1))
            tan19 = abs((gammadot * s - Vc * math.sin(gamma)) / (Vc * math.cos(gamma)))
            assert math.tan(alpha) == pytest.approx(tan19, rel=1e-12, abs=1e-12)


def test_blade_element_forces_oppose_motion_and_match_eqs_15_18():
    """A plate moving purely normal to itself feels C_N = 3.4 (alpha = 90 deg) and no
    tangential force; moving along its span at alpha = 0 it feels only C_T = 0.4."""
    rho, c, l = 1000.0, 0.03, 0.015
    nodes, weights = np.polynomial.legendre.leggauss(6)
    quad = np.concatenate([0.5 * (nodes + 1), 0.5 * weights])     # as laid out in p
    f1, f2, m, pw = segment_fluid_forces(0.0, 0.2, 0.0, l, c, rho, quad, 0, 6, 6)
    assert f2 == pytest.approx(-0.5 * 3.4 * rho * c * 0.2 ** 2 * l, rel=1e-12)
    assert f1 == 0.0 and pw < 0
    f1, f2, m, pw = segment_fluid_forces(-0.2, 0.0, 0.0, l, c, rho, quad, 0, 6, 6)
    assert f1 == pytest.approx(+0.5 * 0.4 * rho * c * 0.2 ** 2 * l, rel=1e-12)
    assert f2 == 0.0


def test_coast_down_without_fins_matches_closed_form():
    """m_x udot = -1/2 rho S_A C_D u^2 gives u = u0 / (1 + k u0 t), k = rho S_A C_D/(2 m_x)."""
    cfg = BASE.replace({"fins.present": False})
    u0 = 0.1
    res = pecfin.simulate(cfg, duration=20.0, initial_velocity=(u0, 0.0, 0.0), rtol=1e-10,
                          atol=1e-14)
    mx = res.model.p[L.ROBOT.m_x]
    k = cfg.fluid.density * cfg.coefficients.area * cfg.coefficients.drag / (2 * mx)
    exact = u0 / (1 + k * u0 * res.t)
    np.testing.assert_allclose(res.u, exact, rtol=1e-6)
    assert np.max(np.abs(res.v)) == 0.0 and np.max(np.abs(res.r)) == 0.0


@pytest.mark.parametrize("formulation", ["coupled", "paper"])
def test_forward_swimming_stays_on_the_axis(formulation):
    """Both fins beating alike: 20 cycles keep v, r, Y and psi at zero (mirror symmetry)."""
    res = pecfin.simulate(BASE, mode="forward", frequency=2.0, duration=30.0,
                          formulation=formulation)
    for q in (res.v, res.r, res.Y, res.psi):
        assert np.max(np.abs(q)) < 1e-9
    assert res.X[-1] > 0.1


@pytest.mark.parametrize("formulation", ["coupled", "paper"])
def test_left_and_right_turns_are_mirror_images(formulation):
    kw = dict(frequency=2.0, duration=15.0, formulation=formulation, rtol=1e-10, atol=1e-12)
    left = pecfin.simulate(BASE, mode="turn-left", **kw)
    right = pecfin.simulate(BASE, mode="turn-right", **kw)
    assert left.psi[-1] > 0.1 and right.psi[-1] < -0.1      # turn-left turns to port
    pl, pr = per_cycle(left), per_cycle(right)
    tl, tr = 2 * np.pi * left.cycle / np.abs(pl["dpsi"]), 2 * np.pi * right.cycle / np.abs(pr["dpsi"])
    rl = pl["chord"] / (2 * np.abs(np.sin(pl["dpsi"] / 2)))
    rr = pr["chord"] / (2 * np.abs(np.sin(pr["dpsi"] / 2)))
    np.testing.assert_allclose(tl, tr, rtol=1e-6)
    np.testing.assert_allclose(rl, rr, rtol=1e-6)
    np.testing.assert_allclose(left.Y, -right.Y, atol=1e-8)


def test_vacuum_conserves_momentum_and_centre_of_mass():
    """rho = 0 (no fluid forces, no added masses, C_M = 0), fins beating: the coupled system's
    linear and angular momentum are constant and the whole robot's centre of mass stays put."""
    cfg = BASE.replace({"fluid.density": 0.0, "coefficients.yaw_damping": 0.0,
                        "fins.mass": 0.02})
    for mode in ("forward", "turn-left"):
        res = pecfin.simulate(cfg, mode=mode, frequency=1.5, duration=4.0, rtol=1e-10, atol=1e-13)
        mom, com = momenta_and_centre_of_mass(res)
        # starts at rest: all stay zero, to solver tolerance (rtol 1e-10) of the fins' own
        # momentum scale, m_fin x span x max thetadot
        scale = 2 * cfg.fins.mass * cfg.fins.span * np.max(np.abs(res.state[:, res.model.layout.rates()]))
        assert np.max(np.abs(mom[:, :2])) < 1e-8 * scale
        assert np.max(np.abs(mom[:, 2])) < 1e-8 * scale * cfg.body.length
        assert np.max(np.abs(com - com[0])) < 1e-8 * cfg.fins.span
        swing = np.max(np.abs(res.X - res.X[0])) + np.max(np.abs(res.psi))
        assert swing > 1e-4                                # the body itself does move


def test_vacuum_conserves_nonzero_momentum():
    cfg = BASE.replace({"fluid.density": 0.0, "coefficients.yaw_damping": 0.0,
                        "fins.mass": 0.02})
    res = pecfin.simulate(cfg, mode="turn-right", duration=3.0, rtol=1e-10, atol=1e-13,
                          initial_velocity=(0.05, 0.01, 0.3))
    mom = np.array([mass_matrix_and_energy(s, res.model.p)[2:] for s in res.state])
    assert np.max(np.abs(mom[0])) > 1e-3
    np.testing.assert_allclose(mom, np.broadcast_to(mom[0], mom.shape), rtol=0, atol=1e-11)


def _tip_deflection(n, P=1e-3):
    """Static tip deflection of a clamped chain under a small normal tip load, from the
    model's own joint torques (Eq. 24) and twist Jacobian, linearised at theta = 0."""
    cfg = BASE.replace({"fins.segments": n})
    p = pecfin.build_model(cfg).p
    left = L.part_offsets(p)[0]
    l = p[left + L.PART.seg_len]
    KS, KD = L.part_array(p, left, "K_S"), L.part_array(p, left, "K_D")
    K = np.zeros((n, n))
    h = 1e-6
    zero = np.zeros(n)
    for j in range(n):                          # stiffness matrix = -dQ/dtheta (Q linear in theta)
        th = np.zeros(n)
        th[j] = h
        tau = joint_torque(th, np.concatenate([[0.0], th[:-1]]), zero, zero, KS, KD)[0]
        q = -tau                                # -tau_i on segment i, +tau_i on segment i-1
        q[:-1] += tau[1:]
        K[:, j] = -q / h
    e = chain_geometry(np.zeros(n), 1.0, l, 0.0, 0.033, 0.0, 1.0)
    J1, J2, Jw = twist_jacobian(*e, 1.0, 0, n, False)
    Jtip = J2[-1] + l * Jw[-1]                  # normal velocity of the tip (e2 direction)
    theta = np.linalg.solve(K, Jtip * P)
    return float(Jtip @ theta), P, l, cfg.fins.bending_stiffness, cfg.fins.span


def test_static_tip_deflection_of_the_chain():
    """delta_n = (P l^3/EI) n(n+1)(2n+1)/6, so delta_n / (P S^3/3EI) = 1 + 3/(2n) + 1/(2n^2)."""
    ratios = {}
    for n in (1, 2, 3, 5, 8, 20, 60):
        d, P, l, EI, S = _tip_deflection(n)
        assert d == pytest.approx(P * l ** 3 / EI * n * (n + 1) * (2 * n + 1) / 6, rel=1e-6)
        ratios[n] = d / (P * S ** 3 / (3 * EI))
        assert ratios[n] == pytest.approx(1 + 3 / (2 * n) + 1 / (2 * n * n), rel=1e-6)
    assert 60 * (ratios[60] - 1) == pytest.approx(1.5 + 1 / 120, rel=1e-5)
    assert abs(60 * (ratios[60] - 1) - 1.5) < abs(20 * (ratios[20] - 1) - 1.5)


@pytest.mark.parametrize("n", [1, 2, 4])
def test_free_oscillations_have_the_linear_chain_eigenfrequencies(n):
    """Body clamped (10 t, 1e4 kg m^2 against a 10 g fin), no fluid, no damping: the linearised model's eigenvalues are
    +-i omega with omega^2 the eigenvalues of M^-1 K of a chain of uniform rods."""
    cfg = BASE.replace({"fins.segments": n, "fluid.density": 0.0, "coefficients.yaw_damping": 0.0,
                        "fins.damping": 0.0, "body.mass": 1e4, "body.inertia": 1e4,
                        "actuation.mode": "turn-left", "actuation.idle_angle": 0.0,
                        "fins.mass": 0.01})
    model = pecfin.build_model(cfg)
    p, y0 = model.p, model.initial_state()
    # hold the right fin's servo at 0 and linearise about rest (left fin idle at 0 too)
    servo = np.zeros(4)
    N = y0.size
    A = np.zeros((N, N))
    h = 1e-7
    for j in range(N):
        yp, ym = y0.copy(), y0.copy()
        yp[j] += h
        ym[j] -= h
        A[:, j] = (evaluate(0.0, yp, p, servo)[0] - evaluate(0.0, ym, p, servo)[0]) / (2 * h)
    lam = np.linalg.eigvals(A)
    omega_model = np.sort(np.abs(lam.imag[lam.imag > 1e-3]))
    # independent reference: uniform rods, transverse velocity l sum_{j<k} thd_j + s thd_k
    m, l, KS = cfg.fins.mass / n, cfg.fins.span / n, cfg.fins.bending_stiffness / (cfg.fins.span / n)
    K, M = linear_chain(np.full(n, KS), m, m * l / 2, m * l * l / 3, l)
    omega_ref = np.sort(np.sqrt(np.linalg.eigvals(np.linalg.solve(M, K)).real))
    omega_ref = np.sort(np.concatenate([omega_ref, omega_ref]))       # both fins
    np.testing.assert_allclose(omega_model, omega_ref, rtol=1e-5)


def test_energy_balance_of_the_coupled_formulation():
    """W_servo = E_diss + W_water + Delta(T + V) over a whole simulation, to solver tolerance."""
    for mode in ("forward", "turn-right"):
        res = pecfin.simulate(BASE, mode=mode, frequency=1.5, duration=6.0, rtol=1e-10,
                              atol=1e-13, energy=True)
        W_servo, E_diss, W_water, W_pos = (res.energy[k][-1] for k in
                                           ("W_servo", "E_diss", "W_water", "W_servo_positive"))
        assert W_pos >= W_servo > 0 and E_diss > 0 and W_water > 0
        residual = W_servo - E_diss - W_water - (stored_energy(res, -1) - stored_energy(res, 0))
        assert abs(residual) < 1e-8 * W_servo


def test_free_hinge_transmits_nothing():
    """K_S = K_D = 0: the root is a free hinge, no torque reaches the fin, no thrust."""
    cfg = BASE.replace({"fins.bending_stiffness": 0.0, "fins.damping": 0.0})
    res = pecfin.simulate(cfg, duration=6.0)
    assert np.max(np.abs(res.state[:, res.model.layout.body])) == 0.0


def test_rhs_is_a_pure_function():
    model = pecfin.build_model(BASE)
    y = model.initial_state((0.02, 0.001, 0.01))
    y[L.N_BODY:] += 0.01 * np.arange(y.size - L.N_BODY)
    a = rhs(0.3, y.copy(), model.p)
    b = rhs(0.3, y.copy(), model.p)
    assert np.array_equal(a, b) and np.all(np.isfinite(a))
