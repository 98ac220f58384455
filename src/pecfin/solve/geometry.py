"""Where the robot is: the hull outline, every segment's pivots and tip, the servo arms.

Pure numbers for drawing and for measuring shapes (the app layer draws them; a renderer of a
controller's environment reads them). One state or many at once: every function takes
arrays whose leading axes are time. The segment directions come from the dynamics' own
kernel, :func:`pecfin.physics.chain.segment_frame` (docs/model.md D3), and the pivots from
docs/model.md §1: A_1 is the mount, A_{i+1} = A_i + l s_i.
"""
from __future__ import annotations

from typing import TYPE_CHECKING, Any, Union

import numpy as np

from pecfin.physics import layout as L
from pecfin.physics.chain import segment_frame
from pecfin.physics.layout import PART, part_offsets

if TYPE_CHECKING:
    from pecfin.model.build import Model
    from pecfin.model.config import Config

#: a part, by name or by index
Part = Union[str, int]

#: the compiled kernel's Python source, which is elementwise and so takes arrays
_frame = getattr(segment_frame, "py_func", segment_frame)


def _block(model: Model, part: Part) -> int:
    """Offset in ``model.p`` of a part's block (by name or index)."""
    return part_offsets(model.p)[model.layout.index(part)]


def span_axis(model: Model, part: Part, theta: Any) -> tuple[np.ndarray, np.ndarray]:
    """Span unit vector e1 (body axes) of a part at angle(s) ``theta`` [rad], D3.

    Parameters
    ----------
    model : Model
    part : str or int
        The part's name ('left', 'right', an appendage) or index.
    theta : float or ndarray
        Angles [rad] from the mount's direction, in the part's sense.

    Returns
    -------
    ex, ey : numpy.ndarray
        The components, shaped like ``theta``.
    """
    a = _block(model, part)
    theta = np.asarray(theta, dtype=float)
    e1x, e1y, _, _ = _frame(np.sin(theta), np.cos(theta), model.p[a + PART.mount_cos],
                            model.p[a + PART.mount_sin], model.p[a + PART.sigma])
    return e1x, e1y


def chain_points(model: Model, state: Any, part: Part) -> np.ndarray:
    """The root, the pivots and the tip of one part, in body axes [m], from C.

    Parameters
    ----------
    model : Model
    state : ndarray, shape (..., n_state)
        One state or a time series of them (laid out by ``model.layout``).
    part : str or int
        The part's name or index.

    Returns
    -------
    numpy.ndarray
        Shape (..., n + 1, 2): A_1 (the mount), A_2, ..., A_n, the tip. A fin flexible in
        two directions gives its chord's mean line: each segment at its rays' angles
        averaged with the strips' widths (docs/model.md §12.8); :func:`ray_points` gives
        every ray.
    """
    a = _block(model, part)
    theta = ray_angles(model, state, part)
    width = L.part_array(model.p, a, "ray_width")
    mean = np.einsum("...ji,j->...i", theta, width / width.sum())
    return _polyline(model, a, part, mean)


