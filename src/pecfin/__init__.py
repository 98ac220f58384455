"""pecfin: robotic fish with flexible pectoral fins (Behbahani, Wang & Tan, AIM 2013).

    >>> import pecfin
    >>> res = pecfin.simulate(pecfin.preset("aim2013"), mode="forward", frequency=1.5)
    >>> res.metrics()["speed_m_s"]

The package is layered (docs/architecture.md): ``physics`` -> ``model`` -> ``solve`` ->
``analysis`` -> ``studies`` -> ``app``, each importing only from the layers before it. The
names below are the public interface; the studies (``steady``, ``run_point``, ``run_batch``, the modules
``pecfin.sweep`` and ``pecfin.fit``) load on first use, so ``import pecfin`` stays light.
"""
__version__ = "0.1.0"

import importlib as _importlib

from pecfin import _compat  # noqa: F401  (old module paths, deprecated)
from pecfin.errors import ConfigError, PecfinError, SimulationError
from pecfin.model.config import Config, field_info, load_config, loads_config, numeric_fields
from pecfin.model.presets import PRESETS, preset
from pecfin.model.build import Model, build_model
from pecfin.solve.result import SimulationResult
from pecfin.solve.simulate import simulate

#: public names loaded on first use: name -> (module, attribute or None for the module)
_LAZY = {
    "run_point": ("pecfin.analysis.points", "run_point"),
    "run_batch": ("pecfin.analysis.points", "run_batch"),
    "steady": ("pecfin.analysis.points", "steady"),
    "sweep": ("pecfin.studies.sweep", None),
    "fit": ("pecfin.studies.fit", None),
    "reproduce": ("pecfin.app.reproduce", "reproduce"),
}


def __getattr__(name):
    if name in _LAZY:
        module, attr = _LAZY[name]
        mod = _importlib.import_module(module)
        return mod if attr is None else getattr(mod, attr)
    raise AttributeError(f"module 'pecfin' has no attribute {name!r}")


__all__ = ["Config", "ConfigError", "Model", "PRESETS", "PecfinError", "SimulationError",
           "SimulationResult", "build_model", "field_info", "load_config", "loads_config",
           "numeric_fields", "preset", "simulate", "run_point", "run_batch", "steady", "sweep", "fit",
           "reproduce", "__version__"]
