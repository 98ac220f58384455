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

    ``state[i]`` is the state at ``t[i]``, laid out by ``model.layout``
    (:class:`pecfin.physics.layout.StateLayout`); read it by name: ``X`` ... ``r``,
    :meth:`fin_angles`, :meth:`fin_rates`, :attr:`energy`.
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
        return self.model.config

    @property
    def formulation(self) -> str:
        return self.config.simulation.formulation

    @property
    def mode(self) -> str:
        return self.config.actuation.mode

    @property
    def frequency(self) -> float:
        return self.config.actuation.frequency

    @property
    def cycle(self) -> float:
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
        """Segment angles theta_i [rad] of a part ('left', 'right' or an appendage's name),
        shape (len(t), n); no columns for a fin the robot does not have."""
        if side in ("left", "right") and not self.model.fins:
            return np.zeros((self.t.size, 0))
        return self.state[:, self.model.layout.angles(side)]

    def fin_rates(self, side: str) -> np.ndarray:
        """Segment angle rates [rad/s] of a part, shape (len(t), n)."""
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
        """The metrics of the run's mode (:func:`pecfin.solve.metrics.summary`)."""
        return summary(self)

    def to_csv(self, path: str | os.PathLike[str]) -> None:
        """Time series as CSV: t, body state, fin angles, servo angles, forces."""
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
    """One result from a run and its continuation (``second`` starts where ``first`` ends)."""
    start = 1 if second.t[0] <= first.t[-1] else 0
    return SimulationResult(t=np.concatenate([first.t, second.t[start:]]),
                            state=np.vstack([first.state, second.state[start:]]),
                            model=first.model, wall_s=first.wall_s + second.wall_s,
                            solver=first.solver, n_steps=first.n_steps + second.n_steps,
                            n_rhs=first.n_rhs + second.n_rhs)
