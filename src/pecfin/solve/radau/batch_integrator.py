"""B resumable runs advanced together (:class:`BatchIntegrator`): the batch kernels (every
unfinished run a few more steps, in parallel threads: numba's prange) and the Python object
that owns the stacked workspaces, as :class:`~pecfin.solve.radau.integrator.Integrator` does
for one run.
"""
import numpy as np
from numba import njit, prange, types

from pecfin._jit import Compilation
from pecfin.solve.radau.checks import batch_args, check_stops
from pecfin.solve.radau.control import resume_run
from pecfin.solve.radau.core import RHS_TYPE, radau5_advance, radau5_start
from pecfin.solve.radau.watch import UNLIMITED, batch_states_at, dense_state
from pecfin.solve.radau.workspace import (F_H, F_T, I_STATUS, N_STATS, RUNNING, STOPPED, V_Y,
                                          allocate)


def _batch_start_py(rhs, t0, y0, t_out, n_out, p, rtol, atol, h0, t_stops, n_stops, struct,
                    fw, iw, vec, jac, e1, eq1, e2, eq2, piv, qpiv, y_out, stats):
    for b in range(y0.shape[0]):
        radau5_start(rhs, t0[b], y0[b], t_out[b, :n_out[b]], p[b], rtol, atol, h0,
                     t_stops[b, :n_stops[b]], struct, fw[b], iw[b], vec[b], jac[b], e1[b],
                     eq1[b], e2[b], eq2[b], piv[b], qpiv[b], y_out[b, :n_out[b]], stats[b])


def _batch_advance_py(rhs, t_out, n_out, p, max_steps, t_stops, n_stops, struct,
                      fw, iw, vec, jac, e1, eq1, e2, eq2, piv, qpiv, y_out, stats, n_steps,
                      t_until):
    nb = fw.shape[0]
    for b in prange(nb):
        if iw[b, I_STATUS] == RUNNING and fw[b, F_T] < t_until[b]:
            radau5_advance(rhs, t_out[b, :n_out[b]], p[b], max_steps, t_stops[b, :n_stops[b]],
                           struct, fw[b], iw[b], vec[b], jac[b], e1[b], eq1[b], e2[b], eq2[b],
                           piv[b], qpiv[b], y_out[b, :n_out[b]], stats[b], n_steps, t_until[b])
    running = 0
    for b in range(nb):
        if iw[b, I_STATUS] == RUNNING and fw[b, F_T] < t_until[b]:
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
                      _I64, _A1)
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
    """``kernel`` compiled for its one signature, on first use: its entry point, which only
    unboxes the arguments (no typing, no dispatch), as the stepper's watched kernel."""
    entry = _ENTRIES.get(kernel)
    if entry is None:
        if not kernel.signatures:
            compile_batch_kernels()
        entry = _ENTRIES[kernel] = kernel.overloads[signature.args].entry_point
    return entry


#: kernel -> its compiled entry point (:func:`_compiled`)
_ENTRIES: dict = {}


