"""Every command and snippet in README.md runs, as a user who copies it would run it.

* Each ```bash block runs as one bash script (``set -e -o pipefail``), each ```python block
  is saved as a script and run with ``python FILE`` (the name in its first line if that is a
  ``# NAME.py`` comment, as the README tells the user to save it). All blocks run in README
  order in one temporary folder, so ``my.toml`` written by an early block is there for the
  later ones. The folder holds copies of the checkout's ``examples/`` and ``benchmarks/``
  (never ``docs/``: no README command may overwrite the repository's figures; they write
  into ``out/``).
* ``pecfin`` and ``python`` resolve to this tree: small shims in the folder's ``bin/`` on
  PATH run ``sys.executable [-m pecfin]`` with PYTHONPATH = this tree's ``src``.
* Nothing is skipped by default. :data:`NOT_RUN` removes exactly the install and test-suite
  commands (CI runs those); :data:`SUBSTITUTIONS` shortens the few long runs by changing
  sizes only. Every entry of both tables must occur in the README exactly once, so a README
  edit cannot silently bring back the long version or leave a stale entry.
* Inline code spans that look runnable (``pecfin ...``, ``python ...``, ``pip ...``, calls
  ``name(...)``) must be listed in :data:`INLINE` (run here) or :data:`INLINE_NOT_RUN`
  (with the reason); dotted names ``pecfin.x.y`` in spans must resolve.

A failing block fails its test with the block, the failing command and its stderr.
"""
from __future__ import annotations

import json
import os
import re
import shutil
import signal
import subprocess
import sys
import textwrap
import time
import warnings
from pathlib import Path

import pytest

from support import ROOT, subprocess_env

README = ROOT / "README.md"
#: the parts of the checkout that README commands read (copied into the work folder)
CHECKOUT_DIRS = ("examples", "benchmarks")
TIMEOUT_S = 600

# --- what does not run as written --------------------------------------------------------------

#: README text removed before a block runs: installing and the test suite are CI's job (this
#: test is part of that suite, and the package is on PYTHONPATH here). A block left without a
#: command is not run.
NOT_RUN = {
    "python -m pip install -e . && ": "CI installs the package; the rest of the line runs",
    'python -m pip install -e ".[test]" && python -m pytest -q':
        "CI installs the test extras and runs the suite, this test included",
    'python -m pip install -e ".[docs]" && python -m sphinx -W -b html docs docs/_build/html':
        "tests/project/test_docs.py runs this build (the work folder holds no docs/)",
}

