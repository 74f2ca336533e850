"""Numba kernels for the contact LCP: the verified solve and its retry ladder.

:func:`solve_kernel`: Lemke (:mod:`.lemke`) with the final basis refined
against M, then Lemke on M + reg I for a ladder of regularisations (with
proximal-point restarts), then projected Gauss-Seidel / SOR as the flagged
fallback; every answer is checked by :mod:`.lcp_verify`.  The user-facing
description lives in :mod:`prosthesis_env.lcp`.  Everything here is
``@njit(cache=True)`` and allocation free.
"""

import numpy as np
from numba import njit

from .lcp_verify import _compute_w, _residual, _scale
from .lemke import FAILED, FALLBACK, SOLVED, SOLVED_REGULARIZED, _lemke_core

# ----------------------------------------------------------------------------
# the ladder's constants (see prosthesis_env.lcp for the rationale)
REG_LADDER_FIRST = 1e-6   # regularisation retries: reg = 1e-6, 1e-5, 1e-4 * scale(M)
REG_LADDER_STEPS = 3
PROX_ITERS = 10      # proximal-point restarts per regularised retry (see _try_regularized)
REFINE_ITERS = 20    # iterative-refinement steps on a terminal basis (see _refine)
REFINE_CONTRACT = 0.5     # ... which stops once |dx_k| > REFINE_CONTRACT * |dx_k-1|
PSOR_ITERS = 300     # projected Gauss-Seidel sweeps of the generic fallback
PSOR_CHECK = 25      # PSOR checks its residual every PSOR_CHECK sweeps
PSOR_DIAG_FLOOR = 1e-3    # PSOR divisor d_i = max(M_ii, PSOR_DIAG_FLOOR * scale(M))
PSOR_OMEGA = 1.0     # relaxation (1.0 = plain projected Gauss-Seidel)


@njit(cache=True)
def _basis_to_z(T, n, basis, z, clamp):
    rhs = 2 * n + 1
    for j in range(n):
        z[j] = 0.0
    for k in range(n):
        b = basis[k]
        if b > n:
            x = T[k, rhs]
            if clamp and x < 0.0:
                x = 0.0
            z[b - n - 1] = x
    return


@njit(cache=True)
def _refine(M, q, n, z, T, basis, iters, tol):
    """Iterative refinement of a terminal Lemke basis against the ORIGINAL M.

    After Lemke on M + reg I ended with z0 non-basic, T[:, :n] holds the
    inverse of the (regularised) basis matrix B_reg and T[:, rhs] the basic
    values x.  With B the same basis matrix built from the original M, this
    iterates  x <- x + B_reg^-1 (q - B x)  (column n, z0's, is scratch for
    the residual q - B x), i.e. it solves the original equations of the
    final active set (a singular but consistent B is fine: the iteration
    does not move along its null space).  Checks the LCP residual after
    every step and undoes a step that did not lower it, then stops; also
    stops once the corrections stop contracting (|dx_k| > REFINE_CONTRACT *
    |dx_k-1|, Wilkinson's rule: an inconsistent system would otherwise let
    z drift off to infinity).  z holds the best iterate (clamped at 0).
    Returns (steps, residual).  Also used for reg = 0, where it is plain
    iterative refinement of an ill-conditioned basis.
    """
    rhs = 2 * n + 1
    for k in range(n):
        if basis[k] == n:   # z0 still basic (degenerate termination): skip
            _basis_to_z(T, n, basis, z, True)
            return 0, _residual(M, q, n, z)
    _basis_to_z(T, n, basis, z, True)
    res = _residual(M, q, n, z)
    k = 0
    dxprev = np.inf
    while k < iters and res > tol:
        _basis_to_z(T, n, basis, z, False)
        # r = q + M z - w_basic  (stored in column n)
        for i in range(n):
            s = q[i]
            for j in range(n):
                s += M[i, j] * z[j]
            T[i, n] = s
        for kk in range(n):
            b = basis[kk]
            if b < n:
                T[b, n] -= T[kk, rhs]
        # x += B_reg^-1 r
        dxn = 0.0
        for kk in range(n):
            s = 0.0
            for j in range(n):
                s += T[kk, j] * T[j, n]
            T[kk, rhs] += s
            a = abs(s)
            if a > dxn:
                dxn = a
        k += 1
        _basis_to_z(T, n, basis, z, True)
        r2 = _residual(M, q, n, z)
        if k > 1 and not (dxn <= REFINE_CONTRACT * dxprev):
            # corrections do not contract (inconsistent / too ill-conditioned
            # system): keep this step only if it helped, then stop
            if r2 < res:
                return k, r2
            r2 = np.inf
        dxprev = dxn
        if not (r2 < res):
            # no progress: undo this step (r is still in column n) and stop
            for kk in range(n):
                s = 0.0
                for j in range(n):
                    s += T[kk, j] * T[j, n]
                T[kk, rhs] -= s
            _basis_to_z(T, n, basis, z, True)
            return k, _residual(M, q, n, z)
        res = r2
    return k, res


