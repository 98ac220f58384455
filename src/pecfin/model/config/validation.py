"""Validation: every value's type and range, then the physical limits that involve several
fields (a fin root on the hull, a stroke the servo can follow, a tail beat with a common
period), and the derived quantities those limits use."""
from __future__ import annotations

import math
import numbers
from dataclasses import fields
from typing import Any
import dataclasses

import numpy as np

from pecfin.errors import ConfigError
from pecfin.model.config.experiment import Actuation
from pecfin.model.config.fields import SECTIONS, _base_type
from pecfin.model.config.robot import Appendage, Feathering

#: a :class:`~pecfin.model.config.Config` (typed loosely: the configuration module imports
#: this one)
Config = Any


def _coerce(dotted: str, f: dataclasses.Field[Any], value: Any) -> Any:
    """Check type and range of one value; ints are accepted for floats."""
    meta, typ = f.metadata, _base_type(f)
    if value is None:
        if meta["optional"]:
            return None
        raise ConfigError(dotted, value, f"a value is required ({typ.__name__})")
    if typ is bool:
        if not isinstance(value, (bool, np.bool_)):
            raise ConfigError(dotted, value, "true or false")
        return bool(value)
    if typ is str:
        if not isinstance(value, str) or (meta["choices"] and value not in meta["choices"]):
            raise ConfigError(dotted, value, f"one of {', '.join(meta['choices'])}")
        return value
    plain = type(value) in (int, float)         # the common case, without the ABC checks
    if not plain and (isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real)):
        raise ConfigError(dotted, value, f"a number ({typ.__name__}) in {meta['unit']}")
    if typ is int:                              # NumPy integers and whole floats are accepted
        if not (type(value) is int or isinstance(value, numbers.Integral)
                or float(value).is_integer()):
            raise ConfigError(dotted, value, "a whole number")
        value = int(value)
    else:
        # a float32 stands for the decimal it prints as (np.float32(1e-6) is 1e-6, not the
        # 9.99999997e-07 it holds), so that it passes where the Python float passes
        value = float(str(value)) if isinstance(value, np.floating) and \
            np.finfo(value.dtype).bits < 64 else float(value)
        if not math.isfinite(value):
            raise ConfigError(dotted, value, f"a finite number in {meta['unit']}")
    lo, hi = meta["lo"], meta["hi"]
    if (lo is not None and (value < lo or (meta["lo_open"] and value == lo))) or \
       (hi is not None and (value > hi or (meta["hi_open"] and value == hi))):
        lo_s = "-inf" if lo is None else f"{lo:g}"
        hi_s = "inf" if hi is None else f"{hi:g}"
        br = ("(" if meta["lo_open"] else "[") + f"{lo_s}, {hi_s}" + (")" if meta["hi_open"] else "]")
        raise ConfigError(dotted, value, f"must lie in {br} {meta['unit']}")
    return value


def _appendages(value: Any) -> tuple[Appendage, ...]:
    """Appendages from a list of tables (TOML) or of :class:`Appendage`, checked strictly."""
    if isinstance(value, (dict, str)) or not hasattr(value, "__iter__"):
        raise ConfigError("appendages", value, "a list of [[appendages]] tables")
    out = []
    for i, item in enumerate(value):
        if isinstance(item, Appendage):
            out.append(item)
            continue
        if not isinstance(item, dict):
            raise ConfigError(f"appendages[{i}]", item, "a table of key = value pairs")
        known = {f.name: f for f in fields(Appendage)}
        kv: dict[str, Any] = {}
        for k, v in item.items():
            if k not in known:
                raise ConfigError(f"appendages[{i}].{k}", v,
                                  f"unknown key; allowed: {', '.join(known)}")
            kv[k] = _coerce(f"appendages[{i}].{k}", known[k], v)
        out.append(Appendage(**kv))
    return tuple(out)