#: Shorter sizes for long runs: (exact README text, replacement, why). Only sizes change; the
#: command is the README's.
SUBSTITUTIONS = [
    # benchmarks/run.py: a 60 s NumPy baseline, batches up to 10,000 swims and two compilations
    # in fresh processes (~2 min); --quick is its documented short run (20 s baseline, batches
    # up to 1000). It still measures the compilation in a fresh process on an empty cache
    # (~25 s of one core), which no option shortens: see BACKGROUND.
    ("python benchmarks/run.py            #",
     "python benchmarks/run.py --quick    #",
     "the benchmark's own short run"),
    # examples/stiffness_map.py: two 9 x 7 sweeps until steady; --quick is its 3 x 3 grid
    ("python examples/stiffness_map.py          #",
     "python examples/stiffness_map.py --quick  #",
     "the example's own 3 x 3 grid"),
    # examples/design_study.py: 14 optimisations of 4 variables (~10 min); --quick is its
    # documented short run (one frequency, one short local run each)
    ("python examples/design_study.py            #",
     "python examples/design_study.py --quick    #",
     "the example's own short run"),
    # the 9 x 7 design sweep: 3 x 2 points, same ranges and spacing
    # the passive-joint study: 9 frequencies x (13 stiffnesses + 9 lengths); --quick is its 3 x 3
    ("pecfin reproduce --study passive-joint --out out/passive_joint",
     "pecfin reproduce --study passive-joint --quick --out out/passive_joint",
     "the study's own 3 x 3 grid"),
    # the caudal-fin study: 5 x 4 tail beats twice, 7 biases; --quick is its 2 x 2 grid
    ("pecfin reproduce --study caudal --out out/caudal",
     "pecfin reproduce --study caudal --quick --out out/caudal",
     "the study's own short grids"),
    # the chordwise study: 7 frequencies, 6 resolutions, 2 sweeps of 5 x 4; --quick is its 2 x 2
    ("pecfin reproduce --study chordwise --out out/chordwise",
     "pecfin reproduce --study chordwise --quick --out out/chordwise",
     "the study's own short grids"),
    # examples/train_heading.py: 1e6 PPO steps (~100 s of one core) -> 3 rollouts of 16 fish x
    # 256 steps (the first 600-step episodes end in the third), then the report evaluates it
    ("python examples/train_heading.py --steps 1000000 --seed 0",
     "python examples/train_heading.py --steps 10000 --seed 0",
     "3 PPO rollouts instead of 1e6 env steps"),
    ("--set fins.bending_stiffness=7.8e-6:7.8e-4:9:log --set actuation.frequency=0.5:2:7",
     "--set fins.bending_stiffness=7.8e-6:7.8e-4:3:log --set actuation.frequency=0.5:2:2",
     "grid counts 9 x 7 -> 3 x 2"),
]

#: Blocks (identified by a text they contain) that run in the background from the start,
#: beside the others, in a folder of their own: they read and write nothing the other blocks
#: use, and most of their time is one core compiling (benchmarks/run.py measures the compile
#: time on an empty cache, which --quick does not shorten). This keeps the test within a minute
#: on two cores.
BACKGROUND = ("python benchmarks/run.py",)

#: Inline code spans run here: span -> (language, code, why). The code contains the span
#: verbatim; a prelude gives it the names the surrounding text defines.
INLINE = {
    "pecfin config show aim2013": (
        "bash", "pecfin config show aim2013 > shown.toml\ngrep -q bending_stiffness shown.toml",
        "as written, then a look at what it printed"),
    'pecfin.reproduce(cfg, out_dir="reproduce")': (
        "python",
        'import pecfin\ncfg = pecfin.preset("aim2013")\n'
        'pecfin.reproduce(cfg, out_dir="reproduce")\n'
        'import os; assert os.path.exists("reproduce/report.md")\n',
        "cfg is the preset"),
    "simulate(cfg, profile=fn)": (
        "python",
        "import math\nimport pecfin\nfrom pecfin import simulate\n"
        # a callable profile runs through scipy: 3 s instead of the config's 60
        'cfg = pecfin.preset("aim2013").replace({"simulation.duration": 3.0})\n'
        "def fn(t):\n    a = math.radians(30) * math.sin(2 * math.pi * t)\n    return a, a\n"
        "res = simulate(cfg, profile=fn)\nassert res.t[-1] > 2.9\n",
        "fn: both fins rowing +-30 deg at 1 Hz; duration 3 s"),
    "--profile file.csv": (
        "bash",
        "python - <<'EOF'\n"
        "import math\n"
        "with open('file.csv', 'w') as f:\n"
        "    f.write('time_s,left_deg,right_deg\\n')\n"
        "    for i in range(301):\n"
        "        a = 30 * math.sin(2 * math.pi * i / 100)\n"
        "        f.write(f'{i / 100}, {a}, {a}\\n')\n"
        "EOF\n"
        "pecfin simulate --profile file.csv --duration 3 --json",
        "file.csv: a 3 s sampled profile with the stated columns"),
    "python examples/data/make_synthetic_tank.py": (
        "bash",
        "cp examples/data/synthetic_tank.csv shipped.csv\n"
        "python examples/data/make_synthetic_tank.py\n"
        "python compare_data.py shipped.csv examples/data/synthetic_tank.csv",
        "regenerates the file in the copy; it must match the shipped one (the model unchanged)"),
}

