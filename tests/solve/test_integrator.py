"""Tests of pecfin.solve.radau (compiled Radau IIA(5)).

Reference solutions: closed forms where they exist, otherwise scipy's
solve_ivp(method="Radau") at rtol 1e-10.  Every bound below was set from the
method's expected accuracy (global error ~ rtol), not tuned to pass; each
test checks a property that a broken integrator would violate.
"""

import numpy as np
import pytest
from numba import njit
from scipy.integrate import solve_ivp

from pecfin.physics.actuation import stroke as servo_stroke
from pecfin.solve.radau import STATS_FIELDS, solve, solve_batch

N_STEPS, N_REJ, N_RHS, N_JAC, N_LU = range(5)
assert STATS_FIELDS == ("n_steps", "n_rejected", "n_rhs", "n_jac", "n_lu", "n_rejected_newton",
                        "n_newton")


# --------------------------------------------------------------------------
# problems
# --------------------------------------------------------------------------
@njit
def linear_rhs(t, y, p):
    """y' = A y + b sin(w t); A (3x3, row-major) in p[0:9], b in p[9:12], w = p[12]."""
    out = np.empty(3)
    s = np.sin(p[12] * t)
    for i in range(3):
        acc = p[9 + i] * s
        for j in range(3):
            acc += p[3 * i + j] * y[j]
        out[i] = acc
    return out


LIN_V = np.array([[1.0, 0.3, -0.2], [0.5, 1.0, 0.4], [-0.3, 0.2, 1.0]])
LIN_LAM = np.array([-1.0, -1e3, -1e6])


def linear_problem():
    """Eigenvalues -1, -1e3, -1e6 with non-orthogonal eigenvectors (coupled modes)."""
    v, lam = LIN_V, LIN_LAM
    vinv = np.linalg.inv(v)
    a = v @ np.diag(lam) @ vinv
    b = np.array([1.0, -2.0, 0.5]) * 1e3
    w = 2.0 * np.pi
    p = np.concatenate([a.ravel(), b, [w]])
    return p, np.array([1.0, 0.0, -1.0]), lambda t, y0: linear_exact(t, y0, b, w)


def linear_exact(t, y0, b, w):
    """Closed form, mode by mode (u = V^-1 y: u' = lam u + c sin(w t), c = V^-1 b)."""
    v, lam = LIN_V, LIN_LAM
    vinv = np.linalg.inv(v)
    c = vinv @ b
    beta = -w * c / (lam ** 2 + w ** 2)    # u_p = alpha sin + beta cos
    alpha = -lam * c / (lam ** 2 + w ** 2)
    u0 = vinv @ y0
    t = np.atleast_1d(t)[:, None]
    u = (u0 - beta) * np.exp(lam * t) + alpha * np.sin(w * t) + beta * np.cos(w * t)
    return u @ v.T


@njit
def robertson_rhs(t, y, p):
    out = np.empty(3)
    out[0] = -p[0] * y[0] + p[1] * y[1] * y[2]
    out[2] = p[2] * y[1] * y[1]
    out[1] = -out[0] - out[2]
    return out


ROBERTSON_P = np.array([0.04, 1e4, 3e7])


@njit
def stroke(t, amp, t1):
    """C1 half-cosine strokes from -amp to amp in t1 and back in 5 t1: pecfin's own servo
    profile (pecfin.physics.actuation.stroke, D11) with f = 1/(2 t1)."""
    return servo_stroke(t, 0.5 / t1, 5.0, -amp, amp)


@njit
def chain_rhs(t, y, p):
    """2 masses; mass 1 driven by the stroke through k1, c1; coupled by k2, c2."""
    m1, c1, k1, m2, c2, k2, c3, amp, t1 = p[0], p[1], p[2], p[3], p[4], p[5], p[6], p[7], p[8]
    a, da = stroke(t, amp, t1)
    f12 = k2 * (y[0] - y[2]) + c2 * (y[1] - y[3])
    out = np.empty(4)
    out[0] = y[1]
    out[1] = (k1 * (a - y[0]) + c1 * (da - y[1]) - f12) / m1
    out[2] = y[3]
    out[3] = (f12 - c3 * y[3]) / m2
    return out


# eigenvalues of the chain: about -2.1e5, -5.8e3, -9.2, -4.5 (time constants 5e-6 .. 0.2 s)
CHAIN_P = np.array([1e-4, 10.0, 100.0, 1e-3, 10.0, 50.0, 1.0, 0.5, 0.1])
CHAIN_Y0 = np.array([-0.5, 0.0, -0.5, 0.0])
CHAIN_T_END = 10.0
CHAIN_T_OUT = np.linspace(0.0, CHAIN_T_END, 201)
CHAIN_STOPS = np.unique(np.concatenate([np.arange(0.0, 10.0, 0.6), np.arange(0.1, 10.0, 0.6)]))


@njit
def misc_rhs(t, y, p):
    """Small problems sharing one compilation, chosen by p[0]:
    0: y' = y^2 (blows up at t = 1/y0);  1: y' = -y, NaN for t > p[1];  2: y' = -p[1] y."""
    mode = p[0]
    out = np.empty(y.shape[0])
    for i in range(y.shape[0]):
        if mode == 0.0:
            out[i] = y[i] * y[i]
        elif mode == 1.0:
            out[i] = np.nan if t > p[1] else -y[i]
        else:
            out[i] = -p[1] * y[i]
    return out


