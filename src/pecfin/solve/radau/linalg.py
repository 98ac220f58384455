"""The linear algebra of the Newton iterations: the finite-difference Jacobian, small LU
routines, the structured solve of (c I - J) x = b (with groups: one LU per group and a Schur
complement for the hub, :func:`couple_groups`), and the error norms.

Every system the core solves is one of the two shifted matrices c I - J, c = gamma/h (real)
or c = (alpha - i beta)/h (complex), of the block-diagonalised Radau IIA Newton matrix. The
state's structure (:func:`split_structure`) shrinks them: positions are eliminated and the
quadratures get their own small system (:func:`newton_solve`). The LU factorisation is
a small compiled partial-pivoting routine (LAPACK getrf convention), for real and complex
matrices alike.

Functions marked inline are inlined into their caller at numba's IR level, under the
caller's fast-math flags.
"""
import numpy as np
from numba import njit

from pecfin._jit import SOLVER_FASTMATH as FASTMATH
from pecfin.solve.radau.tableau import ALPHA, BETA, EPS, GAMMA, GROUP_MIN

# --- small dense LU with partial pivoting (real or complex) ----------------------------------
@njit(cache=True, fastmath=FASTMATH, inline="always")
def lu_block(a, lo, hi, piv):
    """In-place LU with row pivoting (LAPACK getrf convention) of the diagonal block
    a[lo:hi, lo:hi] (rows swapped within the block's columns only); piv[k] the absolute row
    swapped with row k. 0 if regular."""
    info = 0
    for k in range(lo, hi):
        m = k
        amax = abs(a[k, k])
        for i in range(k + 1, hi):
            v = abs(a[i, k])
            if v > amax:
                amax = v
                m = i
        piv[k] = m
        if amax == 0.0:
            info = k - lo + 1
            continue
        if m != k:
            for j in range(lo, hi):
                tmp = a[k, j]
                a[k, j] = a[m, j]
                a[m, j] = tmp
        inv = 1.0 / a[k, k]
        for i in range(k + 1, hi):
            lik = a[i, k] * inv
            a[i, k] = lik
            if lik != 0.0:
                for j in range(k + 1, hi):
                    a[i, j] -= lik * a[k, j]
    return info


@njit(cache=True, fastmath=FASTMATH, inline="always")
def lu_solve_block(a, lo, hi, piv, b):
    """Solve a[lo:hi, lo:hi] x = b[lo:hi] in place with factors from :func:`lu_block`."""
    for k in range(lo, hi):
        m = piv[k]
        if m != k:
            tmp = b[k]
            b[k] = b[m]
            b[m] = tmp
    for i in range(lo, hi):
        s = b[i]
        for j in range(lo, i):
            s -= a[i, j] * b[j]
        b[i] = s
    for i in range(hi - 1, lo - 1, -1):
        s = b[i]
        for j in range(i + 1, hi):
            s -= a[i, j] * b[j]
        b[i] = s / a[i, i]


@njit(cache=True, fastmath=FASTMATH)
def lu_factor(a, piv):
    """In-place LU with row pivoting (LAPACK getrf convention). 0 if regular."""
    return lu_block(a, 0, a.shape[0], piv)


