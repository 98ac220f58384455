"""The linear algebra of the Newton iterations: the finite-difference Jacobian, small LU
routines, the structured solve of (c I - J) x = b, and the error norms.

Every system the core solves is one of the two shifted matrices c I - J, c = gamma/h (real)
or c = (alpha - i beta)/h (complex), of the block-diagonalised Radau IIA Newton matrix. The
state's structure (:func:`split_structure`) shrinks them: positions are eliminated and the
quadratures get their own small system (:func:`structured_solve`). The LU factorisation is
a small compiled partial-pivoting routine (LAPACK getrf convention), for real and complex
matrices alike.

Functions marked inline are inlined into their caller at numba's IR level, under the
caller's fast-math flags.
"""
import numpy as np
from numba import njit

from pecfin._jit import FASTMATH
from pecfin.solve.radau.tableau import ALPHA, BETA, EPS, GAMMA


# --- small dense LU with partial pivoting (real or complex) ----------------------------------
@njit(cache=True, fastmath=FASTMATH)
def lu_factor(a, piv):
    """In-place LU with row pivoting (LAPACK getrf convention). 0 if regular."""
    n = a.shape[0]
    info = 0
    for k in range(n):
        m = k
        amax = abs(a[k, k])
        for i in range(k + 1, n):
            v = abs(a[i, k])
            if v > amax:
                amax = v
                m = i
        piv[k] = m
        if amax == 0.0:
            info = k + 1
            continue
        if m != k:
            for j in range(n):
                tmp = a[k, j]
                a[k, j] = a[m, j]
                a[m, j] = tmp
        inv = 1.0 / a[k, k]
        for i in range(k + 1, n):
            lik = a[i, k] * inv
            a[i, k] = lik
            if lik != 0.0:
                for j in range(k + 1, n):
                    a[i, j] -= lik * a[k, j]
    return info


@njit(cache=True, fastmath=FASTMATH, inline="always")
def lu_solve(a, piv, b):
    """Solve a x = b in place (b overwritten) with factors from lu_factor."""
    n = a.shape[0]
    for k in range(n):
        m = piv[k]
        if m != k:
            tmp = b[k]
            b[k] = b[m]
            b[m] = tmp
    for i in range(n):
        s = b[i]
        for j in range(i):
            s -= a[i, j] * b[j]
        b[i] = s
    for i in range(n - 1, -1, -1):
        s = b[i]
        for j in range(i + 1, n):
            s -= a[i, j] * b[j]
        b[i] = s / a[i, i]


# --- norms and checks ------------------------------------------------------------------------
@njit(cache=True, fastmath=FASTMATH, inline="always")
def all_finite(v):
    for i in range(v.shape[0]):
        if not np.isfinite(v[i]):
            return False
    return True


@njit(cache=True)
def rms(v, scal):
    """RMS of v_i / scal_i (exact IEEE arithmetic: the initial step's estimates)."""
    s = 0.0
    n = v.shape[0]
    for i in range(n):
        q = v[i] / scal[i]
        s += q * q
    return np.sqrt(s / n)


@njit(cache=True, fastmath=FASTMATH, inline="always")
def rms_scaled(v, iscal):
    """RMS of v_i * iscal_i (iscal: inverse error scales)."""
    s = 0.0
    n = v.shape[0]
    for i in range(n):
        q = v[i] * iscal[i]
        s += q * q
    return np.sqrt(s / n)


# --- the structured Newton systems -----------------------------------------------------------
@njit(cache=True)
def split_structure(struct, n):
    """Decode ``struct`` (see :func:`pecfin.solve.radau.solve`): core, pos, vel, the position of
    each vel in the core, quad, and the Jacobian columns to difference (all but the inert)."""
    npos = nq = ni = 0
    if struct.shape[0] > 0:
        npos, nq, ni = struct[0], struct[1], struct[2]
    pos = struct[3:3 + npos].copy()
    vel = struct[3 + npos:3 + 2 * npos].copy()
    quad = struct[3 + 2 * npos:3 + 2 * npos + nq].copy()
    inert = struct[3 + 2 * npos + nq:3 + 2 * npos + nq + ni]
    kind = np.zeros(n, dtype=np.int64)
    for k in range(npos):
        kind[pos[k]] = 1
    for k in range(nq):
        kind[quad[k]] = 2
    core = np.empty(n - npos - nq, dtype=np.int64)
    loc = np.full(n, -1, dtype=np.int64)
    m = 0
    for i in range(n):
        if kind[i] == 0:
            core[m] = i
            loc[i] = m
            m += 1
    vloc = np.empty(npos, dtype=np.int64)
    for k in range(npos):
        vloc[k] = loc[vel[k]]
    cols = np.ones(n, dtype=np.bool_)
    for k in range(ni):
        cols[inert[k]] = False
    return core, pos, vel, vloc, quad, cols