def rel_err(y, ref):
    """Max over outputs of |y - ref| / max|ref| per component."""
    return float(np.max(np.abs(y - ref) / np.max(np.abs(ref), axis=0)))


@pytest.fixture(scope="module")
def chain_reference():
    f = lambda t, y: chain_rhs(t, y, CHAIN_P)  # noqa: E731
    r = solve_ivp(f, (0.0, CHAIN_T_END), CHAIN_Y0, method="Radau", rtol=1e-10, atol=1e-10,
                  t_eval=CHAIN_T_OUT)
    assert r.success
    return r.y.T


# --------------------------------------------------------------------------
# accuracy
# --------------------------------------------------------------------------
def test_linear_stiff_exact_solution_and_convergence():
    p, y0, exact = linear_problem()
    t_out = np.linspace(0.0, 5.0, 251)
    ref = exact(t_out, y0)
    errs = {}
    for rtol in (1e-5, 1e-7, 1e-9):
        status, y_out, stats, t_last, y_last = solve(linear_rhs, 0.0, y0, t_out, p, rtol,
                                                     rtol * 1e-2, 0.0, 100_000)
        assert status == 0
        assert t_last == t_out[-1]
        np.testing.assert_array_equal(y_last, y_out[-1])
        errs[rtol] = rel_err(y_out, ref)
        assert errs[rtol] < 3.0 * rtol, (rtol, errs[rtol])
        # linear problem: Newton converges at once, the first Jacobian is kept
        assert stats[N_JAC] == 1
        assert stats[N_LU] < stats[N_STEPS]
    # convergence: two decades of rtol buy well over one decade of accuracy
    assert errs[1e-7] < errs[1e-5] / 10.0
    assert errs[1e-9] < errs[1e-7] / 10.0


def test_fast_mode_does_not_ring():
    """Start far off the slow manifold: the -1e6 mode must be damped at once (L-stability)."""
    p, _, exact = linear_problem()
    y0 = np.array([5.0, -5.0, 5.0])
    t_out = np.array([1e-5, 1e-4, 1e-3, 1e-2, 0.1, 1.0])
    st, y_out, stats, _, _ = solve(linear_rhs, 0.0, y0, t_out, p, 1e-6, 1e-8, 0.0, 100_000)
    assert st == 0
    ref = exact(t_out, y0)
    assert np.max(np.abs(y_out - ref) / np.max(np.abs(ref), axis=0)) < 3e-6


def test_robertson_against_scipy_radau():
    y0 = np.array([1.0, 0.0, 0.0])
    t_out = np.array([0.0, 1e-4, 1e-2, 1.0, 40.0, 1e3, 1e4, 1e5])
    f = lambda t, y: robertson_rhs(t, y, ROBERTSON_P)  # noqa: E731
    r = solve_ivp(f, (0.0, 1e5), y0, method="Radau", rtol=1e-10, atol=1e-14, t_eval=t_out)
    assert r.success
    ref = r.y.T
    atol = np.array([1e-10, 1e-14, 1e-10])
    st, y_out, stats, _, _ = solve(robertson_rhs, 0.0, y0, t_out, ROBERTSON_P, 1e-7, atol,
                                   0.0, 100_000)
    assert st == 0
    # relative error of every component at every output (y2 ~ 1e-5 .. 1e-8)
    rel = np.abs(y_out[1:] - ref[1:]) / np.abs(ref[1:])
    assert rel.max() < 1e-5, rel.max()
    # mass conservation is built into the method (linear invariant)
    np.testing.assert_allclose(y_out.sum(axis=1), 1.0, rtol=0, atol=1e-12)
    # 9 decades of time in few steps (scipy's Radau: ~360 steps, ~440 LUs, ~185 Jacobians
    # at these tolerances), with Jacobian and LU reused over many steps
    assert stats[N_STEPS] < 600
    assert stats[N_LU] < stats[N_STEPS] / 3
    assert stats[N_JAC] < stats[N_STEPS] / 10


