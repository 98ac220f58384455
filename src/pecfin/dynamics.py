"""Equations of motion of the whole robot, in two formulations (MODEL.md 3, 5, D5, D7, D8).

``coupled`` (default, D7): body plus 2n fin segments as one planar multibody system. Each
part k has a constant inertia K_k on its own twist xi_k (body: diag(m_x, m_y, I_z) with the
strips' sway-yaw coupling; segment: :func:`pecfin.fin.segment_inertia`) and obeys Kirchhoff's
equations in its own frame, d(K xi)/dt + ad*(xi) K xi = F. The twists are xi_k = J_k nu, with
generalised velocities nu = (u, v, r, thetadot_L, thetadot_R), and the principle of virtual
power gives  M(theta) nudot = sum_k J_k^T (F_k - K_k b_k - ad*_k) + Q_joints,
M = sum_k J_k^T K_k J_k, b_k = Jdot_k nu. Without fins it is Eqs. (1)-(5) in Kirchhoff's
consistent form m_x udot - m_y v r = f_x, m_y vdot + m_x u r = f_y, I_z rdot - (m_x - m_y) u v = tau_z.
The fins' angles are relative to the body, so the joint-1 reaction torque reaches the body.

``paper`` (D8): the same exact chain dynamics with the root fixed in the body frame (body
motion enters the fins only through the water velocity), the body loaded by the root force
F_0 = sum_i (F_h,i - m_p a_i) with moment r_C x F_0 (Eqs. 22, 35, 36) and the body equations
as printed, Eqs. (3)-(5).

Both are pure functions of (t, y, p): compiled by numba, or plain NumPy with NUMBA_DISABLE_JIT.
"""
import numpy as np

from . import layout as L
from ._jit import jit
from .actuation import servo_angles
from .fin import chain_geometry, twist_bias, twist_jacobian
from .hydro.blade_element import segment_forces
from .hydro.body_forces import body_forces

#: names of the diagnostic outputs of :func:`evaluate`
DIAGNOSTICS = ("fin_fx", "fin_fy", "fin_mz", "body_fx", "body_fy", "body_mz",
               "p_servo", "p_diss", "p_water", "p_servo_positive")


@jit
def _joint_torques(theta, thetadot, th0, thd0, KS, KD):
    """tau_i = K_S (theta_i - theta_{i-1}) + K_D (thetadot_i - thetadot_{i-1}), theta_0 the servo
    (Eq. 24); returns tau and the generalised joint force on each angle, -tau_i + tau_{i+1}."""
    n = theta.shape[0]
    prev = np.empty(n)
    prevd = np.empty(n)
    prev[0], prevd[0] = th0, thd0
    prev[1:], prevd[1:] = theta[:-1], thetadot[:-1]
    rel_d = thetadot - prevd
    tau = KS * (theta - prev) + KD * rel_d
    q = -tau
    q[:-1] += tau[1:]
    return tau, q, KD * rel_d * rel_d


@jit
def evaluate(t, y, p, servo):
    """State derivative and diagnostics at (t, y) for servo = (th0_L, thd0_L, th0_R, thd0_R).

    Diagnostics (see DIAGNOSTICS): the fins' hydrodynamic force on the robot in body axes and
    its moment about C; the body's drag + lift force and yaw moment (Eqs. 29-34); servo power
    sum M_1 thetadot_0, joint dissipation sum K_D (dthetadot)^2, power given to the water
    -[sum dF.w + f_body.(u, v) + M_D r], and the servo power counting positive parts only.
    """
    n, k = int(p[L.N_SEG]), int(p[L.N_QUAD])
    fins = p[L.FINS] == 1.0
    paper = p[L.FORM] == 1.0
    u, v, r, psi = y[L.U], y[L.V], y[L.R], y[L.PSI]
    rho, l, chord = p[L.RHO], p[L.SEGLEN], p[L.CHORD]
    m1, m2, kc, ki, mp = p[L.KM1], p[L.KM2], p[L.KC], p[L.KI], p[L.MP]
    KS = p[L.HEADER:L.HEADER + n]
    KD = p[L.HEADER + n:L.HEADER + 2 * n]
    nodes = p[L.HEADER + 2 * n:L.HEADER + 2 * n + k]
    weights = p[L.HEADER + 2 * n + k:L.HEADER + 2 * n + 2 * k]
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
        # Kirchhoff's equations of the body (MODEL.md 3, D5): K0 = [[mx,0,0],[0,my,Y],[0,Y,Iz]]
        M[0, 0], M[1, 1], M[2, 2], M[1, 2], M[2, 1] = mx, my, iz, yr, yr
        mu0, mu1 = mx * u, my * v + yr * r
        Q[0] = fx + r * mu1
        Q[1] = fy - r * mu0
        Q[2] = md - (u * mu1 - v * mu0)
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
        # Eqs. (3)-(5) as printed, loaded by Eqs. (32)-(34)
        dy[L.U] = ((mb - my) * v * r + fx + F0x) / mx
        dy[L.V] = (-(mx - mb) * u * r + fy + F0y) / my
        dy[L.R] = (md + M0) / iz
    else:
        nudot = np.linalg.solve(M, Q)
        dy[L.U], dy[L.V], dy[L.R] = nudot[0], nudot[1], nudot[2]
        if fins:
            dy[L.BODY + 2 * n:L.BODY + 4 * n] = nudot[3:]
    # kinematics, Eqs. (6)-(8)
    c, s = np.cos(psi), np.sin(psi)
    dy[L.X] = u * c - v * s
    dy[L.Y] = u * s + v * c
    dy[L.PSI] = r
    if y.shape[0] == n_base + L.EXTRA_ENERGY:
        dy[n_base], dy[n_base + 1], dy[n_base + 2], dy[n_base + 3] = diag[6], diag[7], diag[8], diag[9]
    return dy, diag


