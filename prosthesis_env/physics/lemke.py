"""Numba kernels for the contact LCP: Lemke's method, verification, fallbacks.

Everything here is ``@njit(cache=True)`` and allocation free: the caller owns
all buffers, so the kernels can be called every time step from compiled code.
The user-facing documentation (statuses, tolerances, retry ladder) lives in
:mod:`prosthesis_env.lcp`; the constants below are the single source of truth.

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

# ----------------------------------------------------------------------------
# statuses (plain ints so that numba code can use them)
SOLVED = 0
SOLVED_REGULARIZED = 1
FALLBACK = 2
FAILED = 3

# ----------------------------------------------------------------------------
# tolerances (all relative, see prosthesis_env.lcp for the rationale)
PIV_TOL = 1e-11      # entering-column entry c_i counts as positive iff c_i > PIV_TOL * max|c|
TIE_TOL = 1e-11      # ratio tie: theta_i <= theta_min + TIE_TOL * max|x| / max|c|
                     # (so a tie choice makes no basic variable more negative than
                     #  TIE_TOL * max|x|); same rule, column-wise, for B^-1 ties
RES_FLOOR = 1e-3     # floor of the residual's row scale, x a-priori row size (see _residual)
RES_CAP = 1e4        # cap of the residual's row / variable scales, x a-priori size
REG_LADDER_FIRST = 1e-6   # regularisation retries: reg = 1e-6, 1e-5, 1e-4 * scale(M)
REG_LADDER_STEPS = 3
PROX_ITERS = 10      # proximal-point restarts per regularised retry (see _try_regularized)
REFINE_ITERS = 20    # iterative-refinement steps on a terminal basis (see _refine)
REFINE_CONTRACT = 0.5     # ... which stops once |dx_k| > REFINE_CONTRACT * |dx_k-1|
PSOR_ITERS = 300     # projected Gauss-Seidel sweeps of the generic fallback
PSOR_CHECK = 25      # PSOR checks its residual every PSOR_CHECK sweeps
PSOR_DIAG_FLOOR = 1e-3    # PSOR divisor d_i = max(M_ii, PSOR_DIAG_FLOOR * scale(M))
PSOR_OMEGA = 1.0     # relaxation (1.0 = plain projected Gauss-Seidel)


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


@njit(cache=True)
def _compute_w(M, q, n, z, w):
    for i in range(n):
        s = q[i]
        for j in range(n):
            s += M[i, j] * z[j]
        w[i] = s


@njit(cache=True)
def _scale(M, n):
    """max |M_ii|, or max |M_ij| if the diagonal is all zero, or 1.0 if M == 0."""
    d = 0.0
    for i in range(n):
        a = abs(M[i, i])
        if a > d:
            d = a
    if d == 0.0:
        for i in range(n):
            for j in range(n):
                a = abs(M[i, j])
                if a > d:
                    d = a
    if d == 0.0 or not np.isfinite(d):
        d = 1.0
    return d


@njit(cache=True)
def _residual(M, q, n, z):
    """Scaled residual of z for LCP(M, q) without writing anything.

    Notation: w = M z + q, qs = max|q|, zs = max|z|, Zp = qs / scale(M)
    (an a-priori size of z: what it takes to change w by qs), and for row i
    mi = max_j |M_ij|, for column i ci = max_j |M_ji|.  Per row / variable:

        prior_i = qs + mi * Zp                       a-priori size of w_i
        s_i     = min(|q_i| + sum_j |M_ij z_j| + RES_FLOOR * prior_i,
                      RES_CAP * prior_i)             scale of w_i
        zh_i    = min(zs, RES_CAP * qs / ci)         scale of z_i

        r = max_i max( max(-z_i, 0) / zh_i,
                       max(-w_i, 0) / s_i,
                       min(z_i / zh_i, |w_i| / s_i)  for z_i > 0 )

    So each w_i is measured against the size of the terms that form it (a
    per-row backward error: unit-consistent for mixed velocity / impulse
    rows such as the friction-cone rows mu pn - beta+ - beta-), each z_i
    against the largest z.  RES_FLOOR keeps round-off-level entries of z
    (~1e-17 zs) from making an otherwise empty row count as violated; the
    RES_CAP caps stop a garbage z with huge, cancelling entries (e.g. on a
    ray) from inflating the scales until anything passes: a result whose
    rows grow beyond RES_CAP times their a-priori size is judged against
    that cap (so tol must be << 1/RES_CAP).  0/0 counts as 0; +inf if any
    z or w is non-finite.
    """
    zs = 0.0
    qs = 0.0
    for j in range(n):
        zj = z[j]
        if not np.isfinite(zj):
            return np.inf
        a = abs(zj)
        if a > zs:
            zs = a
        a = abs(q[j])
        if a > qs:
            qs = a
    zp = qs / _scale(M, n)
    r = 0.0
    for i in range(n):
        wi = q[i]
        si = abs(wi)
        mi = 0.0
        ci = 0.0
        for j in range(n):
            mij = M[i, j]
            t = mij * z[j]
            wi += t
            si += abs(t)
            a = abs(mij)
            if a > mi:
                mi = a
            a = abs(M[j, i])
            if a > ci:
                ci = a
        if not np.isfinite(wi) or not np.isfinite(si):
            return np.inf
        prior = qs + mi * zp
        si += RES_FLOOR * prior
        cap = RES_CAP * prior
        if cap > 0.0 and si > cap:
            si = cap
        zh = zs
        if ci > 0.0:
            cap = RES_CAP * qs / ci
            if cap > 0.0 and zh > cap:
                zh = cap
        zi = z[i]
        if zi < 0.0:
            v = -zi / zh
            if v > r:
                r = v
        if wi < 0.0:
            v = -wi / si
            if v > r:
                r = v
        if zi > 0.0 and wi != 0.0:
            a = zi / zh
            b = abs(wi) / si
            v = a if a < b else b
            if v > r:
                r = v
    return r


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


@njit(cache=True)
def verify(M, q, n, z, w, tol):
    """Recompute w[:n] = M z + q (written into w) and return the scaled residual.

    See :func:`_residual` for the scaling; ``residual <= tol`` means OK
    (``tol`` is not used for anything else).  +inf on non-finite values.
    """
    _compute_w(M, q, n, z, w)
    return _residual(M, q, n, z)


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


@njit(cache=True)
def pgs_box_friction(W, b, nn, nc, mu, p, iters, tol):
    """Projected Gauss-Seidel on the Delassus form of the contact problem.

    Rows 0..nn-1: normal rows (the first nc are contacts with friction, the
    rest joint-limit rows without friction); rows nn..nn+nc-1: the tangent
    rows of the nc contacts.  W (m x m, m = nn + nc) = J Ai J^T, b = J v* +
    bias.  Finds p with p_n >= 0 _|_ (W p + b)_n >= 0 and
    |p_t,c| <= mu_c p_n,c (tangent row c: p_t minimises its row's velocity
    within the box, i.e. (W p + b)_t = 0 when sticking, sliding otherwise).
    Each sweep updates all normal rows, then all tangent rows (clamped to the
    box of the CURRENT normal impulse).  Warm-started from p's incoming
    values; rows with non-positive diagonal are set to 0 and skipped.

    Returns (iterations_used, residual) with residual = max_i |dp_i| of the
    last sweep divided by max_i |p_i| (relative change; 0 if p stays 0);
    stops when residual <= tol (or is non-finite) or after ``iters`` sweeps.
    """
    m = nn + nc
    for i in range(m):
        if not (W[i, i] > 0.0):
            p[i] = 0.0
    res = np.inf
    k = 0
    while k < iters:
        dmax = 0.0
        for i in range(m):
            if not (W[i, i] > 0.0):
                continue
            v = b[i]
            for j in range(m):
                v += W[i, j] * p[j]
            x = p[i] - v / W[i, i]
            if i < nn:
                if x < 0.0:
                    x = 0.0
            else:
                c = i - nn
                lim = mu[c] * p[c]
                if lim < 0.0:
                    lim = 0.0
                if x > lim:
                    x = lim
                elif x < -lim:
                    x = -lim
            d = abs(x - p[i])
            if d > dmax:
                dmax = d
            p[i] = x
        k += 1
        pmax = 0.0
        for i in range(m):
            a = abs(p[i])
            if a > pmax:
                pmax = a
        if pmax > 0.0:
            res = dmax / pmax
        elif dmax == 0.0:
            res = 0.0
        else:
            res = 1.0    # everything just dropped to 0: one more sweep to confirm
        if res <= tol or not np.isfinite(res):
            break
    return k, res


def workspace(nmax):
    """Allocate (T, basis) for problems up to size nmax (call once, reuse)."""
    T = np.zeros((nmax, 2 * nmax + 2), dtype=np.float64)
    basis = np.zeros(nmax, dtype=np.int64)
    return T, basis


# ----------------------------------------------------------------------------
# warm start from the previous step's active pattern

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
