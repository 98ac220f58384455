"""A small top-view renderer for the environments' ``render_mode="rgb_array"``: the body
outline, every fin segment, the trail and the goal, drawn on matplotlib's Agg canvas (a
Figure object: the user's backend is never changed).

Self-contained until the project's animation module lands; then the environments should
call that one (see docs/control.md).
"""
from __future__ import annotations

import math

import numpy as np

from pecfin.physics import layout as L
from pecfin.physics.layout import PART, part_offsets


def fin_points(model, y):
    """Per part, the pivots of its chain in the world frame [m]: a list of [n + 1, 2] arrays
    (segment i spans rows i and i + 1; the frame is docs/model.md D3's).

    Parameters
    ----------
    model : Model
    y : array
        The state.
    """
    p = model.p
    c, s = math.cos(y[L.PSI]), math.sin(y[L.PSI])
    out = []
    for i, a in enumerate(part_offsets(p)):
        th = y[model.layout.angles(i)]
        mc, ms, sg, l = p[a + PART.mount_cos], p[a + PART.mount_sin], p[a + PART.sigma], \
            p[a + PART.seg_len]
        e1x = mc * np.cos(th) - sg * ms * np.sin(th)
        e1y = ms * np.cos(th) + sg * mc * np.sin(th)
        bx = np.concatenate([[p[a + PART.mount_x]], p[a + PART.mount_x] + l * np.cumsum(e1x)])
        by = np.concatenate([[p[a + PART.mount_y]], p[a + PART.mount_y] + l * np.cumsum(e1y)])
        out.append(np.column_stack([y[L.X] + c * bx - s * by, y[L.Y] + s * bx + c * by]))
    return out


def top_view(model, y, trail=None, goal=None, tank=None, t=None, size=(480, 480)):
    """An RGB image [H, W, 3] uint8 of the robot seen from above.

    Parameters
    ----------
    model : Model
    y : array
        The state.
    trail : array [k, 2], optional
        Past positions of C [m].
    goal : (float, float), optional
        A goal to mark [m].
    tank : Tank, optional
        Walls to draw (and the view's extent).
    t : float, optional
        Time [s] for the title.
    size : (int, int)
        Image width and height [px].
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.patches import Ellipse
    dpi = 80
    fig = Figure(figsize=(size[0] / dpi, size[1] / dpi), dpi=dpi)
    canvas = FigureCanvasAgg(fig)
    ax = fig.add_axes([0.1, 0.1, 0.85, 0.82])
    body = model.config.body
    ax.add_patch(Ellipse((y[L.X], y[L.Y]), body.length, body.width,
                         angle=math.degrees(y[L.PSI]), fc="0.75", ec="k"))
    for pts in fin_points(model, y):
        ax.plot(pts[:, 0], pts[:, 1], "-o", color="C3", ms=2, lw=2)
    if trail is not None and len(trail):
        tr = np.asarray(trail)
        ax.plot(tr[:, 0], tr[:, 1], "-", color="C0", lw=1)
    if goal is not None:
        ax.plot([goal[0]], [goal[1]], "*", color="C2", ms=12)
    if tank is not None:
        ax.plot([tank.x_min, tank.x_max, tank.x_max, tank.x_min, tank.x_min],
                [tank.y_min, tank.y_min, tank.y_max, tank.y_max, tank.y_min], "k-", lw=1.5)
        ax.set_xlim(tank.x_min - 0.05, tank.x_max + 0.05)
        ax.set_ylim(tank.y_min - 0.05, tank.y_max + 0.05)
    else:
        ax.set_xlim(y[L.X] - 0.3, y[L.X] + 0.3)
        ax.set_ylim(y[L.Y] - 0.3, y[L.Y] + 0.3)
    ax.set_aspect("equal", adjustable="box")
    ax.set(xlabel="X [m]", ylabel="Y [m]")
    speed = math.hypot(y[L.U], y[L.V])
    ax.set_title(("" if t is None else f"t = {t:.2f} s, ") + f"speed {100 * speed:.2f} cm/s",
                 fontsize=9)
    canvas.draw()
    return np.asarray(canvas.buffer_rgba())[:, :, :3].copy()
