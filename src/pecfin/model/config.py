"""Parameters of a pecfin robot: typed, validated, with units and sources; TOML in and out.

Ranges are physical (no negative sizes, angles that keep the fin off the hull) and sane
(sizes up to 10 m, masses up to 10 t: far beyond any robotic fish, short of overflow).

A :class:`Config` is the static description of one robot and one experiment (MuJoCo's
"model"); the changing state lives in the integrator. Every field carries its unit and where
its value comes from (``field_info``). Angles are in degrees and frequencies in Hz here, at
the edge; :mod:`pecfin.model` converts everything to SI before it reaches the physics.
"""
from __future__ import annotations

import dataclasses
import math
import numbers
import sys
from dataclasses import dataclass, field, fields
from typing import Any

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib
import numpy as np
import tomli_w

from pecfin.errors import ConfigError
from pecfin.inputs import read_user_file
from pecfin.vocabulary import FORMULATIONS, MODE_NAMES


def _p(default, unit, source, *, lo=None, hi=None, lo_open=False, hi_open=False,
       choices=None, optional=False):
    """A parameter field: default, unit, source note and the allowed range or choices."""
    meta = dict(unit=unit, source=source, lo=lo, hi=hi, lo_open=lo_open, hi_open=hi_open,
                choices=choices, optional=optional)
    return field(default=default, metadata=meta)


@dataclass(frozen=True)
class Fluid:
    density: float = _p(998.0, "kg/m^3", "fresh water at 20 C (paper: not stated, docs/model.md §9)",
                        lo=0.0, hi=1e5)


@dataclass(frozen=True)
class Body:
    mass: float = _p(0.46, "kg", "paper Sec. III-A; body without pectoral fins (docs/model.md D0)",
                     lo=0.0, lo_open=True, hi=1e4)
    inertia: float = _p(6.2e-4, "kg m^2", "uniform ellipsoid 15 x 6.6 cm: m_b (a^2+b^2)/5 "
                        "(paper: not stated)", lo=0.0, lo_open=True, hi=1e4)
    length: float = _p(0.15, "m", "paper Sec. III-A", lo=0.0, lo_open=True, hi=10.0)
    width: float = _p(0.066, "m", "paper Sec. III-A", lo=0.0, lo_open=True, hi=10.0)
    height: float = _p(0.12, "m", "paper Sec. III-A", lo=0.0, lo_open=True, hi=10.0)


@dataclass(frozen=True)
class AddedMass:
    surge_method: str = _p("lamb", "-", "docs/model.md D4: Lamb's k1 of a prolate spheroid; 'eq11' "
                           "is the printed Eq. (11)", choices=("lamb", "eq11"))
    lateral_method: str = _p("ellipsoid", "-", "m_ay, I_az: 'ellipsoid' (Lamb's k2, k') or "
                             "'strip' (Eqs. 9-10); strips overestimate at L/H = 1.25 (docs/model.md §2)",
                             choices=("ellipsoid", "strip"))
    ellipsoid_length: float = _p(0.15, "m", "l_e = body length", lo=0.0, lo_open=True, hi=10.0)
    ellipsoid_diameter: float = _p(0.089, "m", "d_e = sqrt(width x height), same volume as the "
                                   "15 x 6.6 x 12 cm ellipsoid", lo=0.0, lo_open=True, hi=10.0)
    strip_radius: float = _p(0.06, "m", "R of Eqs. (9)-(10): half the body height, the "
                             "dimension normal to sway", lo=0.0, lo_open=True, hi=10.0)
    strip_front: float = _p(0.075, "m", "x1 of Eqs. (9)-(10), from C (nose)", lo=-10.0, hi=10.0)
    strip_rear: float = _p(-0.075, "m", "x2 of Eqs. (9)-(10), from C (tail)", lo=-10.0, hi=10.0)
    sway_yaw_coupling: bool = _p(True, "-", "keep the strips' Y_rdot = -pi rho R^2 (x1^2-x2^2)/2 "
                                 "(coupled formulation only; zero for the ellipsoid)")
    surge: float | None = _p(None, "kg", "m_ax given directly (overrides surge_method)",
                             lo=0.0, hi=1e4, optional=True)
    sway: float | None = _p(None, "kg", "m_ay given directly", lo=0.0, hi=1e4, optional=True)
    yaw: float | None = _p(None, "kg m^2", "I_az given directly", lo=0.0, hi=1e4, optional=True)


