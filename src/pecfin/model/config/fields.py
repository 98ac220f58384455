"""The table of sections and the lookup of a field by its dotted name (``fins.segments``):
unit, source, range, type."""
from __future__ import annotations

import dataclasses
from dataclasses import fields
from typing import Any

from pecfin.errors import ConfigError
from pecfin.model.config.experiment import Actuation, Simulation
from pecfin.model.config.robot import (AddedMass, Body, Caudal, Coefficients, Feathering,
                                       Fins, Fluid, Plate)


#: TOML section name -> its dataclass, in file order
SECTIONS: dict[str, Any] = {"fluid": Fluid, "body": Body, "added_mass": AddedMass, "fins": Fins,
                            "feathering": Feathering, "plate": Plate, "caudal": Caudal,
                            "coefficients": Coefficients, "actuation": Actuation,
                            "simulation": Simulation}


def _split(dotted: str, value: Any = None) -> tuple[str, str]:
    """(section, key) of a dotted name; ``value`` (what the user gave) goes into the error."""
    if not isinstance(dotted, str) or dotted.count(".") != 1:
        raise ConfigError(str(dotted), value, "a dotted field name such as fins.segments")
    section, key = dotted.split(".")
    if section not in SECTIONS:
        raise ConfigError(dotted, value, f"unknown section; allowed: {', '.join(SECTIONS)}")
    return section, key


#: fields that were removed, with what replaced them (a config that sets one is refused with
#: the replacement named; CHANGELOG)
REMOVED = {
    "actuation.servo_lag": "no field: the servo model has no lag since it became rate- and "
                           "acceleration-limited; set actuation.servo_max_acceleration "
                           "[rad/s^2] instead (docs/model.md D15)",
}


def _field(section: str, key: str, value: Any = None) -> dataclasses.Field[Any]:
    for f in fields(SECTIONS[section]):
        if f.name == key:
            return f
    if f"{section}.{key}" in REMOVED:
        raise ConfigError(f"{section}.{key}", value, REMOVED[f"{section}.{key}"])
    names = ", ".join(f.name for f in fields(SECTIONS[section]))
    raise ConfigError(f"{section}.{key}", value, f"unknown key; allowed in [{section}]: {names}")


def _base_type(f: dataclasses.Field[Any]) -> type:
    t = f.type if isinstance(f.type, str) else getattr(f.type, "__name__", str(f.type))
    t = t.replace(" | None", "")
    return {"float": float, "int": int, "str": str, "bool": bool}[t]


def is_int_field(dotted: str) -> bool:
    """Whether the config field ``dotted`` holds whole numbers (``fins.segments``); False for
    a key its section does not have.

    Parameters
    ----------
    dotted : str
        ``section.key``.

    Returns
    -------
    bool
    """
    section, key = dotted.split(".")
    for f in fields(SECTIONS[section]):
        if f.name == key:
            return _base_type(f) is int
    return False


def field_info(dotted: str) -> dict[str, Any]:
    """Unit, source and allowed range of a dotted field: the one declaration the validation,
    the TOML comments and these docstrings read.

    Parameters
    ----------
    dotted : str
        ``section.key``, e.g. ``"actuation.frequency"``.

    Returns
    -------
    dict
        ``unit`` (str, ``"-"`` if none), ``source`` (str), ``lo`` and ``hi`` (float or
        None), ``lo_open`` and ``hi_open`` (bool: the bound itself excluded), ``choices``
        (tuple of str or None), ``optional`` (bool: may be unset).

    Raises
    ------
    ConfigError
        If there is no such field.

    Examples
    --------
    >>> import pecfin
    >>> pecfin.field_info("actuation.frequency")["unit"]
    'Hz'
    """
    section, key = _split(dotted)
    return dict(_field(section, key).metadata)


def numeric_fields() -> list[str]:
    """Dotted names of every numeric field (what sweeps and fits may vary).

    Returns
    -------
    list of str
        In section and declaration order.
    """
    out: list[str] = []
    for s, cls in SECTIONS.items():
        for f in fields(cls):
            if _base_type(f) in (float, int):
                out.append(f"{s}.{f.name}")
    return out
