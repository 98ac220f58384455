"""Design sweeps: many configurations, one call, results as an xarray Dataset.

``sweep`` runs every point of a full factorial ``grid`` over numeric config fields (dotted
names as in the TOML, ``fins.bending_stiffness``, ``actuation.frequency``) or of a list of
``points``, in parallel on the local cores or on an existing Dask cluster, and returns one
Dataset: a dimension per swept field (or a single ``point`` dimension), a variable for every
numeric metric of the mode, and ``notes``, ``error`` and ``wall_s``.

With ``out`` the sweep is checkpointed: every finished point is appended to a JSON-lines
journal next to the output (``OUT.journal.jsonl``; one line per point, flushed and fsynced;
its first line holds the sweep definition), and the final NetCDF file is written to a
temporary file and renamed into place. An interrupted sweep (Ctrl-C, SIGTERM, kill -9, a
power cut) continues with ``resume=True`` (``--resume``): the points in the journal are
taken as they are, only the others run. A point that fails - invalid parameters
(:class:`~pecfin.errors.ConfigError`), a diverged run (:class:`~pecfin.errors.SimulationError`)
- is recorded with its message and the sweep goes on.

    >>> import pecfin
    >>> from pecfin.studies.sweep import sweep
    >>> ds = sweep(pecfin.preset("aim2013"), "forward",
    ...            {"fins.bending_stiffness": [3.9e-5, 7.8e-5, 1.6e-4],
    ...             "actuation.frequency": [0.5, 1.0, 1.5, 2.0]}, out="map.nc")
    >>> ds.speed_m_s.idxmax("fins.bending_stiffness")

Command line: ``pecfin sweep --set fins.bending_stiffness=7.8e-6:7.8e-4:9:log
--set actuation.frequency=0.5,1,1.5,2 --out map.nc`` (see :func:`add_cli_arguments`).
"""
from __future__ import annotations

import argparse
import contextlib
import csv as _csv
import datetime
import difflib
import hashlib
import io
import json
import math
import numbers
import os
import shlex
import signal
import sys
import tempfile
import threading
import time
import uuid
from pathlib import Path
from typing import Any, Iterable, Sequence

from pecfin.model.config import Config, field_info, numeric_fields
from pecfin.errors import ConfigError, PecfinError

__all__ = ["sweep", "parse_set", "read_points", "summary", "journal_path", "csv_path",
           "add_cli_arguments", "cli_main", "run_task", "SweepInterrupted", "SweepIncomplete",
           "MODES", "JOURNAL_SUFFIX"]

MODES = ("forward", "turn-left", "turn-right")
FORMULATIONS = ("coupled", "paper")
#: the journal of ``OUT`` is ``OUT + JOURNAL_SUFFIX``
JOURNAL_SUFFIX = ".journal.jsonl"
JOURNAL_FORMAT = 1
#: variables every sweep Dataset has besides the metrics
RESERVED = ("notes", "error", "wall_s")
#: the journal is written line by line (a killed process loses nothing) and fsynced at most
#: this often [s] and when the sweep ends or stops (a power cut loses at most this much work)
FSYNC_INTERVAL = 0.2
#: test and diagnostic hook: if set, every point appends its index to this file when it starts
RUNLOG_ENV = "PECFIN_SWEEP_RUNLOG"

_SET_SYNTAX = ("FIELD=START:STOP:COUNT, FIELD=START:STOP:COUNT:log or FIELD=V1,V2,... "
               "(e.g. fins.bending_stiffness=7.8e-6:7.8e-4:9:log, actuation.frequency=0.5,1,1.5)")


class SweepInterrupted(KeyboardInterrupt):
    """The sweep was stopped by Ctrl-C or SIGTERM. The journal holds every finished point;
    ``str(exc)`` says how to resume. ``done``/``total`` count points, ``journal`` is its path
    (None without ``out``), ``signum`` the signal."""

    def __init__(self, message, done=0, total=0, journal=None, signum=signal.SIGINT):
        super().__init__(message)
        self.done, self.total, self.journal, self.signum = done, total, journal, signum

    @property
    def exit_code(self) -> int:
        return 128 + int(self.signum)

    def __str__(self):
        return self.args[0]


class SweepIncomplete(PecfinError):
    """Some points could not be run at all (a worker process died, the cluster lost them).
    They are not in the journal, so ``resume=True`` runs them again."""

    def __init__(self, message, lost=(), journal=None):
        super().__init__(message)
        self.lost, self.journal = list(lost), journal


# --- sweep definition ----------------------------------------------------------------------

def _check_field(name: str, option: str, spec: str | None = None) -> str:
    """``name`` if it is a numeric config field, else a ConfigError naming ``option``."""
    fields = numeric_fields()
    if name in fields:
        return name
    shown = spec if spec is not None else name
    try:
        field_info(name)
        known = True
    except (ConfigError, KeyError):
        known = False
    if known:
        raise ConfigError(option, shown, f"'{name}' is not a numeric field; only numbers can be "
                          "swept (use --mode, --formulation or a --config file for the others)")
    close = difflib.get_close_matches(name, fields, n=3, cutoff=0.6)
    hint = f" (did you mean {', '.join(close)}?)" if close else ""
    raise ConfigError(option, shown, f"unknown numeric field '{name}'{hint}; the fields are "
                      "the dotted names of 'pecfin config show', e.g. fins.bending_stiffness")


def _number(text: str, option: str, spec: str) -> float:
    try:
        x = float(text.strip())
    except ValueError:
        raise ConfigError(option, spec,
                          f"'{text.strip()}' is not a number; expected {_SET_SYNTAX}") from None
    if not math.isfinite(x):
        raise ConfigError(option, spec, f"'{text.strip()}' is not a finite number")
    return x


