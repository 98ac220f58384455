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
from pecfin.physics.actuation import (SERVO_HOLD, SERVO_STROKES, SERVO_TABLE, CallableProfile,
                                      SampledProfile, cycle_period, servo_angles)
from pecfin.physics.layout import PART, PART_CHAIN, ROBOT, StateLayout, part_offsets
from pecfin.vocabulary import MODES
from pecfin.model.config import Config
from pecfin.errors import ConfigError
from pecfin.physics.chain import segment_inertia
from pecfin.physics.hydro.added_mass import body_added_mass, fin_added_mass_per_segment


@dataclass(frozen=True)
class Model:
    """The static model: configuration, flat parameter array ``p``, the state's layout and
    what was derived."""
    config: Config
    p: np.ndarray
    layout: StateLayout
    derived: dict = field(default_factory=dict)
    profile: object = None            # None (strokes), SampledProfile or CallableProfile

    @property
    def parts(self) -> tuple[str, ...]:
        """Names of the parts in order: 'left', 'right' (the pectoral fins), then appendages."""
        return self.layout.names

    @property
    def n(self) -> int:
        """Segments per pectoral fin (0 without fins)."""
        return self.layout.segments[0] if self.fins else 0

    @property
    def fins(self) -> bool:
        return self.config.fins.present

    @property
    def n_state(self) -> int:
        """Length of the state, energy integrals included when the model carries them."""
        return self.layout.n_state

    @property
    def dry_mass(self) -> float:
        """Body and every part's structural mass [kg]."""
        return float(self.p[ROBOT.m_b] + sum(self.p[a + PART.m_seg] * self.p[a + PART.n]
                                             for a in part_offsets(self.p)))

    @property
    def cycle(self) -> float:
        """Stroke cycle T_c [s] (for a sampled or callable profile: the config's value)."""
        a = self.config.actuation
        return cycle_period(a.frequency, a.recovery_ratio)

    @property
    def has_current(self) -> bool:
        """The water moves (fluid.current_x or current_y non-zero, docs/model.md D14)."""
        return bool(self.p[ROBOT.current_x] != 0.0 or self.p[ROBOT.current_y] != 0.0)

    def newton_structure(self) -> np.ndarray:
        """The integrator's Newton structure of this model's state
        (:meth:`~pecfin.physics.layout.StateLayout.newton_structure`)."""
        return self.layout.newton_structure(heading_coupled=self.has_current)

    def initial_state(self, velocity=(0.0, 0.0, 0.0)) -> np.ndarray:
        """At rest (or at the given body velocity (u, v, r)), every chain straight at its
        servo's angle theta_0(0), energy integrals zero."""
        y = np.zeros(self.n_state)
        y[L.U:L.R + 1] = velocity
        s = self.servo(0.0)
        for i in range(len(self.parts)):
            y[self.layout.angles(i)] = s[2 * i]
        return y

    def servo(self, t: float) -> np.ndarray:
        """(theta0, thetadot0) of every part's servo at time t, in part order [rad, rad/s]."""
        out = servo_angles(float(t), self.p)
        if isinstance(self.profile, CallableProfile):
            out[:4] = self.profile.servo(t)
        return out


def build_model(cfg: Config, profile=None, energy: bool = True) -> Model:
    """Derive the flat parameter array. ``profile``: None, a SampledProfile or a callable
    (it drives the two pectoral fins); ``energy``: the state carries the energy integrals.

    Raises ConfigError if a derived quantity overflows (absurd magnitudes in the config)."""
    try:
        with np.errstate(over="raise", invalid="raise"):
            model = _build(cfg, profile, energy)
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
    """k-point Gauss-Legendre nodes and weights on [0, 1] (docs/model.md §4), computed once per k."""
    nodes, weights = np.polynomial.legendre.leggauss(k)
    return 0.5 * (nodes + 1.0), 0.5 * weights


def _part_values(name, fins, chain, mount, servo, cfg, nodes, weights) -> dict:
    """The layout values of one chain (see pecfin.physics.layout.PART_FIELDS)."""
    rho = cfg.fluid.density
    n = chain.segments
    l = chain.span / n
    m_s = chain.mass / n
    m_a = fin_added_mass_per_segment(rho, chain.chord, l, fins.added_mass_model)
    m1, m2, c, I = segment_inertia(m_s, m_a, l, cfg.simulation.formulation,
                                   fins.paper_segment_inertia)
    KS = np.full(n, chain.bending_stiffness / l)    # Eq. (25): K_S = E d h^3/(12 l) = EI/l (D12)
    KS[0] *= chain.root_stiffness_scale
    KD = np.full(n, chain.damping / l)              # D12: K_D = b/l
    x, y, angle, sense = mount
    return dict(kind=PART_CHAIN, n=n, k=fins.quadrature_points, mount_x=x, mount_y=y,
                mount_cos=_exact_trig(math.cos(math.radians(angle))),
                mount_sin=_exact_trig(math.sin(math.radians(angle))), sigma=float(sense),
                chord=chain.chord, seg_len=l, m1=m1, m2=m2, kc=c, ki=I,
                m_p=m_s + m_a,                      # Eq. (27)
                m_seg=m_s, K_S=KS, K_D=KD, nodes=nodes, weights=weights, **servo)


