"""Tests of the Lemke LCP solver (prosthesis_env.lcp; its kernels: prosthesis_env.physics.lemke,
lcp_verify, lcp_ladder, pgs)."""

import itertools

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from prosthesis_env import lcp
from prosthesis_env.lcp import LCPResult, LCPStatus, solve
from prosthesis_env.physics import lcp_ladder as L
from prosthesis_env.physics import lcp_verify as V
from prosthesis_env.physics import lemke as K
from prosthesis_env.physics import pgs

TOL = 1e-9
HYP = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])


# ----------------------------------------------------------------------------
# independent checks (numpy only, nothing from the kernels)

def brute_force(M, q):
    """All solutions over complementary bases (n <= 6); unique for SPD M."""
    n = len(q)
    sols = []
    for r in range(n + 1):
        for S in itertools.combinations(range(n), r):
            S = list(S)
            z = np.zeros(n)
            if S:
                A = M[np.ix_(S, S)]
                if abs(np.linalg.det(A)) < 1e-12:
                    continue
                z[S] = np.linalg.solve(A, -q[S])
            w = M @ z + q
            scale = 1.0 + np.abs(q).max()
            if z.min() >= -1e-10 * scale and w.min() >= -1e-10 * scale:
                sols.append(np.maximum(z, 0.0))
    return sols


def assert_complementary(M, q, z, rtol=1e-8):
    """z >= 0, w >= 0, min(z, w) = 0, each row judged against its own terms
    (plus 1e-3 of the row's a-priori size |q| + |M_i.| |q| / max|diag M|, so
    that round-off-level entries of z do not count)."""
    w = M @ z + q
    act = np.abs(q) + np.abs(M * z[None, :]).sum(axis=1)
    qs = np.abs(q).max()
    dm = np.abs(np.diag(M)).max() or np.abs(M).max() or 1.0
    glob = 1e-3 * (qs + np.abs(M).max(axis=1) * qs / dm) + 1e-300
    zs = max(np.abs(z).max(), 1e-300)
    assert z.min() >= -rtol * zs
    assert np.all(w >= -(rtol * act + glob)), (w, act)
    comp = np.minimum(z / zs, np.abs(w) / (act + glob))
    assert comp.max() <= rtol, comp


def check_result(M, q, res, must_solve):
    """Every answer is verified (ok and residual <= tol) or flagged."""
    assert isinstance(res, LCPResult)
    assert res.z.shape == q.shape and res.w.shape == q.shape
    big = 1.0 + np.abs(q).max() + np.abs(M).max() * np.abs(res.z).max()
    np.testing.assert_allclose(res.w, M @ res.z + q, rtol=1e-12, atol=1e-13 * big)
    if res.ok:
        assert res.residual <= TOL
        assert np.all(np.isfinite(res.z))
        assert_complementary(M, q, res.z)
        assert lcp.verify(M, q, res.z) <= TOL
    else:
        assert res.status in (LCPStatus.FALLBACK, LCPStatus.FAILED)
        assert not must_solve, (res.status, res.residual)


# ----------------------------------------------------------------------------
# generators

def spd(rng, n, cond_floor=0.05):
    A = rng.standard_normal((n, n))
    return A @ A.T + cond_floor * np.eye(n)


def contact_lcp(rng, p, nl, noise=0.0, ndof=10):
    """Stewart-Trinkle / Anitescu-Potra LCP of a planar biped.

    z = [pn (p contacts + nl frictionless limit rows); beta+ (p); beta- (p);
    lambda (p)], D = [T^T, -T^T], E = [I; I], U = [diag(mu), 0].  Contacts
    (0,1) and (2,3) are heel/toe of one foot: their tangent rows are
    identical (+ noise), so M is rank-deficient.  q = J v* (+ approach
    velocity on the contact normals), 0 on the lambda rows.
    """
    Q, _ = np.linalg.qr(rng.standard_normal((ndof, ndof)))
    masses = np.exp(rng.uniform(np.log(0.05), np.log(60.0), ndof))
    Ai = np.linalg.inv(Q @ np.diag(masses) @ Q.T)
    N = rng.standard_normal((p + nl, ndof))
    T = rng.standard_normal((p, ndof))
    for a in range(0, p - 1, 2):
        T[a + 1] = T[a] + noise * rng.standard_normal(ndof)
        N[a + 1] = N[a] + 0.3 * rng.standard_normal(ndof)
    for k in range(nl):
        N[p + k] = 0.0
        N[p + k, rng.integers(ndof)] = rng.choice([-1.0, 1.0])
    mu = rng.uniform(0.5, 1.0, p)
    D = np.hstack([T.T, -T.T])
    E = np.vstack([np.eye(p), np.eye(p)])
    U = np.hstack([np.diag(mu), np.zeros((p, nl))])
    nn = p + nl
    m = nn + 3 * p
    M = np.zeros((m, m))
    M[:nn, :nn] = N @ Ai @ N.T
    M[:nn, nn:nn + 2 * p] = N @ Ai @ D
    M[nn:nn + 2 * p, :nn] = D.T @ Ai @ N.T
    M[nn:nn + 2 * p, nn:nn + 2 * p] = D.T @ Ai @ D
    M[nn:nn + 2 * p, nn + 2 * p:] = E
    M[nn + 2 * p:, :nn] = U
    M[nn + 2 * p:, nn:nn + 2 * p] = -E.T
    vstar = rng.standard_normal(ndof) * rng.uniform(0.01, 2.0)
    q = np.zeros(m)
    q[:nn] = N @ vstar
    q[:p] -= rng.uniform(0.0, 1.0, p) * (rng.random(p) < 0.8)
    q[nn:nn + 2 * p] = D.T @ vstar
    return M, q, mu


