"""The result of a simulation: time series, the model behind them, named accessors.

One object, as SciPy's ``solve_ivp`` returns one; the state's layout is
:mod:`pecfin.physics.layout`'s, read here by name, never by position.
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np

from pecfin.physics import layout as L
from pecfin.physics.dynamics import evaluate
from pecfin.physics.layout import DIAGNOSTICS
from pecfin.model.build import Model
from pecfin.model.config import Config
from pecfin.solve.metrics import summary


def _version() -> str:
    from pecfin import __version__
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
        """Surge velocity u along the body x axis (forward) [m/s], shape (len(t),)."""
        return self.state[:, L.U]

    @property
    def v(self) -> np.ndarray:
        """Sway velocity v along the body y axis (to the left) [m/s], shape (len(t),)."""
        return self.state[:, L.V]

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

    def to_csv(self, path: str | os.PathLike[str]) -> None:
        """Write the time series as CSV: t, body state, fin angles, servo angles, forces.

        The column names carry the units (``u_m_s``, ``theta_left_1_rad``, ...); a first
        comment line names the version, formulation, mode, frequency and config.

        Parameters
        ----------
        path : str or path-like
            The file to write.
        """
        cols = {"t_s": self.t, "X_m": self.X, "Y_m": self.Y, "psi_rad": self.psi,
                "u_m_s": self.u, "v_m_s": self.v, "r_rad_s": self.r}
        for side in self.parts:
            for i, th in enumerate(self.fin_angles(side).T):
                cols[f"theta_{side}_{i + 1}_rad"] = th
        for i, side in enumerate(self.parts):
            cols[f"servo_{side}_rad"] = self.servo[:, 2 * i]
        for name, val in self.diagnostics.items():
            cols[f"{name}_{L.DIAGNOSTIC_UNITS[name].replace(' ', '_')}"] = val
        header = ",".join(cols)
        data = np.column_stack(list(cols.values()))
        with open(path, "w", encoding="utf-8") as fh:
            fh.write(f"# pecfin {self.version}, formulation {self.formulation}, mode {self.mode}, "
                     f"frequency {self.frequency} Hz, config {self.config.name}\n")
            np.savetxt(fh, data, delimiter=",", header=header, comments="", fmt="%.10g")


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
