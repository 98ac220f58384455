"""Equations of motion of the whole robot, in two formulations (MODEL.md 3, 5, D5, D7, D8).

``coupled`` (default, D7): body plus 2n fin segments as one planar multibody system. Each
part k has a constant inertia K_k on its own twist xi_k (body: diag(m_x, m_y, I_z) with the
strips' sway-yaw coupling; segment: :func:`pecfin.physics.chain.segment_inertia`) and obeys Kirchhoff's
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

from pecfin.physics import layout as L
from pecfin._jit import jit, jit_inline
from pecfin.physics.actuation import servo_angle
from pecfin.physics.chain import chain_geometry, twist_jacobian
from pecfin.physics.hydro.blade_element import element_forces
from pecfin.physics.hydro.body_forces import body_forces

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


@jit_inline
def _spd_solve(A, b):
    """Solve A x = b for symmetric positive definite A by Cholesky, in place: x overwrites b,
    and L (with 1/L_jj on the diagonal) A's lower triangle, the only part read. NaN if A is
    not positive definite (the integrator then reports the failure)."""
    m = b.shape[0]
    x = b
    for j in range(m):
        d = A[j, j]
        for k in range(j):
            d -= A[j, k] * A[j, k]
        if not d > 0.0:
            x[:] = np.nan
            return x
        d = np.sqrt(d)
        A[j, j] = 1.0 / d                      # the diagonal holds 1/L_jj: no divisions below
        for i in range(j + 1, m):
            s = A[i, j]
            for k in range(j):
                s -= A[i, k] * A[j, k]
            A[i, j] = s * A[j, j]
    for i in range(m):                      # L z = b
        s = x[i]
        for k in range(i):
            s -= A[i, k] * x[k]
        x[i] = s * A[i, i]
    for i in range(m - 1, -1, -1):          # L^T x = z
        s = x[i]
        for k in range(i + 1, m):
            s -= A[k, i] * x[k]
        x[i] = s * A[i, i]
    return x


@jit
def fin_arrays(p):
    """n, k and the views of p's tail: K_S[n], K_D[n], quadrature nodes[k] and weights[k]."""
    n, k = int(p[L.N_SEG]), int(p[L.N_QUAD])
    ks0, kd0, nd0, wt0, end = L.tails(n, k)
    return n, k, p[ks0:kd0], p[kd0:nd0], p[nd0:wt0], p[wt0:end]


@jit_inline
def body_kirchhoff(M, Q, u, v, r, mx, my, iz, yr, fx, fy, md):
    """The body's part of M and Q: Kirchhoff's equations in body axes (MODEL.md 3, D5) with
    K0 = [[m_x, 0, 0], [0, m_y, Y_rdot], [0, Y_rdot, I_z]] and the forces (f_x, f_y, M_D)."""
    M[0, 0], M[1, 1], M[2, 2], M[1, 2], M[2, 1] = mx, my, iz, yr, yr
    mu0, mu1 = mx * u, my * v + yr * r
    Q[0] += fx + r * mu1
    Q[1] += fy - r * mu0
    Q[2] += md - (u * mu1 - v * mu0)


@jit_inline
def printed_body_equations(dy, u, v, r, mb, mx, my, iz, fx, fy, tz):
    """Eqs. (3)-(5) as printed (the paper formulation, D8), loaded by Eqs. (32)-(34)."""
    dy[L.U] = ((mb - my) * v * r + fx) / mx
    dy[L.V] = (-(mx - mb) * u * r + fy) / my
    dy[L.R] = tz / iz


@jit_inline
def kinematics_and_energy(dy, y, diag, n_base):
    """Eqs. (6)-(8), and the energy integrals' rates when the state carries them."""
    u, v, r, psi = y[L.U], y[L.V], y[L.R], y[L.PSI]
    c, s = np.cos(psi), np.sin(psi)
    dy[L.X] = u * c - v * s
    dy[L.Y] = u * s + v * c
    dy[L.PSI] = r
    if y.shape[0] == n_base + L.EXTRA_ENERGY:
        dy[n_base], dy[n_base + 1], dy[n_base + 2], dy[n_base + 3] = diag[6], diag[7], diag[8], diag[9]


