"""The layout values of each kind of part (:data:`pecfin.physics.layout.PART_FIELDS`) from its
config section: a chain's segment inertia, joint stiffness and damping and quadrature
(docs/model.md §2, §4, §5, D12), the caudal fin's (§11) and a feathering plate's (§10).
:func:`pecfin.model.build.build_model` assembles them (:mod:`pecfin.model.assembly`).
"""
from __future__ import annotations

import functools
import math
from typing import Any

import numpy as np

from pecfin.errors import ConfigError
from pecfin.model.config import Appendage, Config, Fins, caudal_mount_x, feathering_hinge
from pecfin.physics.actuation import SERVO_SINE
from pecfin.physics.chain import segment_inertia
from pecfin.physics.hydro.added_mass import fin_added_mass_per_segment
from pecfin.physics.hydro.tail import (blasius_coefficient, brennen_plate_factor,
                                      helmbold_lift_factor)
from pecfin.physics.layout import PART_CHAIN, PART_PLATE


@functools.lru_cache(maxsize=64)
def gauss_legendre(k: int) -> tuple[np.ndarray, np.ndarray]:
    """k-point Gauss-Legendre nodes and weights on [0, 1] (docs/model.md §4), computed once per k."""
    nodes, weights = np.polynomial.legendre.leggauss(k)
    return 0.5 * (nodes + 1.0), 0.5 * weights


