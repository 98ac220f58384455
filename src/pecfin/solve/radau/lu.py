"""Small dense LU with partial pivoting (LAPACK getrf convention), for real and complex
matrices alike, and its triangular solves: the factorisations of the Newton systems
(:mod:`~pecfin.solve.radau.linalg`).

The loops are written for a compiler without reassociation (``SOLVER_FASTMATH``, which keeps
runs bitwise reproducible across processes): the LU's row updates run through row slices, which
vectorise, and the triangular solves' sums in four interleaved partial sums (:func:`dot4`),
which pipeline. Functions marked inline are inlined into their caller at numba's IR level.
"""
from numba import njit

from pecfin._jit import SOLVER_FASTMATH as FASTMATH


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
        ak = a[k, k + 1:hi]         # row slices: the update loop vectorises (real a: 2 x)
        for i in range(k + 1, hi):
            lik = a[i, k] * inv
            a[i, k] = lik
            if lik != 0.0:
                ai = a[i, k + 1:hi]
                for j in range(ak.shape[0]):
                    ai[j] -= lik * ak[j]
    return info


@njit(cache=True, fastmath=FASTMATH, inline="always")
def dot4(a, i, j0, j1, b):
    """sum_j a[i, j] b[j] over j0 <= j < j1 (j0 < j1) in four interleaved partial sums: four
    independent chains of multiply-adds that pipeline without reassociation (SOLVER_FASTMATH
    has none), where a single chain waits on each add."""
    s0 = a[i, j0] * b[j0]
    s1 = s0 * 0.0
    s2 = s1
    s3 = s1
    j = j0 + 1
    while j + 4 <= j1:
        s0 += a[i, j] * b[j]
        s1 += a[i, j + 1] * b[j + 1]
        s2 += a[i, j + 2] * b[j + 2]
        s3 += a[i, j + 3] * b[j + 3]
        j += 4
    while j < j1:
        s0 += a[i, j] * b[j]
        j += 1
    return (s0 + s1) + (s2 + s3)


@njit(cache=True, fastmath=FASTMATH, inline="always")
def lu_solve_block(a, lo, hi, piv, b):
    """Solve a[lo:hi, lo:hi] x = b[lo:hi] in place with factors from :func:`lu_block`."""
    if hi <= lo:
        return
    for k in range(lo, hi):
        m = piv[k]
        if m != k:
            tmp = b[k]
            b[k] = b[m]
            b[m] = tmp
    for i in range(lo + 1, hi):
        b[i] = b[i] - dot4(a, i, lo, i, b)
    b[hi - 1] = b[hi - 1] / a[hi - 1, hi - 1]
    for i in range(hi - 2, lo - 1, -1):
        b[i] = (b[i] - dot4(a, i, i + 1, hi, b)) / a[i, i]


@njit(cache=True, fastmath=FASTMATH)
def lu_factor(a, piv):
    """In-place LU with row pivoting (LAPACK getrf convention). 0 if regular."""
    return lu_block(a, 0, a.shape[0], piv)


@njit(cache=True, fastmath=FASTMATH, inline="always")
def lu_solve(a, piv, b):
    """Solve a x = b in place (b overwritten) with factors from lu_factor."""
    lu_solve_block(a, 0, a.shape[0], piv, b)