def test_counters_add_up():
    """The split counters account for every rhs call: f(t0, y0), the initial step's estimate
    (h0 <= 0), 3 per Newton iteration, one per differenced Jacobian column, f(t, y) after every
    accepted step but the last, and at most one error refinement per attempt after a
    rejection, a stop or at the start. Robertson's first steps fail in Newton, the stroked
    chain's rejections are all error-test failures (Newton converges on a linear problem)."""
    N_REJ_NEWTON, N_NEWTON = 5, 6
    y0 = np.array([1.0, 0.0, 0.0])
    t_out = np.array([0.0, 1e-4, 1e-2, 1.0, 40.0, 1e3, 1e4, 1e5])
    atol = np.array([1e-10, 1e-14, 1e-10])
    cases = [(robertson_rhs, y0, t_out, ROBERTSON_P, 1e-7, atol, h0, None, 3)
             for h0 in (0.0, 1.0)]
    cases += [(chain_rhs, CHAIN_Y0, CHAIN_T_OUT, CHAIN_P, 1e-6, 1e-8, 0.0, stops, 4)
              for stops in (None, CHAIN_STOPS)]
    newton_rejections = {}
    for f, y, t, p, rtol, at, h0, stops, cols in cases:
        st, _, stats, _, _ = solve(f, 0.0, y, t, p, rtol, at, h0, 100_000, stops)
        assert st == 0
        n_stops = 0 if stops is None else len(stops)
        assert 0 <= stats[N_REJ_NEWTON] <= stats[N_REJ]
        assert stats[N_NEWTON] >= stats[N_STEPS] + stats[N_REJ] - stats[N_REJ_NEWTON]
        refinements = (stats[N_RHS] - 1 - (h0 <= 0.0) - 3 * stats[N_NEWTON]
                       - cols * stats[N_JAC] - (stats[N_STEPS] - 1))
        assert 0 <= refinements <= stats[N_REJ] + 1 + n_stops, refinements
        newton_rejections[f] = newton_rejections.get(f, 0) + stats[N_REJ_NEWTON]
        if f is chain_rhs:
            assert stats[N_REJ] > 0 and stats[N_REJ_NEWTON] == 0
    assert newton_rejections[robertson_rhs] > 0


def test_chain_with_c1_strokes_against_scipy_radau(chain_reference):
    results = {}
    for label, stops in (("plain", None), ("t_stops", CHAIN_STOPS)):
        if stops is None:
            out = solve(chain_rhs, 0.0, CHAIN_Y0, CHAIN_T_OUT, CHAIN_P, 1e-6, 1e-8, 0.0, 100_000)
        else:
            out = solve(chain_rhs, 0.0, CHAIN_Y0, CHAIN_T_OUT, CHAIN_P, 1e-6, 1e-8, 0.0, 100_000,
                        stops)
        st, y_out, stats, t_last, _ = out
        assert st == 0 and t_last == CHAIN_T_END
        err = rel_err(y_out, chain_reference)
        results[label] = (err, stats)
        print(f"chain {label}: rel err {err:.2e}, " +
              ", ".join(f"{k} {v}" for k, v in zip(STATS_FIELDS, stats)))
        assert err < 2e-6, (label, err)  # ~rtol (the method's local error control)
        assert stats[N_JAC] == 1  # linear in y: the Jacobian is never recomputed
        assert stats[N_STEPS] + stats[N_REJ] < 4000
    # announcing the stroke changes removes most rejections
    assert results["t_stops"][1][N_REJ] < results["plain"][1][N_REJ] / 2
    # and tighter tolerances converge to the reference
    st, y_tight, _, _, _ = solve(chain_rhs, 0.0, CHAIN_Y0, CHAIN_T_OUT, CHAIN_P, 1e-8, 1e-10,
                                 0.0, 100_000, CHAIN_STOPS)
    assert st == 0
    assert rel_err(y_tight, chain_reference) < results["t_stops"][0] / 10.0


def test_dense_output_between_steps_is_accurate():
    """Many output points per step: interpolated values as accurate as the step values."""
    p, y0, exact = linear_problem()
    t_coarse = np.array([0.0, 5.0])
    t_fine = np.linspace(0.0, 5.0, 5001)
    _, _, stats_c, _, _ = solve(linear_rhs, 0.0, y0, t_coarse, p, 1e-7, 1e-9, 0.0, 100_000)
    st, y_out, stats_f, _, _ = solve(linear_rhs, 0.0, y0, t_fine, p, 1e-7, 1e-9, 0.0, 100_000)
    assert st == 0
    # outputs do not change the steps (no stepping to output points)
    np.testing.assert_array_equal(stats_c, stats_f)
    assert stats_f[N_STEPS] < 5000
    assert rel_err(y_out, exact(t_fine, y0)) < 3e-7


# --------------------------------------------------------------------------
# outputs, statuses and failures
# --------------------------------------------------------------------------
def test_output_at_t0_is_y0_exactly():
    y0 = np.array([0.1234567890123, -7.0, 3.0e-9])
    t_out = np.array([2.5, 2.5, 3.0])
    p = np.array([2.0, 0.7])
    st, y_out, _, _, _ = solve(misc_rhs, 2.5, y0, t_out, p, 1e-6, 1e-12, 0.0, 1000)
    assert st == 0
    assert np.array_equal(y_out[0], y0) and np.array_equal(y_out[1], y0)
    np.testing.assert_allclose(y_out[2], y0 * np.exp(-0.7 * 0.5), rtol=1e-5)
    # only t0 requested: no step at all
    st, y_out, stats, t_last, y_last = solve(misc_rhs, 2.5, y0, np.array([2.5]), p, 1e-6, 1e-12,
                                             0.0, 1000)
    assert st == 0 and np.array_equal(y_out[0], y0) and stats[N_STEPS] == 0 and t_last == 2.5


