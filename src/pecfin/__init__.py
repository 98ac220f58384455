"""pecfin: robotic fish with flexible pectoral fins (Behbahani, Wang & Tan, AIM 2013).

    >>> import pecfin
    >>> res = pecfin.simulate(pecfin.preset("aim2013"), mode="forward", frequency=1.5)
    >>> res.metrics()["speed_m_s"]

The package is layered (docs/architecture.md): ``physics`` -> ``model`` -> ``solve`` ->
``analysis`` -> ``studies`` -> ``app``, each importing only from the layers before it. The
names below are the public interface; the studies (``steady``, ``run_point``, ``run_batch``, the modules
``pecfin.sweep`` and ``pecfin.fit``) load on first use, so ``import pecfin`` stays light.
"""
from pecfin._version import __version__

import importlib as _importlib
from typing import Any as _Any
import os as _os
import sys as _sys

#: first contact: on a cold numba cache, says so on stderr before the imports below compile
_first_contact: _Any = None


class _LoadInterrupt:
    """Ctrl-C while pecfin loads: numba's code cache calls back into Python through ctypes,
    and a KeyboardInterrupt raised inside such a callback is not propagated but handed to
    ``sys.unraisablehook`` (which would print it, traceback and all, and go on loading).
    While loading, that hook keeps such an interrupt, silently, and :meth:`restore` raises
    it once the load returns."""

    def __init__(self) -> None:
        self.seen = False
        self._previous: _Any = _sys.unraisablehook
        _sys.unraisablehook = self._hook

    def _hook(self, unraisable: _Any) -> None:
        if isinstance(unraisable.exc_value, KeyboardInterrupt):
            self.seen = True
        else:
            self._previous(unraisable)

    def restore(self) -> None:
        """Put the previous hook back; raise the interrupt if one was kept."""
        if self._previous is not None:
            _sys.unraisablehook = self._previous
            self._previous = None
        if self.seen:
            self.seen = False
            raise KeyboardInterrupt


_load_interrupt = _LoadInterrupt()
try:    # loading compiles the model on a cold cache (~30 s): Ctrl-C may come here
    from pecfin._jit import Compilation as _Compilation
    _first_contact = _Compilation("model")
    from pecfin import _compat  # noqa: F401  (old module paths, deprecated)
    from pecfin.errors import ConfigError, PecfinError, SimulationError
    from pecfin.model.config import Config, field_info, load_config, loads_config, numeric_fields
    from pecfin.model.presets import PRESETS, preset
    from pecfin.model.build import Model, build_model
    from pecfin.solve.result import SimulationResult, register_viewer as _register_viewer
    from pecfin.solve.simulate import simulate
    if _first_contact.cold:     # compile the first run's part now too: one burst, then its time
        try:
            from pecfin.solve.warmup import warm_model as _warm_model
            _warm_model()
            _first_contact.done()
        except Exception:       # noqa: BLE001  the user's own first run reports the error
            _first_contact.abandon()
    _load_interrupt.restore()
except KeyboardInterrupt:
    _load_interrupt.seen = False
    _load_interrupt.restore()                # the hook back; this interrupt is the one
    if _first_contact is not None:
        _first_contact.abandon()
    # the command line (``pecfin``, ``python -m pecfin``) ends as after any Ctrl-C: exit 130,
    # one line, no traceback; in Python, the KeyboardInterrupt goes on as usual
    if _sys.argv[:1] == ["-m"] or _os.path.basename(_sys.argv[0]) == "pecfin":
        print("pecfin: interrupted", file=_sys.stderr, flush=True)
        _os._exit(130)      # nothing is loaded yet that needs closing; no shutdown to interrupt
    raise


# The composition root: a result draws itself through the app layer, which the solve layer
# may not import. The app (and matplotlib) load on the first drawing (docs/architecture.md,
# "Results that draw themselves").
def _animate(result: SimulationResult, path: _Any = None, **options: _Any) -> _Any:
    from pecfin.app import animate
    return animate.animate(result, path, **options)


def _plot_run(result: SimulationResult, path: _Any = None, **options: _Any) -> _Any:
    from pecfin.app import plotting
    return plotting.plot_run(result, path, **options)


def _plot_fin_shapes(result: SimulationResult, path: _Any = None, **options: _Any) -> _Any:
    from pecfin.app import plotting
    return plotting.plot_fin_shapes(result, path, **options)


def _renderer(model: Model, **options: _Any) -> _Any:
    from pecfin.app import animate
    return animate.Renderer(model, **options)


_register_viewer("animate", _animate)
_register_viewer("renderer", _renderer)
_register_viewer("plot_run", _plot_run)
_register_viewer("plot_fin_shapes", _plot_fin_shapes)

#: public names loaded on first use: name -> (module, attribute or None for the module)
_LAZY = {
    "run_point": ("pecfin.analysis.points", "run_point"),
    "run_batch": ("pecfin.analysis.points", "run_batch"),
    "steady": ("pecfin.analysis.points", "steady"),
    "sweep": ("pecfin.studies.sweep", None),
    "fit": ("pecfin.studies.fit", None),
    "reproduce": ("pecfin.app.reproduce", "reproduce"),
}


def __getattr__(name: str) -> _Any:
    if name in _LAZY:
        module, attr = _LAZY[name]
        mod = _importlib.import_module(module)
        return mod if attr is None else getattr(mod, attr)
    raise AttributeError(f"module 'pecfin' has no attribute {name!r}")


__all__ = ["Config", "ConfigError", "Model", "PRESETS", "PecfinError", "SimulationError",
           "SimulationResult", "build_model", "field_info", "load_config", "loads_config",
           "numeric_fields", "preset", "simulate", "run_point", "run_batch", "steady", "sweep", "fit",
           "reproduce", "__version__"]
