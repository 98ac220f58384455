"""The studies layer: what pecfin computes from many runs.

:mod:`.data` (measured data), :mod:`.experiments` (the frequency grid), :mod:`.claims` (the
paper's claims), :mod:`.sensitivity` (local sensitivities), :mod:`.reproduce` (the paper's
experiments as a whole), :mod:`.fit` (parameter identification) and :mod:`.sweep` (design
sweeps). They compute and return; writing files for people is the app layer's.
"""
