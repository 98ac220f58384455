"""Ctrl-C stops a long run within about a second, cleanly (real subprocesses, real SIGINT).

The compiled integrator returns to Python every ~0.1 s (pecfin.solve.radau.integrator), and
Python runs its SIGINT handler then: a single simulation and a batch must both exit soon after
the signal, with exit code 130 and no traceback. Each test waits for a marker that the long
integration is under way (compilation done), signals, and times the exit. The limits are
seconds on an idle machine scaled by a reference measured around the signal
(:class:`support.Limit`), so a loaded machine does not break them and a regression does.
"""
import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest

from support import PECFIN, ROOT, Limit, slowdown, subprocess_env

ENV = subprocess_env()
#: seconds from SIGINT to exit allowed on an idle machine (chunks take ~0.1 s; the rest is
#: interpreter shutdown), scaled by support.Limit
EXIT_WITHIN = 1.5

pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals")


def _interrupt_after(cmd, marker, timeout=120.0, wait=0.3, cwd=ROOT):
    """Start cmd, wait for ``marker`` on its stderr (None: no marker), then ``wait`` seconds
    (times the machine's measured slowdown: a loaded machine starts and loads slower),
    send SIGINT, check the exit came within EXIT_WITHIN (scaled, :class:`support.Limit`); return
    (seconds from the signal to exit, exit code, stderr)."""
    limit = Limit(EXIT_WITHIN)          # its reference is measured now and after the exit
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=ENV,
                            cwd=cwd)
    err = b""
    deadline = time.monotonic() + timeout
    try:
        while marker is not None and marker not in err:
            chunk = os.read(proc.stderr.fileno(), 4096)
            if not chunk or time.monotonic() > deadline:
                pytest.fail(f"no marker {marker!r} (exit {proc.poll()}): {err.decode()}")
            err += chunk
        time.sleep(wait * slowdown(limit.before))   # well inside the computation (or the load)
        assert proc.poll() is None, "the run ended before the signal"
        sent = time.monotonic()
        proc.send_signal(signal.SIGINT)
        _, rest = proc.communicate(timeout=30)
        elapsed = time.monotonic() - sent
        limit.check(elapsed, "exit after SIGINT")
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    return elapsed, proc.returncode, (err + rest).decode(errors="replace")


def test_sigint_stops_a_long_simulation_with_exit_130():
    # 40,000 s of swimming take ~10 s; its progress bar ("simulating") says it has started
    elapsed, code, err = _interrupt_after(
        [*PECFIN, "simulate", "--duration", "40000", "--output-rate",
         "1", "--json"], b"simulating")
    assert code == 130, err
    assert "interrupted" in err and "Traceback" not in err, err
    print(f"exit {elapsed:.3f} s after SIGINT")


BATCH_SCRIPT = textwrap.dedent("""
    import sys
    import pecfin
    cfgs = [pecfin.preset("aim2013").replace({"actuation.frequency": f}) for f in (1.0, 1.5)]
    pecfin.run_batch(cfgs, duration=2.0, until_steady=False)     # compile / load the kernels
    print("batch running", file=sys.stderr, flush=True)
    try:
        pecfin.run_batch(cfgs * 2, duration=20000.0, until_steady=False)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        sys.exit(130)
    sys.exit(0)
""")


def test_sigint_stops_a_long_batch():
    elapsed, code, err = _interrupt_after([sys.executable, "-c", BATCH_SCRIPT],
                                          b"batch running")
    assert code == 130, err
    assert "interrupted" in err and "Traceback" not in err, err
    print(f"exit {elapsed:.3f} s after SIGINT")


def test_sigint_stops_reproduce_and_keeps_the_finished_points(tmp_path):
    # the first row of the grid on the progress bar (" 1/"): the main grid has finished
    out = tmp_path / "rep"
    elapsed, code, err = _interrupt_after(
        [*PECFIN, "reproduce", "--frequencies", "0.5,1,1.5,2",
         "--out", str(out)], b" 1/", wait=0.1)
    assert code == 130, err
    assert "interrupted" in err and "Traceback" not in err, err
    kept = (out / "results.partial.csv").read_text().splitlines()
    assert kept[0].startswith("mode,frequency_hz") and len(kept) >= 2, kept
    assert not (out / "results.csv").exists()      # a partial grid is never the result
    print(f"exit {elapsed:.3f} s after SIGINT, {len(kept) - 1} points kept")