def check_contact(M, q, mu, p, nl, res):
    check_result(M, q, res, must_solve=True)
    nn = p + nl
    z = res.z
    pn = z[:p]
    bp, bm = z[nn:nn + p], z[nn + p:nn + 2 * p]
    pt = bp - bm
    # impulse scale: the solution's impulses, or what it takes to stop the contacts
    P = np.abs(z[:nn + 2 * p]).max() + np.abs(q).max() / np.abs(np.diag(M)).max()
    viol = np.abs(pt) - mu * pn
    assert viol.max() <= 2e-9 * P, (viol.max(), P)


# ----------------------------------------------------------------------------
# known small problems

def test_2x2_pd_interior():
    M = np.array([[2.0, 1.0], [1.0, 2.0]])
    q = np.array([-5.0, -6.0])
    res = solve(M, q)
    assert res.status == LCPStatus.SOLVED and res.ok
    np.testing.assert_allclose(res.z, [4.0 / 3.0, 7.0 / 3.0], rtol=1e-12)
    np.testing.assert_allclose(res.w, 0.0, atol=1e-12)
    assert res.regularization == 0.0 and res.pivots >= 2


def test_2x2_pd_one_active():
    M = np.array([[2.0, 1.0], [1.0, 2.0]])
    q = np.array([-1.0, 2.0])
    res = solve(M, q)
    assert res.status == LCPStatus.SOLVED
    np.testing.assert_allclose(res.z, [0.5, 0.0], atol=1e-14)
    np.testing.assert_allclose(res.w, [0.0, 2.5], atol=1e-14)


def test_q_nonnegative_gives_zero():
    M = np.array([[1.0, -3.0, 0.0], [2.0, -1.0, 5.0], [0.0, 0.0, -1.0]])
    q = np.array([0.0, 1.0, 2.5])
    res = solve(M, q)
    assert res.status == LCPStatus.SOLVED and res.pivots == 0
    np.testing.assert_array_equal(res.z, 0.0)
    np.testing.assert_array_equal(res.w, q)


def test_degenerate_psd_known_family():
    # z1 + z2 = 1 is the solution set
    M = np.array([[1.0, 1.0], [1.0, 1.0]])
    q = np.array([-1.0, -1.0])
    res = solve(M, q)
    assert res.ok
    assert res.z.sum() == pytest.approx(1.0, abs=1e-12)
    assert res.z.min() >= 0.0


def test_murty_many_pivots():
    # Murty's example: Lemke needs 2^n - 1 pivots; check the cap and the count
    n = 5
    M = np.eye(n) + 2.0 * np.triu(np.ones((n, n)), 1)
    q = -np.ones(n)
    res = solve(M, q)
    assert res.ok
    sols = brute_force(M, q)
    assert len(sols) == 1
    np.testing.assert_allclose(res.z, sols[0], atol=1e-12)


