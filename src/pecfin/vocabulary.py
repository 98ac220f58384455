"""The words every layer shares: experiment modes, formulations, measured quantities.

Written once here; the config's choices, the command line, the data readers, fit and sweep
all take them from this module.
"""

#: mode -> (left fin beats, right fin beats). Beating the right fin turns the robot to port
#: (docs/model.md, "Actuation").
MODES = {"forward": (True, True), "turn-left": (False, True), "turn-right": (True, False)}
MODE_NAMES = tuple(MODES)

#: 'coupled': one momentum-consistent multibody system (docs/model.md D7);
#: 'paper': the fin-body coupling as printed (D8)
FORMULATIONS = ("coupled", "paper")

#: the steady quantities a run measures, with their SI units
QUANTITIES = {"speed_m_s": "m/s", "turn_period_s": "s", "turn_radius_m": "m"}


def quantities_of(mode: str) -> tuple[str, ...]:
    """The steady quantities that an experiment of this mode measures."""
    return ("speed_m_s",) if mode == "forward" else ("turn_period_s", "turn_radius_m")


def modes_of(quantity: str) -> tuple[str, ...]:
    """The modes whose experiments measure this quantity."""
    return tuple(m for m in MODE_NAMES if quantity in quantities_of(m))
