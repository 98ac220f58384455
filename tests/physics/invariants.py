"""What the physics tests share: the invariants of the conservation tests (of chains, and of
two-direction fins ray by ray), random states of a model for the tests that compare two
evaluations of the equations, the linearised chain (K, M) the discretisation and plate tests
compare against, and the mirror check of the turns."""
import numpy as np

from pecfin.physics import layout as L
from pecfin.physics.reference import center_of_mass, mass_matrix_and_energy


def stored_energy(res, i):
    """Kinetic energy (added masses included) plus the joint springs' potential energy
    T + V [J] of the run ``res`` at its sample ``i`` (docs/model.md §5.5)."""
    s, sv = res.state[i], res.servo[i]
    p, lay = res.model.p, res.model.layout
    V = 0.0
    for f, a in enumerate(L.part_offsets(p)):
        th, KS = s[lay.angles(f)], L.part_array(p, a, "K_S")
        V += 0.5 * np.sum(KS * (th - np.concatenate([[sv[2 * f]], th[:-1]])) ** 2)
    return mass_matrix_and_energy(s, p)[1] + V


def momenta_and_centre_of_mass(res, every=1):
    """The robot's linear and angular momentum (Px, Py, H) and its centre of mass (X_G, Y_G) at
    every ``every``-th sample of the run ``res``, as two arrays of rows."""
    p, states = res.model.p, res.state[::every]
    return (np.array([mass_matrix_and_energy(s, p)[2:] for s in states]),
            np.array([center_of_mass(s, p) for s in states]))


def random_states(model, rng, count):
    """``count`` random (state, servo) pairs of ``model`` drawn from ``rng``: body pose and
    velocities, joint angles and rates, and each part's servo angle and rate."""
    lay = model.layout
    for _ in range(count):
        y = model.initial_state()
        y[lay.body] = rng.normal(scale=[1, 1, 3, 0.05, 0.02, 0.5])
        y[lay.angles()] = rng.normal(scale=0.6, size=lay.n_coords)
        y[lay.rates()] = rng.normal(scale=0.6, size=lay.n_coords)
        yield y, rng.normal(scale=np.tile([0.5, 2.0], len(lay.names)))


def linear_chain(K, m2, c, I, l):
    """(K, M) of a clamped chain of len(K) segments linearised about straight, in the segment
    angles (docs/model.md §5.1, §5.2): V = 1/2 sum_i K_i (theta_i - theta_{i-1})^2 with
    theta_0 = 0, and T = 1/2 sum_k [m2 a_k^2 + 2 c a_k w_k + I w_k^2], a_k = l sum_{j<k}
    dtheta_j the pivot's normal velocity and w_k = dtheta_k."""
    n = len(K)
    M = np.zeros((n, n))
    for k in range(n):
        v = np.zeros(n)
        v[:k] = l
        e = np.zeros(n)
        e[k] = 1.0
        M += m2 * np.outer(v, v) + c * (np.outer(v, e) + np.outer(e, v)) + I * np.outer(e, e)
    D = np.eye(n) - np.eye(n, k=-1)
    return D.T @ np.diag(K) @ D, M