@njit(cache=True, fastmath=FASTMATH, inline="always")
def lu_solve(a, piv, b):
    """Solve a x = b in place (b overwritten) with factors from lu_factor."""
    lu_solve_block(a, 0, a.shape[0], piv, b)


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
    members, gstart = _groups(struct, n)
    core = np.empty(n - npos - nq, dtype=np.int64)
    loc = np.full(n, -1, dtype=np.int64)
    m = 0
    for i in members:                       # the groups first, in order (see _groups)
        kind[i] = 3
        core[m] = i
        loc[i] = m
        m += 1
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
def _groups(struct, n):
    """The groups of ``struct``'s optional tail ``[n_groups, sizes..., members...]`` if the
    grouped solve is used (at least two groups, each of at least max(GROUP_MIN, k) members, k
    the size of the hub: the core states in no group), else empty: (members in group order,
    group boundaries in the core [n_groups + 1])."""
    none = (np.empty(0, dtype=np.int64), np.empty(0, dtype=np.int64))
    if struct.shape[0] == 0:
        return none
    npos, nq, ni = struct[0], struct[1], struct[2]
    base = 3 + 2 * npos + nq + ni
    if struct.shape[0] <= base or struct[base] < 2:
        return none
    g = struct[base]
    sizes = struct[base + 1:base + 1 + g]
    total = 0
    for i in range(g):
        total += sizes[i]
    k = n - npos - nq - total
    for i in range(g):
        if sizes[i] < max(GROUP_MIN, k):
            return none
    gstart = np.empty(g + 1, dtype=np.int64)
    gstart[0] = 0
    for i in range(g):
        gstart[i + 1] = gstart[i] + sizes[i]
    return struct[base + 1 + g:base + 1 + g + total].copy(), gstart


