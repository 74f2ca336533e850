"""Kinematics and dynamics of a planar tree of 1-DOF joints (compiled with numba).

General, not written for one robot: everything is computed from the :class:`ModelArrays` of a
:class:`~prosthesis_env.model.multibody.MultibodyModel` by a recursive pass down the tree.

* Forward kinematics: each body's frame origin ``pos[i]`` (world, m) and angle ``ang[i]`` (rad).
* Velocity pass: angular velocity, origin velocity, and the *bias* acceleration (the acceleration
  at zero joint acceleration, i.e. J̇ v) of every origin and centre of mass.
* Point Jacobians by walking a body's ancestors: a revolute joint ``j`` contributes
  ``ẑ × (P − o_j)``, a prismatic one its world axis.
* ``A = Σ_i m_i Jv_iᵀ Jv_i + I_i Jω_iᵀ Jω_i`` (the composite-rigid-body mass matrix written as a
  sum over bodies) and ``H = Σ_i m_i Jv_iᵀ (a_bias,i + g ŷ)`` (Coriolis, centrifugal, gravity;
  planar bodies have no gyroscopic term), so that ``A v̇ + H = τ + Jᵀ f``.

All kernels write into caller-provided buffers: the stepper calls them every step without
allocating.
"""

from __future__ import annotations

import numpy as np
from numba import njit

REVOLUTE = 0
PRISMATIC = 1


@njit(cache=True)
def forward_kinematics(parent, jtype, origin, axis, q, pos, ang):
    """Body frame origins ``pos`` (n, 2) and angles ``ang`` (n,) for coordinates ``q``."""
    n = q.shape[0]
    for i in range(n):
        p = parent[i]
        if p < 0:
            px, py, th = 0.0, 0.0, 0.0
        else:
            px, py, th = pos[p, 0], pos[p, 1], ang[p]
        c, s = np.cos(th), np.sin(th)
        ox, oy = origin[i, 0], origin[i, 1]
        if jtype[i] == PRISMATIC:
            ox += q[i] * axis[i, 0]
            oy += q[i] * axis[i, 1]
            ang[i] = th
        else:
            ang[i] = th + q[i]
        pos[i, 0] = px + c * ox - s * oy
        pos[i, 1] = py + s * ox + c * oy


@njit(cache=True)
def point_world(pos, ang, body, local):
    c, s = np.cos(ang[body]), np.sin(ang[body])
    return pos[body, 0] + c * local[0] - s * local[1], pos[body, 1] + s * local[0] + c * local[1]


@njit(cache=True)
def point_jacobian(parent, jtype, axis, pos, ang, body, px, py, Jx, Jy):
    """Rows d(px)/dq and d(py)/dq of world point (px, py) fixed on ``body`` (written into Jx, Jy)."""
    n = Jx.shape[0]
    for k in range(n):
        Jx[k] = 0.0
        Jy[k] = 0.0
    j = body
    while j >= 0:
        if jtype[j] == PRISMATIC:
            p = parent[j]
            th = ang[p] if p >= 0 else 0.0
            c, s = np.cos(th), np.sin(th)
            Jx[j] = c * axis[j, 0] - s * axis[j, 1]
            Jy[j] = s * axis[j, 0] + c * axis[j, 1]
        else:
            Jx[j] = -(py - pos[j, 1])
            Jy[j] = px - pos[j, 0]
        j = parent[j]


