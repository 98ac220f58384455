"""Quasi-steady drag, lift and yaw-damping moment of the body (Eqs. 29-34; docs/model.md §6, D9).

F_D = 1/2 rho |V|^2 S_A C_D against the velocity V = (u, v); F_L = 1/2 rho |V|^2 S_A C_L g(beta)
normal to it, beta = atan2(v, u), with g(beta) = beta as printed (Eq. 30) or the bounded
sin(2 beta)/2, equal to beta for small beta, zero sideways and backwards (D9);
M_D = -C_M r^2 sgn(r) (Eq. 31). Resolved in body axes by Eqs. (32)-(34).
"""
import numpy as np

from pecfin._jit import jit


@jit
def body_forces(u, v, r, rho, area, c_drag, c_lift, c_yaw, bounded):
    """(f_x, f_y, M_D) of drag, lift and yaw damping on the body, body axes."""
    speed2 = u * u + v * v
    if speed2 == 0.0:
        return 0.0, 0.0, -c_yaw * r * abs(r)
    speed = np.sqrt(speed2)
    cb, sb = u / speed, v / speed
    beta = np.arctan2(v, u)
    q = 0.5 * rho * speed2 * area
    F_D = q * c_drag                                        # Eq. (29)
    F_L = q * c_lift * (sb * cb if bounded else beta)       # Eq. (30), D9
    fx = -F_D * cb + F_L * sb                               # Eq. (32)
    fy = -F_D * sb - F_L * cb                               # Eq. (33)
    return fx, fy, -c_yaw * r * abs(r)                      # Eq. (31)