INLINE["python benchmarks/steady_accuracy.py"] = (
    "bash", "python benchmarks/steady_accuracy.py > acc.txt\ngrep -q 'run until steady' acc.txt",
    "as written (~20 s), then a look at what it printed")
INLINE['gym.make_vec("pecfin/Heading-v1", num_envs=64)'] = (
    "python", "import gymnasium as gym\nimport pecfin.envs\n"
    'envs = gym.make_vec("pecfin/Heading-v1", num_envs=64)\n'
    "assert isinstance(envs, pecfin.envs.FishVectorEnv) and envs.num_envs == 64\n"
    "envs.reset(seed=0)\nenvs.step(envs.action_space.sample())\n",
    "as written, then the batch env checked, reset and stepped")
INLINE["pecfin simulate --preset aim2013-two-direction --duration 5 --json"] = (
    "bash", "pecfin simulate --preset aim2013-two-direction --duration 5 --json > run.json\n"
    "grep -q speed_m_s run.json", "as written, then a look at what it printed")
INLINE["import pecfin.envs"] = (
    "python", "import pecfin.envs\nimport gymnasium as gym\nenv = gym.make('pecfin/Heading-v1')\n"
    "env.reset(seed=0)\n", "then the registered id made and reset")

#: Inline spans that look runnable but are not commands to run: span -> why
INLINE_NOT_RUN = {
    "pecfin compile": "the command's name in prose (the command-line block runs it)",
    "help(pecfin.simulate)": "interactive help; tests/project/test_docstrings.py checks what it shows",
    "pecfin optimize": "the command's name in prose (its block runs)",
    'python -m pip install -e ".[dask]"': "installing is CI's job (the test extras include dask)",
    'pip install -e ".[rl]"': "installing is CI's job (the test extras include gymnasium)",
    'pip install -e ".[rl-train]"': "installing is CI's job (the test extras include "
                                    "stable-baselines3 and torch's CPU build)",
    "pecfin reproduce": "the command's name in prose (its blocks run)",
    "pecfin sweep": "the command's name in prose (its blocks run)",
    "python sweep_frequency.py": "the python block below it is saved as sweep_frequency.py and "
                                 "run exactly so",
    "fn(t) -> (theta_left, theta_right)": "a signature",
    'solve_ivp(method="BDF", rtol=1e-6)': "describes the baseline; benchmarks/run.py runs it",
    'res.plot("run").show()': "opens a window; tests/app/test_plotting.py checks that the "
                              "figure is pyplot's (so show works) and the backend unchanged",
}

# --- the README's blocks -----------------------------------------------------------------------

FENCE = re.compile(r"^```(\w*)[ \t]*\n(.*?)^```[ \t]*$", re.S | re.M)


def readme_text() -> str:
    return README.read_text(encoding="utf-8")


def blocks(text: str | None = None):
    """(line, language, code) of every fenced bash or python block, in order."""
    text = readme_text() if text is None else text
    out = []
    for m in FENCE.finditer(text):
        lang = m.group(1).lower()
        if lang in ("bash", "sh", "shell"):
            lang = "bash"
        if lang in ("bash", "python"):
            out.append((text.count("\n", 0, m.start()) + 1, lang, m.group(2)))
    return out


def prepared(code: str) -> str:
    """A block's code as it runs here: NOT_RUN removed, SUBSTITUTIONS applied."""
    for text in NOT_RUN:
        code = code.replace(text, "")
    for old, new, _ in SUBSTITUTIONS:
        code = code.replace(old, new)
    return code


def has_command(code: str) -> bool:
    return any(ln.strip() and not ln.strip().startswith("#") for ln in code.splitlines())