#: rows of evaluate's workspace: per segment (sin, cos, span and normal axes, pivot, force)
#: and per generalised coordinate of a fin's compact block (twist Jacobian rows, forces)
_SN, _CS, _E1X, _E1Y, _E2X, _E2Y, _PX, _PY, _F1, _F2, _G1, _G2, _GW, _QC = range(14)
_NROWS = 14


@jit
def evaluate(t, y, p, servo):
    """State derivative and diagnostics at (t, y) for servo = (th0_L, thd0_L, th0_R, thd0_R).

    Diagnostics (see DIAGNOSTICS): the fins' hydrodynamic force on the robot in body axes and
    its moment about C; the body's drag + lift force and yaw moment (Eqs. 29-34); servo power
    sum M_1 thetadot_0, joint dissipation sum K_D (dthetadot)^2, power given to the water
    -[sum dF.w + f_body.(u, v) + M_D r], and the servo power counting positive parts only.
    Written as loops over segments and blade elements (fast when compiled); the same
    equations with dense Jacobians are :func:`pecfin.physics.reference.evaluate_reference`.
    """
    return _evaluate(t, y, p, servo[0], servo[1], servo[2], servo[3])


@jit_inline
def _evaluate(t, y, p, th0_l, thd0_l, th0_r, thd0_r):
    """:func:`evaluate` with the servo angles and rates as scalars."""
    n, k = int(p[L.N_SEG]), int(p[L.N_QUAD])
    ks0, kd0, nd0, wt0, _ = L.tails(n, k)                   # read by index, not as views
    fins = p[L.FINS] == 1.0
    paper = p[L.FORM] == 1.0
    u, v, r = y[L.U], y[L.V], y[L.R]
    rho, l, chord = p[L.RHO], p[L.SEGLEN], p[L.CHORD]
    m1, m2, kc, ki, mp = p[L.KM1], p[L.KM2], p[L.KC], p[L.KI], p[L.MP]
    mx, my, iz, yr, mb = p[L.MX], p[L.MY], p[L.IZ], p[L.YR], p[L.MB]
    root_x, root_y = p[L.ROOTX], p[L.ROOTY]

    nf = 2 if fins else 0
    n_base = L.BODY + 4 * n * nf // 2
    dy = np.zeros(y.shape[0])
    diag = np.zeros(10)
    # (a non-finite state propagates NaN to dy: the integrator reports the divergence)

    # body: drag, lift, yaw moment (Eqs. 29-34)
    fx, fy, md = body_forces(u, v, r, rho, p[L.SA], p[L.CD], p[L.CL], p[L.CM],
                             p[L.LIFT_BOUNDED] == 1.0)
    diag[3], diag[4], diag[5] = fx, fy, md
    diag[8] = -(fx * u + fy * v + md * r)

    ndof = 3 + nf * n
    M = np.zeros((ndof, ndof))
    Q = np.zeros(ndof)
    if not paper:
        body_kirchhoff(M, Q, u, v, r, mx, my, iz, yr, fx, fy, md)
    F0x, F0y, M0 = 0.0, 0.0, 0.0          # paper formulation: the fins' load on the body

    nb = 0 if paper else 3                 # body columns in a fin's compact block
    nc = nb + n
    # one workspace, rows named _SN ... _QC (indexed, not sliced: views cost reference counts in
    # this hot loop), and the fin's compact mass matrix Mc (lower triangle)
    W = np.empty((_NROWS, nc))
    Mc = np.empty((nc, nc))
    for f in range(nf):
        sigma = 1.0 - 2.0 * f                                   # +1 left, -1 right
        th0i = L.BODY + f * n                                   # y[th0i + i] = theta_i
        om0i = L.BODY + 2 * n + f * n                           # y[om0i + i] = thetadot_i
        th0, thd0 = (th0_l, thd0_l) if f == 0 else (th0_r, thd0_r)
        col = 3 + f * n
        # chain geometry (fin.chain_geometry): span e1 = s, e2 = z x s, pivots A_i
        ax, ay = root_x, sigma * root_y
        for i in range(n):
            sni, csi = np.sin(y[th0i + i]), np.cos(y[th0i + i])
            W[_SN, i], W[_CS, i] = sni, csi
            W[_E1X, i], W[_E1Y, i], W[_E2X, i], W[_E2Y, i] = -sni, sigma * csi, -sigma * csi, -sni
            W[_PX, i], W[_PY, i] = ax, ay
            ax -= l * sni
            ay += l * sigma * csi
        Mc[:, :] = 0.0
        W[_QC, :] = 0.0
        for i in range(n):
            e1x, e1y, e2x, e2y = W[_E1X, i], W[_E1Y, i], W[_E2X, i], W[_E2Y, i]
            px, py = W[_PX, i], W[_PY, i]
            omi = y[om0i + i]
            # pivot velocity from the fin's own motion (e1.pdot = P1, e2.pdot = P2) and the
            # centripetal sums of fin.twist_bias
            P1, P2, Sc, Ss = 0.0, 0.0, 0.0, 0.0
            W[_G1, :], W[_G2, :], W[_GW, :] = 0.0, 0.0, 0.0
            for j in range(i):
                sd = l * (W[_SN, i] * W[_CS, j] - W[_CS, i] * W[_SN, j])   # l sin(theta_i - theta_j)
                cd = l * (W[_CS, i] * W[_CS, j] + W[_SN, i] * W[_SN, j])   # l cos(theta_i - theta_j)
                omj = y[om0i + j]
                P1 += sd * omj
                P2 += cd * omj
                Sc += cd * omj * omj
                Ss += sd * omj * omj
                W[_G1, nb + j], W[_G2, nb + j] = sd, sigma * cd
            P2 *= sigma
            W[_GW, nb + i] = sigma
            j1r = -(e2x * px + e2y * py)                         # e1 . (z x p_i)
            j2r = e1x * px + e1y * py                            # e2 . (z x p_i)
            a1 = e1x * u + e1y * v + j1r * r + P1                # twist relative to still water
            a2 = e2x * u + e2y * v + j2r * r + P2
            w = r + sigma * omi
            # blade elements, Eqs. (15)-(21)
            f1, f2, mh, pw = 0.0, 0.0, 0.0, 0.0
            for q in range(k):
                sq, wq = l * p[nd0 + q], l * p[wt0 + q]
                w2 = a2 + sq * w
                dft, dfn = element_forces(a1, w2, rho, chord)
                f1 += wq * dft
                f2 += wq * dfn
                mh += wq * sq * dfn
                pw += wq * (dft * a1 + dfn * w2)
            W[_F1, i], W[_F2, i] = f1, f2
            fxs, fys = f1 * e1x + f2 * e2x, f1 * e1y + f2 * e2y
            diag[0] += fxs
            diag[1] += fys
            diag[2] += mh + px * fys - py * fxs
            diag[8] -= pw
            # inertial wrench K b + ad*(xi) K xi of the segment (D7, D13); in the paper
            # formulation from the twist relative to the body (D8)
            if paper:
                A1, A2, Wz, rr = P1, P2, sigma * omi, 0.0
            else:
                A1, A2, Wz, rr = a1, a2, w, r
                W[_G1, 0], W[_G1, 1], W[_G1, 2] = e1x, e1y, j1r
                W[_G2, 0], W[_G2, 1], W[_G2, 2] = e2x, e2y, j2r
                W[_GW, 2] = 1.0
            b1 = sigma * omi * A2 - rr * P2 - Sc
            b2 = -sigma * omi * A1 + rr * P1 + sigma * Ss
            mu1s, mu2s = m1 * A1, m2 * A2 + kc * Wz
            W1 = m1 * b1 - Wz * mu2s
            W2 = m2 * b2 + Wz * mu1s
            W3 = kc * b2 + A1 * mu2s - A2 * mu1s
            hi = nb + i + 1                                      # entries beyond are zero
            for a in range(hi):
                g1a, g2a, gwa = W[_G1, a], W[_G2, a], W[_GW, a]
                W[_QC, a] += g1a * (f1 - W1) + g2a * (f2 - W2) + gwa * (mh - W3)
                for b in range(a + 1):                           # lower triangle (Cholesky)
                    g1b, g2b, gwb = W[_G1, b], W[_G2, b], W[_GW, b]
                    Mc[a, b] += (m1 * g1a * g1b + m2 * g2a * g2b
                                 + kc * (g2a * gwb + gwa * g2b) + ki * gwa * gwb)
        # joints, Eq. (24): tau_i = K_S (theta_i - theta_{i-1}) + K_D (thetadot_i - thetadot_{i-1})
        # acts -tau_i on segment i and +tau_i on segment i-1 (the servo arm for i = 1)
        prev, prevd = th0, thd0
        for i in range(n):
            rel_d = y[om0i + i] - prevd
            tau = p[ks0 + i] * (y[th0i + i] - prev) + p[kd0 + i] * rel_d
            W[_QC, nb + i] -= tau
            if i > 0:
                W[_QC, nb + i - 1] += tau
            else:
                p_servo = -tau * thd0                           # servo torque M_1 = -tau_1
                diag[6] += p_servo
                diag[9] += max(p_servo, 0.0)                    # a servo recovers no energy
            diag[7] += p[kd0 + i] * rel_d * rel_d
            prev, prevd = y[th0i + i], y[om0i + i]
            dy[th0i + i] = y[om0i + i]
        if not paper:
            for a in range(3):                                   # lower triangles only
                Q[a] += W[_QC, a]
                for b in range(a + 1):
                    M[a, b] += Mc[a, b]
                for b in range(n):
                    M[col + b, a] += Mc[3 + b, a]
            for a in range(n):
                Q[col + a] += W[_QC, 3 + a]
                for b in range(a + 1):
                    M[col + a, col + b] += Mc[3 + a, 3 + b]
        else:
            thdd = _spd_solve(Mc, W[_QC])
            for i in range(n):
                dy[om0i + i] = thdd[i]
            # root force F_0 = sum_i (F_h,i - m_p a_i), a_i of the segment's midpoint relative
            # to the body (Eq. 22; n = sigma e2), and its moment r_C x F_0 (Eqs. 35-36)
            sx, sy, fx0, fy0 = 0.0, 0.0, 0.0, 0.0
            for i in range(n):
                e1x, e1y, e2x, e2y = W[_E1X, i], W[_E1Y, i], W[_E2X, i], W[_E2Y, i]
                omi = y[om0i + i]
                gx = l * (sigma * e2x * thdd[i] - e1x * omi * omi)
                gy = l * (sigma * e2y * thdd[i] - e1y * omi * omi)
                fx0 += W[_F1, i] * e1x + W[_F2, i] * e2x - mp * (sx + 0.5 * gx)
                fy0 += W[_F1, i] * e1y + W[_F2, i] * e2y - mp * (sy + 0.5 * gy)
                sx += gx
                sy += gy
            F0x += fx0
            F0y += fy0
            M0 += root_x * fy0 - sigma * root_y * fx0

    if paper:
        printed_body_equations(dy, u, v, r, mb, mx, my, iz, fx + F0x, fy + F0y, md + M0)
    else:
        nudot = _spd_solve(M, Q)
        dy[L.U], dy[L.V], dy[L.R] = nudot[0], nudot[1], nudot[2]
        for a in range(nf * n):
            dy[L.BODY + 2 * n + a] = nudot[3 + a]
    kinematics_and_energy(dy, y, diag, n_base)
    return dy, diag


@jit
def rhs(t, y, p):
    """dy/dt for the servo profile encoded in p (strokes or sampled table)."""
    th0_l, thd0_l = servo_angle(t, p, 0)
    th0_r, thd0_r = servo_angle(t, p, 1)
    return _evaluate(t, y, p, th0_l, thd0_l, th0_r, thd0_r)[0]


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
