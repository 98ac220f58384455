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


def test_documentation_cites_only_files_in_the_repository():
    """Code, presets, config comments and docs cite docs/model.md's sections, never a file a
    user who clones the repository does not have."""
    import re
    outside = re.compile(r"(?<![A-Za-z/_.])MODEL\.md|\.\./MODEL|shared/")
    hits = []
    for pattern in ("src/**/*.py", "src/**/*.toml", "docs/**/*.md", "README.md", "tests/*.py",
                    "benchmarks/*.py", "examples/**/*.py"):
        for path in ROOT.glob(pattern):
            if path.name == "test_architecture.py":
                continue
            for i, line in enumerate(path.read_text(errors="replace").splitlines(), 1):
                if outside.search(line):
                    hits.append(f"{path.relative_to(ROOT)}:{i}: {line.strip()[:80]}")
    assert not hits, "\n".join(hits)