def script_name(code: str) -> str | None:
    """``NAME.py`` if a python block starts with the comment ``# NAME.py``."""
    first = code.lstrip().splitlines()[0] if code.strip() else ""
    m = re.match(r"#\s*([\w.-]+\.py)\s*$", first)
    return m.group(1) if m else None


def block_id(block) -> str:
    line, lang, code = block
    name = script_name(code)
    first = name or next((ln.strip() for ln in code.splitlines()
                          if ln.strip() and not ln.strip().startswith("#")), "")
    first = re.sub(r"[^\w.=-]+", "-", first)[:40].strip("-")
    return f"L{line}-{lang}-{first}"


BLOCKS = blocks()


# --- running -----------------------------------------------------------------------------------

def _env(bindir: Path) -> dict:
    env = subprocess_env(PATH=str(bindir) + os.pathsep + os.environ.get("PATH", ""))
    env.pop("PYTHONSTARTUP", None)
    return env


def make_folder(path: Path) -> Path:
    """A folder like a checkout, with ``pecfin`` and ``python`` shims in ``bin/``."""
    path.mkdir(parents=True, exist_ok=True)
    for d in CHECKOUT_DIRS:
        shutil.copytree(ROOT / d, path / d, ignore=shutil.ignore_patterns("__pycache__"),
                        dirs_exist_ok=True)
    bindir = path / "bin"
    bindir.mkdir(exist_ok=True)
    for name, cmd in (("pecfin", f'exec "{sys.executable}" -m pecfin "$@"'),
                      ("python", f'exec "{sys.executable}" "$@"'),
                      ("python3", f'exec "{sys.executable}" "$@"')):
        shim = bindir / name
        shim.write_text(f"#!/bin/sh\n{cmd}\n")
        shim.chmod(0o755)
    (path / "compare_data.py").write_text(COMPARE_DATA)
    return path


BASH_PRELUDE = """set -e -o pipefail
trap 'echo "README command failed (exit $?): $BASH_COMMAND" >&2' ERR
"""


def start(lang: str, code: str, folder: Path, name: str) -> tuple[subprocess.Popen, list]:
    if lang == "bash":
        script = folder / f"{name}.sh"
        script.write_text(BASH_PRELUDE + code)
        argv = ["bash", str(script)]
    else:
        script = folder / (script_name(code) or f"{name}.py")
        script.write_text(code)
        argv = [sys.executable, script.name]
    return subprocess.Popen(argv, cwd=folder, env=_env(folder / "bin"), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True), argv


def stop(proc: subprocess.Popen):
    """End a block this test started, with everything it started (its own process group)."""
    if proc.poll() is None:
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    return proc.communicate()


def finish(proc: subprocess.Popen, argv, code: str, where: str, started: float) -> dict:
    try:
        out, err = proc.communicate(timeout=max(1.0, TIMEOUT_S - (time.monotonic() - started)))
    except subprocess.TimeoutExpired:
        out, err = stop(proc)
        return {"ok": False, "message": f"{where}: timed out after {TIMEOUT_S} s\n"
                f"--- code ---\n{code}\n--- stderr (end) ---\n{err[-3000:]}"}
    wall = time.monotonic() - started
    if proc.returncode != 0:
        failed = re.findall(r"README command failed \(exit \d+\): .*", err)
        return {"ok": False, "wall": wall, "message":
                f"{where} failed (exit {proc.returncode}, {' '.join(map(str, argv))})\n"
                + (f"{failed[-1]}\n" if failed else "")
                + f"--- code as run ---\n{code}\n--- stdout (end) ---\n{out[-2000:]}\n"
                f"--- stderr (end) ---\n{err[-4000:]}"}
    return {"ok": True, "wall": wall, "stdout": out, "stderr": err}


