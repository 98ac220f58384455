"""The straightforward implementation of the same equations: vectorised NumPy.

It builds the twist Jacobians of :mod:`pecfin.fin` as dense matrices and assembles the mass
matrix with matrix products, equation by equation as in :mod:`pecfin.dynamics`, whose
compiled, loop-based :func:`~pecfin.physics.dynamics.evaluate` is the one pecfin integrates. This
copy exists for two reasons: it is the baseline of ``benchmarks/run.py`` (run with
``NUMBA_DISABLE_JIT=1`` it is plain NumPy), and ``tests/test_reference.py`` holds the two
implementations to each other on random states, in both formulations.
"""
import numpy as np

from pecfin.physics import layout as L
from pecfin._jit import jit
from pecfin.physics.actuation import servo_angles
from pecfin.physics.dynamics import _joint_torques, body_kirchhoff, fin_arrays, kinematics_and_energy, printed_body_equations
from pecfin.physics.chain import chain_geometry, twist_bias, twist_jacobian
from pecfin.physics.hydro.blade_element import segment_forces
from pecfin.physics.hydro.body_forces import body_forces


@jit
def evaluate_reference(t, y, p, servo):
    """:func:`pecfin.physics.dynamics.evaluate`, written with dense twist Jacobians (see module doc):
    the same state derivative and diagnostics."""
    n, k, KS, KD, nodes, weights = fin_arrays(p)
    fins = p[L.FINS] == 1.0
    paper = p[L.FORM] == 1.0
    u, v, r = y[L.U], y[L.V], y[L.R]
    rho, l, chord = p[L.RHO], p[L.SEGLEN], p[L.CHORD]
    m1, m2, kc, ki, mp = p[L.KM1], p[L.KM2], p[L.KC], p[L.KI], p[L.MP]
    mx, my, iz, yr, mb = p[L.MX], p[L.MY], p[L.IZ], p[L.YR], p[L.MB]

    nf = 2 if fins else 0
    n_base = L.BODY + 4 * n * nf // 2
    dy = np.zeros(y.shape[0])
    diag = np.zeros(10)
    if not (np.all(np.isfinite(y)) and np.all(np.isfinite(servo))):
        return dy + np.nan, diag + np.nan       # the integrator reports the divergence
    ndof = 3 + nf * n
    nu = np.zeros(ndof)
    nu[0], nu[1], nu[2] = u, v, r
    if fins:
        nu[3:] = y[L.BODY + 2 * n:L.BODY + 4 * n]

    # body: drag, lift, yaw moment (Eqs. 29-34)
    fx, fy, md = body_forces(u, v, r, rho, p[L.SA], p[L.CD], p[L.CL], p[L.CM],
                             p[L.LIFT_BOUNDED] == 1.0)
    diag[3], diag[4], diag[5] = fx, fy, md
    diag[8] = -(fx * u + fy * v + md * r)

    M = np.zeros((ndof, ndof))
    Q = np.zeros(ndof)
    if not paper:
        body_kirchhoff(M, Q, u, v, r, mx, my, iz, yr, fx, fy, md)
    F0x, F0y, M0 = 0.0, 0.0, 0.0          # paper formulation: fins' load on the body

    for f in range(nf):
        sigma = 1.0 - 2.0 * f                                   # +1 left, -1 right
        th = y[L.BODY + f * n:L.BODY + (f + 1) * n]
        om = y[L.BODY + 2 * n + f * n:L.BODY + 2 * n + (f + 1) * n]
        th0, thd0 = servo[2 * f], servo[2 * f + 1]
        e1x, e1y, e2x, e2y, px, py, S, C = chain_geometry(th, sigma, l, p[L.ROOTX], p[L.ROOTY])
        col = 3 + f * n
        J1, J2, Jw = twist_jacobian(e1x, e1y, e2x, e2y, px, py, S, C, sigma, col, ndof, True)
        a1, a2, w = J1 @ nu, J2 @ nu, Jw @ nu                  # twists relative to still water
        f1, f2, mh, pw = segment_forces(a1, a2, w, l, chord, rho, nodes, weights)
        tau, qj, diss = _joint_torques(th, om, th0, thd0, KS, KD)
        fxs, fys = f1 * e1x + f2 * e2x, f1 * e1y + f2 * e2y    # segment forces, body axes
        diag[0] += np.sum(fxs)
        diag[1] += np.sum(fys)
        diag[2] += np.sum(mh + px * fys - py * fxs)
        p_servo = -tau[0] * thd0                                # servo torque M_1 = -tau_1
        diag[6] += p_servo
        diag[9] += max(p_servo, 0.0)                            # a servo recovers no energy
        diag[7] += np.sum(diss)
        diag[8] += -np.sum(pw)
        if not paper:
            # Kirchhoff per segment: inertial wrench K b + ad*(xi) K xi (D7, D13)
            b1, b2 = twist_bias(a1, a2, om, r, S, C, sigma)
            mu1s, mu2s = m1 * a1, m2 * a2 + kc * w
            W1 = m1 * b1 - w * mu2s
            W2 = m2 * b2 + w * mu1s
            W3 = kc * b2 + a1 * mu2s - a2 * mu1s
            M += J1.T @ (m1 * J1) + J2.T @ (m2 * J2) + kc * (J2.T @ Jw + Jw.T @ J2) \
                + ki * (Jw.T @ Jw)
            Q += J1.T @ (f1 - W1) + J2.T @ (f2 - W2) + Jw.T @ (mh - W3)
            Q[col:col + n] += qj                                # Eq. (24)
        else:
            # chain in the body frame (D8): twists from the fin's own motion only
            R1, R2, Rw = twist_jacobian(e1x, e1y, e2x, e2y, px, py, S, C, sigma, 0, n, False)
            ar1, ar2, wr = R1 @ om, R2 @ om, Rw @ om
            b1, b2 = twist_bias(ar1, ar2, om, 0.0, S, C, sigma)
            mu1s, mu2s = m1 * ar1, m2 * ar2 + kc * wr
            W1 = m1 * b1 - wr * mu2s
            W2 = m2 * b2 + wr * mu1s
            W3 = kc * b2 + ar1 * mu2s - ar2 * mu1s
            Mf = R1.T @ (m1 * R1) + R2.T @ (m2 * R2) + kc * (R2.T @ Rw + Rw.T @ R2) \
                + ki * (Rw.T @ Rw)
            Qf = R1.T @ (f1 - W1) + R2.T @ (f2 - W2) + Rw.T @ (mh - W3) + qj
            thdd = np.linalg.solve(Mf, Qf)
            dy[L.BODY + 2 * n + f * n:L.BODY + 2 * n + (f + 1) * n] = thdd
            # root force F_0 = sum_i (F_h,i - m_p a_i), a_i of the segment's midpoint relative
            # to the body (Eq. 22); n = sigma e2
            gx = l * (sigma * e2x * thdd - e1x * om * om)
            gy = l * (sigma * e2y * thdd - e1y * om * om)
            acx = np.cumsum(gx) - 0.5 * gx
            acy = np.cumsum(gy) - 0.5 * gy
            fx0 = np.sum(fxs - mp * acx)
            fy0 = np.sum(fys - mp * acy)
            F0x += fx0
            F0y += fy0
            M0 += p[L.ROOTX] * fy0 - sigma * p[L.ROOTY] * fx0       # Eqs. (35)-(36)
        dy[L.BODY + f * n:L.BODY + (f + 1) * n] = om

    if paper:
        printed_body_equations(dy, u, v, r, mb, mx, my, iz, fx + F0x, fy + F0y, md + M0)
    else:
        nudot = np.linalg.solve(M, Q)
        dy[L.U], dy[L.V], dy[L.R] = nudot[0], nudot[1], nudot[2]
        if fins:
            dy[L.BODY + 2 * n:L.BODY + 4 * n] = nudot[3:]
    kinematics_and_energy(dy, y, diag, n_base)
    return dy, diag


@jit
def rhs_reference(t, y, p):
    """dy/dt by the reference implementation."""
    return evaluate_reference(t, y, p, servo_angles(t, p))[0]
