"""Resumable runs: a Radau run as a Python object that advances in chunks.

:class:`Integrator` (one problem; B problems advanced in parallel threads:
:class:`~pecfin.solve.radau.batch_integrator.BatchIntegrator`) owns a run's workspace (:mod:`~pecfin.solve.radau.workspace`) and call the
compiled core (:func:`~pecfin.solve.radau.core.radau5_advance`) for a bounded number of
steps at a time. Between two calls Python runs (signal handlers: Ctrl-C raises
KeyboardInterrupt there; progress bars; wall-time budgets), and the run continues exactly
where it stopped: step size, Jacobian, LU factors, the step-size controller's history and
the collocation polynomial are all kept, so any chunking gives bitwise the results of
:func:`~pecfin.solve.radau.solve`. The same object is what a stepping simulator needs
(:meth:`Integrator.advance_watching` then :meth:`Integrator.state_at` for the state at a
control time, :mod:`~pecfin.solve.radau.watch`)::

    run = Integrator(rhs, t0, y0, t_out, p, rtol, atol, 0.0, max_steps, t_stops, struct)
    while run.running:
        run.advance(n_steps=5000)           # ~0.1 s; returns to Python
    status, y_out, stats, t_last, y_last = run.result()

A caller that starts many short runs on an rhs that does not raise (pecfin's, in
:mod:`pecfin.solve.batch`) passes :func:`resolved_rhs` of it: each kernel call then costs
~5 us instead of the ~35 us numba spends typing and looking up a jit function argument.
"""
import numpy as np
from numba.core.dispatcher import Dispatcher

from pecfin.solve.radau.checks import check_stops, single_args
from pecfin.solve.radau.control import resume_run
from pecfin.solve.radau.core import RHS_SIGNATURE, RHS_TYPE, radau5_advance, radau5_start

try:        # the lookup numba itself does on every call with an @njit rhs
    from numba.experimental.function_type import _get_wrapper_address
except ImportError:     # pragma: no cover - another numba: the rhs is passed as it is
    _get_wrapper_address = None
from pecfin.solve.radau.watch import UNLIMITED, dense_state, state_at, watched_advance
from pecfin.solve.radau.workspace import (F_H, F_HOLD, F_T, I_STATUS, N_STATS, RUNNING,
                                          STOPPED, V_Y, allocate)


# --- the rhs, resolved once --------------------------------------------------------------------
class ResolvedRhs:
    """An ``@njit`` rhs with its compiled entry point looked up once (:func:`resolved_rhs`).

    Passed to a kernel in place of the rhs, it saves the ~30 us that numba spends on every call
    with a jit function as an argument (typing it, finding its compiled overload and its two
    addresses): numba reads its type from ``_numba_type_`` and its address from
    ``__wrapper_address__`` (numba's wrapper-address protocol), ~4 us in all. The kernel then
    calls the rhs through numba's C wrapper of the same compiled function: bitwise the same
    results, at the same speed; but an exception raised in the rhs cannot travel through that
    wrapper (it is printed and the run reads a null array). So this is only for an rhs that
    does not raise on the arguments it gets: pecfin's own (``error_model="numpy"``; it raises
    only if an array allocation fails, for a parameter array not built by
    :class:`pecfin.model.build.Model`). Called from Python it is the rhs.

    Parameters
    ----------
    rhs : ``@njit`` function
        The rhs.
    address : int
        Its compiled C wrapper's address for ``RHS_SIGNATURE``.
    """
    _numba_type_ = RHS_TYPE

    def __init__(self, rhs, address):
        self.rhs = rhs
        self._address = address

    def __wrapper_address__(self):
        return self._address

    def signature(self):
        return RHS_SIGNATURE

    def __call__(self, t, y, p):
        return self.rhs(t, y, p)


_RESOLVED: dict = {}


def resolved_rhs(rhs):
    """``rhs`` as a :class:`ResolvedRhs` (one per rhs and process; its compiled overload for
    ``RHS_SIGNATURE`` compiled or loaded on the first call), or ``rhs`` itself where it is
    not a numba dispatcher (``NUMBA_DISABLE_JIT=1``) or already resolved. Only for an rhs that
    cannot raise (see :class:`ResolvedRhs`).

    Parameters
    ----------
    rhs : ``@njit`` function
        ``rhs(t, y, p) -> float64[n]``, as :func:`~pecfin.solve.radau.solve` takes it.

    Returns
    -------
    ResolvedRhs, or ``rhs``
    """
    if _get_wrapper_address is None or not isinstance(rhs, Dispatcher):
        return rhs
    got = _RESOLVED.get(rhs)
    if got is None:
        got = _RESOLVED[rhs] = ResolvedRhs(rhs, _get_wrapper_address(rhs, RHS_SIGNATURE))
    return got


