"""The public API of pecfin, listed in one place.

What is listed here is what the version policy (CHANGELOG.md, "Versions") protects, what the
API reference (docs/api.md) documents, what tests/project/test_docstrings.py requires numpydoc
docstrings of, and what tests/project/test_types.py type-checks. Every module of the package whose
path has no part starting with ``_`` is named once here: public (:data:`MODULES`), a public
alias of a public module (:data:`ALIASES`) or internal (:data:`INTERNAL`, with the reason);
tests/project/test_public_modules.py checks that, so a branch that adds a module adds one line.

* :data:`MODULES`: module -> the public names it defines (classes, functions, constants);
  None: the module's ``__all__`` (the package root, and packages that gather their
  submodules' names). A public class's public methods, properties and attributes are
  public too. Each module gets a page of the API reference (docs/conf.py).
* :data:`ALIASES`: public import paths that re-export a public module's names, documented
  on that module's page.
* :data:`INTERNAL`: modules that may change in any version, and why (``"pkg.*"``: every
  module below the package ``pkg``; a module named exactly takes precedence).
* :data:`STRICT`: the modules mypy checks with ``--strict`` (every function annotated,
  no implicit Any), beyond which only the public names' signatures must be annotated.
"""
from __future__ import annotations

import functools
from typing import Any, Iterator

#: public module -> its public names (None: the module's ``__all__``)
MODULES: dict[str, tuple[str, ...] | None] = {
    "pecfin": None,
    "pecfin.errors": ("PecfinError", "ConfigError", "SimulationError", "Interrupted"),
    "pecfin.model.config": ("Config", "Fluid", "Body", "AddedMass", "Fins", "Coefficients",
                            "Actuation", "Simulation", "Appendage", "SECTIONS", "field_info",
                            "numeric_fields", "from_dict", "load_config", "loads_config",
                            "validate"),
    "pecfin.model.presets": ("PRESETS", "preset"),
    "pecfin.model.build": ("Model", "build_model"),
    "pecfin.model.profiles": ("read_profile",),
    "pecfin.solve.simulate": ("simulate",),
    "pecfin.solve.result": ("SimulationResult", "concatenate", "register_viewer", "viewer"),
    "pecfin.solve.geometry": ("chain_points", "span_axis", "mount", "span_length",
                              "hull_outline", "to_world", "body_pose", "bending",
                              "ray_angles", "ray_points", "chordwise_rotation",
                              "chord_section"),
    "pecfin.solve.warmup": ("warm_model", "warm_batch", "compile_all"),
    "pecfin.analysis.points": ("steady", "run_point", "run_batch", "configs_for"),
    "pecfin.studies.sweep": ("sweep", "SweepInterrupted", "SweepIncomplete", "parse_set",
                             "read_points", "MAX_POINTS"),
    "pecfin.studies.fit": ("fit", "FitResult", "FitError", "DataRow", "load_data",
                           "write_data", "ALIASES"),
    "pecfin.studies.cases.aim2013": ("reproduce", "ReproduceResult"),
    "pecfin.studies.cases.caudal": ("caudal", "CaudalResult", "turn", "steady_cycle",
                                    "cycle_mean", "towed", "steering_cases", "interact",
                                    "equivalent_bias", "answer", "tail_alone",
                                    "TAIL_FREQUENCIES", "AMPLITUDES", "PECTORAL_FREQUENCIES",
                                    "BIASES", "TOW_SPEEDS", "BEAT", "PECTORAL_FREQUENCY",
                                    "QUICK"),
    "pecfin.studies.cases.chordwise": ("chordwise", "ChordwiseResult", "point", "optima",
                                       "largest_rotation", "FREQUENCIES", "RATIOS",
                                       "EI_SCALES", "CONVERGENCE", "REFERENCE",
                                       "SWEEP_FREQUENCIES"),
    "pecfin.app.reproduce": ("reproduce",),
    "pecfin.app.case_study": ("CaseStudy", "table_row", "centimetres"),
    "pecfin.app.cases": ("STUDIES", "DEFAULT", "study"),
    "pecfin.app.cases.caudal": ("STUDY", "report", "write_csv", "summary", "plot_speed",
                                "plot_bias", "plot_steering", "plot_interaction", "FIGURES",
                                "FILES", "QUICK"),
    "pecfin.app.cases.chordwise": ("STUDY", "report", "write_csv", "summary",
                                   "plot_figs", "plot_sweeps", "FIGURES", "FILES", "QUICK"),
    "pecfin.figures": ("agg_figure", "subplots", "plot_doc", "save_figure", "interpolate"),
    "pecfin.figures.topview": ("TopView", "draw_frame", "Renderer", "render_rgb", "reach",
                               "ARM_FRACTION"),
    "pecfin.app.animate": ("animate", "Animation", "TopView", "draw_frame", "Renderer",
                           "render_rgb"),
    "pecfin.studies.optimize": ("optimize", "Optimum", "Variable", "parse_variables",
                                "OBJECTIVES", "CONSTRAINTS"),
    "pecfin.control": None,
    "pecfin.envs": None,
}

