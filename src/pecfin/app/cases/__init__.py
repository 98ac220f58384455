"""The case studies of ``pecfin reproduce --study NAME``, one module each, and their registry.

A case module computes nothing itself: it draws and writes what its study in
:mod:`pecfin.studies.cases` returns, through one :class:`~pecfin.app.case_study.CaseStudy`
(``STUDY``; aim2013, with its own arguments and partial results, implements the same
``cli_main(args, config)``). A new case study is its computation in ``studies/cases/``, its
module here, and one line of :data:`STUDIES`.
"""
from __future__ import annotations

import importlib
from typing import Any

#: ``--study`` name -> (the module in this package, the ``--help`` line); the modules load
#: only when chosen, so ``pecfin reproduce --help`` compiles nothing
STUDIES: dict[str, tuple[str, str]] = {
    "aim2013": ("aim2013", "the AIM 2013 paper's Figs. 6-8 (default)"),
    "passive-joint": ("passive_joint", "the feathering joint against the rigid joint "
                                       "(docs/model.md §10)"),
    "caudal": ("caudal", "the tail fin's propulsion, turning and pectoral steering "
                         "(docs/model.md §11)"),
    "chordwise": ("chordwise", "the fin flexible in two directions against the spanwise "
                               "chain (docs/model.md §12.9)"),
}
#: the study of ``pecfin reproduce`` without ``--study``
DEFAULT = "aim2013"


def study(name: str) -> Any:
    """The case module of ``--study NAME`` (its ``cli_main(args, config)`` runs it).

    Parameters
    ----------
    name : str
        A key of :data:`STUDIES`.

    Returns
    -------
    module
    """
    if name not in STUDIES:
        from pecfin.errors import ConfigError
        raise ConfigError("study", name, "one of " + ", ".join(STUDIES))
    return importlib.import_module(f"{__name__}.{STUDIES[name][0]}")
