"""pecfin's own exceptions: every failure a user can cause or meet says what and where."""
from __future__ import annotations

from typing import Any


class PecfinError(Exception):
    """Base class of all errors raised on purpose by pecfin."""


class ConfigError(PecfinError, ValueError):
    """A configuration value is missing, of the wrong type or outside what is allowed.

    ``field`` is the dotted name (``fins.segments``), ``value`` what was given and
    ``allowed`` a short statement of what is accepted.
    """

    def __init__(self, field: str, value: Any, allowed: str) -> None:
        self.field, self.value, self.allowed = field, value, allowed
        super().__init__(f"{field} = {value!r}: {allowed}")


class SimulationError(PecfinError, RuntimeError):
    """The integration failed: the state diverged, left its physical range or the step collapsed.

    ``t`` is the time of failure [s], ``state`` the last state vector, ``cause`` a short reason.
    """

    def __init__(self, message: str, t: float | None = None, state: Any = None,
                 cause: str | None = None) -> None:
        self.t, self.state, self.cause = t, state, cause
        super().__init__(message)