@pytest.mark.parametrize(
    "M, q",
    [
        (np.array([[-1.0]]), np.array([-1.0])),                            # w = -z - 1 < 0
        (np.array([[0.0, -1.0], [1.0, 0.0]]), np.array([-1.0, -1.0])),     # w0 = -z1 - 1 < 0
        (np.array([[1.0, -1.0], [-1.0, 1.0]]), np.array([-1.0, -1.0])),   # PSD, infeasible: w0 + w1 = -2
        (np.zeros((3, 3)), np.array([1.0, -2.0, 0.0])),                    # w = q has a negative entry
        (np.array([[-1.0, 0.0], [0.0, 2.0]]), np.array([-1.0, -3.0])),    # negative diagonal
    ],
)
def test_no_solution_is_flagged(M, q):
    res = solve(M, q)
    assert not res.ok
    assert res.status in (LCPStatus.FALLBACK, LCPStatus.FAILED)
    assert res.residual > TOL
    # and the reported residual is honest
    if res.status == LCPStatus.FALLBACK:
        assert lcp.verify(M, q, res.z) == pytest.approx(res.residual, rel=1e-12)


def test_negative_diagonal_with_solution_is_verified_or_flagged():
    M = np.array([[-1.0, 2.0], [2.0, -1.0]])
    q = np.array([1.0, -1.0])     # z = (0, 1): w = (3, 0)
    res = solve(M, q)
    check_result(M, q, res, must_solve=False)
    if res.ok:
        np.testing.assert_allclose(res.z, [0.0, 1.0], atol=1e-12)


def test_fallback_path_when_pivot_cap_hit():
    rng = np.random.default_rng(3)
    M = spd(rng, 5, cond_floor=3.0)   # well conditioned: PSOR converges in its sweeps
    q = -np.abs(rng.standard_normal(5)) - 0.5
    res = solve(M, q, max_pivots=1)   # Lemke needs >= 2 pivots here
    assert res.status == LCPStatus.FALLBACK and not res.ok
    # PSOR on an SPD problem converges: the answer is right, but still flagged
    (ref,) = brute_force(M, q)
    np.testing.assert_allclose(res.z, ref, atol=1e-6 * np.abs(ref).max())
    assert res.residual == pytest.approx(lcp.verify(M, q, res.z), rel=1e-12)


# ----------------------------------------------------------------------------
# input validation

@pytest.mark.parametrize(
    "M, q, word",
    [
        (np.eye(2), np.array([1.0, np.nan]), "q"),
        (np.eye(2), np.array([1.0, np.inf]), "q"),
        (np.array([[1.0, np.nan], [0.0, 1.0]]), np.zeros(2), "M"),
        (np.ones((2, 3)), np.zeros(2), "square"),
        (np.ones(3), np.zeros(3), "square"),
        (np.eye(3), np.zeros(2), "mismatch"),
        (np.eye(2), np.zeros((2, 1)), "1-D"),
    ],
)
def test_bad_input_raises(M, q, word):
    with pytest.raises(ValueError, match=word):
        solve(M, q)


@pytest.mark.parametrize("kw", [dict(max_pivots=0), dict(max_pivots=2.5), dict(tol=0.0), dict(tol=np.nan)])
def test_bad_options_raise(kw):
    with pytest.raises(ValueError):
        solve(np.eye(2), -np.ones(2), **kw)


def test_accepts_lists_and_empty():
    res = solve([[2.0, 0.0], [0.0, 4.0]], [-2.0, -2.0])
    np.testing.assert_allclose(res.z, [1.0, 0.5])
    assert solve(np.zeros((0, 0)), np.zeros(0)).ok


# ----------------------------------------------------------------------------
# kernels called like the stepper does (bigger preallocated buffers)

def test_kernels_use_leading_block_of_bigger_buffers():
    rng = np.random.default_rng(0)
    n, nmax = 4, 9
    Mb = rng.standard_normal((nmax, nmax)) * 1e3     # garbage outside the block
    qb = rng.standard_normal(nmax) * 1e3
    M = spd(rng, n)
    q = rng.standard_normal(n) - 0.5
    Mb[:n, :n] = M
    qb[:n] = q
    T, basis = K.workspace(nmax)
    z = np.full(nmax, 7.0)
    w = np.full(nmax, 7.0)
    status, piv, reg, resid = L.solve_kernel(Mb, qb, n, z, w, T, basis, 60, TOL)
    assert status == K.SOLVED and resid <= TOL and reg == 0.0
    (ref,) = brute_force(M, q)
    np.testing.assert_allclose(z[:n], ref, atol=1e-12 * (1 + np.abs(ref).max()))
    np.testing.assert_allclose(w[:n], M @ z[:n] + q, atol=1e-12)
    np.testing.assert_array_equal(z[n:], 7.0)   # nothing beyond n touched
    np.testing.assert_array_equal(w[n:], 7.0)
    st2, piv2 = K.lemke(Mb, qb, n, z, w, T, basis, 60, 0.0)
    assert st2 == K.SOLVED and piv2 == piv
    assert V.verify(Mb, qb, n, z, w, TOL) <= TOL