@dataclass(frozen=True)
class Fins:
    present: bool = _p(True, "-", "False removes both fins (coast-down studies)")
    segments: int = _p(3, "-", "n, paper Sec. III-A", lo=1, hi=64)
    quadrature_points: int = _p(4, "-", "Gauss-Legendre blade elements per segment (docs/model.md §4)",
                                lo=1, hi=32)
    span: float = _p(0.045, "m", "S, paper Sec. III-A (at least a micrometre: shorter segments "
                     "make K_S = EI/l overflow)", lo=1e-6, hi=10.0)
    chord: float = _p(0.03, "m", "c, paper Sec. III-A", lo=1e-6, hi=10.0)
    mass: float = _p(6.2e-4, "kg", "one fin: LDPE 920 kg/m^3 x 45 x 30 x 0.5 mm (paper: not "
                     "stated)", lo=0.0, hi=1e4)
    bending_stiffness: float = _p(7.8e-5, "N m^2", "EI = K_S l with the paper's K_S = 5.2e-3 "
                                  "N m/rad at n = 3 (Eq. 25, docs/model.md D12); E = 0.25 GPa at "
                                  "h = 0.5 mm", lo=0.0, hi=1e6)
    damping: float = _p(8.55e-6, "N m^2 s", "b = K_D l with the paper's K_D = 5.7e-4 N m s/rad "
                        "at n = 3 (docs/model.md D12)", lo=0.0, hi=1e6)
    root_stiffness_scale: float = _p(1.0, "-", "joint-1 (root) stiffness as a multiple of EI/l",
                                     lo=0.0, hi=1e6)
    root_x: float = _p(0.02, "m", "x_f: fin root ahead of C (paper: not stated, docs/model.md D1)",
                       lo=-10.0, hi=10.0)
    root_y: float = _p(0.033, "m", "y_f: half the body width (paper: not stated, docs/model.md D1)",
                       lo=0.0, lo_open=True, hi=10.0)
    added_mass_model: str = _p("strip", "-", "'strip': 1/4 rho pi c^2 per unit span on the "
                               "normal velocity (docs/model.md D13); 'eq27': the paper's 1/4 rho pi l^2 c "
                               "per segment", choices=("strip", "eq27"))
    paper_segment_inertia: str = _p("lumped", "-", "paper formulation only: 'lumped': m_p of "
                                    "Eq. (27) lumped at mid-segment in the chain's rotation; "
                                    "'structural': the rod's I_p = m l^2/3 (Eq. 28) in the "
                                    "rotation, m_p only in the root force (docs/model.md D8)",
                                    choices=("lumped", "structural"))


@dataclass(frozen=True)
class Coefficients:
    area: float = _p(6.2e-3, "m^2", "S_A: frontal area of the 6.6 x 12 cm ellipse, pi/4 w h",
                     lo=0.0, hi=100.0)
    drag: float = _p(0.45, "-", "C_D: ellipsoid of fineness 1.7 at Re ~ 1e4 (~0.3) plus "
                     "appendages, sphere ~0.47 as upper bound (docs/model.md D10)", lo=0.0, hi=1e6)
    lift: float = _p(3.6, "1/rad", "C_L: Jones' low-aspect-ratio lift slope pi AR/2 of the side "
                     "profile (AR = 1.0, area 0.0141 m^2), referred to S_A", lo=0.0, hi=1e6)
    yaw_damping: float = _p(1.1e-3, "kg m^2", "C_M: cross-flow drag (C_d = 1.2) of 12 cm high "
                            "strips rotating about C: rho C_d h L^4 / 64", lo=0.0, hi=1e6)
    lift_law: str = _p("bounded", "-", "'bounded': C_L sin(2 beta)/2, equal to C_L beta for small "
                       "beta (docs/model.md D9); 'linear': Eq. (30) as printed",
                       choices=("bounded", "linear"))


@dataclass(frozen=True)
class Actuation:
    mode: str = _p("forward", "-", "forward: both fins; turn-left: right fin beats; turn-right: "
                   "left fin beats (docs/model.md §7)", choices=MODE_NAMES)
    frequency: float = _p(1.5, "Hz", "power-stroke frequency f (paper Sec. III-A)",
                          lo=0.0, lo_open=True, hi=20.0)
    recovery_ratio: float = _p(5.0, "-", "recovery at f/ratio (paper Sec. III-A)",
                               lo=0.0, lo_open=True, hi=100.0)
    power_start: float = _p(-45.0, "deg", "servo angle where the power stroke starts (tip "
                            "forward; paper: not stated, docs/model.md D11)", lo=-85.0, hi=85.0)
    power_end: float = _p(45.0, "deg", "servo angle where the power stroke ends (tip aft)",
                          lo=-85.0, hi=85.0)
    idle_angle: float = _p(0.0, "deg", "angle of the fin held still while turning: the servo's "
                           "neutral, normal to the body (paper: not stated)", lo=-85.0, hi=85.0)
    servo_max_rate: float = _p(13.09, "rad/s", "the servo's top speed: 0.08 s/60 deg, a fast "
                               "standard hobby servo (paper: not stated); the strokes peak at "
                               "pi f (power_end - power_start), 9.9 rad/s at 2 Hz for +-45 deg, "
                               "and every profile is checked against it",
                               lo=0.0, lo_open=True, hi=1.0e4)