@jit
def rhs(t, y, p):
    """dy/dt for the servo profile encoded in p (strokes or sampled table)."""
    return evaluate(t, y, p, servo_angles(t, p))[0]


@jit
def mass_matrix_and_energy(y, p):
    """Kinetic energy T (with all added masses) and joint potential V of the coupled system,
    and its total linear momentum (inertial axes) and angular momentum about the origin."""
    n = int(p[L.N_SEG])
    fins = p[L.FINS] == 1.0
    nf = 2 if fins else 0
    ndof = 3 + nf * n
    l = p[L.SEGLEN]
    m1, m2, kc, ki = p[L.KM1], p[L.KM2], p[L.KC], p[L.KI]
    M = np.zeros((ndof, ndof))
    M[0, 0], M[1, 1], M[2, 2], M[1, 2], M[2, 1] = p[L.MX], p[L.MY], p[L.IZ], p[L.YR], p[L.YR]
    nu = np.zeros(ndof)
    nu[0], nu[1], nu[2] = y[L.U], y[L.V], y[L.R]
    if fins:
        nu[3:] = y[L.BODY + 2 * n:L.BODY + 4 * n]
    for f in range(nf):
        sigma = 1.0 - 2.0 * f
        th = y[L.BODY + f * n:L.BODY + (f + 1) * n]
        e1x, e1y, e2x, e2y, px, py, S, C = chain_geometry(th, sigma, l, p[L.ROOTX], p[L.ROOTY])
        J1, J2, Jw = twist_jacobian(e1x, e1y, e2x, e2y, px, py, S, C, sigma, 3 + f * n, ndof, True)
        M += J1.T @ (m1 * J1) + J2.T @ (m2 * J2) + kc * (J2.T @ Jw + Jw.T @ J2) + ki * (Jw.T @ Jw)
    mom = M @ nu                       # (p_x, p_y, h_C) in body axes, then conjugate momenta
    T = 0.5 * nu @ mom
    c, s = np.cos(y[L.PSI]), np.sin(y[L.PSI])
    Px = c * mom[0] - s * mom[1]
    Py = s * mom[0] + c * mom[1]
    H = mom[2] + y[L.X] * Py - y[L.Y] * Px
    return M, T, Px, Py, H


@jit
def center_of_mass(y, p):
    """Centre of mass of the whole robot (body at C, each segment's structural mass m_fin/n at
    its midpoint), inertial axes [m]."""
    n = int(p[L.N_SEG])
    l = p[L.SEGLEN]
    mb = p[L.MB]
    ms = p[L.MSEG]
    cx, cy, mtot = 0.0, 0.0, mb
    if p[L.FINS] == 1.0:
        for f in range(2):
            sigma = 1.0 - 2.0 * f
            th = y[L.BODY + f * n:L.BODY + (f + 1) * n]
            e1x, e1y, e2x, e2y, px, py, S, C = chain_geometry(th, sigma, l, p[L.ROOTX], p[L.ROOTY])
            cx += ms * np.sum(px + 0.5 * l * e1x)
            cy += ms * np.sum(py + 0.5 * l * e1y)
            mtot += n * ms
    cx, cy = cx / mtot, cy / mtot
    c, s = np.cos(y[L.PSI]), np.sin(y[L.PSI])
    return y[L.X] + c * cx - s * cy, y[L.Y] + s * cx + c * cy


@jit
def jacobian(t, y, p, servo):
    """d(dy/dt)/dy by forward differences with steps sqrt(eps) max(|y_j|, 1e-6): bounded steps,
    so that a stiff state never probes the model far from where it is."""
    f0 = evaluate(t, y, p, servo)[0]
    n = y.shape[0]
    J = np.empty((n, n))
    yp = y.copy()
    for j in range(n):
        h = 1.49e-8 * max(abs(y[j]), 1e-6)
        yp[j] = y[j] + h
        J[:, j] = (evaluate(t, yp, p, servo)[0] - f0) / h
        yp[j] = y[j]
    return J
