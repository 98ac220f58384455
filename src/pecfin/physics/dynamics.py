"""Equations of motion of the assembled robot, in two formulations (docs/model.md §3, §5, D5, D7, D8).

The robot is a body and any number of parts (appendages): today the two pectoral fin
chains, in general chains mounted anywhere on the body (:mod:`pecfin.physics.layout`). The
right-hand side is a short pipeline of named stages, each a kernel of its own module:

1. body forces (:func:`~pecfin.physics.hydro.body_forces.body_forces`, Eqs. 29-34) and the
   body's inertia (:func:`~pecfin.physics.body.body_kirchhoff`);
2. per part, :func:`chain_contribution`: servo angle, chain kinematics
   (:mod:`pecfin.physics.chain`), blade-element forces
   (:func:`~pecfin.physics.hydro.blade_element.segment_fluid_forces`, Eqs. 15-23), each
   segment's inertial wrench, and the joints (:func:`~pecfin.physics.joints.joint_torque`,
   Eq. 24), into the part's compact mass matrix and generalised forces;
3. assembly and solve: ``coupled`` scatters every part into one mass matrix M and force Q and
   solves M nudot = Q; ``paper`` solves each chain in the body frame and loads the body with
   its root force (:func:`paper_root_load`, Eqs. 22, 35-36), then Eqs. (3)-(5) as printed.
   A fin flexible in two directions (:func:`~pecfin.physics.rays.rays_contribution`,
   docs/model.md §12.8) writes its compact block as a chain does, ray by ray.
   A rigid root (the rigid caudal fin, docs/model.md §11.4) imposes its segment's
   acceleration on M nudot = Q before the solve.
   For a robot of chains (the default, ``p[ROBOT.recursive]``) stages 2-3 are instead
   :func:`~pecfin.physics.chain_recursive.parts_recursive`: the same equations by the O(n)
   articulated-body recursion (docs/model.md §5.6), from the same per-segment kernels;
4. kinematics (Eqs. 6-8) and the energy integrals' rates.

``coupled`` (default, D7): body plus every segment as one planar multibody system. Each
part k has a constant inertia K_k on its own twist xi_k and obeys Kirchhoff's equations in
its own frame, d(K xi)/dt + ad*(xi) K xi = F. The twists are xi_k = J_k nu, with
generalised velocities nu = (u, v, r, every part's joint rates), and the principle of
virtual power gives  M(theta) nudot = sum_k J_k^T (F_k - K_k b_k - ad*_k) + Q_joints,
M = sum_k J_k^T K_k J_k, b_k = Jdot_k nu. Without parts it is Eqs. (1)-(5) in Kirchhoff's
consistent form. The chains' angles are relative to the body, so the joint-1 reaction
torque reaches the body.

``paper`` (D8): the same exact chain dynamics with the root fixed in the body frame (body
motion enters the chains only through the water velocity), the body loaded by the root
force F_0 = sum_i (F_h,i - m_p a_i) with moment r_C x F_0 (Eqs. 22, 35, 36) and the body
equations as printed, Eqs. (3)-(5).

Both are pure functions of (t, y, p): compiled by numba, or plain NumPy with
NUMBA_DISABLE_JIT. :mod:`pecfin.physics.reference` derives the same equations with dense
Jacobians; the tests hold the two equal.
"""
import numpy as np

from pecfin._jit import jit, jit_inline
from pecfin.physics import chain as C
from pecfin.physics.actuation import servo_acceleration, servo_angle
from pecfin.physics.body import (body_kinematics, body_kirchhoff, hold_body_velocity,
                                 printed_body_equations)
from pecfin.physics.chain import segment_loads, twist_row
from pecfin.physics.chain_recursive import parts_recursive
from pecfin.physics.feathering import N_POST, plate_contribution, plate_servo_power
from pecfin.physics.hydro.body_forces import body_forces
from pecfin.physics.joints import (constraint_torque, joint_torque, prescribe_coordinate,
                                   rigid_joint_acceleration)
from pecfin.physics.layout import DIAG, DIAGNOSTICS, N_DIAG, PART, PART_CHAIN, R, ROBOT, U, V  # noqa: F401
from pecfin.physics.layout import PART_PLATE, PART_RAYS
from pecfin.physics.rays import rays_contribution