#: public import path -> the public module whose names it re-exports (its page documents them)
ALIASES: dict[str, str] = {
    "pecfin.fit": "pecfin.studies.fit",
    "pecfin.sweep": "pecfin.studies.sweep",
}

_DEPRECATED = "deprecated alias of the module it names; imports warn (CHANGELOG)"
#: module (``pkg.*``: the package and everything below it) -> why it is not public
INTERNAL: dict[str, str] = {
    # the layers' packages: their public names are documented on the modules listed above
    "pecfin.model": "layer package; its public modules are listed in MODULES",
    "pecfin.solve": "layer package; its public modules are listed in MODULES",
    "pecfin.analysis": "layer package; its public modules are listed in MODULES",
    "pecfin.studies": "layer package; its public modules are listed in MODULES",
    "pecfin.studies.cases": "package of the case studies listed in MODULES",
    "pecfin.app": "layer package; its public modules are listed in MODULES",
    # the compiled model: documented equation by equation in docs/model.md
    "pecfin.physics": "the compiled equations (docs/model.md maps each to its function)",
    "pecfin.physics.*": "the compiled equations (docs/model.md maps each to its function)",
    "pecfin.physics.plate": "the two-direction fin's structure, numpy: the matrices the "
                            "compiled fin reads (docs/model.md §12 maps each equation)",
    "pecfin.solve.radau": "the compiled Radau IIA integrator (docs/model.md, Numerics)",
    "pecfin.solve.radau.*": "the compiled Radau IIA integrator (docs/model.md, Numerics)",
    "pecfin.solve.batch": "the parallel batch behind run_batch and BatchSimulator",
    "pecfin.solve.divergence": "the failure judge behind SimulationError",
    "pecfin.solve.metrics": "behind SimulationResult.metrics",
    "pecfin.solve.exports": "behind SimulationResult.to_xarray, to_dataframe and to_csv",
    "pecfin.solve.stepper": "Simulator and BatchSimulator, public as pecfin.control's",
    "pecfin.solve.stepping": "the stepper's parts; pecfin.solve.stepper gathers them",
    "pecfin.solve.stepping.*": "the stepper's parts; pecfin.solve.stepper gathers them",
    "pecfin.solve.steady": _DEPRECATED,
    # the configuration's parts: pecfin.model.config re-exports what is public
    "pecfin.model.config.configuration": "Config, public as pecfin.model.config's",
    "pecfin.model.config.declare": "how a field is declared (field_info gives it)",
    "pecfin.model.config.experiment": "sections, public as pecfin.model.config's",
    "pecfin.model.config.robot": "sections, public as pecfin.model.config's",
    "pecfin.model.config.fields": "the field table (field_info, numeric_fields)",
    "pecfin.model.config.io": "load_config, loads_config, from_dict: pecfin.model.config's",
    "pecfin.model.config.validation": "validate, public as pecfin.model.config's",
    "pecfin.model.docfields": "docstrings filled from the field table",
    "pecfin.model.assembly": "the parts in order, the robot block: behind build_model",
    "pecfin.model.part_values": "each part kind's parameter values: behind build_model",
    "pecfin.model.plate_values": "the two-direction fin's parameter values: behind build_model",
    # the engines behind steady, run_point and run_batch
    "pecfin.analysis.continuation": "behind run_batch (orbits solved in waves)",
    "pecfin.analysis.convergence": "segment-convergence helpers of the benchmarks and tests",
    "pecfin.analysis.monodromy": "behind the orbit's Floquet multipliers",
    "pecfin.analysis.orbit": "the orbit solver behind steady",
    "pecfin.analysis.periodic_orbit": "the orbit as a result and its stability verdict",
    "pecfin.analysis.newton_picard": "the pieces of one Newton-Picard step of the orbit solver",
    "pecfin.analysis.from_rest": "runs from rest to a distance (the 0.5 m stopwatch)",
    "pecfin.analysis.steady_point": "steady and run_point, public as pecfin.analysis.points'",
    "pecfin.analysis.stability": "behind the orbit's Floquet multipliers",
    "pecfin.analysis.until_steady": "the run-until-steady loop behind run_point",
    # the studies' parts: their packages re-export what is public
    "pecfin.studies.data": "the data CSV, public through pecfin.fit",
    "pecfin.studies.experiments": "the frequency grid behind reproduce",
    "pecfin.studies.sensitivity": "the sensitivity table of reproduce",
    "pecfin.studies.design": "Variable and parse_variables, public as pecfin.studies.optimize's",
    "pecfin.studies.cases.aim2013_claims": "the claims of reproduce (ReproduceResult.claim)",
    "pecfin.studies.cases.caudal_answers": "parts of pecfin.studies.cases.caudal",
    "pecfin.studies.cases.caudal_runs": "parts of pecfin.studies.cases.caudal",
    "pecfin.studies.cases.joint_timing": "numbers of docs/model.md §10.7, its study only",
    "pecfin.studies.cases.passive_joint": "the passive-joint study (pecfin reproduce --study)",
    "pecfin.studies.fit.*": "parts of pecfin.studies.fit, which re-exports what is public",
    "pecfin.studies.sweep.*": "parts of pecfin.studies.sweep, which re-exports what is public",
    "pecfin.studies.caudal": _DEPRECATED,
    "pecfin.studies.claims": _DEPRECATED,
    "pecfin.studies.joint_timing": _DEPRECATED,
    "pecfin.studies.passive_joint": _DEPRECATED,
    "pecfin.studies.reproduce": _DEPRECATED,
    # the parts of the public packages
    "pecfin.control.*": "parts of pecfin.control, which re-exports what is public",
    "pecfin.envs.*": "parts of pecfin.envs, which re-exports what is public",
    "pecfin.envs.render": _DEPRECATED,
    # the command line: its interface is `pecfin --help`, not Python
    "pecfin.app.cli": "the command line (pecfin --help)",
    "pecfin.app.control": "pecfin control",
    "pecfin.app.fit": "pecfin fit",
    "pecfin.app.optimize": "pecfin optimize",
    "pecfin.app.sweep": "pecfin sweep",
    "pecfin.app.plotting": "the figures behind SimulationResult.plot and the commands",
    "pecfin.app.report": "report.md of pecfin reproduce",
    "pecfin.app.cases.aim2013": "pecfin reproduce --study aim2013",
    "pecfin.app.cases.passive_joint": "pecfin reproduce --study passive-joint",
    "pecfin.app.caudal": _DEPRECATED,
    "pecfin.app.passive_joint": _DEPRECATED,
    # shared plumbing of every layer
    "pecfin.inputs": "reading user files (bounded, regular files only)",
    "pecfin.outputs": "writing user files atomically (the overwrite policy)",
    "pecfin.vocabulary": "the shared words (modes, formulations, quantities)",
}