def test_sigint_stops_fit(tmp_path):
    # fit reports each model evaluation on stderr: signal after the first, mid-fit
    elapsed, code, err = _interrupt_after(
        [*PECFIN, "fit", "--data",
         os.path.join(ROOT, "examples", "data", "synthetic_tank.csv"), "--out",
         str(tmp_path / "fit")], b"evaluation 1", wait=0.3, cwd=tmp_path)
    assert code == 130, err
    assert "interrupted" in err and "Traceback" not in err, err
    print(f"exit {elapsed:.3f} s after SIGINT")


def test_run_batch_interrupted_keeps_the_finished_configurations(monkeypatch):
    import pecfin
    from pecfin.analysis import points
    from pecfin.errors import Interrupted
    real, calls = points._run_group, []

    def second_group_interrupted(*args):     # Ctrl-C while the second chunk runs
        calls.append(1)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real(*args)
    monkeypatch.setattr(points, "_run_group", second_group_interrupted)
    cfgs = [pecfin.preset("aim2013").replace({"actuation.frequency": f}) for f in (1.0, 1.5, 2.0)]
    with pytest.raises(Interrupted) as info:
        pecfin.run_batch(cfgs, duration=3.0, until_steady=False, chunk=2)
    partial = info.value.partial
    assert [m is not None for m in partial] == [True, True, False]
    assert all("error" not in m and "notes" in m for m in partial[:2])
    assert isinstance(info.value, KeyboardInterrupt)     # still stops code that expects Ctrl-C


# --- runs that crawl: progress, a wall-time budget, Ctrl-C ----------------------------------
#: simulated time of the crawling runs [s]
CRAWL = 60.0


def _stiff_config():
    """64 stiff fin segments: ~1 ms a step, a 60 s run in ~20 s (CRAWL: the runs below end
    long before it)."""
    import pecfin
    return pecfin.preset("aim2013").replace({"fins.segments": 64,
                                              "fins.bending_stiffness": 1e6})


def test_max_wall_stops_a_crawling_run_naming_why(capsys):
    import pecfin
    cfg = _stiff_config()
    pecfin.simulate(cfg, duration=1e-3)              # compile / load first
    limit = Limit(EXIT_WITHIN)
    start = time.monotonic()
    with pytest.raises(pecfin.SimulationError) as info:
        pecfin.simulate(cfg, duration=CRAWL, max_wall=1.0)
    limit.check(time.monotonic() - start - 1.0, "stop after max_wall = 1 s")
    msg = str(info.value)
    assert "max_wall = 1 s" in msg and "step size" in msg and "ms per step" in msg
    assert "the whole run would take about" in msg
    assert 0.0 < info.value.t < CRAWL and "max_wall" in info.value.cause
    err = capsys.readouterr().err
    assert "simulating" in err and "total ~" in err       # progress, with the predicted total
    with pytest.raises(pecfin.ConfigError):
        pecfin.simulate(duration=1.0, max_wall=0.0)


def test_short_run_shows_no_progress(capsys):
    import pecfin
    pecfin.simulate(duration=5.0, max_wall=60.0)
    assert capsys.readouterr().err == ""


def test_sigint_stops_a_crawling_run():
    import threading
    import pecfin
    cfg = _stiff_config()
    pecfin.simulate(cfg, duration=1e-3)
    timer = threading.Timer(0.5, os.kill, (os.getpid(), signal.SIGINT))
    limit = Limit(EXIT_WITHIN)
    start = time.monotonic()
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            pecfin.simulate(cfg, duration=CRAWL)
    finally:
        timer.cancel()
    limit.check(time.monotonic() - start - 0.5, "stop after SIGINT")


