"""The fitted parameters: names and aliases, and how each maps to its fit variable.

A parameter whose allowed range is non-negative and whose start is positive is fitted as
``log(value)``, any other as it is; the bounds are the field's allowed range.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pecfin.errors import ConfigError
from pecfin.model.config import Config, field_info, numeric_fields

#: Short names of the paper's coefficients.
ALIASES = {"C_D": "coefficients.drag", "C_L": "coefficients.lift",
           "C_M": "coefficients.yaw_damping"}
_SHORT = {v: k for k, v in ALIASES.items()}


def parse_params(spec) -> list[str]:
    """Dotted field names from ``"C_D,C_L,C_M"`` or a sequence; aliases C_D, C_L, C_M."""
    if isinstance(spec, str):
        items = [s.strip() for s in spec.split(",") if s.strip()]
    else:
        items = [str(s).strip() for s in spec]
    if not items:
        raise ConfigError("params", spec, "at least one parameter, e.g. C_D,C_M")
    out = []
    allowed = numeric_fields()
    for s in items:
        name = ALIASES.get(s, s)
        field_info(name)  # raises a ConfigError for unknown sections or keys
        if name not in allowed:
            raise ConfigError("params", s, "a numeric config field (pecfin.numeric_fields())")
        if name in out:
            raise ConfigError("params", s, "each parameter once")
        out.append(name)
    return out


def label(name: str) -> str:
    """``C_D (coefficients.drag)`` for aliased fields, else the dotted name."""
    return f"{_SHORT[name]} ({name})" if name in _SHORT else name


def short(name: str) -> str:
    """``C_D`` for aliased fields, else the dotted name."""
    return _SHORT.get(name, name)


def direction(v, params, log_space) -> str:
    """A direction in parameter space as text: ``+0.707 dlog C_D -0.707 dlog C_M``."""
    terms = sorted(zip(v, params, log_space), key=lambda t: -abs(t[0]))
    return " ".join(f"{c:+.3f} {'dlog ' if lg else 'd'}{short(p)}"
                    + ("" if lg else "/|p|") for c, p, lg in terms if abs(c) >= 5e-4)


@dataclass(frozen=True)
class Space:
    """How one parameter maps to its fit variable and the variable's bounds."""
    name: str
    log: bool
    lb: float
    ub: float
    scale: float      # typical size, for relative steps of linear variables

    def to_x(self, value):
        return math.log(value) if self.log else float(value)

    def to_value(self, x):
        if self.log:
            return math.exp(x) if x < 709.0 else math.inf   # inf: rejected by the config
        return float(x)


def space_of(name: str, config: Config) -> Space:
    """The fit variable of parameter ``name``, starting from its value in ``config``."""
    info = field_info(name)
    value = config.get(name)
    if value is None:
        raise ConfigError(name, None, "has no value in the config (computed when omitted): "
                          "give it a starting value to fit it")
    if isinstance(value, bool) or not isinstance(value, float):
        raise ConfigError(name, value, "a real-valued field: integer fields cannot be fitted "
                          "by least squares")
    lo, hi = info["lo"], info["hi"]
    if lo is not None and lo >= 0.0 and value > 0.0:
        lb = math.log(lo) if lo > 0.0 else -np.inf
        ub = math.log(hi) if hi is not None else np.inf
        return Space(name, True, lb, ub, 1.0)
    lb = -np.inf if lo is None else float(lo)
    ub = np.inf if hi is None else float(hi)
    scale = abs(value) if value != 0.0 else (
        (ub - lb) if math.isfinite(ub - lb) and ub > lb else 1.0)
    return Space(name, False, lb, ub, scale)