@njit(cache=True)
def _try_regularized(M, q, n, z, T, basis, max_pivots, tol, reg):
    """One rung of the regularisation ladder.

    Solves LCP(M + reg I, q) by Lemke and refines the final basis against the
    original M (:func:`_refine`).  If that does not verify, up to PROX_ITERS
    proximal-point steps follow: z_{k+1} = LCP(M + reg I, q - reg z_k), each
    refined the same way (a fixed point of the proximal map solves the
    ORIGINAL LCP(M, q) exactly).  Stops as soon as the residual on the
    ORIGINAL M is <= tol.
    Returns (accepted, pivots, residual_on_original_M).
    """
    st, piv = _lemke_core(M, q, n, z, T, basis, max_pivots, reg, 0.0)
    total = piv
    if st != SOLVED:
        return False, total, np.inf
    _k, res = _refine(M, q, n, z, T, basis, REFINE_ITERS, tol)
    k = 0
    while res > tol and k < PROX_ITERS:
        st, piv = _lemke_core(M, q, n, z, T, basis, max_pivots, reg, reg)
        total += piv
        if st != SOLVED:
            return False, total, np.inf
        _k, res = _refine(M, q, n, z, T, basis, REFINE_ITERS, tol)
        k += 1
    return res <= tol, total, res


@njit(cache=True)
def _psor(M, q, n, z, floor, iters, tol):
    """Projected Gauss-Seidel / SOR on LCP(M, q), warm-started from z.

    z_i <- max(0, z_i - omega * (M z + q)_i / d_i), d_i = max(M_ii, floor):
    rows with a ~0 (or negative) diagonal get the regularisation ``floor`` as
    divisor.  Its fixed points are exactly the solutions of the ORIGINAL LCP.
    Returns (sweeps, residual).
    """
    res = np.inf
    k = 0
    while k < iters:
        for i in range(n):
            wi = q[i]
            for j in range(n):
                wi += M[i, j] * z[j]
            d = M[i, i]
            if not (d > floor):
                d = floor
            v = z[i] - PSOR_OMEGA * wi / d
            z[i] = v if v > 0.0 else 0.0
        k += 1
        if k % PSOR_CHECK == 0 or k == iters:
            res = _residual(M, q, n, z)
            if res <= tol or not np.isfinite(res):
                break
    return k, res


@njit(cache=True)
def solve_kernel(M, q, n, z, w, T, basis, max_pivots, tol):
    """Verified LCP solve: Lemke -> regularised Lemke ladder -> PSOR fallback.

    Returns (status, pivots, reg_used, residual); writes z[:n] and
    w[:n] = M z + q (original M).  ``pivots`` is summed over all attempts.

    1. Lemke with reg = 0, final basis refined (_refine); SOLVED if the
       residual on the original M is <= tol.
    2. for reg = 1e-6, 1e-5, 1e-4 times _scale(M): _try_regularized (Lemke
       on M + reg I, refinement against M, up to PROX_ITERS proximal
       restarts); SOLVED_REGULARIZED as soon as the
       residual on the ORIGINAL M is <= tol (strict: ``ok`` always means
       verified at tol on the problem that was posed).
    3. PSOR on the original M (divisor floor PSOR_DIAG_FLOOR * scale),
       warm-started from the best candidate of steps 1-2 (if any); the better
       of PSOR's result and that candidate is returned with status FALLBACK
       (residual reported, may be > tol), or FAILED (z = 0, w = q,
       residual = inf) if nothing finite came out.
    While the ladder runs, ``w`` holds the best candidate z so far (no
    allocation); it is overwritten with M z + q at the end.
    """
    best = np.inf
    best_reg = 0.0
    st, piv = _lemke_core(M, q, n, z, T, basis, max_pivots, 0.0, 0.0)
    total = piv
    if st == SOLVED:
        _k, res = _refine(M, q, n, z, T, basis, REFINE_ITERS, tol)
    else:
        res = _residual(M, q, n, z)
    if st == SOLVED and res <= tol:
        _compute_w(M, q, n, z, w)
        return SOLVED, total, 0.0, res
    if res < best:
        best = res
        for i in range(n):
            w[i] = z[i]
    scale = _scale(M, n)
    reg = REG_LADDER_FIRST * scale
    for _k in range(REG_LADDER_STEPS):
        acc, piv, res = _try_regularized(M, q, n, z, T, basis, max_pivots, tol, reg)
        total += piv
        if acc:
            _compute_w(M, q, n, z, w)
            return SOLVED_REGULARIZED, total, reg, res
        if res < best:
            best = res
            best_reg = reg
            for i in range(n):
                w[i] = z[i]
        reg *= 10.0
    # generic fallback: PSOR from the best candidate (or from 0)
    if best < np.inf:
        for i in range(n):
            z[i] = w[i]
    else:
        for i in range(n):
            z[i] = 0.0
    floor = PSOR_DIAG_FLOOR * scale
    _it, pres = _psor(M, q, n, z, floor, PSOR_ITERS, tol)
    if pres <= best:
        best = pres
        best_reg = floor
    else:
        for i in range(n):
            z[i] = w[i]
    if not np.isfinite(best):
        for i in range(n):
            z[i] = 0.0
            w[i] = q[i]
        return FAILED, total, 0.0, np.inf
    _compute_w(M, q, n, z, w)
    return FALLBACK, total, best_reg, best