def test_batch_and_sweep_points_have_a_default_wall_budget():
    import pecfin
    assert pecfin.Config().simulation.point_max_wall > 0         # on unless changed
    stalled = _stiff_config().replace({"simulation.point_max_wall": 0.3})
    good = pecfin.preset("aim2013")
    pecfin.run_batch([stalled], duration=1e-3, until_steady=False)    # compile / load first
    limit = Limit(10.0)        # the stalled point's 0.3 s and the good point's run
    start = time.monotonic()
    out = pecfin.run_batch([stalled, good], duration=CRAWL, until_steady=False)
    took = time.monotonic() - start
    assert "simulation.point_max_wall = 0.3 s used up" in out[0]["error"]
    assert "step size" in out[0]["error"] and "ms per step" in out[0]["error"]
    assert "error" not in out[1] and "notes" in out[1]                 # the others go on
    limit.check(took, "the batch with a stalled point")
    with pytest.raises(pecfin.SimulationError, match=r"point_max_wall = 0.3 s \(the whole"):
        pecfin.run_point(stalled, "forward", 1.5)


def test_sigint_while_loading_is_a_clean_exit():
    # loading the model takes ~1 s (numba, the cached kernels; ~30 s on a cold cache). The
    # command line loads it for a command that runs one (``presets``, used here before,
    # loads nothing any more: import pecfin has no side effects); 0.3 s in, it is loading
    elapsed, code, err = _interrupt_after(
        [*PECFIN, "simulate", "--duration", "40000", "--output-rate",
         "1", "--json"], None, wait=0.3)
    assert code == 130 and "Traceback" not in err and "interrupted" in err, (code, err)


def test_an_error_raised_in_place_of_ctrl_c_is_an_interrupt():
    # numba, when Ctrl-C lands while it loads a kernel from its cache, raises SystemError
    # "... returned a result with an exception set" caused by the KeyboardInterrupt
    from pecfin.app.cli import _interrupted
    try:
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt as ctrl_c:
            raise SystemError("returned a result with an exception set") from ctrl_c
    except SystemError as exc:
        assert _interrupted(exc)
    assert not _interrupted(ValueError("a real error"))


def test_ctrl_c_dropped_in_a_ctypes_callback_still_interrupts_the_load():
    """numba's code cache calls back into Python through ctypes while the model loads; a
    Ctrl-C landing there is not propagated by ctypes (Python prints it and goes on). The
    command line's load keeps it and raises it when the load returns, without printing a
    traceback (the guard moved from the package root, whose import does nothing now, to
    pecfin.app.cli)."""
    import ctypes
    import io
    import contextlib
    from pecfin.app.cli import _LoadInterrupt

    @ctypes.CFUNCTYPE(None)
    def callback():
        raise KeyboardInterrupt

    before = sys.unraisablehook
    guard = _LoadInterrupt()
    err = io.StringIO()
    try:
        with contextlib.redirect_stderr(err):
            callback()                          # the interrupt is dropped here, as in numba
    finally:
        with pytest.raises(KeyboardInterrupt):
            guard.restore()
    assert "Traceback" not in err.getvalue()
    assert sys.unraisablehook is before                 # the hook is the caller's again


def test_the_command_line_restores_the_unraisable_hook():
    """main() installs the guard for the load only: afterwards the hook is the caller's."""
    import contextlib
    import io
    from pecfin.app.cli import main
    before = sys.unraisablehook
    with contextlib.redirect_stdout(io.StringIO()):
        assert main(["presets"]) == 0
    assert sys.unraisablehook is before


def test_ctrl_c_during_the_libraries_import_is_held_until_they_are_in(tmp_path, monkeypatch):
    """A Ctrl-C that lands while numpy imports broke numpy for the process (ImportError and a
    traceback instead of exit 130): the command line holds it until the import is done, then
    raises it; the module is whole, and the handler is the default one again."""
    from pecfin.app.cli import _import_holding_interrupt
    (tmp_path / "pecfin_test_slow_import.py").write_text(
        "import os, signal, time\nos.kill(os.getpid(), signal.SIGINT)\ntime.sleep(0.05)\n"
        "WHOLE = True\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        with pytest.raises(KeyboardInterrupt):
            _import_holding_interrupt("pecfin_test_slow_import")
        assert sys.modules.pop("pecfin_test_slow_import").WHOLE
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
        # an ignored SIGINT (a background job) stays ignored: nothing is raised
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        _import_holding_interrupt("pecfin_test_slow_import")
        assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
    finally:
        signal.signal(signal.SIGINT, previous)
        sys.modules.pop("pecfin_test_slow_import", None)