def quadrature_points(fins: Any, n: int) -> int:
    """Gauss-Legendre points per segment of a chain of n segments (docs/model.md §4):
    ``fins.quadrature_points`` if set, else ceil(fins.quadrature_per_fin / n).

    Parameters
    ----------
    fins : pecfin.model.config.Fins
        The ``[fins]`` section.
    n : int
        The chain's segments.

    Returns
    -------
    int
    """
    if fins.quadrature_points is not None:
        return int(fins.quadrature_points)
    return max(1, -(-int(fins.quadrature_per_fin) // int(n)))


def joint_constants(EI: float, b: float, span: float, n: int, rule: str,
                    root_scale: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """K_S and K_D of the n joints of a chain cut from a beam of bending stiffness EI and
    damping b per unit length (Eq. 25, docs/model.md D12).

    Joint i >= 2 stands for the beam between the midpoints of segments i-1 and i, length l:
    K_S = EI/l, K_D = b/l. Joint 1, at the clamp, stands under ``rule = 'consistent'`` for the
    beam between the clamp and segment 1's midpoint, length l/2: K_1 = 2 EI/l, K_D,1 = 2 b/l
    (the clamped end of a Hencky bar chain), which makes the chain second order in 1/n;
    ``'equal'`` keeps EI/l, b/l there too (the paper's n = 3 fin, first order).
    ``root_scale`` (``root_stiffness_scale``) multiplies the rule's K_1, not its K_D,1.

    Parameters
    ----------
    EI : float
        Bending stiffness [N m^2].
    b : float
        Damping per unit length [N m^2 s].
    span : float
        The chain's length [m].
    n : int
        Segments (l = span / n).
    rule : str
        ``'equal'`` or ``'consistent'`` (``fins.joint_rule``).
    root_scale : float, default 1
        Multiple of the rule's K_1.

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
        K_S [N m/rad] and K_D [N m s/rad], shape (n,), joint 1 first.
    """
    if rule not in ("equal", "consistent"):
        raise ConfigError("fins.joint_rule", rule, "one of equal, consistent")
    l = span / n
    KS = np.full(n, EI / l)                      # Eq. (25): K_S = E d h^3/(12 l) = EI/l
    KD = np.full(n, b / l)                       # D12: K_D = b/l
    if rule == "consistent":                     # D12: the root spring spans l/2
        KS[0] *= 2.0
        KD[0] *= 2.0
    KS[0] *= root_scale
    return KS, KD


def chain_values(name: str, fins: Any, chain: Any, mount: tuple[float, float, float, int],
                 servo: dict[str, Any], cfg: Config,
                 added_mass_model: str | None = None,
                 added_mass_scale: float = 1.0) -> dict[str, Any]:
    """The layout values of one chain (see pecfin.physics.layout.PART_FIELDS); its added mass
    by ``added_mass_model`` (default ``fins.added_mass_model``) times ``added_mass_scale``."""
    rho = cfg.fluid.density
    n = chain.segments
    k = quadrature_points(fins, n)
    nodes, weights = gauss_legendre(k)
    l = chain.span / n
    m_s = chain.mass / n
    m_a = fin_added_mass_per_segment(rho, chain.chord, l,
                                     added_mass_model or fins.added_mass_model)
    if added_mass_scale != 1.0:                 # the caudal fin's plate factor (§11.3)
        m_a *= added_mass_scale
    m1, m2, c, I = segment_inertia(m_s, m_a, l, cfg.simulation.formulation,
                                   fins.paper_segment_inertia)
    KS, KD = joint_constants(chain.bending_stiffness, chain.damping, chain.span, n,
                             chain.joint_rule, chain.root_stiffness_scale)
    x, y, angle, sense = mount
    return dict(kind=PART_CHAIN, n=n, k=k, mount_x=x, mount_y=y,
                mount_cos=_exact_trig(math.cos(math.radians(angle))),
                mount_sin=_exact_trig(math.sin(math.radians(angle))), sigma=float(sense),
                chord=chain.chord, seg_len=l, m1=m1, m2=m2, kc=c, ki=I,
                m_p=m_s + m_a,                      # Eq. (27)
                m_seg=m_s, K_S=KS, K_D=KD, nodes=nodes, weights=weights, **_NO_PLATE,
                **_NO_CAUDAL, **servo, rays=1.0, chord_rigid=0.0, ray_width=[chain.chord],
                ray_height=[0.0], ray_inertia=[m1, m2, c, I], plate_A=[m_a / l], plate_D2=0.0,
                plate_nu12=0.0, plate_D66=0.0)


#: a pectoral fin's or an appendage's values of the caudal fin's fields: no trailing-edge
#: reactive force, spring-damper roots, not reported as the caudal fin
_NO_CAUDAL = dict(te_mass=0.0, rigid_root=0.0, caudal=0.0, tail_law=0.0, crossflow_cd=0.0,
                  friction_k=0.0)


def caudal_factors(cfg: Config) -> tuple[float, float]:
    """The caudal fin's added-mass and edge-mass factors on the strip value rho pi h^2 / 4
    (docs/model.md §11.3): ``caudal.added_mass_factor`` and ``reactive_factor``, unset:
    Brennen's rectangular plate and Helmbold's lift slope at the tail's h/L ('separate'), or 1
    and 1 ('blade_elements')."""
    cd = cfg.caudal
    separate = cd.hydrodynamics == "separate"
    ka = cd.added_mass_factor
    if ka is None:
        ka = brennen_plate_factor(cd.height, cd.length) if separate else 1.0
    kl = cd.reactive_factor
    if kl is None:
        kl = helmbold_lift_factor(cd.height, cd.length) if separate else 1.0
    return ka, kl


def caudal_values(cfg: Config) -> tuple[Appendage, dict[str, Any], dict[str, Any]]:
    """The caudal fin as a chain pointing aft (docs/model.md §11): its structure (an
    :class:`~pecfin.model.config.Appendage` of the fin's length, height, mass, stiffness and
    damping), its servo (a sine) and the values beyond a chain's (Lighthill's edge mass, the
    rigid root).

    Parameters
    ----------
    cfg : Config
        The configuration (``[caudal]``, ``fluid``, ``body``).

    Returns
    -------
    (Appendage, dict, dict)
        The chain, its servo's layout values, and the part's further layout values.
    """
    cd = cfg.caudal
    rigid = cd.kind == "rigid"
    chain = Appendage(name="caudal", mount_x=caudal_mount_x(cfg), mount_y=0.0,
                      mount_angle=180.0, sense=-1, segments=1 if rigid else cd.segments,
                      span=cd.length, chord=cd.height, mass=cd.mass,
                      bending_stiffness=0.0 if rigid else cd.bending_stiffness,
                      damping=0.0 if rigid else cd.damping, joint_rule="consistent",
                      root_stiffness_scale=1.0)
    servo = dict(servo=SERVO_SINE, frequency=cd.frequency,
                 t_origin=-math.radians(cd.phase) / (2.0 * math.pi * cd.frequency),
                 beat_amplitude=math.radians(cd.amplitude), beat_bias=math.radians(cd.bias),
                 theta_hold=math.radians(cd.bias), omega_hold=0.0)
    rho = cfg.fluid.density
    # §11.3: Lighthill's virtual mass per length at the edge, beta pi rho h^2 / 4, beta the
    # lift's calibration (Helmbold); the tail's own law for the rest of its force
    m_te = caudal_factors(cfg)[1] * 0.25 * math.pi * rho * cd.height ** 2
    separate = cd.hydrodynamics == "separate"
    extra = dict(te_mass=m_te if cd.reactive else 0.0, rigid_root=1.0 if rigid else 0.0,
                 caudal=1.0, tail_law=1.0 if separate else 0.0,
                 crossflow_cd=cd.crossflow_drag if separate else 0.0,
                 friction_k=blasius_coefficient(rho, cd.viscosity, cd.length,
                                                cd.friction_factor) if separate else 0.0)
    return chain, servo, extra


#: a chain's values of the feathering plate's fields (unused by its kernels)
_NO_PLATE = dict(plate_zcp=0.0, plate_zmid=0.0, plate_ma=0.0, plate_Ia=0.0, plate_aoa=0.0,
                 phi_stop=0.0, phi_limit=0.0, contact_k=0.0, contact_c=0.0)


def feathering_values(cfg: Config, fins: Fins) -> tuple[dict[str, Any], dict[str, Any]]:
    """The layout values of a feathering plate (docs/model.md §10) beyond a chain's mount and
    servo: K_S, K_D of its joint, hinge, centre of pressure, added mass and inertia,
    contacts, and the derived values for ``Model.derived``.

    Parameters
    ----------
    cfg : Config
        The configuration (its ``[feathering]`` and ``fluid`` sections).
    fins : Fins
        The fins' section (span, chord, mass, quadrature).

    Returns
    -------
    (dict, dict)
        The part's layout values and the derived values.
    """
    fe, rho = cfg.feathering, cfg.fluid.density
    S, c, m = fins.span, fins.chord, fins.mass
    hinge = feathering_hinge(fe, c)
    zmid, zcp = (0.5 - hinge) * c, (fe.pressure_centre - hinge) * c
    # the flexure strip in bending (docs/model.md §10.3): K = E_j I / L_j, I = w_j t_j^3 / 12
    K_strip = fe.joint_modulus * fe.joint_width * fe.joint_thickness ** 3 / (12.0 * fe.joint_length)
    K = fe.stiffness if fe.stiffness is not None else K_strip
    D = fe.damping if fe.damping is not None else fe.damping_time * K
    ma = 0.25 * math.pi * rho * c * c * S              # strip added mass (D13), whole span
    Ia = (ma * zmid * zmid + math.pi * rho * c ** 4 * S / 128.0 if fe.added_inertia is None
          else fe.added_inertia)
    I_hinge = m * (zmid * zmid + c * c / 12.0) + Ia    # about the hinge line
    limit = math.radians(fe.limit)
    stop = math.radians(fe.stopper_angle) if fe.stopper else -limit
    c_contact = 2.0 * fe.contact_damping_ratio * math.sqrt(fe.contact_stiffness * I_hinge)
    n = 0 if fe.locked else 1
    values = dict(kind=PART_PLATE, n=n, k=quadrature_points(fins, fins.segments) * fins.segments, seg_len=S,
                  chord=c, m1=0.0, m2=0.0, kc=0.0, ki=0.0, m_p=0.0, m_seg=m,
                  K_S=np.full(n, K), K_D=np.full(n, D), plate_zcp=zcp, plate_zmid=zmid,
                  plate_ma=ma, plate_Ia=Ia, plate_aoa=1.0 if fe.angle_of_attack == "span" else 0.0,
                  phi_stop=stop, phi_limit=limit, contact_k=fe.contact_stiffness,
                  contact_c=c_contact)
    derived = {"feathering K_phi [N m/rad]": K, "feathering K_phi of the strip [N m/rad]": K_strip,
               "feathering K_D [N m s/rad]": D, "hinge below the upper edge [chord]": hinge,
               "centre of pressure from the hinge [m]": zcp, "plate added mass [kg]": ma,
               "plate inertia about the hinge [kg m^2]": I_hinge,
               "contact damping [N m s/rad]": c_contact}
    return values, derived


def _exact_trig(x: float) -> float:
    """cos/sin of a mount angle with the rounding residue of multiples of 90 deg removed, so
    that the pectoral fins' frames are exact (cos 90 deg = 0, not 6e-17)."""
    return float(round(x)) if abs(x - round(x)) < 1e-15 else x