@njit(cache=True)
def mass_matrix_and_bias(parent, jtype, origin, axis, mass, com, inertia, gravity, q, v,
                         pos, ang, A, H, Jx, Jy, om, vo, ao):
    """A(q) (n, n) and H(q, v) (n,) into the given buffers (pos/ang must hold the FK of q).

    Jx, Jy: (n,) scratch rows; om (n,), vo (n, 2), ao (n, 2): scratch for the velocity pass
    (left holding each body's angular velocity, origin velocity and origin bias acceleration).
    """
    n = q.shape[0]
    for a in range(n):
        H[a] = 0.0
        for b in range(n):
            A[a, b] = 0.0
    # velocity / bias-acceleration pass down the tree (world frame)
    # per body: omega, origin velocity (vx, vy), origin bias acceleration (ax, ay)
    for i in range(n):
        p = parent[i]
        if p < 0:
            w_p, vpx, vpy, apx, apy, th = 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
        else:
            w_p, vpx, vpy, apx, apy, th = om[p], vo[p, 0], vo[p, 1], ao[p, 0], ao[p, 1], ang[p]
        dx = pos[i, 0] - (pos[p, 0] if p >= 0 else 0.0)
        dy = pos[i, 1] - (pos[p, 1] if p >= 0 else 0.0)
        # omega x d (planar): (-w dy, w dx)
        vx = vpx - w_p * dy
        vy = vpy + w_p * dx
        ax = apx - w_p * w_p * dx
        ay = apy - w_p * w_p * dy
        if jtype[i] == PRISMATIC:
            c, s = np.cos(th), np.sin(th)
            uwx = c * axis[i, 0] - s * axis[i, 1]
            uwy = s * axis[i, 0] + c * axis[i, 1]
            vx += v[i] * uwx
            vy += v[i] * uwy
            # Coriolis of sliding in a rotating frame: 2 ω × (q̇ u)
            ax += -2.0 * w_p * v[i] * uwy
            ay += 2.0 * w_p * v[i] * uwx
            om[i] = w_p
        else:
            om[i] = w_p + v[i]
        vo[i, 0], vo[i, 1], ao[i, 0], ao[i, 1] = vx, vy, ax, ay
    for i in range(n):
        m = mass[i]
        I = inertia[i]
        if m == 0.0 and I == 0.0:
            continue
        c, s = np.cos(ang[i]), np.sin(ang[i])
        cx = c * com[i, 0] - s * com[i, 1]
        cy = s * com[i, 0] + c * com[i, 1]
        Px, Py = pos[i, 0] + cx, pos[i, 1] + cy
        w = om[i]
        acx = ao[i, 0] - w * w * cx
        acy = ao[i, 1] - w * w * cy + gravity
        point_jacobian(parent, jtype, axis, pos, ang, i, Px, Py, Jx, Jy)
        # ancestors only (others are zero): walk the chain for a and b
        a = i
        while a >= 0:
            ra = 1.0 if jtype[a] == REVOLUTE else 0.0
            H[a] += m * (Jx[a] * acx + Jy[a] * acy)
            b = i
            while b >= 0:
                rb = 1.0 if jtype[b] == REVOLUTE else 0.0
                A[a, b] += m * (Jx[a] * Jx[b] + Jy[a] * Jy[b]) + I * ra * rb
                b = parent[b]
            a = parent[a]


@njit(cache=True)
def vertex_state(parent, jtype, axis, pos, ang, vbody, vpos, vxy, Jn, Jt):
    """World positions ``vxy`` (nv, 2) of the contact vertices and their Jacobians.

    Jn (nv, n): d(height)/dq, Jt (nv, n): d(x)/dq.  The gap to the ground y = 0 is ``vxy[:, 1]``
    (to a ground profile, :func:`terrain_rows`).
    """
    for c in range(vbody.shape[0]):
        b = vbody[c]
        px, py = point_world(pos, ang, b, vpos[c])
        vxy[c, 0] = px
        vxy[c, 1] = py
        point_jacobian(parent, jtype, axis, pos, ang, b, px, py, Jt[c], Jn[c])


#: how far either side of a vertex (m) the profile's segments are searched for its nearest point:
#: beyond the distances at which a contact is decided (the stepper's gap tolerance and a step's travel)
GROUND_SEARCH_M = 0.05


@njit(cache=True)
def _last_at_or_left(tx, x):
    """The index of the last profile point with x-coordinate <= x (-1: none)."""
    lo, hi = 0, tx.shape[0]
    while lo < hi:
        mid = (lo + hi) // 2
        if tx[mid] <= x:
            lo = mid + 1
        else:
            hi = mid
    return lo - 1