def validate(cfg: Config) -> None:
    """Check type and range of every field, then the physical limits that involve several
    fields (run by ``Config`` itself on creation).

    Parameters
    ----------
    cfg : Config
        The configuration to check.

    Raises
    ------
    ConfigError
        On the first violation, naming the field, the value and what is allowed.
    """
    for s in SECTIONS:
        sec = getattr(cfg, s)
        if not isinstance(sec, SECTIONS[s]):
            raise ConfigError(s, sec, f"a {SECTIONS[s].__name__} section")
        for f in fields(sec):
            _coerce(f"{s}.{f.name}", f, getattr(sec, f.name))
    if not isinstance(cfg.appendages, tuple):
        raise ConfigError("appendages", cfg.appendages, "a tuple of Appendage")
    names = (["left", "right"] if cfg.fins.present else []) + (["caudal"] if cfg.caudal.present
                                                                else [])
    for i, a in enumerate(cfg.appendages):
        if not isinstance(a, Appendage):
            raise ConfigError(f"appendages[{i}]", a, "an Appendage")
        for f in fields(a):
            _coerce(f"appendages[{i}].{f.name}", f, getattr(a, f.name))
        if a.sense not in (-1, 1):
            raise ConfigError(f"appendages[{i}].sense", a.sense, "+1 or -1")
        if a.name in names:
            raise ConfigError(f"appendages[{i}].name", a.name,
                              f"a name not yet used ({', '.join(names)})")
        names.append(a.name)
    b, fin, act, am = cfg.body, cfg.fins, cfg.actuation, cfg.added_mass
    if fin.present and fin.root_y < 0.5 * b.width * (1 - 1e-9) - 1e-12:
        raise ConfigError("fins.root_y", fin.root_y,
                          f"the fin root must be on or outside the hull: >= width/2 = {b.width / 2:g} m")
    if fin.present and abs(fin.root_x) > 0.5 * b.length:
        raise ConfigError("fins.root_x", fin.root_x,
                          f"the fin root must lie along the body: |x| <= length/2 = {b.length / 2:g} m")
    if act.power_end <= act.power_start:
        raise ConfigError("actuation.power_end", act.power_end,
                          f"must exceed actuation.power_start = {act.power_start:g} deg "
                          "(the power stroke moves the tip aft)")
    stroke = math.radians(act.power_end - act.power_start)
    peak = stroke_peak_rate(act)
    if peak > act.servo_max_rate:
        f_max = act.servo_max_rate * min(1.0, act.recovery_ratio) / (math.pi * stroke)
        raise ConfigError("actuation.frequency", act.frequency,
                          f"at most {f_max:.4g} Hz: the strokes' peak servo rate {peak:.4g} rad/s "
                          f"must not exceed actuation.servo_max_rate = {act.servo_max_rate:g} rad/s")
    aspect = max(am.ellipsoid_length, am.ellipsoid_diameter) / min(am.ellipsoid_length,
                                                                  am.ellipsoid_diameter)
    if aspect > 100.0:
        raise ConfigError("added_mass.ellipsoid_length", am.ellipsoid_length,
                          f"the spheroid's length/diameter (diameter {am.ellipsoid_diameter:g} m) "
                          "must lie between 1/100 and 100")
    if fin.kind == "feathering":
        _validate_feathering(cfg)
    if fin.kind == "two_direction":
        _validate_plate(cfg)
    if cfg.caudal.present:
        _validate_caudal(cfg)
    if am.strip_front <= am.strip_rear:
        raise ConfigError("added_mass.strip_front", am.strip_front,
                          f"must exceed added_mass.strip_rear = {am.strip_rear:g} m")


#: the most bodies a two-direction fin may have, rays x segments (the dense assembly of its
#: right-hand side costs O((m n)^3), docs/model.md §12.9)
MAX_PLATE_BODIES = 256


def _validate_plate(cfg: Config) -> None:
    """The two-direction fin's limits that involve several fields (docs/model.md §12.8)."""
    pl, fin = cfg.plate, cfg.fins
    _coupled_only(cfg, "fins.kind = 'two_direction'", "the fin", "§12.8")
    if fin.added_mass_model != "strip":
        raise ConfigError("fins.added_mass_model", fin.added_mass_model,
                          "'strip' with fins.kind = 'two_direction': the sectional added mass "
                          "across the chord is the strip's (docs/model.md §12.6)")
    if pl.rays * fin.segments > MAX_PLATE_BODIES:
        raise ConfigError("plate.rays", pl.rays, f"at most {MAX_PLATE_BODIES // fin.segments} "
                          f"with fins.segments = {fin.segments} (rays x segments <= "
                          f"{MAX_PLATE_BODIES})")
    if pl.chordwise_rigidity is None and not pl.poisson ** 2 * pl.modulus_ratio < 1.0:
        raise ConfigError("plate.poisson", pl.poisson, "nu12^2 E2/E1 < 1 (plate.modulus_ratio = "
                          f"{pl.modulus_ratio:g})")


def _validate_feathering(cfg: Config) -> None:
    """The feathering fin's limits that involve several fields (docs/model.md §10)."""
    fe, fin = cfg.feathering, cfg.fins
    _coupled_only(cfg, "fins.kind = 'feathering'", "the feathering plate", "§10")
    if fe.locked:
        return
    if fe.stopper and fe.stopper_angle >= fe.limit:
        raise ConfigError("feathering.stopper_angle", fe.stopper_angle,
                          f"below feathering.limit = {fe.limit:g} deg: the stopper must lie on "
                          "the power-stroke side of the feathering range")
    hinge = feathering_hinge(fe, fin.chord)
    if fe.stopper and fe.pressure_centre <= hinge:
        raise ConfigError("feathering.pressure_centre", fe.pressure_centre,
                          f"below the hinge line (> hinge_position = {hinge:.4g} of the chord): "
                          "with the hinge at or below the centre of pressure the power-stroke "
                          "load turns the plate away from the stopper, which is then on the "
                          "wrong side")
    if fe.added_inertia is not None:
        zmid = (0.5 - hinge) * fin.chord
        floor = 0.25 * math.pi * cfg.fluid.density * fin.chord ** 2 * fin.span * zmid ** 2
        if fe.added_inertia < floor * (1 - 1e-12):
            raise ConfigError("feathering.added_inertia", fe.added_inertia,
                              f">= {floor:.4g} kg m^2, the added mass's own moment about the "
                              "hinge (the plate's inertia must stay positive definite)")


