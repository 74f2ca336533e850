"""Numba kernel: projected Gauss-Seidel with box friction on the Delassus form.

The stepper's fallback (:mod:`.stepper`) when Lemke and its retries
(:mod:`.lcp_ladder`) fail on the contact rows.  ``@njit(cache=True)`` and
allocation free.
"""

import numpy as np
from numba import njit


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