def rays_invariants(s, sv, p):
    """(T + V, Px, Py, H) of a robot whose parts are two-direction fins (docs/model.md §12.8),
    from the reference kinematics ray by ray: T = 1/2 nu^T M nu with each ray a chain of its
    strip's structural inertia and the sectional added mass coupling the rays' segments of
    the same span (Eq. P8), V the rays' joint springs and the plate's chordwise and twist
    energy; momentum in inertial axes, H about the origin."""
    from pecfin.physics.reference_chain import (chain_geometry, generalised_velocities,
                                                twist_jacobian)
    ndof = int(p[L.ROBOT.n_dof])
    M = np.zeros((ndof, ndof))
    M[0, 0], M[1, 1], M[2, 2] = p[L.ROBOT.m_x], p[L.ROBOT.m_y], p[L.ROBOT.I_z]
    M[1, 2] = M[2, 1] = p[L.ROBOT.Y_rdot]
    V = 0.0
    for f, a in enumerate(L.part_offsets(p)):
        N, m = int(p[a + L.PART.n]), int(p[a + L.PART.rays])
        ns, col, th_at = N // m, int(p[a + L.PART.col]), int(p[a + L.PART.theta_at])
        inertia = L.part_array(p, a, "ray_inertia").reshape(m, 4)
        KS = L.part_array(p, a, "K_S").reshape(m, ns)
        A = L.part_array(p, a, "plate_A").reshape(m, m)
        l = p[a + L.PART.seg_len]
        rows = []
        for j in range(m):
            th = s[th_at + j * ns:th_at + (j + 1) * ns]
            geo = chain_geometry(th, p[a + L.PART.sigma], l, p[a + L.PART.mount_x],
                                 p[a + L.PART.mount_y], p[a + L.PART.mount_cos],
                                 p[a + L.PART.mount_sin])
            J1, J2, Jw = twist_jacobian(*geo, p[a + L.PART.sigma], col + j * ns, ndof, True)
            m1, m2, kc, ki = inertia[j]
            M += m1 * J1.T @ J1 + m2 * J2.T @ J2 + kc * (J2.T @ Jw + Jw.T @ J2) + ki * Jw.T @ Jw
            V += 0.5 * np.sum(KS[j] * np.diff(np.concatenate([[sv[2 * f]], th])) ** 2)
            rows.append((J2, Jw))
        for j in range(m):               # the water: segment i of ray j with segment i of ray k
            for k in range(m):
                (J2j, Jwj), (J2k, Jwk) = rows[j], rows[k]
                M += A[j, k] * (l * J2j.T @ J2k + 0.5 * l * l * (J2j.T @ Jwk + Jwj.T @ J2k)
                                + l ** 3 / 3.0 * Jwj.T @ Jwk)
        from pecfin.physics import plate as P     # K from the matrices, not the kernel's
        R = P.Rigidities(1.0, p[a + L.PART.plate_D2], p[a + L.PART.plate_nu12],
                         p[a + L.PART.plate_D66])
        span, chord = l * ns, p[a + L.PART.chord]
        K = (P.chordwise_stiffness(m, ns, span, chord, R.D2, R.nu12)
             + P.twist_stiffness(m, ns, span, chord, R.D66))
        rel = s[th_at:th_at + N] - sv[2 * f]
        V += 0.5 * rel @ K @ rel
    nu = generalised_velocities(s, p)
    mom = M @ nu
    c, sn = np.cos(s[L.PSI]), np.sin(s[L.PSI])
    Px, Py = c * mom[0] - sn * mom[1], sn * mom[0] + c * mom[1]
    return 0.5 * nu @ mom + V, Px, Py, mom[2] + s[L.X] * Py - s[L.Y] * Px


def check_mirror(cfg, duration=3.0, **kw):
    """Forward swimming stays straight (v, r below 1e-9) and the turns mirror: turn-left's Y,
    psi and right fin are turn-right's -Y, -psi and left fin, to 1e-9. ``kw``: simulate's
    tolerances. Returns turn-left's run."""
    import pecfin
    kw = dict(frequency=1.5, duration=duration, **kw)
    fwd = pecfin.simulate(cfg, mode="forward", **kw)
    assert np.max(np.abs(fwd.v)) < 1e-9 and np.max(np.abs(fwd.r)) < 1e-9
    left = pecfin.simulate(cfg, mode="turn-left", **kw)
    right = pecfin.simulate(cfg, mode="turn-right", **kw)
    np.testing.assert_allclose(left.Y, -right.Y, atol=1e-9)
    np.testing.assert_allclose(left.psi, -right.psi, atol=1e-9)
    np.testing.assert_allclose(left.fin_angles("right"), right.fin_angles("left"), atol=1e-9)
    return left