def caudal_mount_x(cfg: Config) -> float:
    """The caudal fin's servo shaft, x in body axes [m]: ``caudal.mount_x``, or the body's
    rear end -length/2.

    Parameters
    ----------
    cfg : Config
        The configuration.
    """
    mx: float | None = cfg.caudal.mount_x
    length: float = cfg.body.length
    return -0.5 * length if mx is None else mx


#: the largest number of tail beats (or stroke cycles) in the common period of the pectoral
#: strokes and the tail beat (docs/model.md §11.2)
MAX_BEATS_PER_PERIOD = 12


def common_period(a: float, b: float) -> float | None:
    """The shortest time that is a whole number of both periods a and b [s] with at most
    :data:`MAX_BEATS_PER_PERIOD` of the shorter one, or None.

    Parameters
    ----------
    a, b : float
        Two periods [s].
    """
    lo, hi = min(a, b), max(a, b)
    for k in range(1, MAX_BEATS_PER_PERIOD + 1):
        beats = k * hi / lo
        if abs(beats - round(beats)) < 1e-9 * beats and round(beats) <= MAX_BEATS_PER_PERIOD:
            return k * hi
    return None


def _validate_caudal(cfg: Config) -> None:
    """The caudal fin's limits that involve several fields (docs/model.md §11)."""
    cd = cfg.caudal
    rear = -0.5 * cfg.body.length
    if caudal_mount_x(cfg) > rear * (1 - 1e-9) + 1e-12:
        raise ConfigError("caudal.mount_x", cd.mount_x,
                          f"at or behind the body's rear end: <= -body.length/2 = {rear:g} m "
                          "(a tail fin inside the hull would cut through it)")
    if abs(cd.bias) + cd.amplitude > cd.servo_range * (1 + 1e-12):
        field_name = "caudal.amplitude" if cd.amplitude > abs(cd.bias) else "caudal.bias"
        value = cd.amplitude if field_name == "caudal.amplitude" else cd.bias
        raise ConfigError(field_name, value,
                          f"|bias| + amplitude <= caudal.servo_range = {cd.servo_range:g} deg "
                          f"(now {abs(cd.bias):g} + {cd.amplitude:g}): past the servo's range")
    peak = 2.0 * math.pi * cd.frequency * math.radians(cd.amplitude)
    if peak > cd.servo_max_rate:
        f_max = cd.servo_max_rate / (2.0 * math.pi * math.radians(cd.amplitude))
        raise ConfigError("caudal.frequency", cd.frequency,
                          f"at most {f_max:.4g} Hz: the beat's peak servo rate {peak:.4g} rad/s "
                          f"must not exceed caudal.servo_max_rate = {cd.servo_max_rate:g} rad/s")
    act = cfg.actuation
    tc = (1.0 + act.recovery_ratio) / (2.0 * act.frequency)         # D11
    if (cd.amplitude > 0.0 and cfg.fins.present and act.pectoral == "mode"
            and common_period(tc, 1.0 / cd.frequency) is None):
        raise ConfigError("caudal.frequency", cd.frequency,
                          f"a tail beat with a common period with the pectoral strokes' cycle "
                          f"T_c = {tc:.6g} s: f_c T_c = {cd.frequency * tc:.6g} must be a ratio "
                          f"of whole numbers up to {MAX_BEATS_PER_PERIOD} (e.g. f_c = "
                          f"{round(cd.frequency * tc) / tc:.6g} Hz), or the swimming has no "
                          "steady period")
    if cd.kind == "rigid":
        _coupled_only(cfg, "caudal.kind = 'rigid'", "the rigid fin's servo constraint", "§11.4")


def _coupled_only(cfg: Config, kind: str, what: str, section: str) -> None:
    """Refuse the paper formulation for a part defined in the coupled one only."""
    if cfg.simulation.formulation != "coupled":
        raise ConfigError("simulation.formulation", cfg.simulation.formulation,
                          f"'coupled' with {kind}: {what} is defined in the "
                          f"momentum-consistent formulation only (docs/model.md {section})")


def feathering_hinge(fe: Feathering, chord: float) -> float:
    """The hinge line's position as a fraction of the chord below the plate's upper edge: the
    configured value, or the joint strip's middle, L_j/2 above the plate (docs/model.md §10.1).

    Parameters
    ----------
    fe : Feathering
        The joint's section.
    chord : float
        The plate's chord [m].
    """
    return fe.hinge_position if fe.hinge_position is not None else -0.5 * fe.joint_length / chord


def stroke_peak_rate(act: Actuation) -> float:
    """The strokes' peak servo rate [rad/s]: pi f (power_end - power_start) / min(1, ratio)
    (docs/model.md D11).

    Parameters
    ----------
    act : Actuation
        The actuation section (angles in degrees, frequency in Hz).
    """
    stroke = math.radians(act.power_end - act.power_start)
    return math.pi * act.frequency * stroke / min(1.0, act.recovery_ratio)
