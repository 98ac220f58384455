"""The robot seen from above, drawn from :mod:`pecfin.solve.geometry`: :class:`TopView`
(the artists on any Axes), :func:`draw_frame` (one frame), :class:`Renderer` and
:func:`render_rgb` (RGB arrays: the environments' ``render_mode="rgb_array"`` and videos).

The hull is an ellipse of the body's length and width centred on C, every fin a polyline
through :func:`~pecfin.solve.geometry.ray_points` (each ray of a fin flexible in two
directions, so its cupping shows as the rays part), and the servo arm (of no length
in the model, docs/model.md D2) a stub of :data:`ARM_FRACTION` of the fin's span.
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np

from pecfin.errors import ConfigError
from pecfin.figures import agg_figure
from pecfin.physics.layout import U, V, X, Y
from pecfin.solve import geometry

#: the servo arm is drawn this fraction of the fin's span long (the model's has no length)
ARM_FRACTION = 0.3
#: part colours: the pectoral fins, then the appendages in turn
PART_COLORS = {"left": "tab:blue", "right": "tab:red"}
OTHER_COLORS = ("tab:green", "tab:purple", "tab:orange", "tab:brown")
HULL_FACE, HULL_EDGE, TRAIL = "0.85", "0.25", "0.45"
#: the colour of a goal's star (:meth:`Renderer.render`)
GOAL = "tab:green"


def _color(name: str, i: int) -> str:
    return PART_COLORS.get(name, OTHER_COLORS[i % len(OTHER_COLORS)])


def reach(model: Any) -> float:
    """Radius [m] around C that holds the hull and every part at any angle.

    Parameters
    ----------
    model : Model

    Returns
    -------
    float
    """
    cfg = model.config
    r = 0.5 * max(cfg.body.length, cfg.body.width)
    for name in model.parts:
        mx, my = geometry.mount(model, name)
        r = max(r, math.hypot(mx, my) + geometry.span_length(model, name))
    return float(r)


class TopView:
    """The artists of one top view on a matplotlib Axes: the hull, each part's segments (a
    polyline with a dot at every joint), servo arms and rigid-fin references, the trail and a
    line of text. Create once, then :meth:`update` with each state.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Where to draw (not cleared; limits are the caller's, see :func:`draw_frame`).
    model : Model
        The robot (``result.model``).
    frame : str
        "world": inertial axes X, Y [m]; "body": body axes, y across the screen and x (the
        nose) up, the fins' bending close up (:meth:`limits_body` turns the y axis round so
        that the left, port, fin is on the left as seen from above).
    trail : bool
        Draw the trajectory of C (world frame only).
    text : bool
        Draw time, speed and heading in the corner.
    """

    def __init__(self, ax: Any, model: Any, *, frame: str = "world", trail: bool = True,
                 text: bool = True) -> None:
        if frame not in ("world", "body"):
            raise ValueError(f"frame {frame!r}: 'world' or 'body'")
        self.ax, self.model, self.frame = ax, model, frame
        self.hull_body = geometry.hull_outline(model.config)
        (self.hull,) = ax.fill(*self.hull_body.T, facecolor=HULL_FACE, edgecolor=HULL_EDGE,
                               lw=1.0, zorder=2)
        (self.nose,) = ax.plot([], [], "v" if frame == "body" else "o", color=HULL_EDGE,
                               ms=3, zorder=3)
        self.parts, self.arms, self.rigid = {}, {}, {}
        for i, name in enumerate(model.parts):
            c = _color(name, i)
            (self.rigid[name],) = ax.plot([], [], ":", color="k", lw=1.0, alpha=0.8, zorder=6)
            (self.arms[name],) = ax.plot([], [], "-", color="0.3", lw=5.0, alpha=0.6,
                                         solid_capstyle="round", zorder=4)
            (self.parts[name],) = ax.plot([], [], "-o", color=c, lw=2.0, ms=3.0, zorder=5,
                                          label=name)
        self.trail = None
        if trail and frame == "world":
            (self.trail,) = ax.plot([], [], "-", color=TRAIL, lw=0.8, zorder=1)
        self.text = (ax.text(0.02, 0.98, "", transform=ax.transAxes, va="top", ha="left",
                             fontsize=8, family="monospace", zorder=6) if text else None)
        ax.set_aspect("equal", adjustable="box")

    def _screen(self, pts: Any, pose: Any) -> np.ndarray:
        """Body-axes points to the Axes' coordinates."""
        if self.frame == "body":
            return np.stack([pts[..., 1], pts[..., 0]], axis=-1)
        return geometry.to_world(pts, *pose)

    def update(self, state: Any, t: float | None = None, servo: Any = None,
               trail: Any = None) -> list[Any]:
        """Draw the robot at ``state``.

        Parameters
        ----------
        state : ndarray, shape (n_state,)
            Laid out by ``model.layout``.
        t : float, optional
            Time [s] for the text; also the servo's time if ``servo`` is not given.
        servo : ndarray, shape (2 n_parts,), optional
            Servo angles and rates (``Model.servo(t)``); without it and without ``t`` no arm
            is drawn.
        trail : ndarray, shape (k, 2), optional
            Past positions of C [m], world frame.

        Returns
        -------
        list
            The artists changed.
        """
        state = np.asarray(state, dtype=float)
        pose = geometry.body_pose(state)
        if servo is None and t is not None:
            servo = self.model.servo(t)
        self.hull.set_xy(self._screen(self.hull_body, pose))
        nose = self._screen(self.hull_body[:1], pose)
        self.nose.set_data(nose[:, 0], nose[:, 1])
        for i, name in enumerate(self.model.parts):
            rays = geometry.ray_points(self.model, state, name)      # every ray, one line
            pts = np.concatenate([np.vstack([self._screen(r, pose), [[np.nan, np.nan]]])
                                  for r in rays])[:-1]
            self.parts[name].set_data(pts[:, 0], pts[:, 1])
            if servo is None:
                self.arms[name].set_data([], [])
                self.rigid[name].set_data([], [])
                continue
            root = np.array(geometry.mount(self.model, name))
            e = np.array(geometry.span_axis(self.model, name, servo[2 * i]))
            span = geometry.span_length(self.model, name)
            arm = self._screen(np.array([root, root + ARM_FRACTION * span * e]), pose)
            rigid = self._screen(np.array([root, root + span * e]), pose)
            self.arms[name].set_data(arm[:, 0], arm[:, 1])
            self.rigid[name].set_data(rigid[:, 0], rigid[:, 1])
        changed = [self.hull, self.nose, *self.parts.values(), *self.arms.values(),
                   *self.rigid.values()]
        if self.trail is not None:
            xy = np.empty((0, 2)) if trail is None else np.asarray(trail, dtype=float)
            self.trail.set_data(xy[:, 0], xy[:, 1])
            changed.append(self.trail)
        if self.text is not None:
            speed = math.hypot(state[U], state[V]) * 100.0
            head = math.degrees(pose[2])
            t_txt = "" if t is None else f"t = {t:6.2f} s  "
            self.text.set_text(f"{t_txt}|v| = {speed:5.2f} cm/s  psi = {head:6.1f} deg")
            changed.append(self.text)
        return changed

    def limits_body(self, margin: float = 0.08) -> None:
        """Fixed limits of the body frame that hold the robot at any fin angle.

        Parameters
        ----------
        margin : float
            Extra room, as a fraction of :func:`reach`.
        """
        r = reach(self.model) * (1.0 + margin)
        self.ax.set_xlim(r, -r)                 # y to the left: port on the left, seen from above
        self.ax.set_ylim(-r, r)

    def limits_around(self, x: Any, y: Any, margin: float = 0.1) -> None:
        """World limits holding the points (x, y) [m] and the robot about any of them, as a
        square (the axes keep the aspect ratio 1).

        Parameters
        ----------
        x, y : float or ndarray
            Positions of C [m].
        margin : float
            Extra room, as a fraction of :func:`reach`.
        """
        r = reach(self.model) * (1.0 + margin)
        x, y = np.atleast_1d(x), np.atleast_1d(y)
        cx, cy = 0.5 * (np.min(x) + np.max(x)), 0.5 * (np.min(y) + np.max(y))
        h = 0.5 * max(np.ptp(x), np.ptp(y)) + r
        self.ax.set_xlim(float(cx - h), float(cx + h))
        self.ax.set_ylim(float(cy - h), float(cy + h))