#: parameter name -> the config field it sets, wherever a public callable takes it: its
#: description must be the field's own (``{field:NAME}``, :mod:`pecfin.model.docfields`)
PARAMETER_FIELDS: dict[str, str] = {
    "mode": "actuation.mode",
    "frequency": "actuation.frequency",
    "duration": "simulation.duration",
    "formulation": "simulation.formulation",
    "solver": "simulation.solver",
    "rtol": "simulation.rtol",
    "atol": "simulation.atol",
    "output_rate": "simulation.output_rate",
}

#: modules that mypy checks with --strict, whole (their private helpers too)
STRICT: tuple[str, ...] = (
    "pecfin", "pecfin._jit", "pecfin._public", "pecfin.errors", "pecfin.model.config",
    "pecfin.model.config.declare", "pecfin.model.config.robot", "pecfin.model.config.experiment",
    "pecfin.model.config.fields", "pecfin.model.config.validation",
    "pecfin.model.config.configuration", "pecfin.model.config.io",
    "pecfin.model.presets", "pecfin.model.build", "pecfin.solve.simulate",
    "pecfin.solve.result", "pecfin.solve.warmup", "pecfin.analysis.points",
    "pecfin.model.docfields", "pecfin.model.profiles", "pecfin._cache", "pecfin._viewers",
    "pecfin.solve.exports", "pecfin.model.assembly", "pecfin.model.part_values",
    "pecfin.analysis.steady_point",
)


