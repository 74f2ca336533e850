"""Numba kernels for the contact LCP: Lemke's complementary pivoting.

Everything here is ``@njit(cache=True)`` and allocation free: the caller owns
all buffers, so the kernels can be called every time step from compiled code.
The user-facing documentation (statuses, tolerances, retry ladder) lives in
:mod:`prosthesis_env.lcp`; the constants of each kernel module are the single
source of truth: the statuses and the pivoting tolerances here, the
residual's in :mod:`.lcp_verify`, the retry ladder's in :mod:`.lcp_ladder`.
The other kernels: verification (:mod:`.lcp_verify`), the verified solve with
its regularised retries and PSOR fallback (:mod:`.lcp_ladder`: ``solve_kernel``),
the warm start from the previous step's basis (:mod:`.lcp_warm`), and the
box-friction projected Gauss-Seidel of the stepper (:mod:`.pgs`).

Variable numbering inside the Lemke tableau (n = problem size)::

    0 .. n-1      w_0 .. w_{n-1}
    n             z0 (artificial variable, covering vector e = ones)
    n+1 .. 2n     z_0 .. z_{n-1}
    2n+1          right-hand side column

Tableau (n rows, 2n+2 columns): ``[I, -e, -(M + reg I), q]``.  Its first n
columns always hold the current basis inverse B^-1, which the lexicographic
ratio test uses to break ties.
"""

import numpy as np
from numba import njit

from .lcp_verify import _compute_w

# ----------------------------------------------------------------------------
# statuses (plain ints so that numba code can use them)
SOLVED = 0
SOLVED_REGULARIZED = 1
FALLBACK = 2
FAILED = 3

# ----------------------------------------------------------------------------
# pivoting tolerances (relative, see prosthesis_env.lcp for the rationale)
PIV_TOL = 1e-11      # entering-column entry c_i counts as positive iff c_i > PIV_TOL * max|c|
TIE_TOL = 1e-11      # ratio tie: theta_i <= theta_min + TIE_TOL * max|x| / max|c|
                     # (so a tie choice makes no basic variable more negative than
                     #  TIE_TOL * max|x|); same rule, column-wise, for B^-1 ties


# ----------------------------------------------------------------------------
# helpers

@njit(cache=True)
def _pivot(T, n, r, c):
    """Gauss-Jordan pivot of the n x (2n+2) tableau on entry (r, c)."""
    ncol = 2 * n + 2
    inv = 1.0 / T[r, c]
    for j in range(ncol):
        T[r, j] *= inv
    T[r, c] = 1.0
    for i in range(n):
        if i == r:
            continue
        f = T[i, c]
        if f != 0.0:
            for j in range(ncol):
                T[i, j] -= f * T[r, j]
            T[i, c] = 0.0


@njit(cache=True)
def _complement(v, n):
    if v < n:
        return v + n + 1
    return v - n - 1


@njit(cache=True)
def _ratio_test(T, n, c, cand, z0row):
    """Lexicographic minimum-ratio test on entering column c.

    ``cand`` is an n-float scratch array.  If z0's row (``z0row``) is among
    the rows tied at the minimum ratio it is chosen (this ends Lemke).
    Returns the pivot row, or -1 on a ray (no entry > PIV_TOL * max|c|).
    """
    rhs = 2 * n + 1
    cmax = 0.0
    xmax = 0.0
    for i in range(n):
        a = abs(T[i, c])
        if a > cmax:
            cmax = a
        b = abs(T[i, rhs])
        if b > xmax:
            xmax = b
    if not (cmax > 0.0) or not np.isfinite(cmax) or not np.isfinite(xmax):
        return -1
    ptol = PIV_TOL * cmax
    # cand[i] = ratio theta_i >= 0 for rows with a positive entry, else -1
    tmin = np.inf
    for i in range(n):
        ci = T[i, c]
        if ci > ptol:
            x = T[i, rhs]
            if x < 0.0:          # round-off below zero: treat as degenerate 0
                x = 0.0
            t = x / ci
            cand[i] = t
            if t < tmin:
                tmin = t
        else:
            cand[i] = -1.0
    if tmin == np.inf:
        return -1
    tlim = tmin + TIE_TOL * xmax / cmax
    ncand = 0
    last = -1
    for i in range(n):
        if cand[i] >= 0.0:
            if cand[i] <= tlim:
                ncand += 1
                last = i
            else:
                cand[i] = -1.0
    if ncand == 1:
        return last
    if z0row >= 0 and cand[z0row] >= 0.0:
        return z0row
    # lexicographic tie-breaking with the rows of B^-1 (columns 0..n-1)
    for j in range(n):
        if ncand <= 1:
            break
        vmin = np.inf
        amax = 0.0
        for i in range(n):
            if cand[i] >= 0.0:
                v = T[i, j] / T[i, c]
                if v < vmin:
                    vmin = v
                a = abs(T[i, j])
                if a > amax:
                    amax = a
        vlim = vmin + TIE_TOL * amax / cmax
        ncand = 0
        for i in range(n):
            if cand[i] >= 0.0:
                if T[i, j] / T[i, c] <= vlim:
                    ncand += 1
                    last = i
                else:
                    cand[i] = -1.0
    if ncand == 1:
        return last
    # still tied within tolerance: take the largest pivot
    best = -1
    bc = -1.0
    for i in range(n):
        if cand[i] >= 0.0 and T[i, c] > bc:
            bc = T[i, c]
            best = i
    return best