@jit_inline
def _spd_solve(A, b, m):
    """Solve A x = b on the leading m x m block, for symmetric positive definite A, by
    Cholesky, in place: x overwrites b[:m], and L (with 1/L_jj on the diagonal) A's lower
    triangle, the only part read. NaN if A is not positive definite (the integrator then
    reports the failure). The size is an argument, not a slice: views cost reference counts."""
    x = b
    for j in range(m):
        d = A[j, j]
        for k in range(j):
            d -= A[j, k] * A[j, k]
        if not d > 0.0:
            x[:m] = np.nan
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


@jit_inline
def chain_contribution(W, Mc, y, p, a, th0, thd0, u, v, r, rho, paper, diag):
    """One chain's compact mass matrix Mc (lower triangle) and generalised forces W[QC].

    The compact block has the body's three columns (u, v, r; none in the paper formulation,
    whose chain sees the body as fixed) followed by the chain's n joint rates. Adds the
    chain's fluid force, moment and powers to ``diag`` and writes nothing else.
    ``a``: offset of the part's block in p; (th0, thd0): its servo angle and rate; (u, v, r):
    the body's velocity relative to the water (D14) and yaw rate.
    """
    n, th_at, om_at, ks_at, kd_at, cmu, smu, sigma, l, m1, m2, kc, ki = C.chain_fields(p, a)
    nb = 0 if paper else 3
    # chain geometry: span e1, normal e2 = z x e1, pivots A_i = root + l sum_{j<i} e1_j
    ax, ay = p[a + PART.mount_x], p[a + PART.mount_y]
    for i in range(n):
        e1x, e1y, e2x, e2y = C.store_frame(W, i, y[th_at + i], cmu, smu, sigma, ax, ay)
        ax += l * e1x
        ay += l * e1y
    Mc[:, :] = 0.0
    W[C.QC, :] = 0.0
    for i in range(n):
        e1x, e1y, e2x, e2y = W[C.E1X, i], W[C.E1Y, i], W[C.E2X, i], W[C.E2Y, i]
        omi = y[om_at + i]
        W[C.G1, :], W[C.G2, :], W[C.GW, :] = 0.0, 0.0, 0.0
        P1, P2, Sc, Ss = twist_row(W, i, y, om_at, l, sigma, nb)
        W[C.GW, nb + i] = sigma
        f1, f2, mh, W1, W2, W3, j1r, j2r = segment_loads(W, i, p, a, omi, u, v, r, rho,
                                                         paper, diag, P1, P2, Sc, Ss)
        if not paper:
            W[C.G1, 0], W[C.G1, 1], W[C.G1, 2] = e1x, e1y, j1r
            W[C.G2, 0], W[C.G2, 1], W[C.G2, 2] = e2x, e2y, j2r
            W[C.GW, 2] = 1.0
        hi = nb + i + 1                                      # entries beyond are zero
        for c in range(hi):
            g1a, g2a, gwa = W[C.G1, c], W[C.G2, c], W[C.GW, c]
            W[C.QC, c] += g1a * (f1 - W1) + g2a * (f2 - W2) + gwa * (mh - W3)
            for b in range(c + 1):                           # lower triangle (Cholesky)
                g1b, g2b, gwb = W[C.G1, b], W[C.G2, b], W[C.GW, b]
                Mc[c, b] += (m1 * g1a * g1b + m2 * g2a * g2b
                             + kc * (g2a * gwb + gwa * g2b) + ki * gwa * gwb)
    # joints, Eq. (24)
    prev, prevd = th0, thd0
    for i in range(n):
        tau, diss = joint_torque(y[th_at + i], prev, y[om_at + i], prevd, p[ks_at + i],
                                 p[kd_at + i])
        W[C.QC, nb + i] -= tau
        if i > 0:
            W[C.QC, nb + i - 1] += tau
        else:
            p_servo = -tau * thd0                           # servo torque M_1 = -tau_1
            diag[DIAG.p_servo] += p_servo
            diag[DIAG.p_servo_positive] += max(p_servo, 0.0)   # a servo recovers no energy
        diag[DIAG.p_diss] += diss
        prev, prevd = y[th_at + i], y[om_at + i]


@jit_inline
def scatter_chain(M, Q, Mc, W, p, a):
    """Add a chain's compact block (body columns 0-2, then its joint rates) into the whole
    robot's M (lower triangle) and Q at the chain's columns (coupled formulation)."""
    n, col = int(p[a + PART.n]), int(p[a + PART.col])
    for c in range(3):
        Q[c] += W[C.QC, c]
        for b in range(c + 1):
            M[c, b] += Mc[c, b]
        for b in range(n):
            M[col + b, c] += Mc[3 + b, c]
    for c in range(n):
        Q[col + c] += W[C.QC, 3 + c]
        for b in range(c + 1):
            M[col + c, col + b] += Mc[3 + c, 3 + b]