def _values(name: str, values: Iterable, option: str, spec: Any) -> list:
    """Plain Python numbers for a field (ints for integer fields), no duplicates."""
    import numpy as np
    is_int = _is_int_field(name)
    out = []
    for v in values:
        if isinstance(v, (bool, np.bool_)) or not isinstance(v, numbers.Real):
            raise ConfigError(option, spec, f"{name}: {v!r} is not a number")
        v = float(v)
        if not math.isfinite(v):
            raise ConfigError(option, spec, f"{name}: {v!r} is not a finite number")
        if is_int:
            r = round(v)
            if abs(v - r) > 1e-9 * max(1.0, abs(v)):
                raise ConfigError(option, spec, f"{name} is a whole number; the grid gives {v!r}")
            v = int(r)
        out.append(v)
    if not out:
        raise ConfigError(option, spec, f"{name}: at least one value")
    if len(set(out)) != len(out):
        dup = sorted({v for v in out if out.count(v) > 1})
        raise ConfigError(option, spec, f"{name}: values must be distinct (repeated: "
                          f"{', '.join(f'{d:g}' for d in dup)})")
    return out


def _is_int_field(name: str) -> bool:
    from dataclasses import fields as dc_fields
    from pecfin.model.config import SECTIONS, _base_type
    section, key = name.split(".")
    for f in dc_fields(SECTIONS[section]):
        if f.name == key:
            return _base_type(f) is int
    return False


def parse_set(text: str) -> tuple[str, list]:
    """Parse one ``--set`` option: ``FIELD=START:STOP:COUNT[:log]`` (linear or logarithmic
    spacing, both ends included) or ``FIELD=V1,V2,...``. Returns ``(field, values)``;
    bad syntax or an unknown field raise :class:`ConfigError` naming ``--set``."""
    import numpy as np
    option = "--set"
    if not isinstance(text, str) or "=" not in text:
        raise ConfigError(option, text, f"expected {_SET_SYNTAX}")
    name, spec = (s.strip() for s in text.split("=", 1))
    if not name or not spec:
        raise ConfigError(option, text, f"expected {_SET_SYNTAX}")
    _check_field(name, option, text)
    if ":" in spec:
        parts = [p.strip() for p in spec.split(":")]
        if len(parts) not in (3, 4) or (len(parts) == 4 and parts[3].lower() != "log"):
            raise ConfigError(option, text, f"a range is START:STOP:COUNT or START:STOP:COUNT:log; "
                              f"expected {_SET_SYNTAX}")
        start, stop = _number(parts[0], option, text), _number(parts[1], option, text)
        try:
            count = int(parts[2])
        except ValueError:
            count = 0
        if count < 2:
            raise ConfigError(option, text, f"COUNT '{parts[2]}' must be a whole number >= 2 "
                              f"(for one value write {name}=VALUE)")
        if len(parts) == 4:
            if start <= 0 or stop <= 0:
                raise ConfigError(option, text, "a :log range needs START > 0 and STOP > 0")
            values = np.geomspace(start, stop, count)
            values[0], values[-1] = start, stop
        else:
            values = np.linspace(start, stop, count)
        values = [float(v) for v in values]
    else:
        parts = spec.split(",")
        if any(not p.strip() for p in parts):
            raise ConfigError(option, text, f"an empty value in the list; expected {_SET_SYNTAX}")
        values = [_number(p, option, text) for p in parts]
    return name, _values(name, values, option, text)


def read_points(path) -> list[dict]:
    """Configurations from a CSV file: a header of dotted field names, one row per point.
    Blank lines and lines starting with '#' are skipped."""
    option = "--points"
    try:
        with open(path, newline="", encoding="utf-8") as fh:
            rows = [(i, r) for i, r in enumerate(_csv.reader(fh), 1)
                    if r and any(c.strip() for c in r) and not r[0].lstrip().startswith("#")]
    except FileNotFoundError:
        raise ConfigError(option, str(path), "an existing CSV file") from None
    except (OSError, UnicodeDecodeError, _csv.Error) as exc:
        raise ConfigError(option, str(path), f"a readable UTF-8 CSV file ({exc})") from None
    if len(rows) < 2:
        raise ConfigError(option, str(path), "a header of dotted field names and at least one row")
    header = [h.strip() for h in rows[0][1]]
    for h in header:
        _check_field(h, option, f"{path}: column '{h}'")
    if len(set(header)) != len(header):
        raise ConfigError(option, str(path), "each column (field) once")
    points = []
    for lineno, row in rows[1:]:
        if len(row) != len(header):
            raise ConfigError(option, f"{path}:{lineno}", f"{len(header)} values, as in the header "
                              f"(got {len(row)})")
        pt = {}
        for h, cell in zip(header, row):
            where = f"{path}:{lineno} {h}={cell.strip()!r}"
            try:
                x = float(cell)
            except ValueError:
                raise ConfigError(option, where, "a number") from None
            pt[h] = _values(h, [x], option, where)[0]
        points.append(pt)
    return points