@dataclass(frozen=True)
class Simulation:
    duration: float = _p(60.0, "s", "simulated time", lo=0.0, lo_open=True, hi=1.0e6)
    formulation: str = _p("coupled", "-", "'coupled' (docs/model.md D7) or 'paper' (D8)",
                          choices=FORMULATIONS)
    solver: str = _p("radau5", "-", "integrator: 'radau5' (compiled Radau IIA, pecfin.solve.radau) "
                     "or scipy's 'Radau', 'BDF', 'LSODA'", choices=("radau5", "Radau", "BDF", "LSODA"))
    rtol: float = _p(1e-4, "-", "relative tolerance; steady speed, period and radius then agree "
                     "with rtol = 1e-9 runs to < 1e-4 (benchmarks/run.py)", lo=1e-13, hi=1e-2)
    atol: float = _p(1e-6, "-", "absolute tolerance (SI units of each state)", lo=1e-15, hi=1e-2)
    fin_rate_scale: float = _p(3.0, "rad/s", "typical fin joint rate Omega (the servo's peak "
                               "rate is 7.4 rad/s at 1.5 Hz): the joint rates' absolute tolerance "
                               "is max(atol, rtol Omega), since at every stroke end the fin rests "
                               "and atol alone would resolve a transient that does not change "
                               "the swimming (docs/model.md §5: the fin is stiff; benchmarks/run.py); "
                               "0: atol alone",
                               lo=0.0, hi=1.0e3)
    output_rate: float = _p(100.0, "Hz", "samples per second of the stored time series",
                            lo=0.0, lo_open=True, hi=1.0e5)
    steady_method: str = _p("orbit", "-", "how steady swimming is found (run_point, run_batch "
                            "and every study): 'orbit' solves the periodic orbit of the stroke-cycle "
                            "map directly (docs/model.md §8), 'run' simulates from rest until the "
                            "per-cycle values settle", choices=("orbit", "run"))
    steady_rtol: float = _p(1e-5, "-", "orbit solver: the steady metrics' relative change still "
                            "predicted by the last Newton step; its runs integrate at "
                            "min(rtol, 10 steady_rtol). 1e-5: within 1e-4 of rtol = 1e-9 runs of "
                            "300 cycles; 1e-6: within 1e-5 (docs/model.md §8, benchmarks/run.py)",
                            lo=1e-10, hi=1e-2)


@dataclass(frozen=True)
class Appendage:
    """A further chain mounted on the body, beyond the two pectoral fins (``[[appendages]]``
    tables in TOML): its mount, its structure (unset fields take the ``[fins]`` values) and
    its servo. The equations are those of every chain (docs/model.md, 'The robot as an
    assembly')."""
    name: str = _p("appendage", "-", "name of the part in results and CSV columns")
    mount_x: float = _p(-0.075, "m", "root (joint 1) in body axes, x forward of C",
                        lo=-10.0, hi=10.0)
    mount_y: float = _p(0.0, "m", "root in body axes, y to port", lo=-10.0, hi=10.0)
    mount_angle: float = _p(180.0, "deg", "direction of the span at theta = 0, counter-clockwise "
                            "from +x: 90 a left fin, -90 a right fin, 180 pointing aft",
                            lo=-180.0, hi=180.0)
    sense: int = _p(1, "-", "+1: theta turns the span counter-clockwise, -1: clockwise",
                    lo=-1, hi=1)
    segments: int | None = _p(None, "-", "n (default: fins.segments)", lo=1, hi=64, optional=True)
    span: float | None = _p(None, "m", "span (default: fins.span)", lo=1e-6, hi=10.0,
                            optional=True)
    chord: float | None = _p(None, "m", "chord (default: fins.chord)", lo=1e-6, hi=10.0,
                             optional=True)
    mass: float | None = _p(None, "kg", "structural mass (default: fins.mass)", lo=0.0, hi=1e4,
                            optional=True)
    bending_stiffness: float | None = _p(None, "N m^2", "EI (default: fins.bending_stiffness)",
                                         lo=0.0, hi=1e6, optional=True)
    damping: float | None = _p(None, "N m^2 s", "b (default: fins.damping)", lo=0.0, hi=1e6,
                               optional=True)
    root_stiffness_scale: float | None = _p(None, "-", "joint-1 stiffness as a multiple of EI/l "
                                            "(default: fins.root_stiffness_scale)", lo=0.0,
                                            hi=1e6, optional=True)
    beats: bool = _p(False, "-", "true: the servo plays the [actuation] strokes; false: it holds "
                     "hold_angle")
    hold_angle: float = _p(0.0, "deg", "servo angle held when not beating", lo=-85.0, hi=85.0)

    def resolved(self, fins: "Fins") -> "Appendage":
        """A copy with every unset structural field taken from ``fins``."""
        keys = ("segments", "span", "chord", "mass", "bending_stiffness", "damping",
                "root_stiffness_scale")
        return dataclasses.replace(self, **{k: getattr(fins, k) for k in keys
                                            if getattr(self, k) is None})