def ray_angles(model: Model, state: Any, part: Part) -> np.ndarray:
    """A part's segment angles [rad] ray by ray: m = 1 but for a fin flexible in two
    directions (docs/model.md §12.8), whose chord held straight gives every ray the same
    angles.

    Parameters
    ----------
    model : Model
    state : ndarray, shape (..., n_state)
        One state or a time series of them.
    part : str or int
        The part's name or index.

    Returns
    -------
    numpy.ndarray
        Shape (..., m, n).
    """
    a = _block(model, part)
    theta = np.asarray(state, dtype=float)[..., model.layout.angles(part)]
    m = int(model.p[a + PART.rays])
    if model.p[a + PART.chord_rigid] == 1.0:
        return np.repeat(theta[..., None, :], m, axis=-2)
    return theta.reshape(theta.shape[:-1] + (m, theta.shape[-1] // m))


def ray_points(model: Model, state: Any, part: Part) -> np.ndarray:
    """Every ray's pivots and tip (body axes [m]), rays from the chord's upper edge down
    (:func:`chain_points` of each; one ray for a chain).

    Parameters
    ----------
    model : Model
    state : ndarray, shape (..., n_state)
        One state or a time series of them.
    part : str or int
        The part's name or index.

    Returns
    -------
    numpy.ndarray
        Shape (..., m, n + 1, 2).
    """
    a = _block(model, part)
    return _polyline(model, a, part, ray_angles(model, state, part))


def chord_section(model: Model, state: Any, part: Part) -> np.ndarray:
    """The chord at the fin's tip, seen along the span: each ray's height z_j [m] above
    mid-chord and its tip's distance [m] from the tip of the chord's mean line
    (:func:`chain_points`), along that line's last normal, positive in the theta sense; the
    fin's cupping (docs/model.md §12.8).

    Parameters
    ----------
    model : Model
    state : ndarray, shape (..., n_state)
        One state or a time series of them.
    part : str or int
        The part's name or index.

    Returns
    -------
    numpy.ndarray
        Shape (..., m, 2): (z_j, distance) per ray; one ray at (0, 0) for a chain.
    """
    a = _block(model, part)
    tips = ray_points(model, state, part)[..., -1, :]                 # (..., m, 2)
    mean = chain_points(model, state, part)
    d = mean[..., -1, :] - mean[..., -2, :]
    d = d / np.linalg.norm(d, axis=-1, keepdims=True)
    sigma = model.p[a + PART.sigma]
    rel = tips - mean[..., -1:, :]
    w = sigma * (rel[..., 1] * d[..., None, 0] - rel[..., 0] * d[..., None, 1])
    z = np.broadcast_to(L.part_array(model.p, a, "ray_height"), w.shape)
    return np.stack([z, w], axis=-1)


def chordwise_rotation(model: Model, state: Any, part: Part) -> np.ndarray:
    """The largest chordwise rotation [rad] of a part at each state, max over nodes and
    neighbouring rays of |w_j+1,k - w_jk| / h_z, w the small normal deflection: the measure of
    the two-direction fin's small-deflection error (docs/model.md §12.1; 0 for one ray).

    Parameters
    ----------
    model : Model
    state : ndarray, shape (..., n_state)
        One state or a time series of them.
    part : str or int
        The part's name or index.

    Returns
    -------
    numpy.ndarray
        Shape (...,).
    """
    a = _block(model, part)
    theta = ray_angles(model, state, part)
    m = theta.shape[-2]
    if m < 2:
        return np.zeros(theta.shape[:-2])
    hz = model.p[a + PART.chord] / (m - 1)
    w = model.p[a + PART.seg_len] * np.cumsum(theta, axis=-1)      # the nodes past the root
    rotation: np.ndarray = np.abs(np.diff(w, axis=-2)).max(axis=(-2, -1)) / hz
    return rotation


def _polyline(model: Model, a: int, part: Part, theta: np.ndarray) -> np.ndarray:
    """The mount, the pivots and the tip of chains at angles ``theta`` (..., n), body axes."""
    e1x, e1y = span_axis(model, part, theta)
    l = model.p[a + PART.seg_len]
    pts = np.zeros(theta.shape[:-1] + (theta.shape[-1] + 1, 2))
    pts[..., 0] = model.p[a + PART.mount_x]
    pts[..., 1] = model.p[a + PART.mount_y]
    pts[..., 1:, 0] += l * np.cumsum(e1x, axis=-1)
    pts[..., 1:, 1] += l * np.cumsum(e1y, axis=-1)
    return pts


def mount(model: Model, part: Part) -> tuple[float, float]:
    """A part's root (joint 1) in body axes [m].

    Parameters
    ----------
    model : Model
    part : str or int
        The part's name or index.

    Returns
    -------
    x, y : float
    """
    a = _block(model, part)
    return float(model.p[a + PART.mount_x]), float(model.p[a + PART.mount_y])


def span_length(model: Model, part: Part) -> float:
    """A part's span n l [m] (n the segments of one ray).

    Parameters
    ----------
    model : Model
    part : str or int
        The part's name or index.

    Returns
    -------
    float
    """
    a = _block(model, part)
    per_ray = model.p[a + PART.n] / (1 if model.p[a + PART.chord_rigid] == 1.0
                                     else model.p[a + PART.rays])
    return float(model.p[a + PART.seg_len] * per_ray)


def hull_outline(config: Config, points: int = 73) -> np.ndarray:
    """The hull seen from above, for drawing: an ellipse of the body's length and width
    centred on C [m], body axes, closed (first point repeated).

    Parameters
    ----------
    config : Config
    points : int
        Points on the outline.

    Returns
    -------
    numpy.ndarray
        Shape (points, 2).
    """
    s = np.linspace(0.0, 2.0 * np.pi, points)
    return np.column_stack([0.5 * config.body.length * np.cos(s),
                            0.5 * config.body.width * np.sin(s)])


def to_world(points: Any, X: Any, Y: Any, psi: Any) -> np.ndarray:
    """Body-axes points [m] to the inertial frame, at position (X, Y) [m] and heading psi
    [rad] (docs/model.md §1); X, Y, psi broadcast against the points' leading axes.

    Parameters
    ----------
    points : ndarray, shape (..., 2)
    X, Y, psi : float or ndarray, shape of the points' leading axes (without the last two)

    Returns
    -------
    numpy.ndarray
        Shaped like ``points``.
    """
    points = np.asarray(points, dtype=float)
    X, Y, psi = (np.asarray(v, dtype=float)[..., None] for v in (X, Y, psi))
    c, s = np.cos(psi), np.sin(psi)
    x, y = points[..., 0], points[..., 1]
    return np.stack([X + c * x - s * y, Y + s * x + c * y], axis=-1)


def body_pose(state: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(X, Y, psi) [m, m, rad] of one state or a time series of states.

    Parameters
    ----------
    state : ndarray, shape (..., n_state)

    Returns
    -------
    X, Y, psi : numpy.ndarray
    """
    state = np.asarray(state, dtype=float)
    return state[..., L.X], state[..., L.Y], state[..., L.PSI]


def bending(model: Model, state: Any, servo: Any, part: Part) -> np.ndarray:
    """Deflection of a part from its servo arm [m]: each point of :func:`chain_points` in the
    arm's axes (s along the arm, w across it, positive in the theta sense), i.e. the fin's
    shape relative to a rigid fin at the servo angle.

    Parameters
    ----------
    model : Model
    state : ndarray, shape (..., n_state)
    servo : ndarray, shape (..., 2 n_parts)
        Servo angles and rates (:meth:`Model.servo`, ``SimulationResult.servo``).
    part : str or int

    Returns
    -------
    numpy.ndarray
        Shape (..., n + 1, 2): (s, w) of the root, the pivots and the tip.
    """
    i = model.layout.index(part)
    a = _block(model, part)
    th0 = np.asarray(servo, dtype=float)[..., 2 * i]
    ax_, ay_ = span_axis(model, part, th0)
    sigma = model.p[a + PART.sigma]
    rel = chain_points(model, state, part) - np.array(mount(model, part))
    ax_, ay_ = ax_[..., None], ay_[..., None]
    s = rel[..., 0] * ax_ + rel[..., 1] * ay_
    w = sigma * (rel[..., 1] * ax_ - rel[..., 0] * ay_)     # sigma (z x e1) . r: +theta sense
    return np.stack([s, w], axis=-1)
