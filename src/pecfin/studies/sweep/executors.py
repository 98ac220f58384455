"""Where the points of a sweep run: one record per point (:func:`run_task`), in this process,
in worker processes or on a Dask cluster, and the signal handling that lets Ctrl-C and
SIGTERM stop a sweep between journal writes."""
from __future__ import annotations

import contextlib
import numbers
import os
import signal
import threading
import time
import uuid

from pecfin.errors import ConfigError, PecfinError
from pecfin.model.config import Config

#: test and diagnostic hook: if set, every point appends its index to this file when it starts
RUNLOG_ENV = "PECFIN_SWEEP_RUNLOG"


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


def default_workers() -> int:
    """Cores available to this process."""
    if hasattr(os, "process_cpu_count"):
        n = os.process_cpu_count()
    elif hasattr(os, "sched_getaffinity"):
        n = len(os.sched_getaffinity(0))
    else:
        n = os.cpu_count()
    return max(1, n or 1)


class Serial:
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


class Pool:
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


class Dask:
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


class Signals:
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