def _exact_trig(x: float) -> float:
    """cos/sin of a mount angle with the rounding residue of multiples of 90 deg removed, so
    that the pectoral fins' frames are exact (cos 90 deg = 0, not 6e-17)."""
    return float(round(x)) if abs(x - round(x)) < 1e-15 else x


def _build(cfg: Config, profile, energy: bool) -> Model:
    rho = cfg.fluid.density
    fin, co, act, body = cfg.fins, cfg.coefficients, cfg.actuation, cfg.body
    am = body_added_mass(cfg)
    nodes, weights = _gauss_legendre(fin.quadrature_points)
    beat_l, beat_r = MODES[act.mode]
    coupled = cfg.simulation.formulation == "coupled"
    if profile is not None and not isinstance(profile, (SampledProfile, CallableProfile)):
        profile = CallableProfile(profile)
    table = profile.table() if isinstance(profile, SampledProfile) else None

    strokes = dict(frequency=act.frequency, ratio=act.recovery_ratio,
                   theta_a=math.radians(act.power_start), theta_b=math.radians(act.power_end),
                   theta_c=math.radians(act.power_start), t_origin=0.0, table_column=0.0,
                   track_t0=0.0, track_s0=0.0, servo_lag=act.servo_lag,
                   servo_rate=act.servo_max_rate)

    def servo(beats, hold, column=None):
        if column is not None and table is not None:
            kind = SERVO_TABLE
        else:
            kind = SERVO_STROKES if beats else SERVO_HOLD
        return dict(strokes, servo=kind, theta_hold=math.radians(hold), omega_hold=0.0,
                    table_column=float(column or 0))

    # the parts: two pectoral fins (mounted at (x_f, +-y_f), D1), then the appendages
    chains = []
    if fin.present:
        chains.append(("left", fin, (fin.root_x, fin.root_y, 90.0, 1),
                       servo(beat_l, act.idle_angle, 0)))
        chains.append(("right", fin, (fin.root_x, -fin.root_y, -90.0, -1),
                       servo(beat_r, act.idle_angle, 1)))
    for ap in cfg.appendages:
        chains.append((ap.name, ap.resolved(fin), (ap.mount_x, ap.mount_y, ap.mount_angle,
                                                    ap.sense), servo(ap.beats, ap.hold_angle)))
    layout = StateLayout(tuple(c[0] for c in chains), tuple(c[1].segments for c in chains),
                         energy)
    parts = []
    col = 3
    for i, (name, chain, mount, sv) in enumerate(chains):
        d = _part_values(name, fin, chain, mount, sv, cfg, nodes, weights)
        d.update(theta_at=layout.angles(i).start, omega_at=layout.rates(i).start, col=col)
        col += chain.segments
        parts.append(d)
    robot = dict(formulation=0.0 if coupled else 1.0, energy_at=layout.energy_at, n_dof=col,
                 max_n=max(layout.segments, default=0), rho=rho, m_b=body.mass,
                 m_x=body.mass + am["m_ax"],           # Eq. (12)
                 m_y=body.mass + am["m_ay"],           # Eq. (13)
                 I_z=body.inertia + am["I_az"],        # Eq. (14)
                 Y_rdot=am["Y_rdot"] if coupled else 0.0,   # the paper drops it (docs/model.md §2)
                 S_A=co.area, C_D=co.drag, C_L=co.lift, C_M=co.yaw_damping,
                 lift_bounded=1.0 if co.lift_law == "bounded" else 0.0,
                 current_x=cfg.fluid.current_x, current_y=cfg.fluid.current_y)
    p = L.pack(robot, parts, table)
    n = fin.segments
    l = fin.span / n
    derived = {
        "m_ax [kg]": am["m_ax"], "m_ay [kg]": am["m_ay"], "I_az [kg m^2]": am["I_az"],
        "Y_rdot [kg m]": robot["Y_rdot"], "m_x [kg]": robot["m_x"], "m_y [kg]": robot["m_y"],
        "I_z [kg m^2]": robot["I_z"], "segment length l [m]": l,
        "K_S per joint [N m/rad]": fin.bending_stiffness / l,
        "K_D per joint [N m s/rad]": fin.damping / l, "segment mass m_fin/n [kg]": fin.mass / n,
        "segment added mass [kg]": fin_added_mass_per_segment(rho, fin.chord, l,
                                                              fin.added_mass_model),
        "cycle T_c [s]": cycle_period(act.frequency, act.recovery_ratio),
    }
    return Model(config=cfg, p=p, layout=layout, derived=derived, profile=profile)
