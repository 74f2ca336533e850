"""The velocity–impulse LCP time-stepper (Stewart–Trinkle / Anitescu–Potra), compiled with numba.

One step of size h (docs/model.md §3), with the impedance of every joint treated implicitly:

    (A + h² K + h B) v⁺ = A v + h (τ − H + K (q_ref − q) + B v_ref) + Jnᵀ pn + D β
    q⁺ = q + h v⁺            (semi-implicit, default)   or   q + h v   (the paper's explicit form)

K, B, q_ref, v_ref are per-coordinate stiffness, damping, equilibrium and reference velocity: the
prosthesis spring–damper (K = k, B = β, q_ref = l0) and any stiff PD loop of a controller enter
here, so any k and β of the device stay stable at a fixed h.  τ holds the explicit generalized
forces.

Unilateral rows: each contact vertex with gap φ + h·min(0, Jn v*) < ``gap_tol`` (it touches or
would close within the step), and each joint limit that is reached or would be within the step.
Contacts carry Coulomb friction with the planar cone written exactly as two directions, so the LCP
in z = [pn; β⁺; β⁻; λ] is

    0 ≤ pn ⟂ Jn v⁺ + φ/h (+ ε Jn v) ≥ 0,   0 ≤ β± ⟂ ±Jt v⁺ + λ ≥ 0,   0 ≤ λ ⟂ μ pn − β⁺ − β⁻ ≥ 0

(limit rows are normal rows without friction).  A *compliant* vertex (stiffness k > 0, damping c:
the heel pad and shoe) has a soft normal row instead, the Kelvin–Voigt law pn = h (k (−φ − h vn⁺) −
c vn⁺) as a regularised complementarity (ODE's CFM/ERP, MuJoCo's solref):

    0 ≤ pn ⟂ Jn v⁺ + pn / (h (h k + c)) + (h k / (h k + c)) φ/h ≥ 0        (φ ≤ 0; φ/h while φ > 0)

and no restitution (the element's damping is its dissipation; docs/physics.md).  It is solved by
Lemke (``physics.lemke``, warm-started by ``physics.lcp_warm``) with a verified answer and a
regularised retry (``physics.lcp_ladder``); if that fails, a box-friction projected Gauss–Seidel
(``physics.pgs``) on the same contact problem is the fallback and the step's status says so.  A
non-finite state ends the step with status ``NONFINITE``; nothing is silently clipped.

Everything writes into a preallocated workspace (:func:`make_workspace`): no allocation per step.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .dynamics import forward_kinematics, mass_matrix_and_bias, terrain_rows, vertex_state
from .lcp_warm import solve_kernel_warm
from .lemke import FAILED, FALLBACK, SOLVED, SOLVED_REGULARIZED
from .pgs import pgs_box_friction

NONFINITE = 4
NOT_SPD = 5
STATUS_NAMES = {
    SOLVED: "solved",
    SOLVED_REGULARIZED: "solved_regularized",
    FALLBACK: "fallback",
    FAILED: "failed",
    NONFINITE: "nonfinite",
    NOT_SPD: "not_spd",
}

#: the step counters every backend accumulates (an int64 array of NCOUNTS): steps, LCP fallbacks,
#: regularised solves, pivots, the most rows of one LCP, and the sub-steps redone with a joint
#: saturated at its torque limit (counted by the PyBullet walker)
C_STEPS, C_FALLBACKS, C_REGULARIZED, C_PIVOTS, C_MAX_ROWS, C_SATURATED = range(6)
NCOUNTS = 6
#: positions in the tuples of :func:`model_views` and :func:`ws_views` read outside their unpacking
MODEL_MU = 12
WS_POS, WS_ANG, WS_JX, WS_JY, WS_GAP = 0, 1, 4, 5, 32


def _sizes(n, nv):
    mrows = nv + 2 * n + nv  # normal rows (contacts + both limits of each joint) + tangent rows
    lmax = nv + 2 * n + 3 * nv
    return mrows, lmax


def make_workspace(n: int, nv: int):
    """Buffers for the kernels: one float64 and one int64 array (few arguments = cheap calls);
    :func:`ws_views` carves them into the named arrays inside compiled code."""
    mrows, lmax = _sizes(n, nv)
    nf = (2 * n + n + n * n + n + 3 * n + 4 * n + 2 * nv + 2 * nv * n + n * n + 3 * n
          + 2 * mrows * n + mrows + mrows * mrows + lmax * lmax + 3 * lmax + lmax * (2 * lmax + 2)
          + mrows + nv + nv)
    ni = 2 + lmax + nv + 2 * n + (3 + nv + 2 * n) + lmax
    wsi = np.zeros(ni, np.int64)
    wsi[0], wsi[1] = n, nv
    return np.zeros(nf), wsi


@njit(cache=True)
def ws_views(wsf, wsi):
    """The workspace as a tuple of named views (no copy): see the unpacking in step_kernel."""
    n, nv = wsi[0], wsi[1]
    mrows = nv + 2 * n + nv
    lmax = nv + 2 * n + 3 * nv
    o = 0
    pos = wsf[o:o + 2 * n].reshape((n, 2)); o += 2 * n
    ang = wsf[o:o + n]; o += n
    A = wsf[o:o + n * n].reshape((n, n)); o += n * n
    H = wsf[o:o + n]; o += n
    Jx = wsf[o:o + n]; o += n
    Jy = wsf[o:o + n]; o += n
    om = wsf[o:o + n]; o += n
    vo = wsf[o:o + 2 * n].reshape((n, 2)); o += 2 * n
    ao = wsf[o:o + 2 * n].reshape((n, 2)); o += 2 * n
    vxy = wsf[o:o + 2 * nv].reshape((nv, 2)); o += 2 * nv
    Jn = wsf[o:o + nv * n].reshape((nv, n)); o += nv * n
    Jt = wsf[o:o + nv * n].reshape((nv, n)); o += nv * n
    L = wsf[o:o + n * n].reshape((n, n)); o += n * n
    rhs = wsf[o:o + n]; o += n
    vstar = wsf[o:o + n]; o += n
    tmp = wsf[o:o + n]; o += n
    J = wsf[o:o + mrows * n].reshape((mrows, n)); o += mrows * n
    X = wsf[o:o + mrows * n].reshape((mrows, n)); o += mrows * n
    b = wsf[o:o + mrows]; o += mrows
    W = wsf[o:o + mrows * mrows].reshape((mrows, mrows)); o += mrows * mrows
    M = wsf[o:o + lmax * lmax].reshape((lmax, lmax)); o += lmax * lmax
    ql = wsf[o:o + lmax]; o += lmax
    z = wsf[o:o + lmax]; o += lmax
    w = wsf[o:o + lmax]; o += lmax
    T = wsf[o:o + lmax * (2 * lmax + 2)].reshape((lmax, 2 * lmax + 2)); o += lmax * (2 * lmax + 2)
    p = wsf[o:o + mrows]; o += mrows
    murow = wsf[o:o + nv]; o += nv
    gap = wsf[o:o + nv]; o += nv
    k = 2
    basis = wsi[k:k + lmax]; k += lmax
    cidx = wsi[k:k + nv]; k += nv
    lidx = wsi[k:k + 2 * n]; k += 2 * n
    prev = wsi[k:k + 3 + nv + 2 * n]; k += 3 + nv + 2 * n  # [valid, nc, nl, cidx.., lidx..]
    pattern = wsi[k:k + lmax]; k += lmax
    return (pos, ang, A, H, Jx, Jy, om, vo, ao, vxy, Jn, Jt, L, rhs, vstar, tmp,
            J, X, b, W, M, ql, z, w, T, basis, cidx, lidx, p, murow, prev, pattern, gap)


def pack_model(a):
    """A :class:`ModelArrays` as one float64 and one int64 array (see :func:`model_views`)."""
    n, nv = a.parent.shape[0], a.vbody.shape[0]
    mi = np.concatenate([[n, nv], a.parent, a.jtype, a.vbody, [a.ground.shape[0]]]).astype(np.int64)
    mf = np.concatenate([[a.gravity, a.mu, a.restitution], a.origin.ravel(), a.axis.ravel(), a.mass,
                         a.com.ravel(), a.inertia, a.lower, a.upper, a.vpos.ravel(), a.vstiff,
                         a.vdamp, a.ground[:, 0], a.ground[:, 1]]).astype(np.float64)
    return mf, mi


@njit(cache=True)
def model_views(mf, mi):
    n, nv = mi[0], mi[1]
    parent = mi[2:2 + n]
    jtype = mi[2 + n:2 + 2 * n]
    vbody = mi[2 + 2 * n:2 + 2 * n + nv]
    o = 3
    origin = mf[o:o + 2 * n].reshape((n, 2)); o += 2 * n
    axis = mf[o:o + 2 * n].reshape((n, 2)); o += 2 * n
    mass = mf[o:o + n]; o += n
    com = mf[o:o + 2 * n].reshape((n, 2)); o += 2 * n
    inertia = mf[o:o + n]; o += n
    lower = mf[o:o + n]; o += n
    upper = mf[o:o + n]; o += n
    vpos = mf[o:o + 2 * nv].reshape((nv, 2)); o += 2 * nv
    vstiff = mf[o:o + nv]; o += nv
    vdamp = mf[o:o + nv]; o += nv
    ng = mi[2 + 2 * n + nv]
    gx = mf[o:o + ng]; o += ng
    gy = mf[o:o + ng]; o += ng
    return (parent, jtype, origin, axis, mass, com, inertia, lower, upper, vbody, vpos,
            mf[0], mf[1], mf[2], vstiff, vdamp, gx, gy)


@njit(cache=True)
def _cholesky(L, n):
    for j in range(n):
        s = L[j, j]
        for k in range(j):
            s -= L[j, k] * L[j, k]
        if not (s > 0.0):
            return False
        d = np.sqrt(s)
        L[j, j] = d
        for i in range(j + 1, n):
            t = L[i, j]
            for k in range(j):
                t -= L[i, k] * L[j, k]
            L[i, j] = t / d
        for i in range(j):
            L[i, j] = 0.0
    return True


@njit(cache=True)
def _forward(L, b, x, n):  # L x = b
    for i in range(n):
        s = b[i]
        for k in range(i):
            s -= L[i, k] * x[k]
        x[i] = s / L[i, i]


@njit(cache=True)
def _backward(L, b, x, n):  # L^T x = b
    for i in range(n - 1, -1, -1):
        s = b[i]
        for k in range(i + 1, n):
            s -= L[k, i] * x[k]
        x[i] = s / L[i, i]


@njit(cache=True)
def step_kernel(model, ws, q, v, tau, K, B, qref, vref, h, gap_tol, erp, explicit,
                max_pivots, lcp_tol, pn_out, pt_out, plim_out):
    """Advance (q, v) in place by one step.  Returns (status, pivots, active rows, residual).

    residual: the scaled complementarity residual of the LCP answer (0 with no active row).

    pn_out, pt_out (nv,): normal and tangential impulse of each vertex (N·s); plim_out (n,): the
    net joint-limit impulse on each coordinate (N·s or N·m·s).
    """
    (parent, jtype, origin, axis, mass, com, inertia, lower, upper, vbody, vpos, gravity, mu, eps, vstiff, vdamp,
     gx, gy) = model
    (pos, ang, A, H, Jx, Jy, om, vo, ao, vxy, Jn, Jt, L, rhs, vstar, tmp,
     J, X, b, W, M, ql, z, w, T, basis, cidx, lidx, p, murow, prev, pattern, vgap) = ws
    n = q.shape[0]
    nv = vbody.shape[0]
    forward_kinematics(parent, jtype, origin, axis, q, pos, ang)
    mass_matrix_and_bias(parent, jtype, origin, axis, mass, com, inertia, gravity, q, v,
                         pos, ang, A, H, Jx, Jy, om, vo, ao)
    vertex_state(parent, jtype, axis, pos, ang, vbody, vpos, vxy, Jn, Jt)
    terrain_rows(gx, gy, vxy, Jn, Jt, vgap)
    for i in range(n):
        s = 0.0
        for k in range(n):
            L[i, k] = A[i, k]
            s += A[i, k] * v[k]
        L[i, i] += h * h * K[i] + h * B[i]
        rhs[i] = s + h * (tau[i] - H[i] + K[i] * (qref[i] - q[i]) + B[i] * vref[i])
    for c in range(nv):
        pn_out[c] = 0.0
        pt_out[c] = 0.0
    for i in range(n):
        plim_out[i] = 0.0
    if not _cholesky(L, n):
        return NOT_SPD, 0, 0, np.inf
    _forward(L, rhs, tmp, n)
    _backward(L, tmp, vstar, n)

    # ---- active set: contacts first, then joint limits (normal rows), then contact tangents
    nc = 0
    for c in range(nv):
        vn = 0.0
        for k in range(n):
            vn += Jn[c, k] * vstar[k]
        gap = vgap[c]
        if gap + h * min(vn, 0.0) < gap_tol:
            cidx[nc] = c
            nc += 1
    nl = 0
    for j in range(n):
        if lower[j] > -np.inf:
            gap = q[j] - lower[j]
            if gap + h * min(vstar[j], 0.0) < gap_tol:
                lidx[nl] = j  # +: lower limit
                nl += 1
        if upper[j] < np.inf:
            gap = upper[j] - q[j]
            if gap + h * min(-vstar[j], 0.0) < gap_tol:
                lidx[nl] = -(j + 1)  # -: upper limit
                nl += 1
    nn = nc + nl
    m = nn + nc
    if m == 0:
        for i in range(n):
            if explicit:
                q[i] += h * v[i]
            else:
                q[i] += h * vstar[i]
            v[i] = vstar[i]
        for i in range(n):
            if not (np.isfinite(q[i]) and np.isfinite(v[i])):
                return NONFINITE, 0, 0, np.inf
        return SOLVED, 0, 0, 0.0
    for r in range(nc):
        c = cidx[r]
        vn_pre = 0.0
        for k in range(n):
            J[r, k] = Jn[c, k]
            J[nn + r, k] = Jt[c, k]
            vn_pre += Jn[c, k] * v[k]
        gap = vgap[c]
        kc = vstiff[c]
        if kc > 0.0:
            # Kelvin–Voigt soft row (pn = h (k (-gap - h vn+) - c vn+) while loaded): the
            # penetration is corrected at the spring's own rate; a gap still open is closed first
            bias = gap / h if gap > 0.0 else (h * kc / (h * kc + vdamp[c])) * gap / h
        else:
            bias = gap / h if gap > 0.0 else erp * gap / h
        # Newton restitution of a rigid contact that closes within this step: the normal velocity
        # after it must be at least -eps * (velocity before): v+ >= max(-gap/h, -eps vn_pre)
        if kc == 0.0 and eps > 0.0 and vn_pre < 0.0 and gap + h * vn_pre < 0.0:
            bias = min(bias, eps * vn_pre)
        b[r] = bias
        b[nn + r] = 0.0
        murow[r] = mu
    for r in range(nl):
        code = lidx[r]
        for k in range(n):
            J[nc + r, k] = 0.0
        if code >= 0:
            J[nc + r, code] = 1.0
            gap = q[code] - lower[code]
        else:
            J[nc + r, -code - 1] = -1.0
            gap = upper[-code - 1] - q[-code - 1]
        b[nc + r] = gap / h if gap > 0.0 else erp * gap / h
    # X = L^-1 J^T (row r of X is L^-1 J[r]); W = X X^T = J A^-1 J^T; free velocities J v*
    # (written out, without row views: this block runs every step)
    for i in range(n):
        tmp[i] = 1.0 / L[i, i]
    for r in range(m):
        s = 0.0
        for i in range(n):
            xi = J[r, i]
            s += xi * vstar[i]
            for k in range(i):
                xi -= L[i, k] * X[r, k]
            X[r, i] = xi * tmp[i]
        b[r] += s
        for t in range(r + 1):
            s = 0.0
            for k in range(n):
                s += X[r, k] * X[t, k]
            W[r, t] = s
            W[t, r] = s
    # soft contact rows: the compliance 1/(h (h k + c)) on the diagonal (ODE's CFM, MuJoCo's
    # solref): the impulse is regularised, the complementarity stays
    for r in range(nc):
        kc = vstiff[cidx[r]]
        if kc > 0.0:
            W[r, r] += 1.0 / (h * (h * kc + vdamp[cidx[r]]))
    # ---- LCP in z = [pn (nn); beta+ (nc); beta- (nc); lambda (nc)]
    ls = nn + 3 * nc
    for a in range(ls):
        for c2 in range(ls):
            M[a, c2] = 0.0
    for a in range(nn):
        ql[a] = b[a]
        for c2 in range(nn):
            M[a, c2] = W[a, c2]
        for t in range(nc):
            M[a, nn + t] = W[a, nn + t]
            M[a, nn + nc + t] = -W[a, nn + t]
    for t in range(nc):
        ql[nn + t] = b[nn + t]
        ql[nn + nc + t] = -b[nn + t]
        ql[nn + 2 * nc + t] = 0.0
        for c2 in range(nn):
            M[nn + t, c2] = W[nn + t, c2]
            M[nn + nc + t, c2] = -W[nn + t, c2]
        for u in range(nc):
            wtt = W[nn + t, nn + u]
            M[nn + t, nn + u] = wtt
            M[nn + t, nn + nc + u] = -wtt
            M[nn + nc + t, nn + u] = -wtt
            M[nn + nc + t, nn + nc + u] = wtt
        M[nn + t, nn + 2 * nc + t] = 1.0
        M[nn + nc + t, nn + 2 * nc + t] = 1.0
        M[nn + 2 * nc + t, t] = murow[t]
        M[nn + 2 * nc + t, nn + t] = -1.0
        M[nn + 2 * nc + t, nn + nc + t] = -1.0
    # warm start: the same active rows as the last step -> try its basis first (verified)
    same = prev[0] == 1 and prev[1] == nc and prev[2] == nl
    if same:
        for r in range(nc):
            if prev[3 + r] != cidx[r]:
                same = False
        for r in range(nl):
            if prev[3 + nv + r] != lidx[r]:
                same = False
    status, pivots, reg, resid, _warm = solve_kernel_warm(M, ql, ls, z, w, T, basis, max_pivots, lcp_tol,
                                                          pattern, same)
    prev[0] = 1
    prev[1] = nc
    prev[2] = nl
    for r in range(nc):
        prev[3 + r] = cidx[r]
    for r in range(nl):
        prev[3 + nv + r] = lidx[r]
    if status == SOLVED or status == SOLVED_REGULARIZED:
        for r in range(nn):
            p[r] = z[r]
        for t in range(nc):
            p[nn + t] = z[nn + t] - z[nn + nc + t]
    else:
        # physical fallback: projected Gauss–Seidel with a box friction law on the same rows
        for r in range(m):
            p[r] = 0.0
        _it, resid = pgs_box_friction(W, b, nn, nc, murow, p, 200, 1e-10)
        status = FALLBACK
        for r in range(m):
            if not np.isfinite(p[r]):
                return FAILED, pivots, m, np.inf
    # v+ = v* + A^-1 J^T p = v* + L^-T (X^T p)
    for k in range(n):
        s = 0.0
        for r in range(m):
            s += X[r, k] * p[r]
        tmp[k] = s
    _backward(L, tmp, rhs, n)
    for i in range(n):
        vnew = vstar[i] + rhs[i]
        if explicit:
            q[i] += h * v[i]
        else:
            q[i] += h * vnew
        v[i] = vnew
    for r in range(nc):
        pn_out[cidx[r]] = p[r]
        pt_out[cidx[r]] = p[nn + r]
    for r in range(nl):
        code = lidx[r]
        if code >= 0:
            plim_out[code] += p[nc + r]
        else:
            plim_out[-code - 1] -= p[nc + r]
    for i in range(n):
        if not (np.isfinite(q[i]) and np.isfinite(v[i])):
            return NONFINITE, pivots, m, np.inf
    return status, pivots, m, resid


@njit(cache=True)
def count_step(counts, status, pivots):
    """Book one step of status ``status`` and ``pivots`` pivots in ``counts`` (C_STEPS, C_PIVOTS,
    and C_FALLBACKS or C_REGULARIZED)."""
    counts[C_STEPS] += 1
    counts[C_PIVOTS] += pivots
    if status == FALLBACK:
        counts[C_FALLBACKS] += 1
    elif status == SOLVED_REGULARIZED:
        counts[C_REGULARIZED] += 1


@njit(cache=True)
def add_counts(total, counts):
    """A backend's running counters after a call that counted ``counts`` (:func:`step_n_kernel`'s):
    steps, fallbacks, regularised solves and pivots summed, the most rows kept."""
    for c in (C_STEPS, C_FALLBACKS, C_REGULARIZED, C_PIVOTS):
        total[c] += counts[c]
    if counts[C_MAX_ROWS] > total[C_MAX_ROWS]:
        total[C_MAX_ROWS] = counts[C_MAX_ROWS]


@njit(cache=True)
def step_n_kernel(mf, mi, wsf, wsi, q, v, tau, K, B, qref, vref, h, gap_tol, erp, explicit,
                  max_pivots, lcp_tol, nsteps, pn_out, pt_out, plim_out, pn_sum, pt_sum, counts,
                  fstats):
    """``nsteps`` steps under constant inputs (zero-order hold).

    pn_sum, pt_sum (nv,): impulses summed over the steps (divide by nsteps·h for mean force).
    counts (NCOUNTS,) int64, accumulated (C_STEPS ...; C_SATURATED stays 0 here).
    fstats (4,) float64: [max LCP residual, max penetration (m), max |ft|/(mu fn) - 1, 0], max over
    the steps (running: the caller resets them).
    Stops early on a failed, non-finite or non-SPD step and returns its status; else the worst
    status seen (SOLVED < SOLVED_REGULARIZED < FALLBACK).
    """
    return step_n_views(model_views(mf, mi), ws_views(wsf, wsi), q, v, tau, K, B, qref, vref, h, gap_tol, erp,
                        explicit, max_pivots, lcp_tol, nsteps, pn_out, pt_out, plim_out, pn_sum, pt_sum, counts,
                        fstats)


@njit(cache=True)
def step_n_views(model, ws, q, v, tau, K, B, qref, vref, h, gap_tol, erp, explicit, max_pivots, lcp_tol, nsteps,
                 pn_out, pt_out, plim_out, pn_sum, pt_sum, counts, fstats):
    """:func:`step_n_kernel` on the model and workspace already unpacked (:func:`model_views`,
    :func:`ws_views`): a compiled loop that takes one step at a time (the drop env's control
    period) unpacks them once, not at every step (a few µs each)."""
    worst = SOLVED
    for c in range(pn_sum.shape[0]):
        pn_sum[c] = 0.0
        pt_sum[c] = 0.0
    for _s in range(nsteps):
        st, piv, rows, res = step_kernel(model, ws, q, v, tau, K, B, qref, vref, h, gap_tol, erp,
                                         explicit, max_pivots, lcp_tol, pn_out, pt_out, plim_out)
        if res > fstats[0]:
            fstats[0] = res
        vgap = ws[WS_GAP]
        mu = model[MODEL_MU]
        for c in range(pn_out.shape[0]):
            if -vgap[c] > fstats[1]:
                fstats[1] = -vgap[c]
            if pn_out[c] > 0.0:
                cone = abs(pt_out[c]) / (mu * pn_out[c]) - 1.0 if mu > 0.0 else 0.0
                if cone > fstats[2]:
                    fstats[2] = cone
        count_step(counts, st, piv)
        if rows > counts[C_MAX_ROWS]:
            counts[C_MAX_ROWS] = rows
        for c in range(pn_sum.shape[0]):
            pn_sum[c] += pn_out[c]
            pt_sum[c] += pt_out[c]
        if st >= FAILED:
            return st
        if st > worst:
            worst = st
    return worst