def draw_frame(ax: Any, model: Any, state: Any, t: float | None = None, servo: Any = None, *,
               frame: str = "world", trail: Any = None, text: bool = True) -> TopView:
    """Draw the robot at one state on ``ax`` and set limits around it; returns the
    :class:`TopView` (call its ``update`` to move it).

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    model : Model
    state : ndarray, shape (n_state,)
    t : float, optional
        Time [s] (text; the servo's time if ``servo`` is not given).
    servo : ndarray, optional
        Servo angles and rates of every part (``Model.servo(t)``).
    frame : str
        "world" or "body" (see :class:`TopView`).
    trail : ndarray, shape (k, 2), optional
        Past positions of C [m] (world frame).
    text : bool
        Draw time, speed and heading.

    Returns
    -------
    TopView
    """
    view = TopView(ax, model, frame=frame, trail=trail is not None, text=text)
    view.update(state, t, servo, trail)
    if frame == "body":
        view.limits_body()
    else:
        xy = np.asarray(trail, float) if trail is not None and len(trail) else None
        x = state[X] if xy is None else np.append(xy[:, 0], state[X])
        y = state[Y] if xy is None else np.append(xy[:, 1], state[Y])
        view.limits_around(x, y)
    return view


class Renderer:
    """RGB images of the robot, one state at a time, for environments and videos: one
    figure, canvas and set of artists reused for every call (no pyplot, no backend change).

    Parameters
    ----------
    model : Model
    width, height : int
        Image size [pixels].
    frame : str
        "world" or "body" (:class:`TopView`).
    bounds : tuple of 4 floats, optional
        Fixed world limits (x_min, x_max, y_min, y_max) [m], e.g. a tank; without them the
        view follows the fish, ``half_width`` [m] either side of C.
    half_width : float, optional
        Half the width of a following view [m] (default four times :func:`reach`).
    trail : int
        Keep and draw up to this many past positions of C (0: none); :meth:`reset` clears them.
    """

    def __init__(self, model: Any, width: int = 480, height: int = 480, *, frame: str = "world",
                 bounds: Any = None, half_width: float | None = None, trail: int = 2000) -> None:
        for name, v in (("width", width), ("height", height)):
            if not (isinstance(v, (int, np.integer)) and 8 <= v <= 4096):
                raise ConfigError(f"renderer: {name}", v, "a whole number of pixels, 8 to 4096")
        if bounds is not None and not (len(bounds) == 4 and np.all(np.isfinite(bounds))
                                       and bounds[0] < bounds[1] and bounds[2] < bounds[3]):
            raise ConfigError("renderer: bounds", bounds,
                              "(x_min, x_max, y_min, y_max) [m], finite, min < max")
        self.model, self.bounds = model, bounds
        self.half_width = half_width or 4.0 * reach(model)
        dpi = 100
        self.fig = agg_figure(figsize=(width / dpi, height / dpi), dpi=dpi)
        self.canvas = self.fig.canvas
        self.ax = self.fig.add_axes((0, 0, 1, 1))
        self.ax.set_axis_off()
        self.view = TopView(self.ax, model, frame=frame, trail=trail > 0)
        self.ax.set_aspect("equal", adjustable="box")
        self.trail_size = int(trail)
        self._goal: Any = None
        self.reset()
        if frame == "body":
            self.view.limits_body()
        elif bounds is not None:
            self.ax.set_xlim(bounds[0], bounds[1])
            self.ax.set_ylim(bounds[2], bounds[3])
            self.ax.add_patch(_tank(self.ax, bounds))

    def reset(self) -> None:
        """Forget the trail (a new episode)."""
        self._trail = np.empty((0, 2))

    def render(self, state: Any, t: float | None = None, servo: Any = None, *,
               trail: Any = None, goal: Any = None) -> np.ndarray:
        """The image of ``state`` (see :meth:`TopView.update`).

        Parameters
        ----------
        state : ndarray, shape (n_state,)
        t : float, optional
            Time [s].
        servo : ndarray, optional
            Servo angles and rates of every part.
        trail : ndarray, shape (k, 2), optional
            Past positions of C [m] to draw instead of the ones kept (an environment's
            every step, whether rendered or not).
        goal : (float, float), optional
            A goal to mark [m] (world frame).

        Returns
        -------
        numpy.ndarray
            uint8, shape (height, width, 3).
        """
        state = np.asarray(state, dtype=float)
        if trail is None and self.trail_size:
            self._trail = np.vstack([self._trail, state[[X, Y]]])[-self.trail_size:]
            trail = self._trail
        self.view.update(state, t, servo, trail if self.trail_size else None)
        self._mark(goal)
        if self.view.frame == "world" and self.bounds is None:
            h = self.half_width
            self.ax.set_xlim(state[X] - h, state[X] + h)
            self.ax.set_ylim(state[Y] - h, state[Y] + h)
        self.canvas.draw()
        image: np.ndarray = np.asarray(self.canvas.buffer_rgba())[..., :3].copy()
        return image

    def _mark(self, goal: Any) -> None:
        """Move the goal's star to ``goal`` (created on first use), or hide it (None)."""
        if goal is None or self.view.frame != "world":
            if self._goal is not None:
                self._goal.set_data([], [])
            return
        if self._goal is None:
            (self._goal,) = self.ax.plot([], [], "*", color=GOAL, ms=12, zorder=7)
        self._goal.set_data([goal[0]], [goal[1]])

    __call__ = render