@njit(cache=True)
def fd_jacobian(rhs, t, y, f0, p, jac, cols):
    """Forward differences over the columns in ``cols`` (the others stay as they are: zero);
    returns the number of rhs calls."""
    n = y.shape[0]
    calls = 0
    for j in range(n):
        if not cols[j]:
            continue
        ysafe = y[j]
        delt = np.sqrt(EPS * max(1e-5, abs(ysafe)))
        y[j] = ysafe + delt
        delt = y[j] - ysafe
        fj = rhs(t, y, p)
        calls += 1
        y[j] = ysafe
        for i in range(n):
            jac[i, j] = (fj[i] - f0[i]) / delt
    return calls


@njit(cache=True, fastmath=FASTMATH, inline="always")
def _shifted(jac, idx, fac1, mc, e1, e2):
    """e1 = fac1 I - J[idx, idx] and e2 = mc I - J[idx, idx]."""
    for a in range(idx.shape[0]):
        for b in range(idx.shape[0]):
            e1[a, b] = -jac[idx[a], idx[b]]
            e2[a, b] = -jac[idx[a], idx[b]]
        e1[a, a] += fac1
        e2[a, a] += mc


@njit(cache=True, fastmath=FASTMATH)
def build_matrices(jac, h, e1, e2, q1, q2, core, pos, vloc, quad):
    """The reduced iteration matrices for c = gamma/h (real: e1, q1) and c = (alpha - i beta)/h
    (complex: e2, q2); see :func:`structured_solve`."""
    fac1 = GAMMA / h
    mc = complex(ALPHA / h, -BETA / h)
    _shifted(jac, core, fac1, mc, e1, e2)
    for a in range(core.shape[0]):
        for k in range(pos.shape[0]):           # J_CP x_P with x_P = (b_P + x_V) / c
            jk = jac[core[a], pos[k]]
            e1[a, vloc[k]] -= jk / fac1
            e2[a, vloc[k]] -= jk / mc
    _shifted(jac, quad, fac1, mc, q1, q2)


@njit(cache=True, fastmath=FASTMATH, inline="always")
def structured_solve(c, e, piv, qm, qpiv, jac, b, xr, xq, core, pos, vel, quad):
    """Solve (c I - J) x = b in place (b real or complex) by block elimination.

    The state splits into positions P with y_P' = y_V exactly (V, their velocities, are part
    of the core C), quadratures Q that no core or position derivative depends on, and the
    core C. Then x_P = (b_P + x_V) / c, the core solves the reduced system
    (c I - J_CC - J_CP E_V / c) x_C = b_C + J_CP b_P / c (factors ``e``), and the
    quadratures (c I - J_QQ) x_Q = b_Q + J_QC x_C + J_QP x_P (factors ``qm``). With no
    structure C is the whole state and this is the plain LU solve.
    """
    m = core.shape[0]
    npos = pos.shape[0]
    ci = 1.0 / c
    for a in range(m):
        s = b[core[a]]
        for k in range(npos):
            s += jac[core[a], pos[k]] * b[pos[k]] * ci
        xr[a] = s
    lu_solve(e, piv, xr)
    nq = quad.shape[0]
    for a in range(nq):
        s = b[quad[a]]
        for j in range(m):
            s += jac[quad[a], core[j]] * xr[j]
        xq[a] = s
    for a in range(m):
        b[core[a]] = xr[a]
    for k in range(npos):
        x = (b[pos[k]] + b[vel[k]]) * ci
        b[pos[k]] = x
        for a in range(nq):
            xq[a] += jac[quad[a], pos[k]] * x
    lu_solve(qm, qpiv, xq)
    for a in range(nq):
        b[quad[a]] = xq[a]