@jit_inline
def paper_root_load(dy, W, Mc, y, p, a):
    """Paper formulation (D8): solve the chain in the body frame, write its angular
    accelerations, and return its load on the body: the root force
    F_0 = sum_i (F_h,i - m_p a_i), a_i of segment i's midpoint relative to the body (Eq. 22),
    and its moment r_C x F_0 about C (Eqs. 35-36)."""
    n, om_at = int(p[a + PART.n]), int(p[a + PART.omega_at])
    thdd = _spd_solve(Mc, W[C.QC], n)
    for i in range(n):
        dy[om_at + i] = thdd[i]
    return C.paper_root_force(W, thdd, y, p, a)


@jit_inline
def _parts_dense(t, y, p, servo, dy, diag, u, v, r, rho, paper, fx, fy, md):
    """Stages 2-3 of :func:`evaluate` by the dense assembly: every part's compact block,
    scattered into M and Q (or solved in the body frame, paper formulation), then solved."""
    n_parts, first = int(p[ROBOT.n_parts]), int(p[ROBOT.parts])
    ndof = int(p[ROBOT.n_dof])
    M = np.zeros((ndof, ndof))
    Q = np.zeros(ndof)
    if not paper:
        body_kirchhoff(M, Q, u, v, r, p[ROBOT.m_x], p[ROBOT.m_y], p[ROBOT.I_z],
                       p[ROBOT.Y_rdot], fx, fy, md)

    # stage 2: every part, one workspace for all
    nc = (0 if paper else 3) + int(p[ROBOT.max_n])
    W = np.empty((C.N_ROWS, nc))
    Mc = np.empty((nc, nc))
    Kp = np.empty((7, 6))                 # a feathering plate's inertia (and a spare row)
    post = np.empty((n_parts, N_POST))    # what a plate's servo power needs after the solve
    rigid = np.empty((n_parts, ndof + 1))  # a rigid root's row of M and Q (§11.4)
    F0x, F0y, M0 = 0.0, 0.0, 0.0          # paper formulation: the parts' load on the body
    for ip in range(n_parts):
        a = int(p[first + ip])
        if servo is None:
            th0, thd0 = servo_angle(t, p, a)
        else:
            th0, thd0 = servo[2 * ip], servo[2 * ip + 1]
        if p[a + PART.rigid_root] == 1.0:  # the acceleration it imposes (§11.4), until the solve
            post[ip, 0] = rigid_joint_acceleration(y[int(p[a + PART.theta_at])],
                                                   y[int(p[a + PART.omega_at])], th0, thd0,
                                                   servo_acceleration(t, p, a))
        if p[a + PART.kind] == PART_CHAIN:
            chain_contribution(W, Mc, y, p, a, th0, thd0, u, v, r, rho, paper, diag)
        elif p[a + PART.kind] == PART_PLATE:       # coupled formulation only (build_model)
            plate_contribution(W, Mc, Kp, post, ip, y, p, a, th0, thd0,
                               servo_acceleration(t, p, a), u, v, r, rho, diag)
        elif p[a + PART.kind] == PART_RAYS:        # coupled formulation only (build_model)
            rays_contribution(W, Mc, y, p, a, th0, thd0, u, v, r, rho, diag)
        th_at, om_at = int(p[a + PART.theta_at]), int(p[a + PART.omega_at])
        for i in range(int(p[a + PART.n])):
            dy[th_at + i] = y[om_at + i]
        # stage 3: assembly
        if paper:
            fx0, fy0, m0 = paper_root_load(dy, W, Mc, y, p, a)
            F0x += fx0
            F0y += fy0
            M0 += m0
        else:
            scatter_chain(M, Q, Mc, W, p, a)

    tow = p[ROBOT.tow] == 1.0
    if paper:
        printed_body_equations(dy, u, v, r, p[ROBOT.m_b], p[ROBOT.m_x], p[ROBOT.m_y],
                               p[ROBOT.I_z], fx + F0x, fy + F0y, md + M0)
        if tow:
            dy[U], dy[V], dy[R] = 0.0, 0.0, 0.0
    else:
        for ip in range(n_parts):          # rigid roots: the servo's motion imposed (§11.4)
            a = int(p[first + ip])
            if p[a + PART.rigid_root] == 1.0:
                prescribe_coordinate(M, Q, int(p[a + PART.col]), post[ip, 0], ndof, rigid[ip])
        if tow:
            hold_body_velocity(M, Q, ndof)
        nudot = _spd_solve(M, Q, ndof)
        dy[U], dy[V], dy[R] = nudot[0], nudot[1], nudot[2]
        for ip in range(n_parts):
            a = int(p[first + ip])
            om_at, col = int(p[a + PART.omega_at]), int(p[a + PART.col])
            for i in range(int(p[a + PART.n])):
                dy[om_at + i] = nudot[col + i]
            if p[a + PART.kind] == PART_PLATE:
                plate_servo_power(diag, post, ip, nudot, col, int(p[a + PART.n]))
            elif p[a + PART.rigid_root] == 1.0:     # the servo's torque on the rigid fin
                p_servo = constraint_torque(rigid[ip], nudot, ndof) * y[om_at]
                diag[DIAG.p_servo] += p_servo
                diag[DIAG.p_servo_positive] += max(p_servo, 0.0)


