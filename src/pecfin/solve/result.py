"""The result of a simulation: time series, the model behind them, named accessors.

One object, as SciPy's ``solve_ivp`` returns one; the state's layout is
:mod:`pecfin.physics.layout`'s, read here by name, never by position.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from pecfin.physics import layout as L
from pecfin.physics.dynamics import DIAGNOSTICS, evaluate
from pecfin.model.build import Model
from pecfin.model.config import Config


def _version():
    from pecfin import __version__
    return __version__


@dataclass
class SimulationResult:
    """Time series of one simulation, with the config, version and formulation behind it.

    ``state[i]`` is the state at ``t[i]`` (layout in :mod:`pecfin.layout`); ``cycle_times``
    are the starts of the stroke cycles within the run.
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

    # body state -----------------------------------------------------------------------------
    X = property(lambda self: self.state[:, L.X])
    Y = property(lambda self: self.state[:, L.Y])
    psi = property(lambda self: self.state[:, L.PSI])
    u = property(lambda self: self.state[:, L.U])
    v = property(lambda self: self.state[:, L.V])
    r = property(lambda self: self.state[:, L.R])

    def fin_angles(self, side: str) -> np.ndarray:
        """Segment angles theta_i [rad] of the 'left' or 'right' fin, shape (len(t), n)."""
        n = self.model.n
        if not self.model.fins:
            return np.zeros((self.t.size, 0))
        off = L.BODY + (0 if side == "left" else n)
        return self.state[:, off:off + n]

    @cached_property
    def servo(self) -> np.ndarray:
        """Servo angles and rates (th0_L, thd0_L, th0_R, thd0_R) at every output time."""
        return np.array([self.model.servo(t) for t in self.t])

    @cached_property
    def diagnostics(self) -> dict:
        """Forces and powers at every output time: see :data:`pecfin.physics.dynamics.DIAGNOSTICS`."""
        out = np.array([evaluate(t, s, self.model.p, sv)[1]
                        for t, s, sv in zip(self.t, self.state, self.servo)])
        return {name: out[:, i] for i, name in enumerate(DIAGNOSTICS)}

    def metrics(self) -> dict:
        from pecfin.solve.metrics import summary
        return summary(self)

    def to_csv(self, path) -> None:
        """Time series as CSV: t, body state, fin angles, servo angles, forces."""
        cols = {"t_s": self.t, "X_m": self.X, "Y_m": self.Y, "psi_rad": self.psi,
                "u_m_s": self.u, "v_m_s": self.v, "r_rad_s": self.r}
        for side in ("left", "right"):
            for i, th in enumerate(self.fin_angles(side).T):
                cols[f"theta_{side}_{i + 1}_rad"] = th
        cols["servo_left_rad"], cols["servo_right_rad"] = self.servo[:, 0], self.servo[:, 2]
        units = {"fin_fx": "N", "fin_fy": "N", "fin_mz": "N_m", "body_fx": "N", "body_fy": "N",
                 "body_mz": "N_m", "p_servo": "W", "p_diss": "W", "p_water": "W",
                 "p_servo_positive": "W"}
        for name, val in self.diagnostics.items():
            cols[f"{name}_{units[name]}"] = val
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