def test_blow_up_reports_failure_time_and_nan_outputs():
    t_out = np.linspace(0.0, 2.0, 41)
    p = np.array([0.0, 0.0])
    st, y_out, stats, t_fail, y_fail = solve(misc_rhs, 0.0, np.array([1.0]), t_out, p, 1e-6,
                                             1e-9, 0.0, 100_000)
    assert st in (2, 3)
    assert abs(t_fail - 1.0) < 1e-3
    assert y_fail[0] > 1e3  # y = 1/(1 - t)
    reached = t_out <= t_fail
    assert np.all(np.isnan(y_out[~reached]))
    assert not np.any(np.isnan(y_out[reached]))
    exact = 1.0 / (1.0 - t_out[t_out < 0.9])
    np.testing.assert_allclose(y_out[t_out < 0.9, 0], exact, rtol=1e-5)


def test_max_steps_is_honoured():
    t_out = np.linspace(0.0, 0.9, 10)
    p = np.array([0.0, 0.0])
    st, y_out, stats, t_last, y_last = solve(misc_rhs, 0.0, np.array([1.0]), t_out, p, 1e-8,
                                             1e-10, 0.0, 7)
    assert st == 1
    assert stats[N_STEPS] + stats[N_REJ] == 7
    assert 0.0 < t_last < 0.9
    assert np.isnan(y_out[-1, 0])
    np.testing.assert_allclose(y_last[0], 1.0 / (1.0 - t_last), rtol=1e-6)


def test_non_finite_derivative_gives_status_3():
    p = np.array([1.0, 0.5])  # derivative NaN for t > 0.5
    t_out = np.linspace(0.0, 1.0, 11)
    st, y_out, _, t_fail, y_fail = solve(misc_rhs, 0.0, np.array([1.0, 2.0]), t_out, p, 1e-6,
                                         1e-9, 0.0, 100_000)
    assert st == 3
    assert 0.45 <= t_fail <= 0.5 + 1e-9
    np.testing.assert_allclose(y_fail, np.array([1.0, 2.0]) * np.exp(-t_fail), rtol=1e-5)
    assert np.all(np.isnan(y_out[t_out > 0.5 + 1e-9]))
    # NaN already at t0
    st, y_out, _, t_fail, _ = solve(misc_rhs, 0.0, np.array([np.nan]), t_out, np.array([2.0, 1.0]),
                                    1e-6, 1e-9, 0.0, 100)
    assert st == 3 and t_fail == 0.0 and np.all(np.isnan(y_out[1:]))


def test_atol_scalar_equals_atol_array():
    p, y0, _ = linear_problem()
    t_out = np.linspace(0.0, 1.0, 11)
    a = solve(linear_rhs, 0.0, y0, t_out, p, 1e-6, 1e-9, 0.0, 100_000)
    b = solve(linear_rhs, 0.0, y0, t_out, p, 1e-6, np.full(3, 1e-9), 0.0, 100_000)
    np.testing.assert_array_equal(a[1], b[1])
    np.testing.assert_array_equal(a[2], b[2])


def test_invalid_inputs_raise():
    p = np.array([2.0, 1.0])
    y0 = np.array([1.0])
    with pytest.raises(ValueError):
        solve(misc_rhs, 0.0, y0, np.array([0.0, 1.0, 0.5]), p, 1e-6, 1e-9, 0.0, 100)
    with pytest.raises(ValueError):
        solve(misc_rhs, 1.0, y0, np.array([0.5, 2.0]), p, 1e-6, 1e-9, 0.0, 100)
    with pytest.raises(ValueError):
        solve(misc_rhs, 0.0, y0, np.array([1.0]), p, 1e-6, np.ones(2), 0.0, 100)
    with pytest.raises(ValueError):
        solve(misc_rhs, 0.0, y0, np.array([1.0]), p, 0.0, 1e-9, 0.0, 100)


# --------------------------------------------------------------------------
# batch
# --------------------------------------------------------------------------
def test_solve_batch_equals_serial():
    ps = np.array([CHAIN_P, CHAIN_P * np.array([1, 1, 2, 1, 1, 1, 1, 0.5, 1.5]),
                   CHAIN_P * np.array([2, 1, 1, 1, 3, 1, 1, 1, 0.7])])
    y0s = np.array([CHAIN_Y0, CHAIN_Y0 * 0.5, CHAIN_Y0])
    t_out = np.linspace(0.0, 2.0, 21)
    st, y_out, stats, t_last, y_last = solve_batch(chain_rhs, 0.0, y0s, t_out, ps, 1e-6, 1e-8,
                                                   0.0, 100_000)
    assert y_out.shape == (3, 21, 4) and stats.shape == (3, len(STATS_FIELDS))
    for b in range(3):
        s1, y1, st1, tl1, yl1 = solve(chain_rhs, 0.0, y0s[b], t_out, ps[b], 1e-6, 1e-8, 0.0,
                                      100_000)
        assert st[b] == s1 == 0
        np.testing.assert_array_equal(y_out[b], y1)
        np.testing.assert_array_equal(stats[b], st1)
        assert t_last[b] == tl1
        np.testing.assert_array_equal(y_last[b], yl1)
    assert not np.array_equal(y_out[0], y_out[1])