SECTIONS = {"fluid": Fluid, "body": Body, "added_mass": AddedMass, "fins": Fins,
            "coefficients": Coefficients, "actuation": Actuation, "simulation": Simulation}


@dataclass(frozen=True)
class Config:
    """One robot and one experiment. Sections as in the TOML file."""
    fluid: Fluid = field(default_factory=Fluid)
    body: Body = field(default_factory=Body)
    added_mass: AddedMass = field(default_factory=AddedMass)
    fins: Fins = field(default_factory=Fins)
    coefficients: Coefficients = field(default_factory=Coefficients)
    actuation: Actuation = field(default_factory=Actuation)
    simulation: Simulation = field(default_factory=Simulation)
    #: further chains beyond the two pectoral fins (:class:`Appendage`), in order
    appendages: tuple = ()
    name: str = "custom"

    def __post_init__(self):
        validate(self)

    def get(self, dotted: str):
        """Value of a dotted field name such as ``fins.bending_stiffness``."""
        section, key = _split(dotted)
        return getattr(getattr(self, section), key)

    def replace(self, updates: dict[str, Any] | None = None, **kw) -> "Config":
        """A copy with dotted fields changed: ``cfg.replace({"fins.segments": 6})``."""
        updates = dict(updates or {}, **kw)
        by_section: dict[str, dict] = {}
        extra = {}
        if "appendages" in updates:
            extra["appendages"] = _appendages(updates["appendages"])
        for dotted, value in updates.items():
            if dotted in ("name", "appendages"):
                continue
            section, key = _split(dotted, value)
            by_section.setdefault(section, {})[key] = _coerce(dotted, _field(section, key, value),
                                                              value)
        new = {s: dataclasses.replace(getattr(self, s), **kv) for s, kv in by_section.items()}
        return dataclasses.replace(self, name=updates.get("name", self.name), **new, **extra)

    def to_dict(self) -> dict:
        out = {}
        for s in SECTIONS:
            sec = getattr(self, s)
            out[s] = {f.name: getattr(sec, f.name) for f in fields(sec)
                      if getattr(sec, f.name) is not None}
        if self.appendages:
            out["appendages"] = [{f.name: getattr(a, f.name) for f in fields(a)
                                  if getattr(a, f.name) is not None} for a in self.appendages]
        return out

    def to_toml(self, comments: bool = True) -> str:
        """TOML text; with ``comments`` every value carries its unit and source."""
        if not comments:
            return tomli_w.dumps(self.to_dict())
        lines = [f"# pecfin configuration '{self.name}'. Units and sources after each value;",
                 "# angles in degrees, frequencies in Hz. Omitted optional keys are computed."]
        for s in SECTIONS:
            lines += _commented(f"[{s}]", getattr(self, s))
        for a in self.appendages:
            lines += _commented("[[appendages]]", a)
        return "\n".join(lines) + "\n"

    def save(self, path) -> None:
        with open(path, "w", encoding="utf-8") as fh:
            fh.write(self.to_toml())


def _commented(header: str, section) -> list[str]:
    """A TOML table's lines, each value followed by its unit and source (unset optional
    values as comments)."""
    lines = [f"\n{header}"]
    for f in fields(section):
        v = getattr(section, f.name)
        note = f"[{f.metadata['unit']}] {f.metadata['source']}"
        lines.append(f"# {f.name} = ...  # {note}" if v is None
                     else f"{tomli_w.dumps({f.name: v}).strip()}  # {note}")
    return lines


def stroke_peak_rate(act) -> float:
    """The strokes' peak servo rate [rad/s]: pi f (power_end - power_start) / min(1, ratio)
    (docs/model.md D11).

    Parameters
    ----------
    act : Actuation
        The actuation section (angles in degrees, frequency in Hz).
    """
    stroke = math.radians(act.power_end - act.power_start)
    return math.pi * act.frequency * stroke / min(1.0, act.recovery_ratio)


