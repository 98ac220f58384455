"""The result of a simulation: time series, the model behind them, named accessors.

One object, as SciPy's ``solve_ivp`` returns one; the state's layout is
:mod:`pecfin.physics.layout`'s, read here by name, never by position.
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING, Any

import numpy as np

from pecfin._jit import Compilation
from pecfin.physics import layout as L
from pecfin.physics.dynamics import evaluate
from pecfin.physics.layout import DIAGNOSTICS
from pecfin.physics.hydro.current import current_body_axes
from pecfin.model.build import Model
from pecfin.model.config import Config
from pecfin.solve import exports, geometry
from pecfin.solve.exports import Series, sidecar_path
from pecfin.solve.metrics import summary
from pecfin._viewers import register_viewer, viewer

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["SimulationResult", "Series", "concatenate", "register_viewer", "sidecar_path",
           "viewer"]


def _version() -> str:
    from pecfin._version import __version__
    return __version__


@dataclass
class SimulationResult:
    """Time series of one simulation, with the config, version and formulation behind it.

    Returned by :func:`pecfin.simulate` (as SciPy's ``solve_ivp`` returns one object).
    ``state[i]`` is the state at ``t[i]``, laid out by ``model.layout``
    (:class:`pecfin.physics.layout.StateLayout`, docs/model.md §1); read it by name:
    :attr:`X`, :attr:`Y`, :attr:`psi`, :attr:`u`, :attr:`v`, :attr:`r`, :meth:`fin_angles`,
    :meth:`fin_rates`, :attr:`energy`.

    Parameters
    ----------
    t : numpy.ndarray
        Output times [s], increasing, shape (m,): a uniform grid at
        ``simulation.output_rate`` plus every stroke-cycle start.
    state : numpy.ndarray
        States at ``t``, shape (m, ``model.n_state``), SI units.
    model : Model
        The static model the run integrated (its ``config`` included).
    wall_s : float
        Wall time of the integration [s] (compilation excluded).
    solver : str
        The integrator that ran: ``"radau5"`` (pecfin's compiled Radau IIA) or scipy's
        ``"Radau"``, ``"BDF"``, ``"LSODA"``.
    n_steps : int, default 0
        Accepted integrator steps.
    n_rhs : int, default 0
        Right-hand-side evaluations.
    version : str
        The pecfin version that computed it.

    Examples
    --------
    >>> import pecfin
    >>> res = pecfin.simulate(duration=2.0)
    >>> float(res.t[-1]), res.u.shape == res.t.shape
    (2.0, True)
    """
    t: np.ndarray
    state: np.ndarray
    model: Model
    wall_s: float
    solver: str
    n_steps: int = 0
    n_rhs: int = 0
    version: str = field(default_factory=_version)

    @property
    def config(self) -> Config:
        """The configuration of the run (``model.config``)."""
        return self.model.config

    @property
    def formulation(self) -> str:
        """``"coupled"`` or ``"paper"`` (``simulation.formulation``, docs/model.md D7, D8)."""
        return self.config.simulation.formulation

    @property
    def mode(self) -> str:
        """``"forward"``, ``"turn-left"`` or ``"turn-right"`` (``actuation.mode``)."""
        return self.config.actuation.mode

    @property
    def frequency(self) -> float:
        """Power-stroke frequency f [Hz] (``actuation.frequency``)."""
        return self.config.actuation.frequency

    @property
    def cycle(self) -> float:
        """Stroke cycle T_c [s]: a power stroke at f and a recovery at f/ratio
        (docs/model.md §7)."""
        return self.model.cycle

    # body state, by name (pecfin.physics.layout) ----------------------------------------------
    @property
    def X(self) -> np.ndarray:
        """x of the body's centre C in the inertial frame [m], shape (len(t),)
        (docs/model.md §1)."""
        return self.state[:, L.X]

    @property
    def Y(self) -> np.ndarray:
        """y of the body's centre C in the inertial frame [m], shape (len(t),)."""
        return self.state[:, L.Y]

    @property
    def psi(self) -> np.ndarray:
        """Heading psi, the body x axis from the inertial x axis [rad], shape (len(t),);
        unwrapped (it keeps counting through full turns)."""
        return self.state[:, L.PSI]

    @property
    def u(self) -> np.ndarray:
        """Surge velocity u along the body x axis (forward) relative to the water [m/s], shape
        (len(t),): in a current, :attr:`u_ground` is over the ground (docs/model.md D14)."""
        return self.state[:, L.U]

    @property
    def v(self) -> np.ndarray:
        """Sway velocity v along the body y axis (to the left) relative to the water [m/s],
        shape (len(t),) (docs/model.md D14)."""
        return self.state[:, L.V]

    @property
    def u_ground(self) -> np.ndarray:
        """Surge velocity over the ground, u + c_u [m/s], the current c_u in body axes; equal to
        :attr:`u` in still water (docs/model.md D14)."""
        return np.asarray(self.u + self._current_body_axes()[0], dtype=float)

    @property
    def v_ground(self) -> np.ndarray:
        """Sway velocity over the ground, v + c_v [m/s] (docs/model.md D14)."""
        return np.asarray(self.v + self._current_body_axes()[1], dtype=float)

    def _current_body_axes(self) -> tuple[np.ndarray, np.ndarray]:
        f = self.config.fluid
        cu, cv = current_body_axes(self.psi, f.current_x, f.current_y)
        return np.asarray(cu, float), np.asarray(cv, float)

    @property
    def r(self) -> np.ndarray:
        """Yaw rate r = dpsi/dt, positive turning left [rad/s], shape (len(t),)."""
        return self.state[:, L.R]

    @property
    def parts(self) -> tuple[str, ...]:
        """Names of the robot's parts: 'left', 'right' (pectoral fins), then appendages."""
        return self.model.parts

    def fin_angles(self, side: str) -> np.ndarray:
        """Segment angles theta_i of a part, relative to the body (docs/model.md §1, D3).

        Parameters
        ----------
        side : str
            ``"left"``, ``"right"`` (the pectoral fins) or an appendage's name
            (:attr:`parts`).

        Returns
        -------
        numpy.ndarray
            Angles [rad], shape (len(t), n), segment 1 (the root) first; no columns for a fin
            the robot does not have.
        """
        if side in ("left", "right") and not self.model.fins:
            return np.zeros((self.t.size, 0))
        return self.state[:, self.model.layout.angles(side)]

    def fin_rates(self, side: str) -> np.ndarray:
        """Segment angle rates of a part.

        Parameters
        ----------
        side : str
            ``"left"``, ``"right"`` or an appendage's name (:attr:`parts`).

        Returns
        -------
        numpy.ndarray
            Rates [rad/s], shape (len(t), n).
        """
        if side in ("left", "right") and not self.model.fins:
            return np.zeros((self.t.size, 0))
        return self.state[:, self.model.layout.rates(side)]

    @property
    def energy(self) -> dict[str, np.ndarray] | None:
        """The energy integrals [J] over time (``W_servo``, ``E_diss``, ``W_water``,
        ``W_servo_positive``), or None if the run did not carry them."""
        sl = self.model.layout.energy_slice
        if sl is None:
            return None
        return {f.name: self.state[:, sl.start + i] for i, f in enumerate(L.ENERGY_STATE)}

    @cached_property
    def servo(self) -> np.ndarray:
        """Servo angle and rate (theta0, thetadot0) of every part, in part order, at every
        output time: columns (th0_left, thd0_left, th0_right, thd0_right, ...)."""
        return np.array([self.model.servo(t) for t in self.t])

    @cached_property
    def diagnostics(self) -> dict[str, np.ndarray]:
        """Forces and powers at every output time: see
        :data:`pecfin.physics.layout.DIAGNOSTIC_FIELDS`."""
        with Compilation("diagnostics"):      # announced on a cold cache
            out = np.array([evaluate(t, s, self.model.p, sv)[1]
                            for t, s, sv in zip(self.t, self.state, self.servo)])
        return {name: out[:, i] for i, name in enumerate(DIAGNOSTICS)}

    def metrics(self) -> dict[str, Any]:
        """The steady metrics of the run's mode, judged over whole stroke cycles
        (docs/model.md §8; :func:`pecfin.solve.metrics.summary`).

        Returns
        -------
        dict
            Forward runs: ``speed_m_s`` (steady mean surge speed [m/s]) and
            ``time_to_0_5m_s`` [s]; turns: ``turn_period_s`` [s] and ``turn_radius_m`` [m]
            (stroboscopic: from the positions at the cycle starts). With the energy
            integrals: ``servo_power_W``, ``servo_power_positive_W``, ``dissipation_W``,
            ``water_power_W`` (means over the last cycles [W]) and, forward,
            ``cost_of_transport`` (P / (m g U)). A value the run was too short to settle is
            None, and ``notes`` (list of str) says why.
        """
        return summary(self)

    def fin_points(self, side: str, frame: str = "body") -> np.ndarray:
        """Root, pivots and tip of a part at every output time [m], shape (len(t), n + 1, 2).

        Parameters
        ----------
        side : str
            The part: 'left', 'right' or an appendage's name.
        frame : str
            "body": body axes from C; "world": the inertial frame
            (:mod:`pecfin.solve.geometry`).

        Returns
        -------
        numpy.ndarray
            The root (the mount), the pivots and the tip, in order along the span.
        """
        pts = geometry.chain_points(self.model, self.state, side)
        if frame == "body":
            return pts
        if frame == "world":
            return geometry.to_world(pts, self.X, self.Y, self.psi)
        raise ValueError(f"frame {frame!r}: 'body' or 'world'")

    # the time series in the ecosystem's shapes (pecfin.solve.exports) -------------------------
    def __repr__(self) -> str:
        """A short summary: config, mode, frequency, formulation, times, solver, status."""
        return exports.text(self)

    def _repr_html_(self) -> str:
        return exports.html(self)

    def metadata(self) -> dict[str, Any]:
        """What the run was, in strings and numbers (as NetCDF attributes take them).

        Returns
        -------
        dict
            ``pecfin_version``, ``formulation``, ``experiment_mode`` ("mode" is a reserved
            name in NetCDF files written by scipy), ``frequency_hz``, ``config_name``,
            ``solver``, ``wall_s``, ``n_steps``, ``n_rhs`` and ``config_toml`` (the config's
            values; :func:`pecfin.loads_config` reads it back).
        """
        return exports.metadata(self)

    def to_xarray(self) -> Any:
        """The run as an xarray Dataset; ``ds.to_netcdf(path)`` saves it.

        Returns
        -------
        xarray.Dataset
            Coordinate ``t`` [s]; the body state (``X`` ... ``r``), per part the segment
            angles and rates (``theta_left`` on the dimension ``left_segment``, ...), the
            servo angles and rates, the energy integrals and the diagnostics, each with
            ``units`` and ``long_name``; the run's :meth:`metadata` as attributes.
        """
        return exports.to_xarray(self)

    def columns(self) -> dict[str, dict[str, str]]:
        """The columns of :meth:`to_dataframe` and :meth:`to_csv`, with units and meanings.

        Returns
        -------
        dict
            Column name (carrying its unit: ``X_m``, ``theta_left_1_rad``, ``fin_fx_N``) ->
            ``{"unit": ..., "long_name": ...}``, the time ``t_s`` first.
        """
        return exports.columns(self)

    def to_dataframe(self) -> Any:
        """The run as a pandas DataFrame, one row per output time.

        Returns
        -------
        pandas.DataFrame
            Indexed by ``t_s``; the columns of :meth:`columns` (units in
            ``df.attrs["units"]``, the run's :meth:`metadata` in ``df.attrs["metadata"]``).
        """
        return exports.to_dataframe(self)

    def to_csv(self, path: str | os.PathLike[str]) -> str:
        """Write the time series as CSV, and its metadata as JSON next to it.

        ``pandas.read_csv(path)`` reads the CSV as it is: one header line of the
        :meth:`columns`, then one row per output time, full precision. The JSON (same name,
        suffix ``.json``) holds the run's :meth:`metadata` and each column's unit and meaning.
        Both are written atomically, the JSON after the CSV
        (:func:`pecfin.outputs.write_with_sidecar`).

        Parameters
        ----------
        path : str or path-like
            The CSV file to write.

        Returns
        -------
        str
            The JSON file's path.
        """
        return exports.to_csv(self, path)

    # drawing (the app layer's; see pecfin._viewers) -----------------------------------------
    def animate(self, path: str | os.PathLike[str] | None = None, **options: Any) -> Any:
        """The top view of the run as an animation (``pecfin.app.animate.animate``).

        Parameters
        ----------
        path : str or path-like, optional
            Where to write it: ``.mp4`` (with ffmpeg, else a ``.gif`` beside it), ``.gif``,
            ``.html`` or ``.png`` (one frame).
        **options
            ``fps``, ``speed``, ``start``, ``end``, ``close_up``, ``dpi`` of
            ``pecfin.app.animate.Animation``.

        Returns
        -------
        str or Animation
            The path written or, without ``path``, the animation (notebooks display it).
        """
        return viewer("animate")(self, path, **options)

    def plot(self, kind: str = "run", path: str | os.PathLike[str] | None = None,
             **options: Any) -> Figure:
        """A figure of the run, drawn on the ``ax=`` (axes) or ``fig=`` given, else on a new
        pyplot figure (``res.plot().show()`` shows it); matplotlib's backend is left as it is.

        Parameters
        ----------
        kind : str
            "run": trajectory, speed, fin angles and bending (``pecfin.app.plotting.plot_run``,
            four axes); "fin_shapes": a fin's shape through one stroke
            (``pecfin.app.plotting.plot_fin_shapes``, two axes; three for a two-direction fin).
        path : str or path-like, optional
            Also save the figure there.
        **options
            Passed to the plotting function: ``ax`` (a sequence of the kind's axes), ``fig``,
            and the kind's own.

        Returns
        -------
        matplotlib.figure.Figure
        """
        figure: Figure = viewer(f"plot_{kind}")(self, path, **options)
        return figure


def concatenate(first: SimulationResult, second: SimulationResult) -> SimulationResult:
    """One result from a run and its continuation.

    Parameters
    ----------
    first : SimulationResult
        The earlier run.
    second : SimulationResult
        Its continuation, started from ``first``'s last state at its last time
        (``simulate(..., state0=first.state[-1], t0=first.t[-1])``).

    Returns
    -------
    SimulationResult
        The joined time series (the shared point once), walls, steps and evaluations added.
    """
    start = 1 if second.t[0] <= first.t[-1] else 0
    return SimulationResult(t=np.concatenate([first.t, second.t[start:]]),
                            state=np.vstack([first.state, second.state[start:]]),
                            model=first.model, wall_s=first.wall_s + second.wall_s,
                            solver=first.solver, n_steps=first.n_steps + second.n_steps,
                            n_rhs=first.n_rhs + second.n_rhs)
