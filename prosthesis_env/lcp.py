"""Verified solution of linear complementarity problems (LCPs).

Find z with ::

    w = M z + q,   z >= 0,   w >= 0,   z . w = 0        (M: n x n, q: n)

``solve(M, q)`` is a thin Python wrapper (input validation, buffers, result
object) around the allocation-free numba kernels of :mod:`prosthesis_env.physics`,
which the time-stepper calls directly: ``lemke`` (pivoting, ``workspace``,
the statuses), ``lcp_verify`` (``verify``), ``lcp_ladder`` (``solve_kernel``:
steps 1-4 below), ``lcp_warm`` (the stepper's warm start) and ``pgs``
(``pgs_box_friction``).  Importing this module pulls in numpy and numba only;
kernels compile (and are cached on disk) on first use.

Algorithm
---------
1. **Lemke's complementary pivoting** with covering vector e = ones on the
   tableau ``[I, -e, -M, q]``; if q >= 0 the answer is z = 0 (0 pivots).
   Ratio test: an entering-column entry counts as positive iff it exceeds
   ``PIV_TOL * max|column|``; the minimum ratio is taken lexicographically
   (ties, within ``TIE_TOL * max|x| / max|column|``, are broken by the rows
   of the basis inverse, i.e. the first n tableau columns), and z0 leaves
   whenever it is among the tied rows.  Terminates when z0 leaves (solved),
   on a ray (no positive entry: failed), or after ``max_pivots`` pivots
   (failed); a ray/cap reached with z0 basic at (round-off) zero is a
   solution.  The final basis is then refined against M (iterative
   refinement with the tableau's basis inverse, at most ``REFINE_ITERS``
   steps, stopping when the corrections stop contracting).
2. **Verification** (``verify``): with w recomputed as M z + q, the scaled
   residual is the largest of ``-z_i / zh_i``, ``-w_i / s_i`` and
   ``min(z_i / zh_i, |w_i| / s_i)`` (complementarity), where ``s_i`` is row
   i's activity ``|q_i| + sum_j |M_ij z_j|`` (plus ``RES_FLOOR`` times its
   a-priori size ``max|q| + max_j|M_ij| * max|q| / scale(M)``, capped at
   ``RES_CAP`` times that size) and ``zh_i = max|z|`` (capped at
   ``RES_CAP * max|q| / max_j|M_ji|``).  This is a per-row relative
   (backward) error, so rows with different units -- contact velocities and
   the friction-cone rows ``mu pn - beta+ - beta-`` in impulse units -- are
   each held to ``tol`` of their own size: ``residual <= tol`` implies
   ``|pt| <= mu pn + tol * (mu pn + beta+ + beta-)`` up to the tiny floor.
   The caps keep a garbage answer with huge cancelling entries from passing.
   Non-finite values give ``inf``.  An answer is accepted iff
   ``residual <= tol`` (default 1e-9; keep ``tol << 1 / RES_CAP``).
3. **Regularised retries** if step 1 fails (ray, pivot cap or verification):
   Lemke on ``M + reg I`` for ``reg = 1e-6, 1e-5, 1e-4`` times ``scale(M)``
   (largest |diagonal entry|, else largest |entry|, else 1), each refined
   against the ORIGINAL M and followed, if needed, by up to ``PROX_ITERS``
   proximal-point restarts ``z_{k+1} = LCP(M + reg I, q - reg z_k)``, whose
   fixed points solve the original LCP exactly.  Acceptance is strict: the
   residual on the ORIGINAL M (w = M z + q) must be <= tol, so ``ok`` always
   means "verified at tol on the problem you passed" (a looser acceptance,
   e.g. 1e3 * tol, would have let regularisation error into the friction
   cone; the refinement makes the strict rule reachable).  Status
   ``SOLVED_REGULARIZED``, ``regularization`` = the reg of the rung.
4. **Fallback**: projected Gauss-Seidel on the original M, divisor
   ``d_i = max(M_ii, PSOR_DIAG_FLOOR * scale(M))`` (rows with a ~0 diagonal,
   e.g. the friction-cone rows, get the regularisation so it can run; the
   fixed points are still those of the original LCP), ``PSOR_ITERS`` sweeps,
   warm-started from the best candidate of steps 1-3.  The better of PSOR's
   result and that candidate is returned with status ``FALLBACK`` and its
   residual, **whether or not it verifies**; ``FAILED`` (z = 0, w = q,
   residual = inf) if nothing finite came out.

``pivots`` counts all pivots of all attempts.  Default ``max_pivots`` (per
Lemke run) is ``10 n + 20``; Lemke needs about n pivots on contact problems.

Statuses (:class:`LCPStatus`, same ints as the kernel constants):
``SOLVED`` (0), ``SOLVED_REGULARIZED`` (1), ``FALLBACK`` (2), ``FAILED`` (3).
``LCPResult.ok`` is True for the first two only, and then
``residual <= tol`` holds.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

import numpy as np

from .physics import lcp_ladder, lcp_verify
from .physics import lemke as _k

__all__ = ["solve", "verify", "LCPResult", "LCPStatus", "default_max_pivots"]


class LCPStatus(IntEnum):
    SOLVED = _k.SOLVED
    SOLVED_REGULARIZED = _k.SOLVED_REGULARIZED
    FALLBACK = _k.FALLBACK
    FAILED = _k.FAILED


@dataclass(frozen=True)
class LCPResult:
    z: np.ndarray
    w: np.ndarray            # M z + q with the ORIGINAL M
    status: LCPStatus
    pivots: int              # over all attempts
    regularization: float    # reg of the accepted/returned attempt (0.0 for plain Lemke)
    residual: float          # scaled residual of (z, w), see module docstring

    @property
    def ok(self) -> bool:
        return self.status in (LCPStatus.SOLVED, LCPStatus.SOLVED_REGULARIZED)


def default_max_pivots(n: int) -> int:
    return 10 * n + 20


def _as_problem(M, q):
    M = np.asarray(M, dtype=np.float64)
    q = np.asarray(q, dtype=np.float64)
    if M.ndim != 2 or M.shape[0] != M.shape[1]:
        raise ValueError(f"M must be a square 2-D matrix, got shape {M.shape}")
    if q.ndim != 1:
        raise ValueError(f"q must be a 1-D vector, got shape {q.shape}")
    if q.shape[0] != M.shape[0]:
        raise ValueError(f"shape mismatch: M is {M.shape} but q has length {q.shape[0]}")
    if not np.all(np.isfinite(M)):
        raise ValueError("M contains non-finite values (NaN or inf)")
    if not np.all(np.isfinite(q)):
        raise ValueError("q contains non-finite values (NaN or inf)")
    return np.ascontiguousarray(M), np.ascontiguousarray(q)


def solve(M, q, *, max_pivots=None, tol=1e-9) -> LCPResult:
    """Solve LCP(M, q); see the module docstring for algorithm and statuses.

    M: (n, n) array-like, q: (n,) array-like, both finite.  ``max_pivots``
    bounds each Lemke run (default ``10 n + 20``); ``tol`` is the acceptance
    threshold of the scaled residual.  Raises ValueError on bad input.
    """
    M, q = _as_problem(M, q)
    n = q.shape[0]
    if max_pivots is None:
        max_pivots = default_max_pivots(n)
    if isinstance(max_pivots, bool) or not isinstance(max_pivots, (int, np.integer)) or max_pivots < 1:
        raise ValueError(f"max_pivots must be a positive integer, got {max_pivots!r}")
    tol = float(tol)
    if not (np.isfinite(tol) and tol > 0.0):
        raise ValueError(f"tol must be a positive finite number, got {tol!r}")
    if n == 0:
        return LCPResult(np.zeros(0), np.zeros(0), LCPStatus.SOLVED, 0, 0.0, 0.0)
    z = np.zeros(n)
    w = np.zeros(n)
    T, basis = _k.workspace(n)
    status, pivots, reg, res = lcp_ladder.solve_kernel(M, q, n, z, w, T, basis, int(max_pivots), tol)
    return LCPResult(z, w, LCPStatus(int(status)), int(pivots), float(reg), float(res))


def verify(M, q, z) -> float:
    """Scaled residual of a candidate z for LCP(M, q) (see module docstring)."""
    M, q = _as_problem(M, q)
    z = np.ascontiguousarray(np.asarray(z, dtype=np.float64))
    if z.shape != q.shape:
        raise ValueError(f"shape mismatch: z has shape {z.shape}, expected {q.shape}")
    w = np.zeros_like(q)
    return float(lcp_verify.verify(M, q, q.shape[0], z, w, 1.0))
