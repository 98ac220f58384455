"""The passive joints of a chain: torsional springs and dampers (Eq. 24; docs/model.md D2, D12)."""
from pecfin._jit import jit_inline


@jit_inline
def joint_torque(theta, theta_prev, omega, omega_prev, K_S, K_D):
    """tau_i = K_S (theta_i - theta_{i-1}) + K_D (thetadot_i - thetadot_{i-1}) (Eq. 24), with
    theta_0 the servo for joint 1, and the power K_D (dthetadot)^2 it dissipates. tau acts
    -tau on segment i and +tau on segment i-1 (the servo arm for i = 1). Elementwise."""
    rel_d = omega - omega_prev
    return K_S * (theta - theta_prev) + K_D * rel_d, K_D * rel_d * rel_d