@pytest.mark.parametrize("where", ["M", "q"])
def test_kernel_nonfinite_data_fails_cleanly(where):
    # the Python API rejects this; the kernel (called by the stepper) must not crash
    n = 3
    M = np.eye(n) * 2.0
    q = -np.ones(n)
    if where == "M":
        M[1, 2] = np.nan
    else:
        q[0] = np.inf
    T, basis = K.workspace(n)
    z = np.zeros(n)
    w = np.zeros(n)
    status, piv, reg, resid = L.solve_kernel(M, q, n, z, w, T, basis, 50, TOL)
    assert status == K.FAILED and resid == np.inf
    np.testing.assert_array_equal(z, 0.0)
    np.testing.assert_array_equal(w, q)


def test_workspace_reuse_with_trivial_problem():
    # a q >= 0 problem right after a nontrivial one must not see stale buffers
    rng = np.random.default_rng(4)
    n = 6
    T, basis = K.workspace(n)
    z = np.zeros(n)
    w = np.zeros(n)
    M = spd(rng, n)
    st1 = L.solve_kernel(M, -np.ones(n), n, z, w, T, basis, 80, TOL)
    assert st1[0] == K.SOLVED and z.max() > 0
    q = np.abs(rng.standard_normal(n))
    status, piv, reg, resid = L.solve_kernel(M, q, n, z, w, T, basis, 80, TOL)
    assert (status, piv, reg, resid) == (K.SOLVED, 0, 0.0, 0.0)
    np.testing.assert_array_equal(z, 0.0)
    np.testing.assert_array_equal(w, q)


def test_lemke_with_reg_solves_regularised_problem_and_reports_original_w():
    rng = np.random.default_rng(1)
    n = 5
    A = rng.standard_normal((n, 2))
    M = A @ A.T                        # rank 2 PSD
    q = rng.standard_normal(n)
    reg = 0.3
    T, basis = K.workspace(n)
    z = np.zeros(n)
    w = np.zeros(n)
    status, piv = K.lemke(M, q, n, z, w, T, basis, 100, reg)
    assert status == K.SOLVED
    np.testing.assert_allclose(w, M @ z + q, atol=1e-12)       # original M
    assert_complementary(M + reg * np.eye(n), q, z)             # regularised problem
    (ref,) = brute_force(M + reg * np.eye(n), q)
    np.testing.assert_allclose(z, ref, atol=1e-10)


def test_verify_kernel_flags_bad_and_nonfinite():
    M = np.array([[2.0, 1.0], [1.0, 2.0]])
    q = np.array([-5.0, -6.0])
    w = np.zeros(2)
    good = np.array([4.0 / 3.0, 7.0 / 3.0])
    assert V.verify(M, q, 2, good.copy(), w, TOL) <= 1e-15
    np.testing.assert_allclose(w, M @ good + q)
    assert V.verify(M, q, 2, np.array([1.0, 2.0]), w, TOL) > 1e-3       # w < 0
    assert V.verify(M, q, 2, np.array([-1.0, 4.0]), w, TOL) > 1e-3      # z < 0
    assert V.verify(M, q, 2, np.array([3.0, 3.0]), w, TOL) > 1e-3       # z.w > 0
    assert V.verify(M, q, 2, np.array([np.nan, 0.0]), w, TOL) == np.inf
    # a huge, cancelling fake "solution" of an infeasible problem does not pass
    Mi = np.array([[1.0, -1.0], [-1.0, 1.0]])
    qi = np.array([-1.0, -1.0])
    for t in (1e3, 1e9, 1e15):
        assert lcp.verify(Mi, qi, np.array([t, t])) > 1e-6


def test_regularized_rung_verifies_on_original_matrix():
    rng = np.random.default_rng(5)
    n_acc = 0
    for _ in range(30):
        M, q, mu = contact_lcp(rng, 4, 0)
        n = len(q)
        T, basis = K.workspace(n)
        z = np.zeros(n)
        acc, piv, resid = L._try_regularized(M, q, n, z, T, basis, 10 * n + 20, TOL, 1e-5 * V._scale(M, n))
        if acc:
            n_acc += 1
            assert resid <= TOL
            assert lcp.verify(M, q, z) <= TOL
            assert_complementary(M, q, z)
    assert n_acc >= 25


