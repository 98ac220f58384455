"""The :class:`Config`: one robot and one experiment, its sections validated on creation;
dotted access, changed copies, dicts and TOML text out."""
from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass, field, fields
from typing import Any

import tomli_w

from pecfin.model.config.experiment import Actuation, Simulation
from pecfin.model.config.fields import SECTIONS, _field, _split
from pecfin.model.config.robot import (AddedMass, Appendage, Body, Caudal, Coefficients,
                                       Feathering, Fins, Fluid, Plate)
from pecfin.model.config.validation import _appendages, _coerce, validate


@dataclass(frozen=True)
class Config:
    """One robot and one experiment: the sections of the TOML file, validated on creation.

    Immutable; :meth:`~pecfin.model.config.Config.replace` makes a changed copy. Every field's unit, source and range is
    in its section's docstring (:class:`~pecfin.model.config.Fins`, :class:`~pecfin.model.config.Actuation`, ...) and in
    :func:`~pecfin.model.config.field_info`. Angles are in degrees and frequencies in Hz here (the edges of the
    program); :func:`pecfin.build_model` converts them to SI.

    Parameters
    ----------
    fluid, body, added_mass, fins, feathering, plate, caudal, coefficients, actuation, simulation : section
        The sections (:class:`~pecfin.model.config.Fluid`, :class:`~pecfin.model.config.Body`, :class:`~pecfin.model.config.AddedMass`, :class:`~pecfin.model.config.Fins`,
        :class:`~pecfin.model.config.Feathering`, :class:`~pecfin.model.config.Plate`, :class:`~pecfin.model.config.Caudal`, :class:`~pecfin.model.config.Coefficients`, :class:`~pecfin.model.config.Actuation`, :class:`~pecfin.model.config.Simulation`); defaults: the
        ``aim2013`` values.
    appendages : tuple of Appendage, default ()
        Further chains beyond the two pectoral fins, in order (docs/model.md §5.3).
    name : str, default "custom"
        A label, shown in reports and results (a preset's name, a file's path).

    Raises
    ------
    ConfigError
        If a value has the wrong type or lies outside its range, or the values are
        inconsistent (a fin root inside the hull, a stroke too fast for the servo, ...).

    Examples
    --------
    >>> import pecfin
    >>> cfg = pecfin.preset("aim2013").replace({"fins.segments": 6})
    >>> cfg.fins.segments, cfg.get("actuation.frequency")
    (6, 1.5)
    """
    fluid: Fluid = field(default_factory=Fluid)
    body: Body = field(default_factory=Body)
    added_mass: AddedMass = field(default_factory=AddedMass)
    fins: Fins = field(default_factory=Fins)
    feathering: Feathering = field(default_factory=Feathering)
    plate: Plate = field(default_factory=Plate)
    caudal: Caudal = field(default_factory=Caudal)
    coefficients: Coefficients = field(default_factory=Coefficients)
    actuation: Actuation = field(default_factory=Actuation)
    simulation: Simulation = field(default_factory=Simulation)
    #: further chains beyond the two pectoral fins (:class:`Appendage`), in order
    appendages: tuple[Appendage, ...] = ()
    name: str = "custom"

    def __post_init__(self) -> None:
        validate(self)

    def get(self, dotted: str) -> Any:
        """The value of a dotted field.

        Parameters
        ----------
        dotted : str
            ``section.key`` as in the TOML file, e.g. ``"fins.bending_stiffness"``.

        Returns
        -------
        object
            The value, in the field's unit (:func:`~pecfin.model.config.field_info`).

        Raises
        ------
        ConfigError
            If there is no such field.
        """
        section, key = _split(dotted)
        _field(section, key)                # an unknown key: ConfigError naming the allowed
        return getattr(getattr(self, section), key)

    def replace(self, updates: dict[str, Any] | None = None, **kw: Any) -> "Config":
        """A validated copy with dotted fields changed.

        Parameters
        ----------
        updates : dict of str to object, optional
            Dotted field name -> new value, e.g. ``{"fins.segments": 6}``; ``"appendages"``
            takes a list of tables or :class:`~pecfin.model.config.Appendage`, ``"name"``
            the label.
        **kw
            More updates, for names that are identifiers (``name="stiff"``).

        Returns
        -------
        Config
            The new configuration (this one is unchanged).

        Raises
        ------
        ConfigError
            For an unknown field, a value of the wrong type or out of range, or an
            inconsistent combination.
        """
        updates = dict(updates or {}, **kw)
        by_section: dict[str, dict[str, Any]] = {}
        extra: dict[str, Any] = {}
        if "appendages" in updates:
            extra["appendages"] = _appendages(updates["appendages"])
        for dotted, value in updates.items():
            if dotted in ("name", "appendages"):
                continue
            section, key = _split(dotted, value)
            by_section.setdefault(section, {})[key] = _coerce(dotted, _field(section, key, value),
                                                              value)
        new: dict[str, Any] = {s: dataclasses.replace(getattr(self, s), **kv)
                               for s, kv in by_section.items()}
        return dataclasses.replace(self, name=updates.get("name", self.name), **new, **extra)

    def to_dict(self) -> dict[str, Any]:
        """The configuration as nested dicts, as in the TOML file (unset optional values left
        out).

        Returns
        -------
        dict
            Section name -> {key: value}; ``"appendages"`` -> list of tables.
        """
        out: dict[str, Any] = {}
        for s in SECTIONS:
            sec = getattr(self, s)
            out[s] = {f.name: getattr(sec, f.name) for f in fields(sec)
                      if getattr(sec, f.name) is not None}
        if self.appendages:
            out["appendages"] = [{f.name: getattr(a, f.name) for f in fields(a)
                                  if getattr(a, f.name) is not None} for a in self.appendages]
        return out

    def to_toml(self, comments: bool = True) -> str:
        """The configuration as TOML text, loadable by :func:`loads_config`.

        Parameters
        ----------
        comments : bool, default True
            Follow every value with its unit and source (unset optional values as comments).

        Returns
        -------
        str
            The TOML document.
        """
        if not comments:
            return tomli_w.dumps(self.to_dict())
        lines = [f"# pecfin configuration '{self.name}'. Units and sources after each value;",
                 "# angles in degrees, frequencies in Hz. Omitted optional keys are computed."]
        for s in SECTIONS:
            lines += _commented(f"[{s}]", getattr(self, s))
        for a in self.appendages:
            lines += _commented("[[appendages]]", a)
        return "\n".join(lines) + "\n"

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write :meth:`to_toml` (with units and sources) to a file.

        Parameters
        ----------
        path : str or path-like
            The file to write (replaced if it exists, atomically: a kill leaves the old
            file or the whole new one).
        """
        from pecfin.outputs import atomic_write
        atomic_write(path, self.to_toml())


def _commented(header: str, section: Any) -> list[str]:
    """A TOML table's lines, each value followed by its unit and source (unset optional
    values as comments)."""
    lines = [f"\n{header}"]
    for f in fields(section):
        v = getattr(section, f.name)
        note = f"[{f.metadata['unit']}] {f.metadata['source']}"
        lines.append(f"# {f.name} = ...  # {note}" if v is None
                     else f"{tomli_w.dumps({f.name: v}).strip()}  # {note}")
    return lines