@jit
def evaluate(t, y, p, servo):
    """State derivative and diagnostics at (t, y) for the servo angles and rates ``servo`` =
    (theta0, thetadot0) of every part in turn.

    Diagnostics (:data:`pecfin.physics.layout.DIAGNOSTIC_FIELDS`): the parts' hydrodynamic
    force on the robot in body axes and its moment about C; the body's drag + lift force and
    yaw moment (Eqs. 29-34); servo power sum M_1 thetadot_0, joint dissipation
    sum K_D (dthetadot)^2, power given to the water -[sum dF.w + f_body.(u, v) + M_D r], and
    the servo power counting positive parts only.
    """
    return _evaluate(t, y, p, servo)


@jit_inline
def _evaluate(t, y, p, servo):
    """:func:`evaluate`; ``servo`` None: each part's servo from p (:func:`servo_angle`)."""
    paper = p[ROBOT.formulation] == 1.0
    u, v, r = y[U], y[V], y[R]          # relative to the water (docs/model.md D14)
    rho = p[ROBOT.rho]
    dy = np.zeros(y.shape[0])
    diag = np.zeros(N_DIAG)
    # (a non-finite state propagates NaN to dy: the integrator reports the divergence)

    # stage 1: the body, drag, lift, yaw moment (Eqs. 29-34) and its inertia
    fx, fy, md = body_forces(u, v, r, rho, p[ROBOT.S_A], p[ROBOT.C_D], p[ROBOT.C_L],
                             p[ROBOT.C_M], p[ROBOT.lift_bounded] == 1.0)
    diag[DIAG.body_fx], diag[DIAG.body_fy], diag[DIAG.body_mz] = fx, fy, md
    diag[DIAG.p_water] = -(fx * u + fy * v + md * r)
    if p[ROBOT.recursive] == 1.0:
        # stages 2-3 in O(n): the articulated-body recursion (docs/model.md §5.6)
        Mb = np.zeros((3, 3))
        Qb = np.zeros(3)
        if not paper:
            body_kirchhoff(Mb, Qb, u, v, r, p[ROBOT.m_x], p[ROBOT.m_y], p[ROBOT.I_z],
                           p[ROBOT.Y_rdot], fx, fy, md)
        F0x, F0y, M0 = parts_recursive(t, y, p, servo, dy, diag, Mb, Qb, u, v, r, rho,
                                       paper)
        if paper:
            printed_body_equations(dy, u, v, r, p[ROBOT.m_b], p[ROBOT.m_x], p[ROBOT.m_y],
                                   p[ROBOT.I_z], fx + F0x, fy + F0y, md + M0)
    else:
        _parts_dense(t, y, p, servo, dy, diag, u, v, r, rho, paper, fx, fy, md)
    # stage 4: kinematics (Eqs. 6-8) and the energy integrals
    body_kinematics(dy, y, p)
    e = int(p[ROBOT.energy_at])
    if e >= 0:
        dy[e], dy[e + 1] = diag[DIAG.p_servo], diag[DIAG.p_diss]
        dy[e + 2], dy[e + 3] = diag[DIAG.p_water], diag[DIAG.p_servo_positive]
    return dy, diag


@jit
def rhs(t, y, p):
    """dy/dt for the servo profiles encoded in p (strokes, held angles or a sampled table)."""
    return _evaluate(t, y, p, None)[0]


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