class Runner:
    """Runs the README's blocks in order in one folder, each once; a block runs the earlier
    ones first if they have not run (so a block selected alone with -k finds what they wrote).
    BACKGROUND blocks start at once, in a folder of their own, and no other block waits for
    them."""

    def __init__(self, folder: Path, selected: set[str]):
        self.root = folder
        self.folder = make_folder(folder / "readme")
        self.results: dict[int, dict] = {}
        self.background: dict[int, tuple] = {}
        for i, block in enumerate(BLOCKS):
            if self.is_background(block) and block_id(block) in selected:
                self.background[i] = self._start_background(i)

    @staticmethod
    def is_background(block) -> bool:
        return any(text in block[2] for text in BACKGROUND)

    def _start_background(self, i):
        line, lang, code = BLOCKS[i]
        code = prepared(code)
        proc, argv = start(lang, code, make_folder(self.root / f"background-L{line}"),
                           f"block_L{line}")
        return proc, argv, code, time.monotonic()

    def run(self, i: int) -> dict:
        for j in range(i + 1):
            if j in self.results or (j < i and self.is_background(BLOCKS[j])):
                continue
            line, lang, code = BLOCKS[j]
            code = prepared(code)
            where = f"README.md line {line} ({lang} block)"
            if not has_command(code):
                self.results[j] = {"ok": True, "skipped": "nothing left to run after NOT_RUN: "
                                   + "; ".join(w for s, w in NOT_RUN.items() if s in BLOCKS[j][2])}
                continue
            if self.is_background(BLOCKS[j]):
                proc, argv, code, t0 = (self.background.pop(j) if j in self.background
                                        else self._start_background(j))
            else:
                proc, argv = start(lang, code, self.folder, f"block_L{line}")
                t0 = time.monotonic()
            self.results[j] = finish(proc, argv, code, where, t0)
        return self.results[i]

    def close(self):
        for proc, *_ in self.background.values():
            stop(proc)


# --- the tables stay in step with the README ---------------------------------------------------

def test_tables_match_readme():
    text = readme_text()
    in_blocks = "\n".join(code for _, _, code in BLOCKS)
    for entry in list(NOT_RUN) + [old for old, _, _ in SUBSTITUTIONS]:
        assert in_blocks.count(entry) == 1, (
            f"{entry!r} occurs {in_blocks.count(entry)} times in README blocks, not once: "
            "update NOT_RUN / SUBSTITUTIONS in tests/project/test_readme.py")
    for entry in BACKGROUND:
        assert sum(entry in code for _, _, code in BLOCKS) == 1, entry
    for span, (_, code, _) in INLINE.items():
        assert span in code, f"INLINE[{span!r}] must contain the span verbatim"
    for span in list(INLINE) + list(INLINE_NOT_RUN):
        assert f"`{span}`" in text.replace("\n", " "), f"{span!r} is no longer in README.md"


def inline_spans(text: str) -> list[str]:
    prose = FENCE.sub("", text)
    return re.findall(r"`([^`]+)`", prose.replace("\n", " "))


def looks_runnable(span: str) -> bool:
    return (span.startswith(("pecfin ", "python ", "python3 ", "pip ", "./", "import ", "from "))
            or re.fullmatch(r"[A-Za-z_][\w.]*\(.*\)(\s*->.*)?", span) is not None)


def test_every_runnable_inline_span_is_listed():
    unlisted = [s for s in inline_spans(readme_text()) if looks_runnable(s)
                and s not in INLINE and s not in INLINE_NOT_RUN]
    assert not unlisted, (f"README inline code that looks runnable but is neither run "
                          f"(INLINE) nor explained (INLINE_NOT_RUN) in tests/project/test_readme.py: "
                          f"{unlisted}")


#: inline spans that run long (a full benchmark script, a whole reproduce): in the full set
FULL_INLINE = ("python benchmarks/steady_accuracy.py", 'pecfin.reproduce(cfg, out_dir="reproduce")')


@pytest.mark.parametrize("span", [pytest.param(s, marks=[pytest.mark.full] * (s in FULL_INLINE))
                                  for s in INLINE])
