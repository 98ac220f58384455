"""Resumable runs: a Radau run as a Python object that advances in chunks.

:class:`Integrator` (one problem) and :class:`BatchIntegrator` (B problems, advanced in
parallel threads) own a run's workspace (:mod:`~pecfin.solve.radau.workspace`) and call the
compiled core (:func:`~pecfin.solve.radau.core.radau5_advance`) for a bounded number of
steps at a time. Between two calls Python runs (signal handlers: Ctrl-C raises
KeyboardInterrupt there; progress bars; wall-time budgets), and the run continues exactly
where it stopped: step size, Jacobian, LU factors, the step-size controller's history and
the collocation polynomial are all kept, so any chunking gives bitwise the results of
:func:`~pecfin.solve.radau.solve`. The same object is what a stepping simulator needs
(``advance(t_until=t)`` then :meth:`Integrator.dense` for the state at t)::

    run = Integrator(rhs, t0, y0, t_out, p, rtol, atol, 0.0, max_steps, t_stops, struct)
    while run.running:
        run.advance(n_steps=5000)           # ~0.1 s; returns to Python
    status, y_out, stats, t_last, y_last = run.result()
"""
import numpy as np
from numba import njit, prange, types

from pecfin._jit import Compilation

from pecfin.solve.radau.checks import batch_args, single_args
from pecfin.solve.radau.core import (RHS_TYPE, collocation_increment, radau5_advance,
                                     radau5_start)
from pecfin.solve.radau.workspace import (F_H, F_HOLD, F_T, I_STATUS, RUNNING, STOPPED, V_CONT1,
                                          V_CONT2, V_CONT3, V_Y, allocate)

#: n_steps meaning "no limit"
UNLIMITED = np.iinfo(np.int64).max


class Integrator:
    """One run of :func:`~pecfin.solve.radau.solve` (same arguments) that advances on request.

    The constructor checks the arguments, allocates the workspace and sets the run up (the
    outputs at t0 and f(t0, y0)); :meth:`advance` continues it. ``y_out`` (NaN where not
    reached yet) and ``stats`` fill as it goes.
    """

    def __init__(self, rhs, t0, y0, t_out, p, rtol, atol, h0, max_steps, t_stops=None,
                 struct=None):
        (t0, y0, t_out, p, rtol, atolv, h0, max_steps, stops, struct) = single_args(
            t0, y0, t_out, p, rtol, atol, h0, max_steps, t_stops, struct)
        self.rhs = rhs
        self.t_out = t_out
        self.y_out = np.full((t_out.shape[0], y0.shape[0]), np.nan)
        self.stats = np.zeros(5, dtype=np.int64)
        self.ws = allocate(y0.shape[0], struct)
        self._fixed = (p, max_steps, stops, struct)
        radau5_start(rhs, t0, y0, t_out, p, rtol, atolv, h0, stops, struct, *self.ws,
                     self.y_out, self.stats)

    def advance(self, n_steps=None, t_until=None):
        """Step on for at most ``n_steps`` attempted steps (accepted or rejected) and only
        while t < ``t_until`` (None: no limit; the run always ends at t_out[-1]). The last
        step may pass ``t_until``: steps are not shortened for it (see :meth:`dense`).
        Returns :attr:`status`."""
        p, max_steps, stops, struct = self._fixed
        return radau5_advance(self.rhs, self.t_out, p, max_steps, stops, struct, *self.ws,
                              self.y_out, self.stats,
                              UNLIMITED if n_steps is None else int(n_steps),
                              np.inf if t_until is None else float(t_until))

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

    def dense(self, t):
        """The state at t within the last accepted step [t - hold, t] from its collocation
        polynomial (what :func:`~pecfin.solve.radau.solve` writes into y_out)."""
        fw, vec = self.ws[0], self.ws[2]
        s = (t - fw[F_T]) / fw[F_HOLD]
        if not -1.0 - 1e-12 <= s <= 0.0:
            raise ValueError(f"t = {t} is outside the last step [{fw[F_T] - fw[F_HOLD]}, "
                             f"{fw[F_T]}]")
        return vec[V_Y] + collocation_increment.py_func(s, vec[V_CONT1], vec[V_CONT2], vec[V_CONT3])

    def result(self):
        """(status, y_out, stats, t_last, y_last) as :func:`~pecfin.solve.radau.solve`."""
        return self.status, self.y_out, self.stats, self.t, self.y


# --- many problems -----------------------------------------------------------------------------
def _batch_start_py(rhs, t0, y0, t_out, n_out, p, rtol, atol, h0, t_stops, n_stops, struct,
                    fw, iw, vec, jac, e1, eq1, e2, eq2, piv, qpiv, y_out, stats):
    for b in range(y0.shape[0]):
        radau5_start(rhs, t0[b], y0[b], t_out[b, :n_out[b]], p[b], rtol, atol, h0,
                     t_stops[b, :n_stops[b]], struct, fw[b], iw[b], vec[b], jac[b], e1[b],
                     eq1[b], e2[b], eq2[b], piv[b], qpiv[b], y_out[b, :n_out[b]], stats[b])