@njit(cache=True)
def ground_contact(tx, ty, px, py):
    """The signed distance (m, > 0 above the ground) from the point (px, py) to the ground profile
    (tx, ty) (model/terrain.py's polyline, flat beyond its ends) and the unit normal (nx, ny) there,
    out of the ground.  No points: the plane y = 0, (py, 0, 1) exactly.

    The nearest point on the segments within ``GROUND_SEARCH_M`` of px; on a segment's interior the
    normal is the segment's, at a corner (a stair's nose) the direction from the corner to the point."""
    m = tx.shape[0]
    if m == 0:
        return py, 0.0, 1.0
    k0 = max(_last_at_or_left(tx, px - GROUND_SEARCH_M), 0)
    k1 = min(_last_at_or_left(tx, px + GROUND_SEARCH_M) + 1, m - 1)
    best, qx, qy, snx, sny, corner = np.inf, 0.0, 0.0, 0.0, 1.0, False
    for k in range(k0, k1):
        dx, dy = tx[k + 1] - tx[k], ty[k + 1] - ty[k]
        l2 = dx * dx + dy * dy
        if l2 == 0.0:
            continue
        t = ((px - tx[k]) * dx + (py - ty[k]) * dy) / l2
        t = min(max(t, 0.0), 1.0)
        cx, cy = tx[k] + t * dx, ty[k] + t * dy
        d2 = (px - cx) ** 2 + (py - cy) ** 2
        if d2 < best:
            ln = np.sqrt(l2)
            best, qx, qy, snx, sny, corner = d2, cx, cy, -dy / ln, dx / ln, (t == 0.0 or t == 1.0)
    if best == np.inf:
        # beyond the profile's ends (flat at their heights)
        return (py - ty[0], 0.0, 1.0) if px < tx[0] else (py - ty[m - 1], 0.0, 1.0)
    gap = (px - qx) * snx + (py - qy) * sny
    if not corner:
        return gap, snx, sny
    d = np.sqrt(best)
    if d < 1e-12:
        return 0.0, snx, sny
    s = 1.0 if gap >= 0.0 else -1.0
    return s * d, s * (px - qx) / d, s * (py - qy) / d


@njit(cache=True)
def ground_height(tx, ty, x):
    """The ground profile's height at x (m): 0 without points; at a riser's own x, the height after it."""
    m = tx.shape[0]
    if m == 0:
        return 0.0
    i = _last_at_or_left(tx, x)
    if i < 0:
        return ty[0]
    if i >= m - 1:
        return ty[m - 1]
    dx = tx[i + 1] - tx[i]
    return ty[i] + (ty[i + 1] - ty[i]) * (x - tx[i]) / dx if dx > 0.0 else ty[i + 1]


@njit(cache=True)
def terrain_rows(tx, ty, vxy, Jn, Jt, gap):
    """The contact vertices against the ground profile (tx, ty): each vertex's signed gap, and its
    rows of :func:`vertex_state` turned from (height, x) to (normal, tangent) at its nearest ground
    point, the tangent (ny, −nx) (along +x on flat ground).  No points: the gap is the height."""
    nv = vxy.shape[0]
    if tx.shape[0] == 0:
        for c in range(nv):
            gap[c] = vxy[c, 1]
        return
    n = Jn.shape[1]
    for c in range(nv):
        g, nx, ny = ground_contact(tx, ty, vxy[c, 0], vxy[c, 1])
        gap[c] = g
        for k in range(n):
            jy, jx = Jn[c, k], Jt[c, k]
            Jn[c, k] = nx * jx + ny * jy
            Jt[c, k] = ny * jx - nx * jy


@njit(cache=True)
def com_position(jtype, mass, com, pos, ang):
    """Whole-body centre of mass (x, y) and total mass."""
    mt, sx, sy = 0.0, 0.0, 0.0
    for i in range(mass.shape[0]):
        m = mass[i]
        if m == 0.0:
            continue
        c, s = np.cos(ang[i]), np.sin(ang[i])
        sx += m * (pos[i, 0] + c * com[i, 0] - s * com[i, 1])
        sy += m * (pos[i, 1] + s * com[i, 0] + c * com[i, 1])
        mt += m
    return sx / mt, sy / mt, mt


@njit(cache=True)
def potential_energy(mass, com, gravity, pos, ang):
    e = 0.0
    for i in range(mass.shape[0]):
        s, c = np.sin(ang[i]), np.cos(ang[i])
        e += mass[i] * gravity * (pos[i, 1] + s * com[i, 0] + c * com[i, 1])
    return e