def test_readme_inline(span, tmp_path):
    lang, code, _ = INLINE[span]
    folder = make_folder(tmp_path)
    proc, argv = start(lang, code, folder, "inline")
    res = finish(proc, argv, code, f"README.md inline `{span}`", time.monotonic())
    if not res["ok"]:
        pytest.fail(res["message"], pytrace=False)


def test_dotted_names_in_readme_resolve(tmp_path):
    """``pecfin.x.y`` in the README's prose exists; deprecated old module paths pass with a
    warning that names them."""
    names = sorted({s for s in inline_spans(readme_text())
                    if re.fullmatch(r"pecfin(\.\w+)+", s)})
    code = textwrap.dedent(f"""
        import importlib, json, warnings
        out = {{}}
        for name in {names!r}:
            parts = name.split(".")
            with warnings.catch_warnings(record=True) as w:
                warnings.simplefilter("always")
                obj, err = None, None
                for k in range(len(parts), 0, -1):
                    try:
                        obj = importlib.import_module(".".join(parts[:k]))
                    except ImportError:
                        continue
                    try:
                        for a in parts[k:]:
                            obj = getattr(obj, a)
                    except AttributeError as exc:
                        err = str(exc)
                    break
                else:
                    err = "no importable prefix"
            out[name] = {{"error": err, "deprecated": [str(x.message) for x in w
                          if issubclass(x.category, DeprecationWarning)]}}
        print(json.dumps(out))
    """)
    folder = make_folder(tmp_path)
    proc, argv = start("python", code, folder, "names")
    res = finish(proc, argv, code, "dotted names", time.monotonic())
    assert res["ok"], res["message"]
    found = json.loads(res["stdout"].strip().splitlines()[-1])
    bad = {k: v["error"] for k, v in found.items() if v["error"]}
    assert not bad, f"README names that do not exist: {bad}"
    old = {k: v["deprecated"][0] for k, v in found.items() if v["deprecated"]}
    if old:   # they work, but the README should name the new homes
        warnings.warn(f"README.md names deprecated module paths: {old}", UserWarning)


# --- the synthetic data file -------------------------------------------------------------------

def test_synthetic_data_is_labelled():
    path = ROOT / "examples" / "data" / "synthetic_tank.csv"
    head = [ln for ln in path.read_text(encoding="utf-8").splitlines() if ln.startswith("#")]
    assert head and "SYNTHETIC" in head[0] and "NOT MEASURED" in head[0]
    assert "examples/data/synthetic_tank.csv" in readme_text()


# --- the README's blocks, in order ---------------------------------------------------------

@pytest.fixture(scope="module", autouse=True)
def runner(tmp_path_factory, request):
    """Autouse, so that the BACKGROUND blocks start with the module's first test and run beside
    all the others."""
    selected = {item.callspec.id for item in request.session.items
                if getattr(item, "originalname", None) == "test_readme_block"}
    r = Runner(tmp_path_factory.mktemp("readme"), selected)
    yield r
    r.close()


@pytest.mark.full      # ~2 min of CPU, the benchmark's fresh-process compile among it
@pytest.mark.parametrize("index", range(len(BLOCKS)), ids=[block_id(b) for b in BLOCKS])
def test_readme_block(runner, index):
    res = runner.run(index)
    if not res["ok"]:
        pytest.fail(res["message"], pytrace=False)
    if res.get("skipped"):
        pytest.skip(res["skipped"])