def test_solve_batch_per_problem_times_stops_and_rows_equal_single_solves():
    """Problems with their own start time, output grid and stops (of different lengths) and
    p rows of different lengths: each row is bitwise its single solve, NaN past its grid."""
    struct = np.array([2, 0, 0, 0, 2, 1, 3], dtype=np.int64)
    t0s = [0.0, 0.35, 1.0]
    grids = [np.linspace(0.0, 2.0, 21), np.linspace(0.35, 1.5, 7), np.array([1.0, 1.2, 3.0])]
    stops = [CHAIN_STOPS[CHAIN_STOPS < 2.0], np.empty(0), CHAIN_STOPS]
    ps = [CHAIN_P, CHAIN_P * np.array([1, 1, 2, 1, 1, 1, 1, 0.5, 1.5]),
          np.append(CHAIN_P * np.array([2, 1, 1, 1, 3, 1, 1, 1, 0.7]), [7.0, 8.0])]
    y0s = np.array([CHAIN_Y0, CHAIN_Y0 * 0.5, CHAIN_Y0])
    st, y_out, stats, t_last, y_last = solve_batch(chain_rhs, np.array(t0s), y0s, grids, ps,
                                                   1e-6, 1e-8, 0.0, 100_000, stops, struct)
    assert y_out.shape == (3, 21, 4)
    for b in range(3):
        one = solve(chain_rhs, t0s[b], y0s[b], grids[b], ps[b], 1e-6, 1e-8, 0.0, 100_000,
                    stops[b], struct)
        m = grids[b].size
        assert st[b] == one[0] == 0
        np.testing.assert_array_equal(y_out[b, :m], one[1])
        assert np.all(np.isnan(y_out[b, m:]))
        np.testing.assert_array_equal(stats[b], one[2])
        assert t_last[b] == one[3] == grids[b][-1]
        np.testing.assert_array_equal(y_last[b], one[4])
    with pytest.raises(ValueError):         # one grid per problem, or one for all
        solve_batch(chain_rhs, 0.0, y0s, grids[:2], ps, 1e-6, 1e-8, 0.0, 100)
    with pytest.raises(ValueError):         # each grid starts at its problem's t0
        solve_batch(chain_rhs, 0.5, y0s, grids, ps, 1e-6, 1e-8, 0.0, 100)


def test_tableau_is_radau_iia5():
    """T and T^-1 block-diagonalise A^-1 with the eigenvalues gamma, alpha -/+ i beta; the
    nodes are A's row sums and the method is stiffly accurate (b = A's last row, c3 = 1)."""
    from pecfin.solve.radau import tableau as tb
    lam = np.array([[tb.GAMMA, 0.0, 0.0], [0.0, tb.ALPHA, tb.BETA], [0.0, -tb.BETA, tb.ALPHA]])
    np.testing.assert_allclose(tb.TI @ np.linalg.inv(tb.A) @ tb.T, lam, atol=1e-14 * 4)
    np.testing.assert_allclose(tb.TI @ tb.T, np.eye(3), atol=1e-15 * 4)
    np.testing.assert_allclose(tb.A.sum(axis=1), tb.C, rtol=1e-15, atol=1e-16)
    assert tb.C[2] == 1.0
    # order 5 at the nodes: b integrates t^k exactly for k <= 4, and (stage order 3)
    # A integrates t^k up to each node for k <= 2
    for k in range(5):
        assert abs(tb.A[2] @ tb.C ** k - 1.0 / (k + 1)) < 1e-15
    for k in range(3):
        np.testing.assert_allclose(tb.A @ tb.C ** k, tb.C ** (k + 1) / (k + 1), rtol=1e-14)


# --------------------------------------------------------------------------
# structured Newton systems
# --------------------------------------------------------------------------
def _structured_matrix(rng, n, struct):
    """A random Jacobian with the structure ``struct`` declares."""
    from pecfin.solve.radau.linalg import split_structure as _split_structure
    core, pos, vel, vloc, quad, cols = _split_structure(struct, n)
    J = rng.normal(size=(n, n))
    J[pos, :] = 0.0
    J[pos, vel] = 1.0
    J[np.ix_(np.concatenate([core, pos]), quad)] = 0.0
    J[:, ~cols] = 0.0
    return J