class BatchIntegrator:
    """B runs of :func:`~pecfin.solve.radau.solve_batch` (same arguments) advanced together:
    each :meth:`advance` gives every unfinished run at most ``n_steps`` more attempted steps,
    the runs in parallel threads (numba's prange), then returns to Python. ``rhs`` may be a
    :class:`ResolvedRhs`, as for :class:`Integrator`."""

    def __init__(self, rhs, t0, y0, t_out, p, rtol, atol, h0, max_steps, t_stops=None,
                 struct=None):
        (t0, y0, T, n_out, P, rtol, atolv, h0, max_steps, S, n_stops, s) = batch_args(
            t0, y0, t_out, p, rtol, atol, h0, max_steps, t_stops, struct)
        nb, n = y0.shape
        self.rhs = rhs
        self.y_out = np.full((nb, T.shape[1], n), np.nan)
        self.stats = np.zeros((nb, N_STATS), dtype=np.int64)
        self.ws = allocate(n, s, batch=nb)
        self._fixed = (T, n_out, P, max_steps, S, n_stops, s)
        self._tol = (rtol, atolv.copy())       # as Integrator's: a restart's own copy
        _compiled(_batch_start, _BATCH_START)(rhs, t0, y0, T, n_out, P, rtol, atolv, h0, S,
                                              n_stops, s, *self.ws, self.y_out, self.stats)

    def advance(self, n_steps=None, t_until=None):
        """At most ``n_steps`` more attempted steps for each unfinished run (None: to the
        end), run b only while its t < ``t_until[b]`` (None: no limit; as
        :meth:`Integrator.advance`, the last step may pass it). Returns the number of runs
        still unfinished and short of their ``t_until``."""
        kernel = _compiled(_batch_advance, _BATCH_ADVANCE)
        if t_until is None:
            t_until = np.full(self.ws[0].shape[0], np.inf)
        return int(kernel(self.rhs, *self._fixed, *self.ws, self.y_out, self.stats,
                          UNLIMITED if n_steps is None else int(n_steps),
                          np.ascontiguousarray(t_until, dtype=np.float64)))

    @property
    def p(self):
        """The parameter rows the runs read, [B, k] (not a copy; edit a row in place at that
        run's current time, then :meth:`resume` it)."""
        return self._fixed[2]

    @property
    def t(self):
        """float64[B]: each run's time of its last accepted step (a copy)."""
        return self.ws[0][:, F_T].copy()

    def _ws(self, b):
        return tuple(a[b] for a in self.ws)

    def resume(self, b, t_stops=None):
        """:meth:`Integrator.resume` for run b (its stops ahead replaced by ``t_stops``).

        Parameters
        ----------
        b : int
        t_stops : array, optional
        """
        if t_stops is not None:
            self._set_stops(b, t_stops)
        T, n_out, P, max_steps, S, n_stops, s = self._fixed
        fw, iw, vec = self.ws[0][b], self.ws[1][b], self.ws[2][b]
        resume_run(self.rhs, P[b], S[b, :n_stops[b]], fw, iw, vec)

    def _set_stops(self, b, t_stops):
        """Run b's stops ahead := ``t_stops`` (the stops table widened if need be); returns
        the table."""
        T, n_out, P, max_steps, S, n_stops, s = self._fixed
        st = check_stops(t_stops)
        if st.shape[0] > S.shape[1]:
            S = np.concatenate([S, np.zeros((S.shape[0], st.shape[0] - S.shape[1]))], 1)
            self._fixed = (T, n_out, P, max_steps, S, n_stops, s)
        S[b, :st.shape[0]] = st
        n_stops[b] = st.shape[0]
        return S

    def restart(self, b, t0, y0, t_out, t_stops=None):
        """Start run b anew from (t0, y0) with output times ``t_out`` (at most as many as the
        batch was made with) in its own workspace row.

        Parameters
        ----------
        b : int
        t0 : float
        y0 : array
        t_out : array
        t_stops : array, optional
        """
        T, n_out, P, max_steps, S, n_stops, s = self._fixed
        t_out = np.ascontiguousarray(t_out, dtype=np.float64).reshape(-1)
        if t_out.shape[0] > T.shape[1]:
            raise ValueError(f"restart: at most {T.shape[1]} output times")
        T[b, :t_out.shape[0]] = t_out
        n_out[b] = t_out.shape[0]
        S = self._set_stops(b, t_stops)
        rtol, atol = self._tol[0], self._tol[1].copy()
        for a in self.ws:
            a[b] = 0
        self.y_out[b] = np.nan
        self.stats[b] = 0
        radau5_start(self.rhs, float(t0), np.ascontiguousarray(y0, dtype=np.float64),
                     T[b, :n_out[b]], P[b], rtol, atol, 0.0, S[b, :n_stops[b]], s,
                     *self._ws(b), self.y_out[b, :n_out[b]], self.stats[b])

    def dense(self, b, t, out=None):
        """Run b's state at t within its last accepted step (:meth:`Integrator.dense`).

        Parameters
        ----------
        b : int
        t : float
        out : array, optional
        """
        out = np.empty(self.ws[2].shape[2]) if out is None else out
        dense_state(float(t), self.ws[0][b], self.ws[2][b], out)
        return out

    def time(self, b):
        """Run b's time of its last accepted step.

        Parameters
        ----------
        b : int
        """
        return self.ws[0][b, F_T]

    def states_at(self, t, out, skip, limits, codes):
        """:meth:`Integrator.state_at` for every run b not in ``skip``: the state at t[b] into
        out[b], what is wrong with it into codes[b].

        Parameters
        ----------
        t : float64[B]
        out : float64[B, n]
        skip : bool[B]
        limits : tuple
            (a0, a1, u_at, v_at, speed, fold), as :meth:`Integrator.state_at`.
        codes : int64[B]
        """
        batch_states_at(t, self.ws[0], self.ws[2], self._fixed[0], self.y_out, out, skip,
                        *limits, codes)

    def y(self, b):
        """Run b's state at its time (a copy).

        Parameters
        ----------
        b : int
        """
        return self.ws[2][b, V_Y].copy()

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
        """(status [B], y_out [B, m, n], stats [B, 7], t_last [B], y_last [B, n]) as
        :func:`~pecfin.solve.radau.solve_batch`."""
        return (self.status, self.y_out, self.stats, self.ws[0][:, F_T].copy(),
                self.ws[2][:, V_Y].copy())