@njit(cache=True)
def group_bounds(struct, n):
    """The boundaries of the groups in the core (as :func:`split_structure` orders it), or an
    empty array when the Newton systems are solved without groups."""
    return _groups(struct, n)[1]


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
    (complex: e2, q2); see :func:`newton_solve`."""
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
def _subtract_hub_rows(e1, e2, r, row, hs, c0, c1):
    """Row r of e1 and e2 less ``row`` times the hub rows (from ``hs`` on), in columns
    c0..c1-1: the elimination step of :func:`couple_groups`."""
    for col in range(c0, c1):
        s1 = e1[r, col]
        s2 = e2[r, col]
        for b in range(row.shape[0]):
            s1 -= row[b] * e1[hs + b, col]
            s2 -= row[b] * e2[hs + b, col]
        e1[r, col] = s1
        e2[r, col] = s2


@njit(cache=True, fastmath=FASTMATH)
def couple_groups(e1, e2, gstart):
    """Make the core matrices e1 (real) and e2 (complex) block-arrow shaped (no-op without
    groups): with the core ordered [G_1, ..., G_g, H], a group's rows couple to another group
    only through the hub rows, A_{Gi,Gj} = C_i A_{H,Gj} (j != i); subtracting C_i times the hub
    rows from group i's rows removes those blocks. C_i is fitted by least squares on the other
    groups' columns of e1 (the relation holds for any shift, so the same C_i serves e2) and is
    stored in the cleared block, at the first k columns of group i + 1 (cyclically)."""
    g = gstart.shape[0] - 1
    if g < 2:
        return
    m = e1.shape[0]
    hs = gstart[g]
    k = m - hs
    nrm = np.empty((k, k))
    npiv = np.empty(k, dtype=np.int64)
    row = np.empty(k)
    for i in range(g):
        lo, hi = gstart[i], gstart[i + 1]
        cs = gstart[(i + 1) % g]           # where C_i is kept
        # normal matrix of the hub rows on the other groups' columns
        tr = 0.0
        for a in range(k):
            for b in range(k):
                acc = 0.0
                for x in range(hs):
                    if x < lo or x >= hi:
                        acc += e1[hs + a, x] * e1[hs + b, x]
                nrm[a, b] = acc
            tr += nrm[a, a]
        for a in range(k):
            nrm[a, a] += 1e-13 * tr + 1e-300
        lu_factor(nrm, npiv)
        for r in range(lo, hi):
            for b in range(k):
                acc = 0.0
                for x in range(hs):
                    if x < lo or x >= hi:
                        acc += e1[r, x] * e1[hs + b, x]
                row[b] = acc
            lu_solve(nrm, npiv, row)        # C_i's row r (nrm is symmetric)
            _subtract_hub_rows(e1, e2, r, row, hs, lo, hi)     # the group's own columns
            _subtract_hub_rows(e1, e2, r, row, hs, hs, m)      # and the hub's
            for b in range(k):
                e1[r, cs + b] = row[b]
                e2[r, cs + b] = row[b]


@njit(cache=True, fastmath=FASTMATH)
def factor(e, piv, gstart):
    """LU factors of a core matrix (after :func:`couple_groups`), in place: without groups
    :func:`lu_factor`; with groups, each group's diagonal block, Z_i = A_{Gi,Gi}^-1 A_{Gi,H} in
    place of A_{Gi,H}, and the hub's Schur complement S = A_HH - sum_i A_{H,Gi} Z_i. 0 if
    regular."""
    g = gstart.shape[0] - 1
    if g < 2:
        return lu_factor(e, piv)
    m = e.shape[0]
    hs = gstart[g]
    info = 0
    tmp = np.empty_like(e[0])
    for i in range(g):
        lo, hi = gstart[i], gstart[i + 1]
        info += lu_block(e, lo, hi, piv)
        for col in range(hs, m):
            for r in range(lo, hi):
                tmp[r] = e[r, col]
            lu_solve_block(e, lo, hi, piv, tmp)
            for r in range(lo, hi):
                e[r, col] = tmp[r]
        for a in range(hs, m):
            for col in range(hs, m):
                s = e[a, col]
                for r in range(lo, hi):
                    s -= e[a, r] * e[r, col]
                e[a, col] = s
    return info + lu_block(e, hs, m, piv)


@njit(cache=True, fastmath=FASTMATH, inline="always")
def factor_solve(e, piv, gstart, x):
    """Solve A x = b in place (x holds b) with the factors of :func:`factor`."""
    g = gstart.shape[0] - 1
    if g < 2:
        lu_solve(e, piv, x)
        return
    m = e.shape[0]
    hs = gstart[g]
    k = m - hs
    for i in range(g):                      # b_Gi - C_i b_H, then the group's block solve
        lo, hi = gstart[i], gstart[i + 1]
        cs = gstart[(i + 1) % g]
        for r in range(lo, hi):
            s = x[r]
            for b in range(k):
                s -= e[r, cs + b] * x[hs + b]
            x[r] = s
        lu_solve_block(e, lo, hi, piv, x)
    for a in range(hs, m):                  # the hub: S x_H = b_H - sum_i A_{H,Gi} y_i
        s = x[a]
        for r in range(hs):
            s -= e[a, r] * x[r]
        x[a] = s
    lu_solve_block(e, hs, m, piv, x)
    for r in range(hs):                     # x_Gi = y_i - Z_i x_H
        s = x[r]
        for b in range(k):
            s -= e[r, hs + b] * x[hs + b]
        x[r] = s


@njit(cache=True, fastmath=FASTMATH, inline="always")
def newton_solve(c, e, piv, qm, qpiv, jac, b, xr, xq, core, pos, vel, quad, gstart):
    """Solve (c I - J) x = b in place (b real or complex) by block elimination.

    The state splits into positions P with y_P' = y_V exactly (V, their velocities, are part
    of the core C), quadratures Q that no core or position derivative depends on, and the
    core C. Then x_P = (b_P + x_V) / c, the core solves the reduced system
    (c I - J_CC - J_CP E_V / c) x_C = b_C + J_CP b_P / c (factors ``e``), and the
    quadratures (c I - J_QQ) x_Q = b_Q + J_QC x_C + J_QP x_P (factors ``qm``). With no
    structure C is the whole state and this is the plain LU solve. ``gstart``: the core's
    groups (:func:`group_bounds`; empty for none), whose factors ``e`` are those of
    :func:`couple_groups` and :func:`factor`.
    """
    m = core.shape[0]
    npos = pos.shape[0]
    ci = 1.0 / c
    for a in range(m):
        s = b[core[a]]
        for k in range(npos):
            s += jac[core[a], pos[k]] * b[pos[k]] * ci
        xr[a] = s
    factor_solve(e, piv, gstart, xr)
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
