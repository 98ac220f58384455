"""The uniform water current: a world-frame velocity that the fluid forces see the robot move
relative to (docs/model.md D14)."""
import numpy as np

from pecfin._jit import jit_inline
from pecfin.physics.layout import PSI, ROBOT


@jit_inline
def current_body_axes(y, p):
    """The uniform water current (world frame, p's current_x, current_y) in body axes at the
    heading y[PSI] [m/s]: the fluid forces see the velocity relative to it (docs/model.md D14).

    Parameters
    ----------
    y : float64[n]
        The state (its heading is read).
    p : float64[:]
        The parameter array (its current_x, current_y).
    """
    cx, cy = p[ROBOT.current_x], p[ROBOT.current_y]
    if cx == 0.0 and cy == 0.0:
        return 0.0, 0.0
    c, s = np.cos(y[PSI]), np.sin(y[PSI])
    return c * cx + s * cy, c * cy - s * cx
