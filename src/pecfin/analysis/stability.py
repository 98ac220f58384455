"""Directional stability of steady swimming: Floquet multipliers of the periodic orbit.

Straight swimming is a periodic orbit of the body velocities and fin states. Perturbing its
state at a cycle start and integrating one cycle gives the monodromy matrix; its eigenvalues
are the Floquet multipliers. X, Y and psi are left out: the dynamics do not depend on them
(translation and rotation invariance), so each would only add a multiplier 1. A multiplier
of modulus above 1 is an instability growing at ln|mu| / T_c per second. docs/model.md §3 asks
that such an instability be measured and reported, never hidden by an artificial yaw spring.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pecfin.physics import layout as L
from pecfin.analysis.points import run_point
from pecfin.solve.simulate import simulate


@dataclass(frozen=True)
class Floquet:
    multipliers: np.ndarray          # sorted by decreasing modulus
    antisymmetric: np.ndarray        # True where the mode is sway-yaw (mirror-antisymmetric)
    cycle: float                     # T_c [s]

    @property
    def sway_yaw(self) -> np.ndarray:
        """Multipliers of the mirror-antisymmetric (sway, yaw, asymmetric fin) modes."""
        return self.multipliers[self.antisymmetric]

    @property
    def growth_rate(self) -> float:
        """Largest ln|mu| / T_c [1/s] over all modes: > 0 means unstable."""
        return float(math.log(np.max(np.abs(self.multipliers))) / self.cycle)

    @property
    def stable(self) -> bool:
        return bool(np.max(np.abs(self.multipliers)) < 1.0)


def floquet(config, frequency: float = 1.5, formulation: str | None = None,
            eps: float = 1e-6, rtol: float = 1e-10) -> Floquet:
    """Floquet multipliers of steady forward swimming (both fins beating)."""
    _, res = run_point(config, "forward", frequency, formulation)
    cfg = res.config
    tc = res.cycle
    k = math.floor(res.t[-1] / tc + 1e-9)
    i = int(np.argmin(np.abs(res.t - k * tc)))
    y_star, t_star = res.state[i], res.t[i]
    lay = res.model.layout
    n_base = lay.mechanical.stop
    # reduced state: u, v, r and the fins (everything but X, Y, psi and the energy integrals)
    idx = np.arange(L.U, n_base)

    def one_cycle(y0):
        out = simulate(cfg, duration=tc, state0=y0, t0=t_star, rtol=rtol, atol=rtol * 1e-3,
                       t_eval=[t_star, t_star + tc])
        return out.state[-1]

    Phi = np.zeros((idx.size, idx.size))
    for c, j in enumerate(idx):
        scale = eps * max(abs(y_star[j]), 1e-3 if j < L.N_BODY else 1e-1)
        yp, ym = y_star.copy(), y_star.copy()
        yp[j] += scale
        ym[j] -= scale
        Phi[:, c] = (one_cycle(yp)[idx] - one_cycle(ym)[idx]) / (2 * scale)
    mu, vec = np.linalg.eig(Phi)
    order = np.argsort(-np.abs(mu))
    mu, vec = mu[order], vec[:, order]
    # mirror: v, r and (left - right) fin states change sign
    anti = np.zeros(mu.size, bool)
    for m in range(mu.size):
        w = vec[:, m]
        full = np.zeros(n_base, complex)
        full[idx] = w
        fins_l = np.concatenate([full[lay.angles("left")], full[lay.rates("left")]])
        fins_r = np.concatenate([full[lay.angles("right")], full[lay.rates("right")]])
        sym = np.abs(full[L.U]) ** 2 + np.sum(np.abs(fins_l + fins_r) ** 2) / 2
        asym = np.abs(full[L.V]) ** 2 + np.abs(full[L.R]) ** 2 + np.sum(np.abs(fins_l - fins_r) ** 2) / 2
        anti[m] = asym > sym
    return Floquet(multipliers=mu, antisymmetric=anti, cycle=tc)
