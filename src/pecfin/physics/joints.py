"""The passive joints of a chain: torsional springs and dampers (Eq. 24; docs/model.md D2, D12)."""
from pecfin._jit import jit_inline


@jit_inline
def joint_torque(theta, theta_prev, omega, omega_prev, K_S, K_D):
    """tau_i = K_S (theta_i - theta_{i-1}) + K_D (thetadot_i - thetadot_{i-1}) (Eq. 24), with
    theta_0 the servo for joint 1, and the power K_D (dthetadot)^2 it dissipates. tau acts
    -tau on segment i and +tau on segment i-1 (the servo arm for i = 1). Elementwise."""
    rel_d = omega - omega_prev
    return K_S * (theta - theta_prev) + K_D * rel_d, K_D * rel_d * rel_d


#: how fast a rigid joint's angle error decays [1/s]: the constraint's stabilisation rate
#: (docs/model.md §11.4), much faster than any beat (a 2 Hz beat: 12.6 rad/s)
RIGID_RATE = 200.0


@jit_inline
def rigid_joint_acceleration(theta, omega, theta0, omega0, alpha0):
    """The acceleration a rigid joint imposes on its segment (docs/model.md §11.4): the servo's
    acceleration alpha0, with the angle and rate errors fed back critically damped at
    :data:`RIGID_RATE` (Baumgarte), so that the segment follows the servo exactly up to the
    integration error and recovers from an inconsistent start.

    Parameters
    ----------
    theta, omega : float
        The segment's angle [rad] and rate [rad/s].
    theta0, omega0, alpha0 : float
        The servo's angle [rad], rate [rad/s] and acceleration [rad/s^2].
    """
    k = RIGID_RATE
    return alpha0 + 2.0 * k * (omega0 - omega) + k * k * (theta0 - theta)


@jit_inline
def prescribe_coordinate(M, Q, c, acc, m, row):
    """Impose nudot_c = acc on M nudot = Q (M's lower triangle, size m, changed in place): the
    column moves to the right-hand side, row and column c become the identity's. The original
    row c of M and Q[c] are kept in ``row`` (length m + 1): the constraint's torque is then
    row[:m] . nudot - row[m] (:func:`constraint_torque`).

    Parameters
    ----------
    M, Q : ndarray
        Mass matrix (lower triangle) and generalised forces.
    c : int
        The prescribed coordinate.
    acc : float
        Its acceleration [rad/s^2].
    m : int
        Size of the system.
    row : ndarray
        float64[m + 1], written.
    """
    for b in range(m):
        row[b] = M[c, b] if b <= c else M[b, c]
    row[m] = Q[c]
    for b in range(m):
        if b != c:
            Q[b] -= row[b] * acc
    for b in range(c):
        M[c, b] = 0.0
    for b in range(c + 1, m):
        M[b, c] = 0.0
    M[c, c] = 1.0
    Q[c] = acc


@jit_inline
def constraint_torque(row, nudot, m):
    """The torque a prescribed coordinate's constraint exerts [N m]: its row of M nudot - Q,
    from the row :func:`prescribe_coordinate` kept.

    Parameters
    ----------
    row : ndarray
        float64[m + 1]: the original row of M, then Q.
    nudot : ndarray
        The generalised accelerations.
    m : int
        Size of the system.
    """
    s = -row[m]
    for b in range(m):
        s += row[b] * nudot[b]
    return s