class Integrator:
    """One run of :func:`~pecfin.solve.radau.solve` (same arguments) that advances on request.

    The constructor checks the arguments, allocates the workspace and sets the run up (the
    outputs at t0 and f(t0, y0)); :meth:`advance` continues it. ``y_out`` (NaN where not
    reached yet) and ``stats`` fill as it goes. ``rhs`` may be a :class:`ResolvedRhs`
    (:func:`resolved_rhs`: cheaper kernel calls for an rhs that does not raise).
    """

    def __init__(self, rhs, t0, y0, t_out, p, rtol, atol, h0, max_steps, t_stops=None,
                 struct=None):
        (t0, y0, t_out, p, rtol, atolv, h0, max_steps, stops, struct) = single_args(
            t0, y0, t_out, p, rtol, atol, h0, max_steps, t_stops, struct)
        self.rhs = rhs
        self.t_out = t_out
        self.y_out = np.full((t_out.shape[0], y0.shape[0]), np.nan)
        self.stats = np.zeros(N_STATS, dtype=np.int64)
        self.ws = allocate(y0.shape[0], struct)
        self._fixed = (p, max_steps, stops, struct)
        # the tolerances kept apart from the workspace, which a restart interrupted half-way
        # (Ctrl-C) may leave zeroed: the next restart still has them
        self._tol = (rtol, atolv.copy())
        radau5_start(rhs, t0, y0, t_out, p, rtol, atolv, h0, stops, struct, *self.ws,
                     self.y_out, self.stats)

    @property
    def p(self):
        """The parameter array the run reads (not a copy): a stepping simulator edits it in place
        at the current time and then calls :meth:`resume`."""
        return self._fixed[0]

    def resume(self, t_stops=None):
        """Continue after the problem changed at the current time :attr:`t` (``p`` edited in
        place, the stops ahead replaced by ``t_stops`` if given): f(t, y) and the next step
        boundary are recomputed; step size, Jacobian and LU factors are kept (the Jacobian is
        refreshed by the usual Newton-rate test if it no longer fits).

        Parameters
        ----------
        t_stops : array, optional
            The step boundaries from now on (sorted here).
        """
        p, max_steps, stops, struct = self._fixed
        if t_stops is not None:
            stops = check_stops(t_stops)
            self._fixed = (p, max_steps, stops, struct)
        resume_run(self.rhs, p, stops, self.ws[0], self.ws[1], self.ws[2])

    def restart(self, t0, y0, t_out, t_stops=None):
        """Start a new run from (t0, y0) with the output times ``t_out`` in the same workspace
        (as a new :class:`Integrator` with the same rhs, p, tolerances and structure).

        Parameters
        ----------
        t0 : float
        y0 : array
        t_out : array
            Output times, as the constructor's.
        t_stops : array, optional
        """
        p, max_steps, _, struct = self._fixed
        rtol, atol = self._tol[0], self._tol[1].copy()
        (t0, y0, t_out, _, rtol, atolv, h0, max_steps, stops, struct) = single_args(
            t0, y0, t_out, p, rtol, atol, 0.0, max_steps, t_stops, struct)
        self.t_out = t_out
        if self.y_out.shape != (t_out.shape[0], y0.shape[0]):
            self.y_out = np.empty((t_out.shape[0], y0.shape[0]))
        self.y_out[...] = np.nan
        self.stats[...] = 0
        for a in self.ws:
            a[...] = 0
        self._fixed = (p, max_steps, stops, struct)
        radau5_start(self.rhs, t0, y0, t_out, p, rtol, atolv, h0, stops, struct, *self.ws,
                     self.y_out, self.stats)

    def kernel_args(self):
        """(t_out, p, max_steps, t_stops, struct, *workspace, y_out, stats): the arguments of
        :func:`~pecfin.solve.radau.core.radau5_advance` after ``rhs``, for a compiled caller
        that advances this run itself."""
        return (self.t_out, *self._fixed, *self.ws, self.y_out, self.stats)

    def advance_watching(self, t_until, target, dt):
        """Advance while t < ``t_until`` (no step limit), writing the states at the control
        times target + k dt (k = 0, 1, ...) into the output slots t_out[1:-1] as the run
        passes them, if it is short of ``target`` (:mod:`~pecfin.solve.radau.watch`). Returns
        :attr:`status`. One cached kernel serves every rhs
        (:func:`~pecfin.solve.radau.watch.watched_advance`); with a :class:`ResolvedRhs` a
        call costs a few microseconds.

        Parameters
        ----------
        t_until, target, dt : float
            Where to stop [s], the next control time [s] and the control interval [s].
        """
        return watched_advance()(self.rhs, t_until, target, dt, self.t_out, *self._fixed,
                                 *self.ws, self.y_out, self.stats)

    def state_at(self, t, out, limits):
        """The state at t into ``out`` (the run's state, the output row written at t, or the
        last step's dense output: bitwise :func:`~pecfin.solve.radau.solve`'s outputs), checked
        against ``limits`` = (a0, a1, u_at, v_at, speed, fold). Returns 0, or 1 non-finite,
        2 faster than speed, 3 an angle in a0:a1 at or beyond fold.

        Parameters
        ----------
        t : float
        out : array
        limits : tuple
        """
        return state_at(t, self.ws[0], self.ws[2], self.t_out, self.y_out, out, *limits)

    def snapshot(self):
        """A copy of everything the run carries (workspace, counters, stops): :meth:`restore`
        continues from it bitwise."""
        return (tuple(a.copy() for a in self.ws), self.stats.copy(), self._fixed[2].copy(),
                self.t_out.copy(), self.y_out.copy())

    def restore(self, snap):
        """Return the run to a :meth:`snapshot` (of this integrator).

        Parameters
        ----------
        snap : tuple
        """
        ws, stats, stops, t_out, y_out = snap
        for a, b in zip(self.ws, ws):
            np.copyto(a, b)
        np.copyto(self.stats, stats)
        p, max_steps, _, struct = self._fixed
        self._fixed = (p, max_steps, stops.copy(), struct)
        if self.t_out.shape == t_out.shape:
            np.copyto(self.t_out, t_out)
        else:
            self.t_out = t_out.copy()
        if self.y_out.shape == y_out.shape:
            np.copyto(self.y_out, y_out)
        else:
            self.y_out = y_out.copy()

    def advance(self, n_steps=None, t_until=None):
        """Step on for at most ``n_steps`` attempted steps (accepted or rejected) and only
        while t < ``t_until`` (None: no limit; the run always ends at t_out[-1]). The last
        step may pass ``t_until``: steps are not shortened for it (see :meth:`dense`).
        Returns :attr:`status`."""
        p, max_steps, stops, struct = self._fixed
        n = UNLIMITED if n_steps is None else int(n_steps)
        tu = np.inf if t_until is None else float(t_until)
        return radau5_advance(self.rhs, self.t_out, p, max_steps, stops, struct, *self.ws,
                              self.y_out, self.stats, n, tu)

    @property
    def status(self):
        """RUNNING (-1) while the run can continue, then its status code (see ``solve``)."""
        return int(self.ws[1][I_STATUS])

    @property
    def running(self):
        return self.status == RUNNING

    @property
    def t(self):
        """Time of the last accepted step (the failure time if the run failed)."""
        return float(self.ws[0][F_T])

    @property
    def y(self):
        """The state at :attr:`t` (a copy)."""
        return self.ws[2][V_Y].copy()

    @property
    def h(self):
        """The step size the next step will try."""
        return float(self.ws[0][F_H])

    def stop(self) -> None:
        """End the run here if it is unfinished (status STOPPED; a wall-time budget, say): its
        outputs so far stay."""
        if self.ws[1][I_STATUS] == RUNNING:
            self.ws[1][I_STATUS] = STOPPED

    def dense(self, t):
        """The state at t within the last accepted step [t - hold, t] from its collocation
        polynomial (what :func:`~pecfin.solve.radau.solve` writes into y_out)."""
        fw, vec = self.ws[0], self.ws[2]
        s = (t - fw[F_T]) / fw[F_HOLD]
        if not -1.0 - 1e-12 <= s <= 0.0:
            raise ValueError(f"t = {t} is outside the last step [{fw[F_T] - fw[F_HOLD]}, "
                             f"{fw[F_T]}]")
        out = np.empty(vec.shape[1])
        dense_state(float(t), fw, vec, out)
        return out

    def result(self):
        """(status, y_out, stats, t_last, y_last) as :func:`~pecfin.solve.radau.solve`."""
        return self.status, self.y_out, self.stats, self.t, self.y


# --- chunk size ----------------------------------------------------------------------------
#: wall time a chunk should take [s]: short enough for Ctrl-C to act within a second, long
#: enough that returning to Python costs nothing measurable
CHUNK_WALL = 0.1
#: the first chunk's steps are FIRST_CHUNK_WORK / n**2 (n states), clipped to FIRST_CHUNK_RANGE:
#: a step costs ~0.02-0.15 us x n**2 on pecfin's models (13 us at n = 22, 9 ms with 64 fin
#: segments), so the first chunk takes ~0.02-0.15 s, before the cost is measured
FIRST_CHUNK_WORK = 1e6
FIRST_CHUNK_RANGE = (10, 5000)


def first_chunk(n):
    """Steps of a run's first chunk for n states (see FIRST_CHUNK_WORK)."""
    lo, hi = FIRST_CHUNK_RANGE
    return int(min(hi, max(lo, FIRST_CHUNK_WORK / max(n, 1) ** 2)))


def next_chunk(steps, wall, target=CHUNK_WALL):
    """Steps for the next chunk, from the last one's ``steps`` attempted steps in ``wall``
    seconds: ``target`` seconds at that rate (1 to 10 million)."""
    return int(min(10_000_000, max(1, target * steps / max(wall, 1e-9))))
