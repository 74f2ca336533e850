"""Numba kernels for the contact LCP: verification of a candidate solution.

``w = M z + q`` and the scaled residual that every answer of :mod:`.lemke`,
:mod:`.lcp_ladder` and :mod:`.lcp_warm` must pass (``residual <= tol``); the
user-facing description lives in :mod:`prosthesis_env.lcp`.  Everything here
is ``@njit(cache=True)`` and allocation free.
"""

import numpy as np
from numba import njit

# ----------------------------------------------------------------------------
# tolerances (all relative, see prosthesis_env.lcp for the rationale)
RES_FLOOR = 1e-3     # floor of the residual's row scale, x a-priori row size (see _residual)
RES_CAP = 1e4        # cap of the residual's row / variable scales, x a-priori size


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


@njit(cache=True)
def verify(M, q, n, z, w, tol):
    """Recompute w[:n] = M z + q (written into w) and return the scaled residual.

    See :func:`_residual` for the scaling; ``residual <= tol`` means OK
    (``tol`` is not used for anything else).  +inf on non-finite values.
    """
    _compute_w(M, q, n, z, w)
    return _residual(M, q, n, z)