class _Plan:
    """The definition of a sweep: base config, mode, run length and the points."""

    def __init__(self, config, mode, grid, points, duration, formulation):
        import numpy as np
        if not isinstance(config, Config):
            raise ConfigError("config", type(config).__name__, "a pecfin Config")
        mode = mode or config.actuation.mode
        if mode not in MODES:
            raise ConfigError("mode", mode, f"one of {', '.join(MODES)}")
        formulation = formulation or config.simulation.formulation
        if formulation not in FORMULATIONS:
            raise ConfigError("formulation", formulation, f"one of {', '.join(FORMULATIONS)}")
        if duration is not None:
            if isinstance(duration, bool) or not isinstance(duration, numbers.Real) \
                    or not math.isfinite(duration) or duration <= 0:
                raise ConfigError("duration", duration, "a run length > 0 in s, or None to "
                                  "simulate until steady")
            duration = float(duration)
        if grid is not None and points is not None:
            raise ConfigError("points", "given with a grid", "either a grid or a list of points")
        self.config, self.mode = config, mode
        self.duration, self.formulation = duration, formulation
        self.grid, self.points = None, None
        if points is not None:
            points = list(points)
            if not points or not all(isinstance(p, dict) for p in points):
                raise ConfigError("points", type(points).__name__, "a non-empty list of dicts "
                                  "{dotted field: value}")
            self.fields = list(points[0])
            for f in self.fields:
                _check_field(f, "points")
            for k, p in enumerate(points):
                if list(p) != self.fields and set(p) != set(self.fields):
                    raise ConfigError("points", f"point {k}: {sorted(p)}", "the same fields in "
                                      f"every point: {', '.join(self.fields)}")
            self.points = [tuple(_values(f, [p[f]], "points", f"point {k}")[0] for f in self.fields)
                           for k, p in enumerate(points)]
            self.shape = (len(self.points),)
            self.dims = ("point",)
        else:
            grid = dict(grid or {})
            self.fields = list(grid)
            for f in self.fields:
                _check_field(f, "grid")
            self.grid = {}
            for f, vals in grid.items():
                if isinstance(vals, numbers.Real):
                    vals = [vals]
                elif isinstance(vals, (str, bytes, dict)) or not isinstance(vals, Iterable):
                    raise ConfigError("grid", f"{f}: {vals!r}", "a sequence of numbers")
                elif hasattr(vals, "__array__"):
                    vals = np.asarray(vals).ravel().tolist()
                self.grid[f] = _values(f, list(vals), "grid", f)
            self.shape = tuple(len(v) for v in self.grid.values())
            self.dims = tuple(self.fields)
        self.n = int(np.prod(self.shape, dtype=np.int64)) if self.shape else 1
        # a swept run length means fixed-duration runs of that length
        self.duration_from_config = self.duration is None and "simulation.duration" in self.fields
        defn = {"format": JOURNAL_FORMAT, "mode": self.mode, "duration": self.duration,
                "formulation": self.formulation, "fields": self.fields,
                "grid": self.grid,
                "points": [list(p) for p in self.points] if self.points else None,
                "config": config.to_dict()}
        self.definition = json.loads(json.dumps(defn))
        self.hash = hashlib.sha256(_canon(self.definition).encode()).hexdigest()[:16]

    def values(self, i: int) -> dict:
        if self.points is not None:
            return dict(zip(self.fields, self.points[i]))
        idx, rest = [], i
        for size in reversed(self.shape):
            idx.append(rest % size)
            rest //= size
        idx.reverse()
        return {f: self.grid[f][k] for f, k in zip(self.fields, idx)}

    def task(self, i: int) -> dict:
        return {"i": i, "values": self.values(i), "mode": self.mode, "duration": self.duration,
                "formulation": self.formulation,
                "duration_from_config": self.duration_from_config}

    def differences(self, other: dict) -> list[str]:
        """What differs between this definition and ``other`` (from a journal)."""
        out = []
        for k in sorted(set(self.definition) | set(other)):
            a, b = self.definition.get(k), other.get(k)
            if _canon(a) == _canon(b):
                continue
            if k == "config" and isinstance(a, dict) and isinstance(b, dict):
                diff = [f"{s}.{f}" for s in sorted(set(a) | set(b))
                        for f in sorted(set(a.get(s, {})) | set(b.get(s, {})))
                        if _canon(a.get(s, {}).get(f)) != _canon(b.get(s, {}).get(f))]
                more = ", ..." if len(diff) > 4 else ""
                out.append(f"base config ({', '.join(diff[:4])}{more})")
            else:
                out.append(k)
        return out


def _canon(obj) -> str:
    return json.dumps(obj, sort_keys=True, separators=(",", ":"))


# --- one point (runs in the workers) ---------------------------------------------------------