@pytest.mark.parametrize("struct", [
    np.array([2, 3, 2, 4, 6, 5, 7, 0, 1, 2, 0, 2], dtype=np.int64),   # pos 4,6; quad 0,1,2
    np.array([0, 2, 0, 3, 0], dtype=np.int64),                        # quadratures only
    np.array([3, 0, 0, 0, 1, 2, 3, 4, 5], dtype=np.int64),            # positions only
    np.empty(0, dtype=np.int64),                                      # dense
])
def test_structured_solve_equals_dense_solve(struct):
    """Block elimination gives the solution of the full (c I - J) x = b, real and complex."""
    from pecfin.solve.radau.linalg import (build_matrices as _build_matrices,
                                           lu_factor as _lu_factor,
                                           newton_solve as _newton_solve,
                                           split_structure as _split_structure)
    rng = np.random.default_rng(3)
    n = 8 if struct.size != 9 else 6
    core, pos, vel, vloc, quad, cols = _split_structure(struct, n)
    J = _structured_matrix(rng, n, struct)
    h = 0.01
    m, nq = core.size, quad.size
    e1, e2 = np.empty((m, m)), np.empty((m, m), complex)
    q1, q2 = np.empty((nq, nq)), np.empty((nq, nq), complex)
    _build_matrices(J, h, e1, e2, q1, q2, core, pos, vloc, quad)
    from pecfin.solve.radau.tableau import ALPHA as _ALPH, BETA as _BETA, GAMMA as _MU_R
    for c, e, q, dt in ((_MU_R / h, e1, q1, float), (complex(_ALPH / h, -_BETA / h), e2, q2, complex)):
        piv, qpiv = np.empty(m, np.int64), np.empty(nq, np.int64)
        assert _lu_factor(e, piv) == 0 and _lu_factor(q, qpiv) == 0
        b = rng.normal(size=n) + (1j * rng.normal(size=n) if dt is complex else 0.0)
        x = b.copy()
        _newton_solve(c, e, piv, q, qpiv, J, x, np.empty(m, dt), np.empty(nq, dt), core, pos,
                      vel, quad, np.empty(0, np.int64))              # (no groups)
        np.testing.assert_allclose(x, np.linalg.solve(c * np.eye(n) - J, b), rtol=1e-12,
                                   atol=1e-12 * np.abs(b).max())


def test_structure_matches_pecfin_rhs():
    """The structure pecfin declares is the model's: theta' = thetadot exactly, no rate but the
    quadratures' reads X, Y, psi or the energies, and nothing reads X, Y or the energies."""
    import pecfin
    from pecfin.physics import layout as L
    from pecfin.physics.dynamics import rhs
    from pecfin.solve.radau.linalg import split_structure as _split_structure
    from pecfin.model.build import build_model
    rng = np.random.default_rng(5)
    for form in ("coupled", "paper"):
        m = build_model(pecfin.preset("aim2013").replace({"simulation.formulation": form}))
        y = m.initial_state((0.02, 0.003, 0.05))
        y[m.layout.energy_slice] = rng.normal(size=L.N_ENERGY)
        y[L.N_BODY:] += 0.2 * rng.normal(size=y.size - L.N_BODY)
        y[L.PSI] = 0.7
        struct = m.layout.newton_structure()
        core, pos, vel, vloc, quad, cols = _split_structure(struct, y.size)
        f0 = rhs(0.37, y, m.p)
        J = np.empty((y.size, y.size))
        for j in range(y.size):
            yp = y.copy()
            yp[j] += 1e-7 * max(1.0, abs(y[j]))
            J[:, j] = (rhs(0.37, yp, m.p) - f0) / (yp[j] - y[j])
        np.testing.assert_array_equal(f0[pos], y[vel])
        assert np.all(J[np.ix_(np.concatenate([core, pos]), quad)] == 0.0)
        assert np.all(J[:, ~cols] == 0.0)
        assert np.any(J[np.ix_(quad, [L.PSI])] != 0.0)      # X and Y do read psi


def test_structure_changes_the_work_not_the_solution(chain_reference):
    """The chain solved with its second-order structure declared has the same accuracy against
    the reference; a quadrature added on top is integrated as accurately, and declaring it
    inert saves its Jacobian column and nothing else."""
    struct = np.array([2, 0, 0, 0, 2, 1, 3], dtype=np.int64)
    dense = solve(chain_rhs, 0.0, CHAIN_Y0, CHAIN_T_OUT, CHAIN_P, 1e-6, 1e-8, 0.0, 100_000,
                  CHAIN_STOPS)
    fast = solve(chain_rhs, 0.0, CHAIN_Y0, CHAIN_T_OUT, CHAIN_P, 1e-6, 1e-8, 0.0, 100_000,
                 CHAIN_STOPS, struct)
    assert dense[0] == fast[0] == 0
    err_dense, err_fast = rel_err(dense[1], chain_reference), rel_err(fast[1], chain_reference)
    assert err_fast < 2e-6 and err_dense < 2e-6     # ~rtol, as in the test above
    assert rel_err(fast[1], dense[1]) < 2e-6
    assert fast[2][N_JAC] == dense[2][N_JAC] == 1      # linear: one Jacobian either way
    # with a quadrature: y4' = y1^2 (depends on the core, nothing depends on it)
    quad = solve(chain_quad_rhs, 0.0, np.append(CHAIN_Y0, 0.0), CHAIN_T_OUT, CHAIN_P, 1e-6,
                 1e-8, 0.0, 100_000, CHAIN_STOPS,
                 np.array([2, 1, 1, 0, 2, 1, 3, 4, 4], dtype=np.int64))
    assert quad[0] == 0
    assert rel_err(quad[1][:, :4], chain_reference) < 2e-6
    ref_q = np.concatenate([[0.0], np.cumsum(0.5 * (chain_reference[1:, 1] ** 2
                                                   + chain_reference[:-1, 1] ** 2)
                                            * np.diff(CHAIN_T_OUT))])
    assert abs(quad[1][-1, 4] / ref_q[-1] - 1) < 1e-2      # trapezoid on 201 points: ~1e-3
    # declaring y4 inert skips its (zero) Jacobian column, and changes nothing else
    active = solve(chain_quad_rhs, 0.0, np.append(CHAIN_Y0, 0.0), CHAIN_T_OUT, CHAIN_P, 1e-6,
                   1e-8, 0.0, 100_000, CHAIN_STOPS,
                   np.array([2, 1, 0, 0, 2, 1, 3, 4], dtype=np.int64))
    np.testing.assert_array_equal(active[1], quad[1])
    assert active[2][N_RHS] - quad[2][N_RHS] == quad[2][N_JAC] == 1


