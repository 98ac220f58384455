"""``python -m pecfin``: the command line (pecfin.app.cli)."""
import sys

from pecfin.app.cli import main

sys.exit(main())
