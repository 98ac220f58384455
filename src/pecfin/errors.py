"""pecfin's own exceptions: every failure a user can cause or meet says what and where."""


class PecfinError(Exception):
    """Base class of all errors raised on purpose by pecfin."""


class ConfigError(PecfinError, ValueError):
    """A configuration value is missing, of the wrong type or outside what is allowed.

    ``field`` is the dotted name (``fins.segments``), ``value`` what was given and
    ``allowed`` a short statement of what is accepted.
    """

    def __init__(self, field, value, allowed):
        self.field, self.value, self.allowed = field, value, allowed
        super().__init__(f"{field} = {value!r}: {allowed}")


class SimulationError(PecfinError, RuntimeError):
    """The integration failed: the state diverged, left its physical range or the step collapsed.

    ``t`` is the time of failure [s], ``state`` the last state vector, ``cause`` a short reason.
    """

    def __init__(self, message, t=None, state=None, cause=None):
        self.t, self.state, self.cause = t, state, cause
        super().__init__(message)


class Interrupted(KeyboardInterrupt):
    """Ctrl-C (SIGINT) stopped a computation of many parts; ``partial`` holds what finished.

    A ``KeyboardInterrupt``, so code that stops on Ctrl-C still does; code that wants the
    finished part catches this class. ``partial`` is in the order of the request, ``None``
    where not finished.
    """

    def __init__(self, message, partial=None):
        self.partial = partial
        super().__init__(message)