@njit
def chain_quad_rhs(t, y, p):
    """chain_rhs and the quadrature y4' = y1^2."""
    out = np.empty(5)
    out[:4] = chain_rhs(t, y[:4].copy(), p)
    out[4] = y[1] * y[1]
    return out


def test_invalid_structure_raises():
    y0 = np.array([1.0, 2.0])
    for bad in ([1, 0, 0, 0], [1, 0, 0, 0, 5], [1, 1, 0, 0, 1, 1], [-1, 0, 0]):
        with pytest.raises(ValueError):
            solve(misc_rhs, 0.0, y0, np.array([1.0]), np.array([2.0, 1.0]), 1e-6, 1e-9, 0.0,
                  100, None, np.array(bad, dtype=np.int64))


# --------------------------------------------------------------------------
# resumable runs: chunks are bitwise one call
# --------------------------------------------------------------------------
def _pecfin_problem(duration):
    import pecfin
    from pecfin.model.build import build_model
    from pecfin.physics.dynamics import rhs
    from pecfin.solve.simulate import absolute_tolerances, output_times, stroke_switch_times
    m = build_model(pecfin.preset("aim2013"), None, energy=True)
    sim = m.config.simulation
    t_out = output_times(0.0, duration, sim.output_rate, m.cycle)
    return (rhs, 0.0, m.initial_state((0.0, 0.0, 0.0)), t_out, m.p, sim.rtol,
            absolute_tolerances(sim, m.layout), 0.0, 1_000_000,
            stroke_switch_times(m, 0.0, duration), m.layout.newton_structure())


def _chunk_problems():
    p, y0, _ = linear_problem()
    struct = np.array([2, 0, 0, 0, 2, 1, 3], dtype=np.int64)
    return {
        "pecfin": _pecfin_problem(8.0),
        "linear": (linear_rhs, 0.0, y0, np.linspace(0.0, 2.0, 41), p, 1e-6, 1e-9, 0.0, 100_000,
                   None, None),
        "robertson": (robertson_rhs, 0.0, np.array([1.0, 0.0, 0.0]),
                      np.geomspace(1e-5, 1e3, 30), ROBERTSON_P, 1e-6, 1e-10, 0.0, 100_000,
                      None, None),
        "chain, stops, struct": (chain_rhs, 0.0, CHAIN_Y0, CHAIN_T_OUT[:81], CHAIN_P, 1e-6, 1e-8,
                                 0.0, 100_000, CHAIN_STOPS, struct),
        "max_steps": (chain_rhs, 0.0, CHAIN_Y0, CHAIN_T_OUT, CHAIN_P, 1e-6, 1e-8, 0.0, 150,
                      CHAIN_STOPS, struct),
        "blow-up": (misc_rhs, 0.0, np.array([1.0]), np.linspace(0.0, 2.0, 11),
                    np.array([0.0, 0.0]), 1e-6, 1e-9, 0.0, 100_000, None, None),
    }


@pytest.mark.parametrize("name", list(_chunk_problems()))
def test_chunked_run_is_bitwise_one_call(name):
    """Integrator.advance in chunks of 1, 7 and 1000 steps (and to intermediate times) gives
    exactly solve's y_out, stats, status, t_last and y_last: nothing of the run is lost at a
    chunk boundary (a restart from the last state would differ at rounding level and more)."""
    from pecfin.solve.radau import RUNNING, Integrator
    from pecfin.solve.radau.workspace import F_HOLD
    args = _chunk_problems()[name]
    ref = solve(*args)
    for chunk in (1, 7, 1000):
        run = Integrator(*args)
        calls = 0
        while run.advance(n_steps=chunk) == RUNNING:
            calls += 1
        assert calls >= (ref[2][N_STEPS] + ref[2][N_REJ]) // chunk - 1
        got = run.result()
        assert got[0] == ref[0]
        np.testing.assert_array_equal(got[1], ref[1])
        np.testing.assert_array_equal(got[2], ref[2])
        assert got[3] == ref[3]
        np.testing.assert_array_equal(got[4], ref[4])
    run = Integrator(*args)
    t_end = args[3][-1]
    for tu in np.linspace(args[1], t_end, 5)[1:-1]:
        if run.advance(t_until=tu) == RUNNING:
            assert run.t >= tu     # advanced past tu, and stopped at the first step beyond
            np.testing.assert_array_equal(run.dense(run.t), run.y)
            for k in np.flatnonzero((args[3] > run.t - run.ws[0][F_HOLD]) & (args[3] <= run.t)):
                np.testing.assert_allclose(run.dense(args[3][k]), ref[1][k], rtol=1e-12,
                                           atol=1e-12 * np.abs(ref[1][k]).max())
    run.advance()
    np.testing.assert_array_equal(run.y_out, ref[1])
    np.testing.assert_array_equal(run.stats, ref[2])