def _tank(ax: Any, bounds: Any) -> Any:
    from matplotlib.patches import Rectangle
    return Rectangle((bounds[0], bounds[2]), bounds[1] - bounds[0], bounds[3] - bounds[2],
                     fill=False, ec="0.5", lw=1.5, zorder=0)


_RENDERERS: dict[tuple[int, tuple[tuple[str, str], ...]], tuple[Any, Renderer]] = {}


def render_rgb(model: Any, state: Any, t: float | None = None, servo: Any = None,
               **options: Any) -> np.ndarray:
    """An RGB image (uint8, (height, width, 3)) of the robot at ``state``, by a
    :class:`Renderer` kept per model and options (no trail unless ``trail`` is given).

    Parameters
    ----------
    model : Model
    state : ndarray, shape (n_state,)
    t : float, optional
        Time [s].
    servo : ndarray, optional
        Servo angles and rates.
    **options
        :class:`Renderer`'s keywords (``width``, ``height``, ``frame``, ``bounds``, ...).

    Returns
    -------
    numpy.ndarray
    """
    options.setdefault("trail", 0)
    key = (id(model), tuple(sorted((k, repr(v)) for k, v in options.items())))
    entry = _RENDERERS.get(key)
    if entry is None or entry[0] is not model:
        if len(_RENDERERS) >= 8:
            _RENDERERS.pop(next(iter(_RENDERERS)))
        entry = _RENDERERS[key] = (model, Renderer(model, **options))
    return entry[1].render(state, t, servo)