def status(module: str) -> str | None:
    """Where a module of the package is listed: 'public', 'alias' or 'internal'.

    Parameters
    ----------
    module : str
        A dotted module name (``pecfin.solve.result``).

    Returns
    -------
    str or None
        'public' (:data:`MODULES`), 'alias' (:data:`ALIASES`), 'internal' (:data:`INTERNAL`,
        by name or under a ``pkg.*`` entry), or None: listed nowhere.
    """
    if module in MODULES:
        return "public"
    if module in ALIASES:
        return "alias"
    parts = module.split(".")
    if module in INTERNAL or any(".".join(parts[:i]) + ".*" in INTERNAL
                                 for i in range(1, len(parts))):
        return "internal"
    return None


def names(module: str) -> tuple[str, ...]:
    """The public names of a public module (:data:`MODULES`; the root's ``__all__``).

    Parameters
    ----------
    module : str
        A key of :data:`MODULES`.

    Returns
    -------
    tuple of str
        The names, in the order listed.
    """
    import importlib
    listed = MODULES[module]
    if listed is None:
        mod = importlib.import_module(module)
        return tuple(n for n in mod.__all__ if not n.startswith("__"))
    return listed


def walk() -> Iterator[tuple[str, Any, Any]]:
    """Every public object: the listed names, and the public members of the listed classes.

    Yields
    ------
    qualname : str
        ``module.name`` or ``module.Class.member``.
    obj : object
        The object (for members: as found on the class, so properties are ``property``).
    owner : type or None
        The class a member belongs to, None for a module-level name.
    """
    import importlib
    import inspect
    seen: set[int] = set()
    for module in MODULES:
        mod = importlib.import_module(module)
        for name in names(module):
            obj = getattr(mod, name)
            yield f"{module}.{name}", obj, None
            if not inspect.isclass(obj) or id(obj) in seen:
                continue
            seen.add(id(obj))
            for member, value in vars(obj).items():
                if member.startswith("_") or not _own_member(obj, member, value):
                    continue
                yield f"{module}.{name}.{member}", value, obj


def _own_member(cls: type, name: str, value: Any) -> bool:
    """Methods, properties and class-level constants defined by the class itself (not
    dataclass field defaults, which are documented as attributes of the class)."""
    import dataclasses
    import inspect
    if dataclasses.is_dataclass(cls) and name in {f.name for f in dataclasses.fields(cls)}:
        return False
    if isinstance(value, (staticmethod, classmethod)):
        value = value.__func__
    return inspect.isfunction(value) or isinstance(value, (property, functools.cached_property))