def test_batch_in_chunks_is_bitwise_one_call():
    """BatchIntegrator advanced 7 steps per problem and call: each row is its single solve."""
    from pecfin.solve.radau import BatchIntegrator
    struct = np.array([2, 0, 0, 0, 2, 1, 3], dtype=np.int64)
    ps = [CHAIN_P, CHAIN_P * np.array([1, 1, 2, 1, 1, 1, 1, 0.5, 1.5])]
    grids = [CHAIN_T_OUT[:41], np.linspace(0.3, 1.5, 9)]
    run = BatchIntegrator(chain_rhs, np.array([0.0, 0.3]), CHAIN_Y0, grids, ps, 1e-6, 1e-8, 0.0,
                          100_000, [CHAIN_STOPS, CHAIN_STOPS[CHAIN_STOPS > 0.3]], struct)
    calls = 0
    while run.advance(7):
        calls += 1
    assert calls > 10
    st, y_out, stats, t_last, y_last = run.result()
    for b in range(2):
        one = solve(chain_rhs, [0.0, 0.3][b], CHAIN_Y0, grids[b], ps[b], 1e-6, 1e-8, 0.0,
                    100_000, [CHAIN_STOPS, CHAIN_STOPS[CHAIN_STOPS > 0.3]][b], struct)
        assert st[b] == one[0] == 0
        np.testing.assert_array_equal(y_out[b, :grids[b].size], one[1])
        np.testing.assert_array_equal(stats[b], one[2])
        assert t_last[b] == one[3]
        np.testing.assert_array_equal(y_last[b], one[4])


# --------------------------------------------------------------------------
# per-call costs: the rhs resolved once, the structure checked once
# --------------------------------------------------------------------------
def test_resolved_rhs_is_bitwise_the_rhs():
    """The rhs resolved once to its compiled entry point (what the internal runners pass) runs
    exactly the same integration as the jit function passed as it is: one run and a batch on
    pecfin's fish, and a chunked run on the chain with stops and structure."""
    from pecfin.solve.radau import BatchIntegrator, Integrator
    from pecfin.solve.radau.integrator import ResolvedRhs, resolved_rhs
    args = _pecfin_problem(3.0)
    fast = resolved_rhs(args[0])
    assert isinstance(fast, ResolvedRhs) and resolved_rhs(args[0]) is fast
    assert resolved_rhs(fast) is fast
    ref = solve(*args)
    run = Integrator(fast, *args[1:])
    run.advance()
    got = run.result()
    assert got[0] == ref[0] == 0
    for a, b in zip(got[1:], ref[1:]):
        np.testing.assert_array_equal(a, b)
    struct = np.array([2, 0, 0, 0, 2, 1, 3], dtype=np.int64)
    ps = [CHAIN_P, CHAIN_P * np.array([1, 1, 2, 1, 1, 1, 1, 0.5, 1.5])]
    batch = [BatchIntegrator(f, 0.0, CHAIN_Y0, CHAIN_T_OUT[:41], ps, 1e-6, 1e-8, 0.0, 100_000,
                             CHAIN_STOPS, struct) for f in (chain_rhs, resolved_rhs(chain_rhs))]
    while batch[1].advance(7):
        pass
    batch[0].advance()
    for a, b in zip(batch[0].result(), batch[1].result()):
        np.testing.assert_array_equal(a, b)
    # resume() (a changed problem) calls the resolved rhs from Python
    runs = [Integrator(f, 0.0, CHAIN_Y0, CHAIN_T_OUT[:41], CHAIN_P.copy(), 1e-6, 1e-8, 0.0,
                       100_000, CHAIN_STOPS, struct) for f in (chain_rhs, resolved_rhs(chain_rhs))]
    for r in runs:
        r.advance(t_until=0.4)
        r.p[0] *= 1.5
        r.resume()
        r.advance()
    for a, b in zip(runs[0].result(), runs[1].result()):
        np.testing.assert_array_equal(a, b)


def test_structure_is_checked_again_when_it_changes():
    """A structure that passed the check is remembered by its contents: the same array edited
    into an invalid one, or a valid one used with too few states, is still rejected."""
    y0 = np.array([1.0, 2.0])
    p = np.array([2.0, 1.0])
    good = np.array([1, 0, 0, 0, 1], dtype=np.int64)
    st, *_ = solve(misc_rhs, 0.0, y0, np.array([1.0]), p, 1e-6, 1e-9, 0.0, 100, None, good)
    assert st == 0
    good[4] = 0                         # position and velocity the same state
    with pytest.raises(ValueError, match="distinct"):
        solve(misc_rhs, 0.0, y0, np.array([1.0]), p, 1e-6, 1e-9, 0.0, 100, None, good)
    with pytest.raises(ValueError, match="indices"):
        solve(misc_rhs, 0.0, np.array([1.0]), np.array([1.0]), p, 1e-6, 1e-9, 0.0, 100, None,
              np.array([1, 0, 0, 0, 1], dtype=np.int64))