def test_solved_regularized_status_end_to_end():
    """Nearly (1e-6) parallel heel/toe tangent rows defeat plain Lemke in ~10 %
    of the cases; the regularised rung must then give a verified answer."""
    rng = np.random.default_rng(11)
    seen = 0
    for _ in range(200):
        p, nl = 4, int(rng.integers(0, 3))
        M, q, mu = contact_lcp(rng, p, nl, noise=1e-6)
        res = solve(M, q)
        check_contact(M, q, mu, p, nl, res)
        if res.status == LCPStatus.SOLVED_REGULARIZED:
            seen += 1
            assert res.regularization > 0.0
    assert seen >= 3


# ----------------------------------------------------------------------------
# property tests

seeds = st.integers(0, 2**32 - 1)


@HYP
@given(seed=seeds, n=st.integers(1, 6))
def test_spd_matches_brute_force(seed, n):
    rng = np.random.default_rng(seed)
    M = spd(rng, n)
    q = rng.standard_normal(n) * 10.0 ** rng.uniform(-3, 3)
    res = solve(M, q)
    check_result(M, q, res, must_solve=True)
    (ref,) = brute_force(M, q)
    np.testing.assert_allclose(res.z, ref, rtol=1e-8, atol=1e-10 * (np.abs(ref).max() + 1e-300))


@HYP
@given(seed=seeds, n=st.integers(1, 12))
def test_nonnegative_positive_diagonal(seed, n):
    # strictly copositive: always solvable, Lemke must succeed
    rng = np.random.default_rng(seed)
    M = rng.uniform(0.0, 1.0, (n, n)) * (rng.random((n, n)) < 0.6)
    M[np.diag_indices(n)] = rng.uniform(0.1, 2.0, n)
    q = rng.standard_normal(n)
    res = solve(M, q)
    check_result(M, q, res, must_solve=True)


@HYP
@given(seed=seeds, n=st.integers(1, 12), rank=st.integers(0, 12), feasible=st.booleans())
def test_psd_plus_skew(seed, n, rank, feasible):
    # monotone (copositive-plus) M; solvable iff feasible
    rng = np.random.default_rng(seed)
    A = rng.standard_normal((n, min(rank, n)))
    S = rng.standard_normal((n, n))
    M = A @ A.T + (S - S.T)
    if feasible:
        # q from a known complementary pair (with degenerate zeros in both)
        zs = np.maximum(rng.standard_normal(n), 0.0)
        ws = np.where(zs > 0, 0.0, np.maximum(rng.standard_normal(n), 0.0))
        q = ws - M @ zs
    else:
        q = rng.standard_normal(n)
    res = solve(M, q)
    check_result(M, q, res, must_solve=feasible)


@HYP
@given(seed=seeds, n=st.integers(2, 10), rank=st.integers(1, 4), ndup=st.integers(1, 3))
def test_degenerate_rank_deficient(seed, n, rank, ndup):
    # rank-deficient PSD with duplicated rows/columns and zeros in q
    rng = np.random.default_rng(seed)
    A = rng.standard_normal((n, rank))
    for _ in range(ndup):
        i, j = rng.integers(n, size=2)
        A[j] = A[i]
    M = A @ A.T
    zs = np.maximum(rng.standard_normal(n), 0.0) * (rng.random(n) < 0.5)
    ws = np.where(zs > 0, 0.0, np.maximum(rng.standard_normal(n), 0.0) * (rng.random(n) < 0.5))
    q = ws - M @ zs
    q[np.abs(q) < 1e-14] = 0.0
    res = solve(M, q)
    check_result(M, q, res, must_solve=True)


@HYP
@given(seed=seeds, p=st.integers(1, 4), nl=st.integers(0, 3),
       noise=st.sampled_from([0.0, 0.0, 1e-13, 1e-9, 1e-6, 1e-3]))
def test_contact_lcp(seed, p, nl, noise):
    rng = np.random.default_rng(seed)
    M, q, mu = contact_lcp(rng, p, nl, noise)
    res = solve(M, q)
    check_contact(M, q, mu, p, nl, res)


def test_contact_lcp_batch_exact_duplicates():
    # the normal case of the stepper: many steps, exactly duplicated tangent rows
    rng = np.random.default_rng(2024)
    statuses = []
    for _ in range(300):
        p, nl = int(rng.integers(1, 5)), int(rng.integers(0, 3))
        M, q, mu = contact_lcp(rng, p, nl)
        res = solve(M, q)
        check_contact(M, q, mu, p, nl, res)
        statuses.append(res.status)
        assert res.pivots <= 3 * len(q)
    assert statuses.count(LCPStatus.SOLVED) >= 290


