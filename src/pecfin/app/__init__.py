"""The app layer: the command line (:mod:`.cli` and one module per study command:
:mod:`.reproduce`, :mod:`.fit`, :mod:`.sweep`), the figures (:mod:`.plotting`) and the
report of ``pecfin reproduce`` (:mod:`.report`)."""