@njit(cache=True)
def _lemke_core(M, q, n, z, T, basis, max_pivots, reg, shift):
    """Lemke on LCP(M + reg I, q - shift * z_in).  Writes z only (not w).

    ``z`` is read on entry when shift != 0 (proximal step) and is otherwise
    scratch; on return it holds the basic solution (clamped at 0).
    Returns (status, pivots) with status 0 (solved) or 3 (ray / pivot cap /
    non-finite data).
    """
    rhs = 2 * n + 1
    z0 = n
    # right-hand side and the most negative entry (largest index on exact ties,
    # which is the lexicographic choice for B^-1 = I)
    qmin = np.inf
    r = -1
    finite = True
    for i in range(n):
        qi = q[i]
        if shift != 0.0:
            qi -= shift * z[i]
        T[i, rhs] = qi
        if not np.isfinite(qi):
            finite = False
        if qi <= qmin:
            qmin = qi
            r = i
    if not finite:
        for i in range(n):
            z[i] = 0.0
        return FAILED, 0
    if qmin >= 0.0:
        # z = 0; leave a consistent all-w basis behind (B^-1 = I, x = q) so
        # that _refine sees a valid terminal tableau
        for i in range(n):
            z[i] = 0.0
            basis[i] = i
            for j in range(n):
                T[i, j] = 0.0
            T[i, i] = 1.0
        return SOLVED, 0
    for i in range(n):
        for j in range(n):
            T[i, j] = 0.0
            T[i, n + 1 + j] = -M[i, j]
        T[i, i] = 1.0
        T[i, n + 1 + i] -= reg
        T[i, n] = -1.0
        basis[i] = i
    # first pivot: z0 enters, w_r leaves
    _pivot(T, n, r, z0)
    basis[r] = z0
    z0row = r
    pivots = 1
    entering = _complement(r, n)
    status = FAILED
    while True:
        if pivots >= max_pivots:
            break
        row = _ratio_test(T, n, entering, z, z0row)
        if row < 0:
            break
        _pivot(T, n, row, entering)
        pivots += 1
        leaving = basis[row]
        basis[row] = entering
        if leaving == z0:
            status = SOLVED
            break
        entering = _complement(leaving, n)
    if status != SOLVED:
        # ray or pivot cap with z0 basic at (round-off) zero: the current
        # basis is complementary with z0 = 0, i.e. already a solution
        xmax = 0.0
        for i in range(n):
            a = abs(T[i, rhs])
            if a > xmax:
                xmax = a
        if T[z0row, rhs] <= TIE_TOL * xmax:
            status = SOLVED
    for i in range(n):
        z[i] = 0.0
    for i in range(n):
        b = basis[i]
        if b > n:
            x = T[i, rhs]
            z[b - n - 1] = x if x > 0.0 else 0.0
    return status, pivots


# ----------------------------------------------------------------------------
# public kernels

@njit(cache=True)
def lemke(M, q, n, z, w, T, basis, max_pivots, reg):
    """Lemke's method for w = (M + reg I) z + q, z >= 0, w >= 0, z.w = 0.

    Uses the leading n x n block of M and q[:n].  Writes z[:n] and
    w[:n] = M z + q (ORIGINAL M, without reg).  T: float64 workspace of shape
    >= (n, 2n+2); basis: int64 workspace of length >= n.
    Returns (status, pivots): status SOLVED (0) when z0 left the basis (or
    q >= 0: z = 0, 0 pivots; or a ray / the cap was hit with z0 basic at
    round-off zero, which is a complementary solution), FAILED (3) on a ray,
    after max_pivots pivots, or on non-finite q.  The result is NOT verified
    or refined here (see verify / solve_kernel).
    """
    status, pivots = _lemke_core(M, q, n, z, T, basis, max_pivots, reg, 0.0)
    _compute_w(M, q, n, z, w)
    return status, pivots


def workspace(nmax):
    """Allocate (T, basis) for problems up to size nmax (call once, reuse)."""
    T = np.zeros((nmax, 2 * nmax + 2), dtype=np.float64)
    basis = np.zeros(nmax, dtype=np.int64)
    return T, basis