def field_info(dotted: str) -> dict:
    """Unit, source and allowed range of a dotted field."""
    section, key = _split(dotted)
    return dict(_field(section, key).metadata)


def numeric_fields() -> list[str]:
    """Dotted names of every numeric field (what sweeps and fits may vary)."""
    out = []
    for s, cls in SECTIONS.items():
        for f in fields(cls):
            if _base_type(f) in (float, int):
                out.append(f"{s}.{f.name}")
    return out


def from_dict(data: dict, name: str = "custom", base: Config | None = None) -> Config:
    """Build a Config from nested dicts (as parsed from TOML), strictly: unknown keys fail."""
    if not isinstance(data, dict):
        raise ConfigError("config", data, "a table of sections")
    base = base or Config()
    updates = {}
    for s, table in data.items():
        if s == "name":
            name = str(table)
            continue
        if s == "appendages":
            updates["appendages"] = table
            continue
        if s not in SECTIONS:
            raise ConfigError(s, table, f"unknown section; allowed: {', '.join(SECTIONS)}")
        if not isinstance(table, dict):
            raise ConfigError(s, table, "a table of key = value pairs")
        for k, v in table.items():
            updates[f"{s}.{k}"] = v
    return base.replace(updates, name=name)


def load_config(path, base: Config | None = None) -> Config:
    """Read a TOML file; keys not given keep the values of ``base`` (default: the defaults)."""
    text = read_user_file(path, "config", "TOML file")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError("config", str(path), f"valid TOML ({exc})") from None
    return from_dict(data, name=str(path), base=base)


def loads_config(text: str, base: Config | None = None) -> Config:
    """Parse TOML text (see :func:`load_config`)."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError("config", text[:40], f"valid TOML ({exc})") from None
    return from_dict(data, base=base)


# --- validation -------------------------------------------------------------------------------

def _split(dotted: str, value=None):
    """(section, key) of a dotted name; ``value`` (what the user gave) goes into the error."""
    if not isinstance(dotted, str) or dotted.count(".") != 1:
        raise ConfigError(str(dotted), value, "a dotted field name such as fins.segments")
    section, key = dotted.split(".")
    if section not in SECTIONS:
        raise ConfigError(dotted, value, f"unknown section; allowed: {', '.join(SECTIONS)}")
    return section, key


def _field(section: str, key: str, value=None):
    for f in fields(SECTIONS[section]):
        if f.name == key:
            return f
    names = ", ".join(f.name for f in fields(SECTIONS[section]))
    raise ConfigError(f"{section}.{key}", value, f"unknown key; allowed in [{section}]: {names}")


def _base_type(f):
    t = f.type if isinstance(f.type, str) else getattr(f.type, "__name__", str(f.type))
    t = t.replace(" | None", "")
    return {"float": float, "int": int, "str": str, "bool": bool}[t]


def _coerce(dotted, f, value):
    """Check type and range of one value; ints are accepted for floats."""
    meta, typ = f.metadata, _base_type(f)
    if value is None:
        if meta["optional"]:
            return None
        raise ConfigError(dotted, value, f"a value is required ({typ.__name__})")
    if typ is bool:
        if not isinstance(value, bool):
            raise ConfigError(dotted, value, "true or false")
        return value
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
        value = float(value)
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


def _appendages(value) -> tuple:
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
        kv = {}
        for k, v in item.items():
            if k not in known:
                raise ConfigError(f"appendages[{i}].{k}", v,
                                  f"unknown key; allowed: {', '.join(known)}")
            kv[k] = _coerce(f"appendages[{i}].{k}", known[k], v)
        out.append(Appendage(**kv))
    return tuple(out)


def validate(cfg: Config) -> None:
    """Type and range of every field, then the physical limits that involve several fields."""
    for s in SECTIONS:
        sec = getattr(cfg, s)
        if not isinstance(sec, SECTIONS[s]):
            raise ConfigError(s, sec, f"a {SECTIONS[s].__name__} section")
        for f in fields(sec):
            _coerce(f"{s}.{f.name}", f, getattr(sec, f.name))
    if not isinstance(cfg.appendages, tuple):
        raise ConfigError("appendages", cfg.appendages, "a tuple of Appendage")
    names = ["left", "right"] if cfg.fins.present else []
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
    if am.strip_front <= am.strip_rear:
        raise ConfigError("added_mass.strip_front", am.strip_front,
                          f"must exceed added_mass.strip_rear = {am.strip_rear:g} m")
