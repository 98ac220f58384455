"""Parameters of a pecfin robot: typed, validated, with units and sources; TOML in and out.

Ranges are physical (no negative sizes, angles that keep the fin off the hull) and sane
(sizes up to 10 m, masses up to 10 t: far beyond any robotic fish, short of overflow).

A :class:`Config` is the static description of one robot and one experiment (MuJoCo's
"model"); the changing state lives in the integrator. Every field carries its unit and where
its value comes from (``field_info``). Angles are in degrees and frequencies in Hz here, at
the edge; :mod:`pecfin.model` converts everything to SI before it reaches the physics.

The package, by concern: :mod:`~pecfin.model.config.declare` (how a field is declared),
:mod:`~pecfin.model.config.robot` and :mod:`~pecfin.model.config.experiment` (the sections),
:mod:`~pecfin.model.config.fields` (lookup by dotted name), :mod:`~pecfin.model.config.validation`,
:mod:`~pecfin.model.config.configuration` (the :class:`Config`) and
:mod:`~pecfin.model.config.io` (TOML and dicts in). Every name is importable from here.
The underscore helpers (``_p``, ``_field``, ``_split``, ``_base_type``, ``_coerce``,
``_appendages``, ...) are this package's own, shared among its modules; they are re-exported
here because the one module they came from had them.
"""
from __future__ import annotations

from pecfin.model.config.declare import _p as _p
from pecfin.model.config.experiment import Actuation, Simulation
from pecfin.model.config.fields import (REMOVED, SECTIONS, field_info, is_int_field,
                                        numeric_fields)
from pecfin.model.config.fields import _base_type as _base_type, _field as _field
from pecfin.model.config.fields import _split as _split
from pecfin.model.config.robot import (AddedMass, Appendage, Body, Caudal, Coefficients,
                                       Feathering, Fins, Fluid, Plate)
from pecfin.model.config.validation import (MAX_BEATS_PER_PERIOD, caudal_mount_x,
                                            common_period, feathering_hinge, stroke_peak_rate,
                                            validate)
from pecfin.model.config.validation import _appendages as _appendages, _coerce as _coerce
from pecfin.model.config.validation import _validate_caudal as _validate_caudal
from pecfin.model.config.validation import _validate_feathering as _validate_feathering
from pecfin.model.config.configuration import Config
from pecfin.model.config.configuration import _commented as _commented
from pecfin.model.config.io import from_dict, load_config, loads_config
from pecfin.model.config.io import _parse_toml as _parse_toml

__all__ = ["Config", "Fluid", "Body", "AddedMass", "Fins", "Feathering", "Plate", "Caudal",
           "Coefficients", "Actuation", "Simulation", "Appendage", "SECTIONS", "REMOVED",
           "MAX_BEATS_PER_PERIOD", "field_info", "is_int_field", "numeric_fields", "validate",
           "caudal_mount_x", "common_period", "feathering_hinge", "stroke_peak_rate",
           "from_dict", "load_config", "loads_config"]

# the classes and functions are documented, pickled and cited as pecfin.model.config.NAME
for _obj in (Config, Fluid, Body, AddedMass, Fins, Feathering, Plate, Caudal, Coefficients, Actuation,
             Simulation, Appendage, field_info, is_int_field, numeric_fields, validate,
             caudal_mount_x, common_period, feathering_hinge, stroke_peak_rate, from_dict,
             load_config, loads_config):
    _obj.__module__ = __name__
del _obj
