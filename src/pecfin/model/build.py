"""From a :class:`~pecfin.model.config.Config` to the flat SI parameter array the physics reads.

MuJoCo's split: the Model is static (built once per configuration); the state changes.
Everything derived here (added masses, per-joint K_S and K_D, segment inertia) is listed in
``Model.derived`` with its equation.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np

from pecfin.physics import layout as L
from pecfin.physics.actuation import MODES, SampledProfile, CallableProfile, cycle_period, servo_angles
from pecfin.model.config import Config
from pecfin.errors import ConfigError
from pecfin.physics.chain import segment_inertia
from pecfin.physics.hydro.added_mass import body_added_mass, fin_added_mass_per_segment


@dataclass(frozen=True)
class Model:
    """The static model: configuration, flat parameter array ``p`` and what was derived."""
    config: Config
    p: np.ndarray
    derived: dict = field(default_factory=dict)
    profile: object = None            # None (strokes), SampledProfile or CallableProfile

    @property
    def n(self) -> int:
        return int(self.p[L.N_SEG])

    @property
    def fins(self) -> bool:
        return self.p[L.FINS] == 1.0

    @property
    def n_state(self) -> int:
        return L.BODY + (4 * self.n if self.fins else 0)

    @property
    def cycle(self) -> float:
        """Stroke cycle T_c [s] (for a sampled or callable profile: the config's value)."""
        a = self.config.actuation
        return cycle_period(a.frequency, a.recovery_ratio)

    def initial_state(self, velocity=(0.0, 0.0, 0.0)) -> np.ndarray:
        """At rest (or at the given body velocity (u, v, r)), fins straight at theta_0(0)."""
        y = np.zeros(self.n_state)
        y[L.U:L.R + 1] = velocity
        if self.fins:
            n = self.n
            s = self.servo(0.0)
            y[L.BODY:L.BODY + n] = s[0]
            y[L.BODY + n:L.BODY + 2 * n] = s[2]
        return y

    def servo(self, t: float) -> np.ndarray:
        if isinstance(self.profile, CallableProfile):
            return self.profile.servo(t)
        return servo_angles(float(t), self.p)


def build_model(cfg: Config, profile=None) -> Model:
    """Derive the flat parameter array. ``profile``: None, a SampledProfile or a callable.

    Raises ConfigError if a derived quantity overflows (absurd magnitudes in the config)."""
    try:
        with np.errstate(over="raise", invalid="raise"):
            model = _build(cfg, profile)
    except (OverflowError, FloatingPointError, ZeroDivisionError) as exc:
        raise ConfigError("config", cfg.name, f"magnitudes whose derived quantities stay finite "
                          f"({exc})") from None
    if not np.all(np.isfinite(model.p)):
        bad = [k for k, v in model.derived.items() if not np.all(np.isfinite(v))]
        raise ConfigError("config", cfg.name, "magnitudes whose derived quantities stay finite "
                          f"(not finite: {', '.join(bad) or 'a parameter'})")
    return model


@functools.lru_cache(maxsize=64)
def _gauss_legendre(k: int):
    """k-point Gauss-Legendre nodes and weights on [0, 1] (MODEL.md 4), computed once per k."""
    nodes, weights = np.polynomial.legendre.leggauss(k)
    return 0.5 * (nodes + 1.0), 0.5 * weights


def _build(cfg: Config, profile) -> Model:
    rho = cfg.fluid.density
    fin, co, act, body = cfg.fins, cfg.coefficients, cfg.actuation, cfg.body
    n, k = fin.segments, fin.quadrature_points
    l = fin.span / n
    am = body_added_mass(cfg)
    m_a = fin_added_mass_per_segment(cfg)
    m_s = fin.mass / n
    m1, m2, c, I = segment_inertia(m_s, m_a, l, cfg.simulation.formulation)
    EI, b = fin.bending_stiffness, fin.damping
    KS = np.full(n, EI / l)                           # Eq. (25): K_S = E d h^3/(12 l) = EI/l (D12)
    KS[0] *= fin.root_stiffness_scale
    KD = np.full(n, b / l)                            # D12: K_D = b/l
    nodes, weights = _gauss_legendre(k)
    beat_l, beat_r = MODES[act.mode]
    coupled = cfg.simulation.formulation == "coupled"

    h = np.zeros(L.HEADER)
    h[L.N_SEG], h[L.N_QUAD], h[L.FINS] = n, k, 1.0 if fin.present else 0.0
    h[L.FORM] = 0.0 if coupled else 1.0
    h[L.RHO], h[L.MB] = rho, body.mass
    h[L.MX] = body.mass + am["m_ax"]                  # Eq. (12)
    h[L.MY] = body.mass + am["m_ay"]                  # Eq. (13)
    h[L.IZ] = body.inertia + am["I_az"]               # Eq. (14)
    h[L.YR] = am["Y_rdot"] if coupled else 0.0        # the paper drops the coupling (MODEL.md 2)
    h[L.CHORD], h[L.SEGLEN] = fin.chord, l
    h[L.KM1], h[L.KM2], h[L.KC], h[L.KI] = m1, m2, c, I
    h[L.MP] = m_s + m_a                               # Eq. (27)
    h[L.MSEG] = m_s
    h[L.ROOTX], h[L.ROOTY] = fin.root_x, fin.root_y
    h[L.SA], h[L.CD], h[L.CL], h[L.CM] = co.area, co.drag, co.lift, co.yaw_damping
    h[L.LIFT_BOUNDED] = 1.0 if co.lift_law == "bounded" else 0.0
    h[L.FREQ], h[L.RATIO] = act.frequency, act.recovery_ratio
    h[L.TH_A], h[L.TH_B] = math.radians(act.power_start), math.radians(act.power_end)
    h[L.IDLE] = math.radians(act.idle_angle)
    h[L.BEAT_L], h[L.BEAT_R] = float(beat_l), float(beat_r)
    parts = [h, KS, KD, nodes, weights]
    if profile is not None and not isinstance(profile, (SampledProfile, CallableProfile)):
        profile = CallableProfile(profile)
    if isinstance(profile, SampledProfile):
        h[L.PROFILE] = 1.0
        parts.append(profile.table())
    p = np.ascontiguousarray(np.concatenate(parts))
    derived = {
        "m_ax [kg]": am["m_ax"], "m_ay [kg]": am["m_ay"], "I_az [kg m^2]": am["I_az"],
        "Y_rdot [kg m]": h[L.YR], "m_x [kg]": h[L.MX], "m_y [kg]": h[L.MY], "I_z [kg m^2]": h[L.IZ],
        "segment length l [m]": l, "K_S per joint [N m/rad]": EI / l,
        "K_D per joint [N m s/rad]": b / l, "segment mass m_fin/n [kg]": m_s,
        "segment added mass [kg]": m_a, "cycle T_c [s]": cycle_period(act.frequency, act.recovery_ratio),
    }
    return Model(config=cfg, p=p, derived=derived, profile=profile)
