"""Numba kernels for the contact LCP: warm start from the previous step's active pattern.

:func:`solve_pattern` tries the last step's complementary basis (one small verified linear
solve); :func:`solve_kernel_warm` falls back to :func:`~.lcp_ladder.solve_kernel` and keeps the
pattern for the next step.  ``@njit(cache=True)`` and allocation free.
"""

import numpy as np
from numba import njit

from .lcp_ladder import solve_kernel
from .lcp_verify import _compute_w, _residual
from .lemke import SOLVED


@njit(cache=True)
def solve_pattern(M, q, n, z, w, T, pattern, tol):
    """Try the complementary basis ``pattern`` (pattern[i] = 1: z_i basic, w_i = 0).

    Solves M_BB z_B = -q_B by Gaussian elimination with partial pivoting (in T), sets the other
    z to 0 and accepts only if the answer verifies (residual on M <= tol, the same test as
    every Lemke answer).  Returns (accepted, residual).  A time-stepper whose contact state did
    not change since the last step usually has the same basis: this skips Lemke's pivots.
    """
    nb = 0
    for i in range(n):
        if pattern[i] != 0:
            nb += 1
    # T[:, :nb] = M_BB, T[:, nb] = -q_B  (rows/cols compressed)
    r = 0
    for i in range(n):
        if pattern[i] == 0:
            continue
        c = 0
        for j in range(n):
            if pattern[j] != 0:
                T[r, c] = M[i, j]
                c += 1
        T[r, nb] = -q[i]
        r += 1
    for k in range(nb):
        piv = k
        big = abs(T[k, k])
        for i in range(k + 1, nb):
            a = abs(T[i, k])
            if a > big:
                big = a
                piv = i
        if not (big > 1e-300):
            return False, np.inf
        if piv != k:
            for j in range(k, nb + 1):
                tmp = T[k, j]
                T[k, j] = T[piv, j]
                T[piv, j] = tmp
        inv = 1.0 / T[k, k]
        for i in range(k + 1, nb):
            f = T[i, k] * inv
            if f != 0.0:
                for j in range(k + 1, nb + 1):
                    T[i, j] -= f * T[k, j]
    for k in range(nb - 1, -1, -1):
        s = T[k, nb]
        for j in range(k + 1, nb):
            s -= T[k, j] * T[j, nb]
        T[k, nb] = s / T[k, k]
    r = 0
    for i in range(n):
        if pattern[i] != 0:
            z[i] = T[r, nb]
            r += 1
        else:
            z[i] = 0.0
    for i in range(n):
        if z[i] < 0.0:
            # a basic variable went negative beyond round-off: this basis no longer holds
            if z[i] < -tol * 1e3:
                return False, np.inf
            z[i] = 0.0
    res = _residual(M, q, n, z)
    if res <= tol:
        _compute_w(M, q, n, z, w)
        return True, res
    return False, res


@njit(cache=True)
def solve_kernel_warm(M, q, n, z, w, T, basis, max_pivots, tol, pattern, use_pattern):
    """:func:`solve_kernel` preceded by a verified warm start from ``pattern`` (when
    ``use_pattern``); on return ``pattern`` holds the basis of an unregularised solution
    (z_i > 0), or is cleared.  Returns (status, pivots, reg, residual, warm_used)."""
    if use_pattern:
        ok, res = solve_pattern(M, q, n, z, w, T, pattern, tol)
        if ok:
            return SOLVED, 0, 0.0, res, True
    st, piv, reg, res = solve_kernel(M, q, n, z, w, T, basis, max_pivots, tol)
    for i in range(n):
        pattern[i] = 1 if (st == SOLVED and z[i] > 0.0) else 0
    return st, piv, reg, res, False