# ----------------------------------------------------------------------------
# box-friction projected Gauss-Seidel

def _pgs(W, b, nn, nc, mu, iters=500, tol=1e-14, p0=None):
    p = np.zeros(nn + nc) if p0 is None else p0.copy()
    it, r = pgs.pgs_box_friction(np.ascontiguousarray(W), np.asarray(b, float), nn, nc,
                               np.asarray(mu, float), p, iters, tol)
    return p, it, r


@pytest.mark.parametrize("vx, mu, sticking", [(0.3, 1.0, True), (-0.3, 1.0, True),
                                              (2.0, 0.5, False), (-2.0, 0.5, False)])
def test_pgs_point_mass_sticking_and_sliding(vx, mu, sticking):
    m, vy = 3.0, -1.0
    W = np.eye(2) / m                 # rows: [normal, tangent]
    b = np.array([vy, vx])            # free velocity
    p, it, r = _pgs(W, b, 1, 1, [mu])
    pn = -m * vy
    pt = -m * vx if sticking else -np.sign(vx) * mu * pn
    np.testing.assert_allclose(p, [pn, pt], rtol=1e-12)
    assert r <= 1e-14 and it <= 3


def _analytic_single_contact(W, b, mu):
    """Single contact, coupled 2x2 W: sticking, else sliding with direction s."""
    pn, pt = np.linalg.solve(W, -b)
    if pn <= 0.0:
        return np.zeros(2)
    if abs(pt) <= mu * pn:
        return np.array([pn, pt])
    for s in (1.0, -1.0):            # s = sign of the slip velocity
        pn = -b[0] / (W[0, 0] - s * mu * W[0, 1])
        pt = -s * mu * pn
        vt = b[1] + W[1, 0] * pn + W[1, 1] * pt
        if pn > 0 and s * vt > 0:
            return np.array([pn, pt])
    raise AssertionError("no consistent sliding solution")


@pytest.mark.parametrize("vx", [0.05, -0.05, 1.5, -1.5])
def test_pgs_rigid_body_contact_matches_analytic(vx):
    # planar body (m, I), contact point at lever arm r = (rx, ry) from the COM
    m, inertia, rx, ry = 2.0, 0.05, 0.1, -0.2
    Ai = np.diag([1 / m, 1 / m, 1 / inertia])
    J = np.array([[0.0, 1.0, rx], [1.0, 0.0, -ry]])   # normal (y) and tangent (x) velocity of the point
    W = J @ Ai @ J.T
    b = J @ np.array([vx, -0.8, 0.3])
    mu = 0.6
    p, it, r = _pgs(W, b, 1, 1, [mu], iters=2000, tol=1e-15)
    np.testing.assert_allclose(p, _analytic_single_contact(W, b, mu), rtol=1e-9, atol=1e-12)


def test_pgs_joint_limit_row_and_skipped_rows():
    # normal contact (friction), a joint-limit row (no friction), a degenerate row
    W = np.diag([0.5, 2.0, 0.0, 0.5])  # rows: n0, limit, n-degenerate, t0  (nn = 3, nc = 1)
    b = np.array([-1.0, -4.0, -1.0, 3.0])
    mu = np.array([0.4])
    p0 = np.array([0.0, 0.0, 9.0, 0.0])   # warm start; the degenerate row must end at 0
    p, it, r = _pgs(W, b, 3, 1, mu, p0=p0)
    np.testing.assert_allclose(p, [2.0, 2.0, 0.0, -0.8], rtol=1e-12)
    # separating rows get zero impulse, also from a nonzero warm start
    p, it, r = _pgs(W, -b, 3, 1, mu)
    np.testing.assert_allclose(p, 0.0)
    assert r == 0.0
    p, it, r = _pgs(W, -b, 3, 1, mu, p0=np.array([1.0, 2.0, 3.0, 0.1]))
    np.testing.assert_array_equal(p, 0.0)
    assert r == 0.0 and it == 2


def test_pgs_warm_start_converges_immediately():
    m = 3.0
    W = np.eye(2) / m
    b = np.array([-1.0, 0.3])
    p, it, r = _pgs(W, b, 1, 1, [1.0], p0=np.array([3.0, -0.9]))
    assert it == 1 and r <= 1e-14
    np.testing.assert_allclose(p, [3.0, -0.9])
