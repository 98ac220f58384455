"""From a :class:`~pecfin.model.config.Config` to the flat SI parameter array the physics reads.

MuJoCo's split: the Model is static (built once per configuration); the state changes.
Everything derived (added masses, per-joint K_S and K_D, segment inertia; each part's values in
:mod:`pecfin.model.part_values`, assembled by :mod:`pecfin.model.assembly`) is listed in
``Model.derived`` with its equation.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pecfin.errors import ConfigError
from pecfin.model.assembly import Chain
from pecfin.model.assembly import (derived_values as derived_values,
                                   part_chains as part_chains, part_values as part_values,
                                   robot_values as robot_values, use_recursion as use_recursion)
from pecfin.model.config import Config, common_period
from pecfin.model.plate_values import plate_values
from pecfin.model.part_values import (caudal_factors as caudal_factors,
                                      caudal_values as caudal_values,
                                      feathering_values as feathering_values,
                                      joint_constants as joint_constants,
                                      quadrature_points as quadrature_points)
from pecfin.physics import layout as L
from pecfin.physics.actuation import (CallableProfile, SampledProfile, cycle_period,
                                      servo_angles)
from pecfin.physics.hydro.added_mass import body_added_mass
from pecfin.physics.hydro.current import current_body_axes
from pecfin.physics.layout import PART, PART_PLATE, ROBOT, StateLayout, part_offsets


@dataclass(frozen=True)
class Model:
    """The static model: configuration, flat parameter array ``p``, the state's layout and
    what was derived (built by :func:`build_model`, read-only while simulating).

    Parameters
    ----------
    config : Config
        The configuration it was built from.
    p : numpy.ndarray
        The flat SI parameter array the compiled physics reads, laid out by
        :mod:`pecfin.physics.layout` (robot block, then one block per part).
    layout : StateLayout
        Where each part's angles and rates and the energy integrals sit in the state.
    derived : dict of str to float or numpy.ndarray
        What was computed from the config, keyed by name with unit (``"m_ax [kg]"``,
        ``"K_S per joint [N m/rad]"``, ...), docs/model.md §2, §5.
    profile : SampledProfile or CallableProfile, optional
        The servo profile replacing the strokes (None: the config's strokes).
    """
    config: Config
    p: np.ndarray
    layout: StateLayout
    derived: dict[str, Any] = field(default_factory=dict)
    profile: Any = None               # None (strokes), SampledProfile or CallableProfile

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
        """Whether the robot has its two pectoral fins (``fins.present``)."""
        return self.config.fins.present

    @property
    def n_state(self) -> int:
        """Length of the state, energy integrals included when the model carries them."""
        return self.layout.n_state

    @property
    def dry_mass(self) -> float:
        """Body and every part's structural mass [kg]."""
        return float(self.p[ROBOT.m_b] + sum(
            self.p[a + PART.m_seg] * (1.0 if self.p[a + PART.kind] == PART_PLATE
                                      else self.p[a + PART.n]) for a in part_offsets(self.p)))

    @property
    def stroke_cycle(self) -> float:
        """The pectoral fins' stroke cycle T_c [s] (D11; for a sampled or callable profile:
        the config's value)."""
        a = self.config.actuation
        return cycle_period(a.frequency, a.recovery_ratio)

    @property
    def cycle(self) -> float:
        """The period of the whole actuation [s], over which steady swimming repeats: the
        stroke cycle T_c, or with the caudal fin beating the common period of T_c and the
        tail's 1/f_c (:func:`actuation_period`)."""
        return actuation_period(self.config)

    @property
    def has_current(self) -> bool:
        """The water moves (fluid.current_x or current_y non-zero, docs/model.md D14)."""
        return bool(self.p[ROBOT.current_x] != 0.0 or self.p[ROBOT.current_y] != 0.0)

    def newton_structure(self) -> np.ndarray:
        """The integrator's Newton structure of this model's state
        (:meth:`~pecfin.physics.layout.StateLayout.newton_structure`).

        Returns
        -------
        numpy.ndarray
        """
        return self.layout.newton_structure()

    def initial_state(self, velocity: Any = (0.0, 0.0, 0.0), heading: float = 0.0) -> np.ndarray:
        """The state at t = 0: every chain straight at its servo's angle theta_0(0), energy
        integrals zero, at C = (0, 0) and the given heading, at rest over the ground or at the
        given body velocity.

        Parameters
        ----------
        velocity : sequence of 3 float, default (0, 0, 0)
            Surge u [m/s], sway v [m/s] over the ground and yaw rate r [rad/s], body axes
            (docs/model.md §1). The state holds (u, v) relative to the water (D14): in a
            current c it starts at velocity - c, so a robot at rest over the ground starts
            at -c through the water.
        heading : float, default 0
            psi [rad].

        Returns
        -------
        numpy.ndarray
            Shape (:attr:`n_state`,).
        """
        y = np.zeros(self.n_state)
        tow = self.config.simulation.tow_speed
        y[L.PSI] = heading
        if tow is None:
            cu, cv = current_body_axes(heading, self.p[ROBOT.current_x],
                                       self.p[ROBOT.current_y])
            y[L.U:L.R + 1] = velocity
            y[L.U] -= cu
            y[L.V] -= cv
        else:                          # towed through the water (docs/model.md §10.6)
            y[L.U:L.R + 1] = (tow, 0.0, 0.0)
        s = self.servo(0.0)
        for i, a in enumerate(part_offsets(self.p)):
            if self.p[a + PART.kind] != PART_PLATE:     # chains and two-direction fins
                y[self.layout.angles(i)] = s[2 * i]
                if self.p[a + PART.rigid_root] == 1.0:     # a rigid fin moves with its servo
                    y[self.layout.rates(i)] = s[2 * i + 1]
            else:                      # a feathering plate starts at its stopper (or at 0)
                y[self.layout.angles(i)] = max(0.0, self.p[a + PART.phi_stop])
        return y

    def servo(self, t: float) -> np.ndarray:
        """The servo set-points of every part at time t (docs/model.md §7).

        Parameters
        ----------
        t : float
            Time [s].

        Returns
        -------
        numpy.ndarray
            (theta0, thetadot0) of every part in part order, flattened: [rad, rad/s, ...].
        """
        out: np.ndarray = servo_angles(float(t), self.p)
        if isinstance(self.profile, CallableProfile):
            out[:4] = self.profile.servo(t)
        return out


def actuation_period(cfg: Config) -> float:
    """The period of the whole actuation [s] (docs/model.md §11.2): the pectoral stroke cycle
    T_c (D11); with the caudal fin beating, 1/f_c while the pectoral fins are held, else the
    common period of T_c and 1/f_c (the configuration checks that they have one,
    :func:`pecfin.model.config.common_period`).

    Parameters
    ----------
    cfg : Config
        The configuration.

    Returns
    -------
    float
    """
    act, cd = cfg.actuation, cfg.caudal
    tc = cycle_period(act.frequency, act.recovery_ratio)
    if not cd.present or cd.amplitude == 0.0:
        return tc
    if act.pectoral == "held" or not cfg.fins.present:
        return 1.0 / cd.frequency
    return common_period(tc, 1.0 / cd.frequency) or tc


def build_model(cfg: Config, profile: Any = None, energy: bool = True) -> Model:
    """Derive the static model: added masses, joint stiffness and damping, segment inertia
    and the flat SI parameter array (docs/model.md §2, §4, §5; the entries of
    ``Model.derived`` name their equations).

    Parameters
    ----------
    cfg : Config
        The configuration.
    profile : SampledProfile or callable, optional
        Servo angles replacing the strokes of the two pectoral fins: a sampled profile, or
        ``fn(t) -> (theta_left, theta_right)`` in radians. None: the config's strokes.
    energy : bool, default True
        Carry the energy integrals (servo work, dissipation, water work) in the state
        (docs/model.md §5.5).

    Returns
    -------
    Model

    Raises
    ------
    ConfigError
        If a derived quantity overflows (absurd magnitudes in the config).
    """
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


def part_coordinates(cfg: Config, chains: list[Chain]) -> tuple[int, ...]:
    """Each part's coordinates in the state, in part order: a chain's n segment angles; a
    pectoral feathering plate's one feathering angle (none when locked, docs/model.md §10); a
    two-direction fin's m n ray angles (n when its chord is held straight, §12.8)."""
    fin = cfg.fins
    if not fin.present or fin.kind == "chain":
        pectoral = fin.segments
    elif fin.kind == "feathering":
        pectoral = 0 if cfg.feathering.locked else 1
    else:
        pectoral = fin.segments * (1 if cfg.plate.chord_rigid else cfg.plate.rays)
    return tuple(pectoral if (fin.present and i < 2) else c[1].segments
                 for i, c in enumerate(chains))


def _build(cfg: Config, profile: Any, energy: bool) -> Model:
    """The model of ``cfg``: its parts (chains, feathering plates, the tail), the packed
    parameter array and the derived values reported with it."""
    if profile is not None and not isinstance(profile, (SampledProfile, CallableProfile)):
        profile = CallableProfile(profile)
    table = profile.table() if isinstance(profile, SampledProfile) else None
    chains, caudal_extra = part_chains(cfg, profile, table)
    plate = cfg.fins.kind == "feathering" and cfg.fins.present
    if isinstance(profile, SampledProfile) and profile.caudal is not None \
            and not cfg.caudal.present:
        raise ConfigError(f"{profile.name}: caudal_deg", "a sampled tail angle",
                          "caudal.present = true (the robot has no caudal fin to drive)")
    layout = StateLayout(tuple(c[0] for c in chains), part_coordinates(cfg, chains), energy)
    if plate and isinstance(profile, CallableProfile):
        raise ConfigError("profile", profile.name, "strokes or a sampled profile with "
                          "fins.kind = 'feathering': the rowed plate needs the servo's "
                          "acceleration, which a Python callable does not give")
    parts, plate_derived, n_dof = part_values(cfg, chains, layout, plate, caudal_extra)
    if cfg.fins.kind == "two_direction" and cfg.fins.present:
        for i in range(2):                       # the pectoral fins as rays (§12.8)
            parts[i], plate_derived = plate_values(cfg, parts[i])
    am = body_added_mass(cfg)
    robot = robot_values(cfg, am, layout, parts, n_dof)
    p = L.pack(robot, parts, table)
    derived = derived_values(cfg, am, robot, layout, caudal_extra, plate_derived)
    return Model(config=cfg, p=p, layout=layout, derived=derived, profile=profile)
