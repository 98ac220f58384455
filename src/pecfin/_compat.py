"""Module paths of pecfin 0.1 (a flat package), kept importable with a DeprecationWarning.

``import pecfin.experiments`` and the like load the module's new home in the layered
package (docs/architecture.md). One table, one import hook; nothing else refers to it.
"""
import importlib
import importlib.abc
import importlib.util
import sys
import warnings

#: old module -> new module
MOVED = {
    "pecfin.layout": "pecfin.physics.layout",
    "pecfin.actuation": "pecfin.physics.actuation",
    "pecfin.fin": "pecfin.physics.chain",
    "pecfin.dynamics": "pecfin.physics.dynamics",
    "pecfin.reference": "pecfin.physics.reference",
    "pecfin.hydro": "pecfin.physics.hydro",
    "pecfin.hydro.added_mass": "pecfin.physics.hydro.added_mass",
    "pecfin.hydro.blade_element": "pecfin.physics.hydro.blade_element",
    "pecfin.hydro.body_forces": "pecfin.physics.hydro.body_forces",
    "pecfin.config": "pecfin.model.config",
    "pecfin.presets": "pecfin.model.presets",
    "pecfin.integrator": "pecfin.solve.radau",
    "pecfin.batch": "pecfin.solve.batch",
    "pecfin.metrics": "pecfin.solve.metrics",
    "pecfin.stability": "pecfin.analysis.stability",
    "pecfin.experiments": "pecfin.app.reproduce",
    "pecfin.report": "pecfin.app.report",
    "pecfin.plotting": "pecfin.app.plotting",
    "pecfin.cli": "pecfin.app.cli",
}
#: modules that keep their public path: the studies behind ``pecfin.sweep`` and ``pecfin.fit``
ALIASES = {"pecfin.sweep": "pecfin.studies.sweep", "pecfin.fit": "pecfin.studies.fit"}


class _Loader(importlib.abc.Loader):
    def __init__(self, target, warn):
        self.target, self.warn = target, warn

    def create_module(self, spec):
        if self.warn:
            warnings.warn(f"{spec.name} is deprecated: use {self.target}", DeprecationWarning,
                          stacklevel=3)
        return importlib.import_module(self.target)

    def exec_module(self, module):
        pass


class _Finder(importlib.abc.MetaPathFinder):
    def find_spec(self, fullname, path=None, target=None):
        if fullname in ALIASES:
            return importlib.util.spec_from_loader(fullname, _Loader(ALIASES[fullname], False))
        new = MOVED.get(fullname)
        if new is None or new == fullname:
            return None
        return importlib.util.spec_from_loader(fullname, _Loader(new, True))


if not any(isinstance(f, _Finder) for f in sys.meta_path):
    sys.meta_path.insert(0, _Finder())
