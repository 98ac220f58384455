"""Case studies: questions pecfin answers with the engines of :mod:`pecfin.studies`.

:mod:`.aim2013` (the AIM 2013 paper's experiments, with :mod:`.aim2013_claims`, its claims),
:mod:`.caudal` (the caudal fin, on :mod:`.caudal_runs` and :mod:`.caudal_answers`), :mod:`.passive_joint` (the passive feathering joint, with
:mod:`.joint_timing`, its timing criteria), :mod:`.chordwise` (the fin flexible in two
directions). Each computes and returns a result; the app's
:mod:`pecfin.app.cases` writes it (``pecfin reproduce --study NAME``).
"""