def run_task(task: dict, config: Config) -> dict:
    """Run one point of a sweep of ``config`` and return its record (a failing point is
    recorded, never raised)."""
    log = os.environ.get(RUNLOG_ENV)
    if log:
        fd = os.open(log, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        try:
            os.write(fd, f"{task['i']}\n".encode())
        finally:
            os.close(fd)
    rec = {"i": task["i"], "values": task["values"], "metrics": {}, "notes": "", "error": ""}
    start = time.perf_counter()
    try:
        from pecfin.analysis.points import run_point
        from pecfin.solve.simulate import simulate
        cfg = config.replace(task["values"])
        duration = task["duration"]
        if duration is None and task.get("duration_from_config"):
            duration = cfg.simulation.duration
        if duration is None:
            metrics, _ = run_point(cfg, mode=task["mode"], frequency=cfg.actuation.frequency,
                                   formulation=task["formulation"])
        else:
            metrics = simulate(cfg, mode=task["mode"], duration=duration,
                               formulation=task["formulation"]).metrics()
        rec["metrics"], rec["notes"] = _numeric_metrics(metrics)
    except PecfinError as exc:
        rec["error"] = f"{type(exc).__name__}: {exc}"
    except Exception as exc:  # a bug, not a property of the point: say so
        rec["error"] = f"internal error, please report ({type(exc).__name__}): {exc}"
    rec["wall_s"] = time.perf_counter() - start
    return rec


def _numeric_metrics(metrics: dict) -> tuple[dict, str]:
    """Every numeric (or None) entry of a metrics dict, and the notes as one string."""
    import numpy as np
    out = {}
    for k, v in metrics.items():
        if k == "notes":
            continue
        if isinstance(v, np.ndarray) and v.ndim == 0:
            v = v.item()
        if v is None:
            out[k] = None
        elif isinstance(v, numbers.Real) and not isinstance(v, (bool, np.bool_)):
            out[k] = float(v)
    notes = metrics.get("notes") or []
    if isinstance(notes, str):
        notes = [notes]
    return out, "; ".join(str(n) for n in notes)


# --- executors -----------------------------------------------------------------------------

def default_workers() -> int:
    """Cores available to this process."""
    if hasattr(os, "process_cpu_count"):
        n = os.process_cpu_count()
    elif hasattr(os, "sched_getaffinity"):
        n = len(os.sched_getaffinity(0))
    else:
        n = os.cpu_count()
    return max(1, n or 1)


class _Serial:
    """In this process, one point after the other (``workers=1``)."""

    def run(self, tasks, config):
        for t in tasks:
            yield t, run_task(t, config)

    def close(self):
        pass

    abort = close


def _mp_context():
    import multiprocessing as mp
    if "forkserver" in mp.get_all_start_methods():
        ctx = mp.get_context("forkserver")
        with contextlib.suppress(Exception):
            ctx.set_forkserver_preload(["pecfin.studies.sweep"])  # numba & co. imported once
        return ctx
    return mp.get_context("spawn")


def _worker_init():
    # Ctrl-C is the parent's business: it journals what is finished and stops the workers.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    import multiprocessing
    parent = multiprocessing.parent_process()
    if parent is None:
        return

    def watch():  # end with the parent, even when it is killed with -9
        parent.join()
        os._exit(1)
    threading.Thread(target=watch, daemon=True, name="pecfin-parent-watch").start()


class _Pool:
    """Worker processes on this machine (forkserver where available, else spawn)."""

    def __init__(self, workers):
        from concurrent.futures import ProcessPoolExecutor
        self.ex = ProcessPoolExecutor(max_workers=workers, mp_context=_mp_context(),
                                      initializer=_worker_init)

    def run(self, tasks, config):
        from concurrent.futures import as_completed
        futures = {self.ex.submit(run_task, t, config): t for t in tasks}
        for fut in as_completed(futures):
            t = futures.pop(fut)
            try:
                rec = fut.result()
            except Exception as exc:  # BrokenProcessPool: a worker died
                rec = exc
            yield t, rec

    def close(self):
        self.ex.shutdown(wait=True)

    def abort(self):
        self.ex.shutdown(wait=False, cancel_futures=True)
        procs = list((getattr(self.ex, "_processes", None) or {}).values())
        for p in procs:
            with contextlib.suppress(Exception):
                p.terminate()
        for p in procs:
            with contextlib.suppress(Exception):
                p.join(5.0)
        with contextlib.suppress(Exception):
            self.ex.shutdown(wait=True)


class _Dask:
    """An existing Dask distributed cluster (``pip install 'pecfin[dask]'``)."""

    def __init__(self, scheduler):
        try:
            import distributed
        except ImportError:
            raise ConfigError("--scheduler", str(scheduler), "needs the optional Dask extra: "
                              "pip install 'pecfin[dask]'") from None
        self.distributed = distributed
        if isinstance(scheduler, distributed.Client):
            self.client, self.own = scheduler, False
        else:
            address = getattr(scheduler, "scheduler_address", scheduler)  # a Cluster object
            try:
                self.client = distributed.Client(address, timeout="10s", set_as_default=False)
            except Exception as exc:
                raise ConfigError("--scheduler", str(address), "the address of a running "
                                  "Dask scheduler, e.g. tcp://HOST:8786 (could not connect: "
                                  f"{exc})") from None
            self.own = True
        self.futures = []

    def run(self, tasks, config):
        tag = uuid.uuid4().hex[:8]
        by_key = {}
        cfg = self.client.scatter(config, broadcast=True, hash=False)  # sent once, not per point
        self.futures.append(cfg)
        for t in tasks:
            fut = self.client.submit(run_task, t, cfg, key=f"pecfin-sweep-{tag}-{t['i']}",
                                     pure=False)
            by_key[fut.key] = t
            self.futures.append(fut)
        for fut in self.distributed.as_completed(self.futures[1:], loop=self.client.loop):
            t = by_key[fut.key]
            try:
                rec = fut.result()
            except Exception as exc:  # KilledWorker, lost data, ...
                rec = exc
            fut.release()
            yield t, rec

    def close(self):
        if self.own:
            with contextlib.suppress(Exception):
                self.client.close()

    def abort(self):
        with contextlib.suppress(Exception):
            self.client.cancel(self.futures)
        self.close()


# --- journal and atomic files ----------------------------------------------------------------

def journal_path(out) -> Path:
    """Where the journal of output file ``out`` lives."""
    return Path(str(out) + JOURNAL_SUFFIX)


def _fsync_dir(path: Path) -> None:
    if os.name != "posix":
        return
    with contextlib.suppress(OSError):
        fd = os.open(str(path), os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _atomic_write(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` so that it holds either the old or the whole new content."""
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=str(path.parent))
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    _fsync_dir(path.parent)


def _lock(fd: int, path: Path) -> None:
    try:
        import fcntl
    except ImportError:  # pragma: no cover - Windows: no advisory lock
        return
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        os.close(fd)
        raise ConfigError("--out", str(path), "an output no other sweep is writing (its journal "
                          "is locked by a running pecfin sweep)") from None


class _Journal:
    """Append-only JSON lines: a header with the sweep definition, then one line per point."""

    def __init__(self, path: Path, fd: int):
        self.path, self.fd, self.synced = path, fd, time.monotonic()

    @classmethod
    def create(cls, path: Path, plan: _Plan, command: str) -> "_Journal":
        from pecfin import __version__
        header = {"pecfin_sweep_journal": JOURNAL_FORMAT, "hash": plan.hash,
                  "pecfin_version": __version__, "created": _now(), "command": command,
                  "points": plan.n, "definition": plan.definition}
        _atomic_write(path, (json.dumps(header) + "\n").encode())
        fd = os.open(str(path), os.O_WRONLY | os.O_APPEND)
        _lock(fd, path)
        return cls(path, fd)

    @classmethod
    def open(cls, path: Path, plan: _Plan) -> tuple["_Journal", dict, dict]:
        """The journal at ``path`` (which must match ``plan``), its header and its records by
        index. A last line cut short by a crash is dropped (that point runs again)."""
        fd = os.open(str(path), os.O_RDWR | os.O_APPEND)
        _lock(fd, path)
        try:
            with open(path, "rb") as fh:
                data = fh.read()
            lines = data.split(b"\n")
            tail = lines.pop()  # b"" when the file ends with a newline
            try:
                header = json.loads(lines[0]) if lines else None
            except ValueError:
                header = None
            if not isinstance(header, dict) or header.get("pecfin_sweep_journal") != JOURNAL_FORMAT:
                raise ConfigError("--resume", str(path), "a pecfin sweep journal (its first line "
                                  "is not a sweep header); delete it to start over")
            diff = plan.differences(header.get("definition") or {})
            if diff:
                raise ConfigError("--resume", str(path), "the journal belongs to a different "
                                  f"sweep (it differs in: {', '.join(diff)}); resume with the "
                                  "original options, or choose another --out, or delete the "
                                  "journal to start over")
            records, bad = {}, None
            for lineno, raw in enumerate(lines[1:], 2):
                try:
                    rec = json.loads(raw)
                    i = rec["i"]
                    ok = isinstance(i, int) and 0 <= i < plan.n and rec["values"] == plan.values(i)
                except (ValueError, KeyError, TypeError):
                    ok = False
                if not ok:
                    bad = bad or lineno
                    continue
                if bad is not None:
                    raise ConfigError("--resume", f"{path}:{bad}", "a valid journal line; the "
                                      "journal is damaged - delete it to start over")
                records.setdefault(i, rec)
            if bad is not None:  # only the last lines are bad: torn by a crash, run them again
                tail = b"\n".join(lines[bad - 1:]) + b"\n" + tail
            if tail:
                os.ftruncate(fd, len(data) - len(tail))
                os.fsync(fd)
        except BaseException:
            os.close(fd)
            raise
        return cls(path, fd), header, records

    def append(self, line: str) -> None:
        data = line.encode()
        while data:  # straight to the OS: survives the death of this process
            n = os.write(self.fd, data)
            data = data[n:]
        if time.monotonic() - self.synced >= FSYNC_INTERVAL:
            self.sync()

    def sync(self) -> None:
        os.fsync(self.fd)
        self.synced = time.monotonic()

    def close(self) -> None:
        if self.fd is not None:
            with contextlib.suppress(OSError):
                os.fsync(self.fd)
            with contextlib.suppress(OSError):
                os.close(self.fd)
            self.fd = None

    def remove(self) -> None:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(self.path)
        self.close()
        _fsync_dir(self.path.parent)


def _now() -> str:
    return datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")


# --- signals ---------------------------------------------------------------------------------

class _Signals:
    """SIGINT/SIGTERM raise KeyboardInterrupt, except inside ``critical()`` (writing the
    journal), where they are held until it ends; after ``hold()`` they are ignored."""

    def __init__(self):
        self.depth, self.pending, self.held, self.signum, self.old = 0, None, False, None, {}

    def __enter__(self):
        if threading.current_thread() is threading.main_thread():
            for s in (signal.SIGINT, getattr(signal, "SIGTERM", None)):
                if s is not None:
                    with contextlib.suppress(ValueError, OSError):
                        self.old[s] = signal.signal(s, self._handler)
        return self

    def __exit__(self, *exc):
        for s, h in self.old.items():
            with contextlib.suppress(ValueError, OSError):
                signal.signal(s, h)
        return False

    def _handler(self, signum, frame):
        if self.held:
            return
        if self.depth:
            self.pending = signum
            return
        self.signum = signum
        raise KeyboardInterrupt

    @contextlib.contextmanager
    def critical(self):
        self.depth += 1
        try:
            yield
        finally:
            self.depth -= 1
        if not self.depth and self.pending is not None and not self.held:
            self.signum, self.pending = self.pending, None
            raise KeyboardInterrupt

    def hold(self):
        self.held = True


# --- results -----------------------------------------------------------------------------------

#: units of the metrics pecfin has; others are read from the name's suffix (speed_m_s, *_W)
_KNOWN_UNITS = {"speed_m_s": "m/s", "time_to_0_5m_s": "s", "turn_period_s": "s",
                "turn_radius_m": "m", "cost_of_transport": "1"}
_SUFFIX_UNITS = ((r"[a-z]_m_s$", "m/s"), (r"_rad_s$", "rad/s"), (r"_W$", "W"), (r"_J$", "J"),
                 (r"_Hz$", "Hz"), (r"_deg$", "deg"), (r"_rad$", "rad"), (r"_m$", "m"),
                 (r"_s$", "s"))


def _metric_units(name: str) -> str | None:
    import re
    if name in _KNOWN_UNITS:
        return _KNOWN_UNITS[name]
    for pattern, unit in _SUFFIX_UNITS:
        if re.search(pattern, name):
            return unit
    return None


def _dataset(plan: _Plan, records: dict, attrs: dict):
    import numpy as np
    import xarray as xr
    keys: list[str] = []
    for i in range(plan.n):
        for k in records[i]["metrics"]:
            if k not in keys:
                keys.append(k)
    shape = plan.shape
    data = {}
    for k in keys:
        a = np.full(plan.n, np.nan)
        for i in range(plan.n):
            v = records[i]["metrics"].get(k)
            if v is not None:
                a[i] = v
        name = f"metric_{k}" if k in RESERVED or k in plan.fields or k == "point" else k
        unit = _metric_units(k)
        data[name] = (plan.dims, a.reshape(shape), {"units": unit} if unit else {})
    notes = np.array([records[i].get("notes", "") for i in range(plan.n)], dtype=object)
    error = np.array([records[i]["error"] for i in range(plan.n)], dtype=object)
    wall = np.array([records[i]["wall_s"] for i in range(plan.n)], dtype=float)
    data["notes"] = (plan.dims, notes.reshape(shape),
                     {"description": "why a metric is missing (run too short to be steady, ...)"})
    data["error"] = (plan.dims, error.reshape(shape),
                     {"description": "empty when the point succeeded, else its error message"})
    data["wall_s"] = (plan.dims, wall.reshape(shape),
                      {"units": "s", "description": "wall time of the point in its worker"})
    coords = {}
    for f in plan.fields:
        info = field_info(f)
        cattrs = {"units": info["unit"], "description": info["source"]}
        dtype = np.int32 if _is_int_field(f) else np.float64
        if plan.points is not None:
            k = plan.fields.index(f)
            coords[f] = ("point", np.array([p[k] for p in plan.points], dtype), cattrs)
        else:
            coords[f] = (f, np.array(plan.grid[f], dtype), cattrs)
    if plan.points is not None:
        coords["point"] = ("point", np.arange(plan.n, dtype=np.int32))
    failed = int(sum(1 for i in range(plan.n) if records[i]["error"]))
    return xr.Dataset(data, coords=coords, attrs={**attrs, "points": plan.n,
                                                   "points_failed": failed})


def _attrs(plan: _Plan, command: str, resumed: int) -> dict:
    from pecfin import __version__
    return {"title": "pecfin sweep", "pecfin_version": __version__,
            "base_config": plan.config.to_toml(), "base_config_name": plan.config.name,
            "sweep_mode": plan.mode, "formulation": plan.formulation,
            "duration": ("simulation.duration (swept)" if plan.duration_from_config else
                         "until steady (run_point)" if plan.duration is None else plan.duration),
            "command": command, "sweep_definition": _canon(plan.definition),
            "sweep_hash": plan.hash, "points_resumed": resumed, "created": _now()}


def _csv_bytes(ds) -> bytes:
    """One row per point: the swept fields, every variable."""
    import numpy as np
    fields = [f for f in ds.coords if f != "point"]
    vars_ = list(ds.data_vars)
    if "point" in ds.dims:
        cols = {"point": ds["point"].values}
        cols.update({f: ds[f].values for f in fields})
    else:
        grids = np.meshgrid(*[ds[d].values for d in ds.dims], indexing="ij") if ds.dims else []
        cols = {d: g.ravel() for d, g in zip(ds.dims, grids)}
    cols.update({v: ds[v].values.ravel() for v in vars_})
    n = int(np.prod([ds.sizes[d] for d in ds.dims], dtype=np.int64)) if ds.dims else 1

    def cell(x):
        if isinstance(x, (float, np.floating)):
            return "" if math.isnan(x) else repr(float(x))
        if isinstance(x, (np.integer,)):
            return str(int(x))
        return str(x)
    buf = io.StringIO()
    w = _csv.writer(buf, lineterminator="\n")
    w.writerow(list(cols))
    for i in range(n):
        w.writerow([cell(np.asarray(c).ravel()[i]) for c in cols.values()])
    return buf.getvalue().encode("utf-8")


def csv_path(out) -> Path:
    """The tidy CSV written next to ``out`` by ``csv=True``: same name, suffix .csv."""
    out = Path(out)
    return out.with_suffix(".csv") if out.suffix else Path(str(out) + ".csv")


def _save(ds, out: Path, csv: bool) -> None:
    _atomic_write(out, bytes(ds.to_netcdf(engine="scipy")))
    if csv:
        _atomic_write(csv_path(out), _csv_bytes(ds))


def _load_finished(out: Path, plan: _Plan):
    import xarray as xr
    try:
        with xr.open_dataset(out, engine="scipy") as f:
            ds = f.load()
    except Exception as exc:
        raise ConfigError("--resume", str(out), f"a sweep file written by pecfin ({exc})") from None
    if ds.attrs.get("sweep_hash") != plan.hash:
        try:
            diff = plan.differences(json.loads(ds.attrs.get("sweep_definition", "")))
        except ValueError:
            diff = []
        what = f" (it differs in: {', '.join(diff)})" if diff else ""
        raise ConfigError("--resume", str(out), "nothing to resume: there is no journal and this "
                          f"file holds a different sweep{what}; run without --resume to "
                          "overwrite it")
    return ds


# --- the sweep ---------------------------------------------------------------------------------

def sweep(config: Config, mode: str | None = None,
          grid: dict[str, Sequence[float]] | None = None,
          points: list[dict] | None = None, *, out=None, workers: int | None = None,
          scheduler=None, resume: bool = False, duration: float | None = None,
          formulation: str | None = None, progress: bool = True, csv: bool = False,
          command: str | None = None):
    """Run every point of a sweep and return the results as an :class:`xarray.Dataset`.

    ``grid`` maps dotted numeric fields to values (a full factorial: one dimension per field,
    in the given order); ``points`` is instead a list of ``{field: value}`` dicts (one
    ``point`` dimension, the fields as coordinates). ``mode`` defaults to the config's
    ``actuation.mode``, ``formulation`` to its ``simulation.formulation``.
    ``duration=None`` simulates each point until its metrics are steady
    (:func:`pecfin.studies.experiments.run_point`); a number runs for that many seconds.

    ``workers``: local processes (default: the number of cores; 1 runs in this process).
    ``scheduler``: a Dask scheduler address (``tcp://host:8786``), ``distributed.Client`` or
    cluster, instead of local processes. ``out``: the NetCDF file to write (with its journal
    ``out + '.journal.jsonl'`` while the sweep runs), ``csv`` also writes ``out`` with suffix
    ``.csv``; ``resume`` continues the sweep of that journal. ``progress`` shows a tqdm bar on
    stderr. ``command`` is stored in the attributes (the CLI passes its command line).

    Raises :class:`ConfigError` for an invalid sweep, :class:`SweepInterrupted` (a
    KeyboardInterrupt) on Ctrl-C/SIGTERM and :class:`SweepIncomplete` if points were lost
    to dying workers; failing points are recorded in ``error``, never raised.
    """
    plan = _Plan(config, mode, grid, points, duration, formulation)
    if command is None:
        command = "pecfin.studies.sweep.sweep() called from: " + shlex.join(sys.argv)
    if workers is not None:
        if isinstance(workers, bool) or not isinstance(workers, numbers.Integral) or workers < 1:
            raise ConfigError("workers", workers, "a whole number >= 1")
        workers = int(workers)
    out = Path(out) if out is not None else None
    if out is None and (resume or csv):
        raise ConfigError("resume" if resume else "csv", True, "needs out= (the file to write)")
    if out is not None:
        if not out.parent.is_dir():
            raise ConfigError("--out", str(out), "a file in an existing directory")
        if out.is_dir():
            raise ConfigError("--out", str(out), "a file name, not a directory")
        if csv and csv_path(out) == out:
            raise ConfigError("--out", str(out), "a name whose suffix is not .csv (the CSV goes "
                              "next to it)")

    dask = _Dask(scheduler) if scheduler is not None else None  # fails before any file is made
    try:
        return _run(plan, out, dask, workers, resume, progress, csv, command)
    finally:
        if dask is not None:
            dask.close()


def _run(plan, out, dask, workers, resume, progress, csv, command):
    journal, records, header, created = None, {}, None, False
    if out is not None:
        jpath = journal_path(out)
        if jpath.exists():
            if not resume:
                raise ConfigError("--out", str(out), f"{jpath} holds an unfinished sweep: add "
                                  "--resume (resume=True) to continue it, or delete the journal "
                                  "to start over")
            journal, header, records = _Journal.open(jpath, plan)
        elif resume and out.exists():
            ds = _load_finished(out, plan)
            ds.attrs["points_resumed"] = ds.attrs.get("points", plan.n)  # nothing ran now
            if csv:
                _atomic_write(csv_path(out), _csv_bytes(ds))
            return ds
        else:
            journal, created = _Journal.create(jpath, plan, command), True
    resumed = len(records)
    if header and header.get("pecfin_version"):
        from pecfin import __version__
        if header["pecfin_version"] != __version__:
            print(f"pecfin sweep: note: the journal was started by pecfin "
                  f"{header['pecfin_version']}, this is {__version__}; the results mix both",
                  file=sys.stderr)

    pending = [plan.task(i) for i in range(plan.n) if i not in records]
    lost: list[tuple[int, str]] = []
    bar, runner = None, None
    with _Signals() as sig:
        try:
            if pending:
                if dask is not None:
                    runner = dask
                else:
                    n_workers = min(workers or default_workers(), len(pending))
                    runner = _Serial() if n_workers == 1 else _Pool(n_workers)
            bar = _progress(progress, plan.n, resumed)
            failed = sum(1 for r in records.values() if r["error"])
            for task, rec in (runner.run(pending, plan.config) if runner else ()):
                with sig.critical():
                    if isinstance(rec, BaseException):  # the point never ran to its end
                        msg = f"{type(rec).__name__}: {rec}"
                        if journal is not None:  # left out: --resume runs it again
                            lost.append((task["i"], msg))
                            continue
                        rec = {"i": task["i"], "values": task["values"], "metrics": {},
                               "notes": "", "error": f"lost: {msg}", "wall_s": 0.0}
                    line = json.dumps(rec, separators=(",", ":")) + "\n"
                    if journal is not None:
                        journal.append(line)
                    records[task["i"]] = json.loads(line)  # as a resumed sweep will read it
                    failed += bool(rec["error"])
                    if bar is not None:
                        bar.update(1)
                        if failed:
                            bar.set_postfix(failed=failed, refresh=False)
            if runner is not None:
                runner.close()
        except BaseException as exc:
            sig.hold()  # no second interruption while cleaning up
            if runner is not None:
                runner.abort()
            if bar is not None:
                bar.close()
                bar = None
            done = len(records)
            if journal is not None:
                journal.close()
                if created and not done:  # nothing to resume from
                    journal.remove()
                    journal = None
            if not isinstance(exc, KeyboardInterrupt):
                raise
            if journal is not None:
                msg = (f"interrupted: {done} of {plan.n} points are saved in {journal.path}; "
                       "run the same sweep with --resume (resume=True) to continue")
            elif out is not None:
                msg = "interrupted before any point finished; nothing to resume"
            else:
                msg = f"interrupted after {done} of {plan.n} points (no out= file, nothing saved)"
            raise SweepInterrupted(msg, done, plan.n, journal.path if journal else None,
                                   sig.signum or signal.SIGINT) from None
        finally:
            if bar is not None:
                bar.close()
    if lost:
        journal.close()
        raise SweepIncomplete(f"{len(lost)} of {plan.n} points could not be run ({lost[0][1]}); "
                              f"the {len(records)} finished are saved in {journal.path}: run "
                              "again with --resume (resume=True) to retry the others",
                              [i for i, _ in lost], journal.path)

    ds = _dataset(plan, records, _attrs(plan, command, resumed))
    if out is not None:
        _save(ds, out, csv)
        journal.remove()
    return ds


def _progress(enabled: bool, total: int, initial: int):
    if not enabled:
        return None
    from tqdm import tqdm
    return tqdm(total=total, initial=initial, unit="pt", desc="sweep", file=sys.stderr,
                dynamic_ncols=True, mininterval=0.5, smoothing=0.05)


# --- command line ------------------------------------------------------------------------------

def add_cli_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the options of ``pecfin sweep`` (the CLI adds --preset/--config itself)."""
    parser.description = ("Run a full factorial grid over numeric config fields (--set, "
                          "repeatable) or a list of configurations (--points) and save every "
                          "metric as NetCDF. Interrupted sweeps continue with --resume.")
    parser.add_argument("--mode", choices=MODES, default=None,
                        help="experiment (default: the config's actuation.mode)")
    parser.add_argument("--set", action="append", default=[], dest="set", metavar="FIELD=SPEC",
                        help="a swept field: FIELD=START:STOP:COUNT, FIELD=START:STOP:COUNT:log "
                        "or FIELD=V1,V2,... with dotted names as in the TOML, e.g. "
                        "fins.bending_stiffness=7.8e-6:7.8e-4:9:log; one grid dimension each")
    parser.add_argument("--points", default=None, metavar="FILE.csv",
                        help="instead of --set: one configuration per row, columns = dotted fields")
    parser.add_argument("--out", required=True, metavar="FILE.nc",
                        help="the NetCDF file to write (its journal FILE.nc.journal.jsonl is "
                        "kept until the sweep is complete)")
    parser.add_argument("--csv", action="store_true",
                        help="also write a tidy CSV (one row per point) next to --out")
    parser.add_argument("--workers", default=None, metavar="N",
                        help="local worker processes (default: the number of cores)")
    parser.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT",
                        help="run on this Dask distributed scheduler (needs pecfin[dask])")
    parser.add_argument("--resume", action="store_true",
                        help="continue the interrupted sweep of --out from its journal")
    parser.add_argument("--duration", default=None, metavar="S",
                        help="fixed run length in s (default: simulate each point until steady)")
    parser.add_argument("--formulation", choices=FORMULATIONS, default=None,
                        help="dynamics formulation (default: the config's)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def _cli_number(text, option, kind):
    if text is None:
        return None
    try:
        x = kind(str(text).strip())
    except ValueError:
        x = None
    ok = x is not None and (x >= 1 if kind is int else (math.isfinite(x) and x > 0))
    if not ok:
        raise ConfigError(option, text, "a whole number >= 1" if kind is int else
                          "a number of seconds > 0")
    return x


def _command_line(args) -> str:
    """The command line of ``args`` (rebuilt from the parsed options, so that it is the same
    however the CLI was entered)."""
    parts = ["pecfin", "sweep"]
    if getattr(args, "config", None):
        parts += ["--config", str(args.config)]
    elif getattr(args, "preset", None):
        parts += ["--preset", str(args.preset)]
    if getattr(args, "mode", None):
        parts += ["--mode", args.mode]
    for text in getattr(args, "set", None) or []:
        parts += ["--set", text]
    for opt in ("points", "workers", "scheduler", "duration", "formulation", "out"):
        value = getattr(args, opt, None)
        if value is not None:
            parts += [f"--{opt}", str(value)]
    for flag in ("csv", "resume", "no_progress"):
        if getattr(args, flag, False):
            parts.append("--" + flag.replace("_", "-"))
    return shlex.join(parts)


def _resume_hint(command: str) -> str:
    return command if "--resume" in shlex.split(command) else command + " --resume"


def summary(ds, elapsed: float | None = None, out=None, csv: bool = False) -> str:
    """A few lines on a finished sweep: points, failures (by message), missing metrics."""
    import numpy as np
    n = int(ds.attrs.get("points", ds["error"].size))
    err = np.asarray(ds["error"].values, dtype=object).ravel()
    failed = [e for e in err if e]
    resumed = int(ds.attrs.get("points_resumed", 0))
    head = f"pecfin sweep: {n} points"
    if elapsed is not None:
        head += f" in {elapsed:.1f} s"
    if resumed:
        head += f" ({resumed} done before, {n - resumed} computed now)"
    head += f", {len(failed)} failed"
    if out is not None:
        head += f" -> {out}" + (f", {csv_path(out)}" if csv else "")
    lines = [head]
    counts: dict[str, int] = {}
    for e in failed:
        counts[e] = counts.get(e, 0) + 1
    for e, c in sorted(counts.items(), key=lambda kv: -kv[1])[:5]:
        lines.append(f"  {c} x {e if len(e) <= 160 else e[:157] + '...'}")
    if len(counts) > 5:
        lines.append(f"  ... and {len(counts) - 5} other errors (see the error variable)")
    ok = np.array([not e for e in err])
    for v in ds.data_vars:
        if v in RESERVED:
            continue
        vals = np.asarray(ds[v].values, float).ravel()
        missing = int(np.sum(np.isnan(vals) & ok))
        have = int(np.sum(~np.isnan(vals)))
        lines.append(f"  {v}: {have} values" + (f", {missing} not steady or not reached"
                                                 if missing else ""))
    return "\n".join(lines)


def cli_main(args, config: Config) -> int:
    """``pecfin sweep``: run, print the summary, return the exit code (0 when every point
    ran, whether it succeeded or failed; 1 if points were lost; 130 on Ctrl-C)."""
    sets = list(getattr(args, "set", None) or [])
    grid = {}
    for text in sets:
        name, values = parse_set(text)
        if name in grid:
            raise ConfigError("--set", text, f"{name} is set twice")
        grid[name] = values
    pts = None
    if getattr(args, "points", None):
        if grid:
            raise ConfigError("--points", args.points, "either --points or --set, not both")
        pts = read_points(args.points)
    workers = _cli_number(getattr(args, "workers", None), "--workers", int)
    duration = _cli_number(getattr(args, "duration", None), "--duration", float)
    command = _command_line(args)
    start = time.perf_counter()
    try:
        ds = sweep(config, args.mode, None if pts is not None else grid, pts, out=args.out,
                   workers=workers, scheduler=args.scheduler, resume=args.resume,
                   duration=duration, formulation=args.formulation,
                   progress=not getattr(args, "no_progress", False), csv=args.csv,
                   command=command)
    except SweepInterrupted as exc:
        if exc.journal is not None:
            print(f"pecfin: sweep interrupted, {exc.done} of {exc.total} points saved in "
                  f"{exc.journal}; to continue run: {_resume_hint(command)}", file=sys.stderr)
        else:
            print(f"pecfin: {exc}", file=sys.stderr)
        return exc.exit_code
    except SweepIncomplete as exc:
        print(f"pecfin: error: {exc}", file=sys.stderr)
        return 1
    print(summary(ds, time.perf_counter() - start, args.out, args.csv))
    return 0