def _batch_advance_py(rhs, t_out, n_out, p, max_steps, t_stops, n_stops, struct,
                      fw, iw, vec, jac, e1, eq1, e2, eq2, piv, qpiv, y_out, stats, n_steps):
    nb = fw.shape[0]
    for b in prange(nb):
        if iw[b, I_STATUS] == RUNNING:
            radau5_advance(rhs, t_out[b, :n_out[b]], p[b], max_steps, t_stops[b, :n_stops[b]],
                           struct, fw[b], iw[b], vec[b], jac[b], e1[b], eq1[b], e2[b], eq2[b],
                           piv[b], qpiv[b], y_out[b, :n_out[b]], stats[b], n_steps, np.inf)
    running = 0
    for b in range(nb):
        if iw[b, I_STATUS] == RUNNING:
            running += 1
    return running


_F64, _I64 = types.float64, types.int64
_A1, _A2, _A3, _IA1, _IA2 = (types.float64[::1], types.float64[:, ::1], types.float64[:, :, ::1],
                             types.int64[::1], types.int64[:, ::1])
_C3, _IA3 = types.complex128[:, :, ::1], types.int64[:, :, ::1]
_BATCH_WS = (_A2, _IA2, _A3, _A3, _A3, _A3, _C3, _C3, _IA3, _IA3)
_BATCH_START = types.none(RHS_TYPE, _A1, _A2, _A2, _IA1, _A2, _F64, _A1, _F64, _A2, _IA1, _IA1,
                          *_BATCH_WS, _A3, _IA2)
_BATCH_ADVANCE = _I64(RHS_TYPE, _A2, _IA1, _A2, _I64, _A2, _IA1, _IA1, *_BATCH_WS, _A3, _IA2,
                      _I64)
# compiled (or loaded from the cache) on first use, not at import
_batch_start = njit(cache=True)(_batch_start_py)
_batch_advance = njit(parallel=True, cache=True)(_batch_advance_py)


def compile_batch_kernels() -> None:
    """Compile (or load from the cache) both batch kernels for their one signature (the rhs a
    function pointer: one compilation for all rhs); on a cold cache announced on stderr
    (:class:`pecfin._jit.Compilation`, stage ``"batch"``)."""
    kernels = ((_batch_start, _BATCH_START), (_batch_advance, _BATCH_ADVANCE))
    if all(k.signatures for k, _ in kernels):
        return
    with Compilation("batch"):
        for kernel, signature in kernels:
            if not kernel.signatures:
                kernel.compile(signature)
                kernel.disable_compile()


def _compiled(kernel, signature):
    """``kernel`` compiled for its one signature, on first use."""
    if not kernel.signatures:
        compile_batch_kernels()
    return kernel


class BatchIntegrator:
    """B runs of :func:`~pecfin.solve.radau.solve_batch` (same arguments) advanced together:
    each :meth:`advance` gives every unfinished run at most ``n_steps`` more attempted steps,
    the runs in parallel threads (numba's prange), then returns to Python."""

    def __init__(self, rhs, t0, y0, t_out, p, rtol, atol, h0, max_steps, t_stops=None,
                 struct=None):
        (t0, y0, T, n_out, P, rtol, atolv, h0, max_steps, S, n_stops, s) = batch_args(
            t0, y0, t_out, p, rtol, atol, h0, max_steps, t_stops, struct)
        nb, n = y0.shape
        self.rhs = rhs
        self.y_out = np.full((nb, T.shape[1], n), np.nan)
        self.stats = np.zeros((nb, 5), dtype=np.int64)
        self.ws = allocate(n, s, batch=nb)
        self._fixed = (T, n_out, P, max_steps, S, n_stops, s)
        _compiled(_batch_start, _BATCH_START)(rhs, t0, y0, T, n_out, P, rtol, atolv, h0, S,
                                              n_stops, s, *self.ws, self.y_out, self.stats)

    def advance(self, n_steps=None):
        """At most ``n_steps`` more attempted steps for each unfinished run (None: to the
        end). Returns the number of runs still unfinished."""
        kernel = _compiled(_batch_advance, _BATCH_ADVANCE)
        return int(kernel(self.rhs, *self._fixed, *self.ws, self.y_out, self.stats,
                          UNLIMITED if n_steps is None else int(n_steps)))

    @property
    def status(self):
        """int64[B]: RUNNING (-1) for the unfinished runs, else their status codes."""
        return self.ws[1][:, I_STATUS].copy()

    @property
    def t(self):
        """float64[B]: the time of each run's last accepted step."""
        return self.ws[0][:, F_T].copy()

    @property
    def h(self):
        """float64[B]: the step size each run will try next."""
        return self.ws[0][:, F_H].copy()

    def stop(self, b):
        """End unfinished run ``b`` here (status STOPPED): the others go on, and its outputs so
        far stay."""
        if self.ws[1][b, I_STATUS] == RUNNING:
            self.ws[1][b, I_STATUS] = STOPPED

    def result(self):
        """(status [B], y_out [B, m, n], stats [B, 5], t_last [B], y_last [B, n]) as
        :func:`~pecfin.solve.radau.solve_batch`."""
        return (self.status, self.y_out, self.stats, self.ws[0][:, F_T].copy(),
                self.ws[2][:, V_Y].copy())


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
