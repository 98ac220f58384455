"""pecfin: robotic fish with flexible pectoral fins (Behbahani, Wang & Tan, AIM 2013).

    >>> import pecfin
    >>> res = pecfin.simulate(pecfin.preset("aim2013"), mode="forward", frequency=1.5)
    >>> res.metrics()["speed_m_s"]
"""
__version__ = "0.1.0"

from .config import Config, load_config, loads_config, field_info, numeric_fields  # noqa: E402
from .errors import ConfigError, PecfinError, SimulationError  # noqa: E402
from .presets import PRESETS, preset  # noqa: E402
from .model import Model, build_model  # noqa: E402
from .simulate import SimulationResult, simulate  # noqa: E402

__all__ = ["Config", "ConfigError", "Model", "PRESETS", "PecfinError", "SimulationError",
           "SimulationResult", "build_model", "field_info", "load_config", "loads_config",
           "numeric_fields", "preset", "simulate", "__version__"]
