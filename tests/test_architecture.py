"""The house: layers import downward only, and no module imports in a cycle.

The contracts are in pyproject.toml ([tool.importlinter]); import-linter reads every import,
at module level or inside a function, so nothing can be hidden from it.
"""
import os
import pathlib
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parents[1]


def test_import_contracts_hold():
    exe = pathlib.Path(sys.executable).with_name("lint-imports")
    cmd = [str(exe)] if exe.exists() else ["lint-imports"]
    run = subprocess.run(cmd + ["--config", str(ROOT / "pyproject.toml")], cwd=ROOT,
                         capture_output=True, text=True, env={**os.environ, "NO_COLOR": "1"})
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-2000:]