#: files the README says its blocks write (checked after they all ran): path -> README text
#: that promises it
OUTPUTS = {
    "my.toml": "pecfin config show aim2013 > my.toml",
    "run/timeseries.csv": "`timeseries.csv`",
    "run/run.png": "`run.png`",
    "out/reproduce/report.md": "`report.md`",
    "out/reproduce/results.csv": "`results.csv`",
    "out/reproduce/fig6_forward_speed.png": "`fig6_forward_speed.png`",
    "out/reproduce/fig7_turning_period.png": "`fig7_turning_period.png`",
    "out/reproduce/fig8_turning_radius.png": "`fig8_turning_radius.png`",
    "out/passive_joint/passive_speed.png": "`passive_speed.png`",
    "out/passive_joint/report.md": "[docs/passive_joint/report.md](docs/passive_joint/report.md)",
    "out/caudal/report.md": "[docs/caudal/report.md](docs/caudal/report.md)",
    "fit/fitted.toml": "`fitted.toml`",
    "fit/report.txt": "`report.txt`",
    "fit/fit.json": "`fit.json`",
    "fit/fit.png": "`fit.png`",
    "map.nc": "--out map.nc --csv",
    "map.csv": "--out map.nc --csv",
    "frequency.nc": 'out="frequency.nc"',
    "stiffness_map_quick.png": "--quick for a 3 x 3 grid",
    "out/turn_left.gif": "--out out/turn_left.gif",
    "fin_shapes.png": 'res.plot("fin_shapes", "fin_shapes.png")',
    "run.png": 'res.plot("run", "run.png")',
    "forward.gif": 'anim.save("forward.gif")',
    "timeseries.csv": 'res.to_csv("timeseries.csv")',
    "timeseries.json": "metadata in timeseries.json",
}


@pytest.mark.full      # runs every block
def test_readme_outputs(runner):
    """After every block: the files the README says they write are there."""
    for i in range(len(BLOCKS)):
        if Runner.is_background(BLOCKS[i]):      # writes nothing in the folder
            continue
        if not runner.run(i)["ok"]:
            pytest.skip("a README block failed (see its test)")
    text = readme_text()
    stale = [why for why in OUTPUTS.values() if why not in text]
    assert not stale, f"OUTPUTS cites README text that is gone: {stale}"
    missing = [f for f in OUTPUTS if not (runner.folder / f).is_file()]
    assert not missing, f"README blocks ran but did not write {missing} in {runner.folder}"


#: compares the shipped data file with a regenerated one (run in the work folder)
COMPARE_DATA = '''\
import csv
import sys


def rows(path):
    with open(path, encoding="utf-8") as fh:
        lines = [ln for ln in fh if ln.strip() and not ln.startswith("#")]
    return list(csv.DictReader(lines, skipinitialspace=True))


def main(shipped, fresh, tol=0.1):
    a, b = rows(shipped), rows(fresh)
    assert len(a) == len(b), (len(a), len(b))
    bad = []
    for x, y in zip(a, b):
        key = (x["mode"], x["frequency_hz"], x["quantity"])
        assert key == (y["mode"], y["frequency_hz"], y["quantity"]), (key, y)
        if abs(float(x["value"]) - float(y["value"])) > tol * float(x["std"]):
            bad.append(f"{key}: shipped {x['value']}, model now {y['value']} (std {x['std']})")
    if bad:
        sys.exit("examples/data/synthetic_tank.csv no longer matches the model (more than "
                 f"{tol} std apart): rerun python examples/data/make_synthetic_tank.py and "
                 "commit the file\\n" + "\\n".join(bad))


if __name__ == "__main__":
    main(*sys.argv[1:3])
'''


def test_readme_commands_write_outside_docs():
    """No README command or snippet writes into ``docs/`` (a user's copy would overwrite the
    shipped figures and reports): every ``--out`` and every file a snippet saves is elsewhere."""
    code = "\n".join(c for _, _, c in blocks())
    outs = re.findall(r"--out[ =](\S+)", code)
    saved = re.findall(r"""(?:plot|save|to_csv|savefig)\([^)]*["']([^"']+\.\w+)["']""", code)
    assert outs and saved
    bad = [p for p in outs + saved if p.strip("'\"").startswith("docs/")]
    assert not bad, bad
