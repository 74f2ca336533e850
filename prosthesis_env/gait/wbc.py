"""Whole-body control of the patient (a prototype, ``gait.wbc`` > 0; docs/walking.md, "A whole-body
controller"): inverse dynamics with the contacts.

Instead of one PD loop per joint, each sub-step solves for the joint torques, the contact forces of
the supporting feet and the accelerations together, from the patient's equations of motion
A q̈ + H = Sᵀτ + τ_known + Jᵀf (docs/model.md; the stepper's implicit pylon and device terms
included), such that

* the supporting vertices do not accelerate (a foot flat on heel and toe, or rolling on one), and
  none pulls on the ground: an active set on the normal forces, so the centre of pressure stays
  within the foot (the heel pads are compliant, the plan rigid: its one known error; in the loading
  response a leading vertex carries at least what its pad still pushes after the sub-step);
* a joint at its stop is held there by the stop's own reaction (an active set too), and a torque
  that would pass its limit is held at it, the rest re-planned;
* the pelvis height follows a reference that rises and falls once a step, lowest at the heel
  strike (the total vGRF is then m(g + ÿ_ref)), and the trunk's pitch a target;
* in single support the swing ankle follows a minimum-jerk path to a Raibert placement
  (:func:`_cartesian_swing`), its catch-up bounded (``wbc_swing_acc``);
* in double support the load passes from the trailing to the leading foot over ``wbc_ds`` of the
  step, the trailing foot's centre of pressure at its toe and its knee flexing;
* each joint's effort relative to its torque limit is a cost (``wbc_effort_reg``).

These are least-squares tasks with weights, under the equations of motion and the contacts as
equality constraints (one KKT solve, a few active-set passes).  Gains are natural frequencies in
units of √(g/L), lengths in units of L: one parameter set for every patient (dynamic similarity).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..physics.dynamics import ground_height, mass_matrix_and_bias, point_jacobian, point_world
from .controller import (
    ACT,
    ANK_L,
    ANK_R,
    BX,
    BY,
    HIP_L,
    HIP_R,
    I_GRAVITY,
    I_LEG_LENGTH,
    I_POWERED,
    I_PRESWING_KNEE,
    I_SEMI_ACTIVE,
    I_STEP_TIME,
    I_SWING_TIME,
    I_TRUNK_TARGET,
    I_V_TARGET,
    I_WBC_AMPLITUDE,
    I_WBC_ANKLE_MAX,
    I_WBC_CLEAR_AT,
    I_WBC_CLEARANCE,
    I_WBC_COP_LEAD,
    I_WBC_COP_SPEED,
    I_WBC_DEVICE_KNEE,
    I_WBC_DEVICE_KNEE_MAX,
    I_WBC_DEVICE_LEAD,
    I_WBC_DEVICE_TRUNK,
    I_WBC_DS,
    I_WBC_EFFORT_REG,
    I_WBC_EFFORT_SWING,
    I_WBC_HEIGHT,
    I_WBC_HEIGHT_FREQ,
    I_WBC_KNEE_FREQ,
    I_WBC_KNEE_WEIGHT,
    I_WBC_LAND,
    I_WBC_LAND_KNEE,
    I_WBC_LAND_REACH,
    I_WBC_LIFT_REST,
    I_WBC_PHASE,
    I_WBC_PLACE_GAIN,
    I_WBC_PLACE_LEAD,
    I_WBC_SHARE_WEIGHT,
    I_WBC_SOUND_LAND,
    I_WBC_SPEED_FREQ,
    I_WBC_STANCE_KNEE,
    I_WBC_SWING_ACC,
    I_WBC_SWING_COAST,
    I_WBC_SWING_FOOT,
    I_WBC_SWING_FREQ,
    I_WBC_THIGH_AT,
    I_WBC_THIGH_OVER,
    I_WBC_TOE_CLEAR,
    I_WBC_TORQUE_REG,
    I_WBC_TRAIL_KNEE,
    I_WBC_TRUNK_FREQ,
    KNEE_L,
    KNEE_R,
    PEL,
    PH_LOADING,
    PH_SINGLE,
    PYL,
    S_LIFT_AX,
    S_LIFT_COM,
    S_LIFT_PITCH,
    S_LIFT_THIGH,
    S_LIFT_THIGH_V,
    S_LIFT_Y,
    S_LOAD_L,
    S_LOAD_R,
    S_PHASE,
    S_STANCE,
    S_T,
    S_TSW,
    S_VBAR,
    S_VC,
    _clip,
    _smooth,
    leg_joints,
    torque_limits,
)

MAXZ = 40  # unknowns: 10 accelerations, 6 torques, 8 vertex forces, joint-limit reactions
MAXE = 36  # equality rows
MAXT = 32  # task rows


@njit(cache=True)
def _foot_body(c):
    return 6 if c < 2 else 9


@njit(cache=True)
def _leg_length(pos, bt, bs, bf):
    """The leg's length through its knee: hip (thigh body) to knee plus knee to ankle (m)."""
    return np.hypot(pos[bs, 0] - pos[bt, 0], pos[bs, 1] - pos[bt, 1]) + np.hypot(
        pos[bf, 0] - pos[bs, 0], pos[bf, 1] - pos[bs, 1])


@njit(cache=True)
def _min_jerk(s):
    """Minimum-jerk blend of s in [0, 1]: (value, d/ds, d²/ds²)."""
    if s <= 0.0:
        return 0.0, 0.0, 0.0
    if s >= 1.0:
        return 1.0, 0.0, 0.0
    return (s ** 3 * (10.0 - 15.0 * s + 6.0 * s * s), 30.0 * s * s * (1.0 - s) ** 2,
            60.0 * s * (1.0 - s) * (1.0 - 2.0 * s))


@njit(cache=True)
def _path(a, b, s, T):
    """A minimum-jerk move from a to b over a duration T, at s in [0, 1] of it: (value, rate, acceleration)."""
    m, dm, ddm = _min_jerk(s)
    d = b - a
    return a + d * m, d * dm / T, d * ddm / (T * T)


@njit(cache=True)
def _placement(p, cs, com_x, com_vx, g, L, device=False):
    """Where the swing foot lands (x, m): x_com + ``wbc_place_lead``·v̄·T_step +
    ``wbc_place_gain``·(v − v_target)·√(L/g) (Raibert's rule: half a step ahead, more when too fast);
    a powered leg's at ``wbc_device_lead`` instead, where that is > 0."""
    lead = p[I_WBC_PLACE_LEAD]
    if device and p[I_POWERED] > 0.0 and p[I_WBC_DEVICE_LEAD] > 0.0:
        lead = p[I_WBC_DEVICE_LEAD]
    # half a step at the stride's mean speed, not the speed of the moment: with legs unlike each other
    # the speed swings within a stride, and a step set by it repeats the swing (step lengths 30-55 %
    # apart on the ideal kind, docs/walking.md)
    return com_x + lead * cs[S_VBAR] * p[I_STEP_TIME] + p[I_WBC_PLACE_GAIN] * (
        com_vx - p[I_V_TARGET]) * np.sqrt(L / g)


@njit(cache=True)
def _cartesian_swing(p, cs, model, q, v, pos, ang, ao, com_x, com_vx, foot, ankle, passive, Tm, tv, wt, nt,
                     Jx, Jy, g, L, ws, vpos_heel):
    """The swing ankle's path as tasks, in the centre of mass's frame: from its offset at toe-off to
    the placement (:func:`_placement`), reached at ``wbc_land`` of the swing time by a minimum-jerk blend; in height
    up to ``wbc_clearance``·L over the landing height by ``wbc_clear_at`` of the way, then down to it;
    then reaching down.  The knee follows from the path; the foot's world pitch turns from its toe-off
    pitch to ``wbc_swing_foot`` (toe up) for the heel strike.  Returns the task count."""
    parent, jtype, axis = model[0], model[1], model[3]
    n = q.shape[0]
    Tsw = p[I_SWING_TIME]
    t = cs[S_TSW]
    land = p[I_WBC_LAND]
    if p[I_SEMI_ACTIVE] > 0.0 and p[I_WBC_SOUND_LAND] > 0.0:
        # the MR kind's sound swing (its prosthetic leg swings by the thigh): the placement reached
        # sooner, the foot set down sooner, the single support over the straight prosthetic leg shorter
        land = p[I_WBC_SOUND_LAND]
    sl = t / (land * Tsw)
    x0, y0 = cs[S_LIFT_AX], cs[S_LIFT_Y]
    xf = _placement(p, cs, com_x, com_vx, g, L)
    T1 = land * Tsw
    # the path in the centre of mass's frame: from the ankle's offset at toe-off to the placement's,
    # so that the foot moves forward with the body from the start (a path at rest in the world left
    # the hip running ahead of it: the thigh still extended at 60-65 % of the cycle, the knees
    # peaking late; docs/walking.md, round 5)
    x0 += com_x - cs[S_LIFT_COM]
    x_d, xd_d, xdd_d = _path(x0, xf, sl, T1)
    if p[I_SEMI_ACTIVE] > 0.0 and p[I_WBC_LIFT_REST] > 0.0 and sl < 1.0:
        # the MR kind's sound swing: the path starts with the toe-off's foot at rest in the world (in the
        # centre of mass's frame moving back at the body's speed, wbc_lift_rest of v-bar), blended by a
        # quintic h(s) = s - 6s^3 + 8s^4 - 3s^5 (h(0) = 0, h'(0) = 1, h''(0) = 0, and h, h', h'' = 0 at 1)
        # so that it still reaches the placement at rest; without it the path runs ahead of the foot
        # from its first instant and its feedback throws the foot forward while the toe is still down
        vl = -p[I_WBC_LIFT_REST] * cs[S_VBAR]
        s2 = sl * sl
        h = sl - 6.0 * s2 * sl + 8.0 * s2 * s2 - 3.0 * s2 * s2 * sl
        dh = 1.0 - 18.0 * s2 + 32.0 * s2 * sl - 15.0 * s2 * s2
        ddh = -36.0 * sl + 96.0 * s2 - 60.0 * s2 * sl
        x_d += vl * T1 * h
        xd_d += vl * dh
        xdd_d += vl * ddh / T1
    xd_d += com_vx
    # the ankle's height when the heel, the foot turned toe up by wbc_swing_foot, touches the ground
    hx, hy = vpos_heel[0], vpos_heel[1]
    phi = p[I_WBC_SWING_FOOT]
    yg = -(np.sin(phi) * hx + np.cos(phi) * hy) + ground_height(model[16], model[17], xf)  # over the ground there
    clear = p[I_WBC_CLEARANCE] * L
    sp = p[I_WBC_CLEAR_AT]
    if sl < 1.0:
        # up from the toe-off height to wbc_clearance·L over the landing height by wbc_clear_at of the
        # way, then down to it, each a minimum-jerk blend (the foot lifts at once, as a person's heel
        # rises highest in initial swing: Winter 1992), at rest at both ends
        yp = yg + clear
        if sl < sp:
            y_d, yd_d, ydd_d = _path(y0, yp, sl / sp, sp * T1)
        else:
            y_d, yd_d, ydd_d = _path(yp, yg, (sl - sp) / (1.0 - sp), (1.0 - sp) * T1)
    else:
        vdown = 0.1 * np.sqrt(g * L)  # then on down slowly, reaching for the ground
        y_d = yg - vdown * (t - T1)
        yd_d, ydd_d = -vdown, 0.0
    if p[I_WBC_LAND_REACH] > 0.0:
        # the target within the leg's reach with its knee wbc_land_knee flexed (Winter 2009: ~5° at
        # heel strike): the leg lands off its extension stop, its knee free to yield under the load
        # (the loading response), instead of a rigid strut whose stop takes the impact
        _h, _k, _a, bt, bs, bf = leg_joints(0 if foot == 6 else 1)
        l1 = np.hypot(pos[bs, 0] - pos[bt, 0], pos[bs, 1] - pos[bt, 1])
        l2 = np.hypot(pos[bf, 0] - pos[bs, 0], pos[bf, 1] - pos[bs, 1])
        r = np.sqrt(l1 * l1 + l2 * l2 + 2.0 * l1 * l2 * np.cos(p[I_WBC_LAND_KNEE]))
        dy = pos[bt, 1] - y_d
        if abs(dy) < r:
            dxm = np.sqrt(r * r - dy * dy)
            if x_d - pos[bt, 0] > dxm:
                x_d = pos[bt, 0] + dxm
                xd_d, xdd_d = com_vx, 0.0
    px, py = pos[foot, 0], pos[foot, 1]
    point_jacobian(parent, jtype, axis, pos, ang, foot, px, py, Jx, Jy)
    vx, vy = 0.0, 0.0
    for k in range(n):
        vx += Jx[k] * v[k]
        vy += Jy[k] * v[k]
    ax = xdd_d + ws * ws * (x_d - px) + 2.0 * ws * (xd_d - vx) - ao[foot, 0]
    ay = ydd_d + ws * ws * (y_d - py) + 2.0 * ws * (yd_d - vy) - ao[foot, 1]
    # the path's feedback bounded by wbc_swing_acc g (0: unbounded): far off its path, the swing leg
    # catches up at a bounded pace instead of asking the hips for torques whose reaction the stance
    # hip (the residual limb's, on the prosthetic side) cannot hold against the trunk
    amax = p[I_WBC_SWING_ACC] * g
    if amax > 0.0:
        fx = ws * ws * (x_d - px) + 2.0 * ws * (xd_d - vx)
        fy = ws * ws * (y_d - py) + 2.0 * ws * (yd_d - vy)
        fn = np.hypot(fx, fy)
        if fn > amax:
            ax = xdd_d + fx * amax / fn - ao[foot, 0]
            ay = ydd_d + fy * amax / fn - ao[foot, 1]
    for k in range(n):
        Tm[nt, k] = Jx[k] / g
        Tm[nt + 1, k] = Jy[k] / g
    tv[nt] = ax / g
    tv[nt + 1] = ay / g
    wt[nt] = 3.0
    wt[nt + 1] = 3.0
    if p[I_WBC_SWING_COAST] > 0.0 and p[I_SEMI_ACTIVE] > 0.0 and x_d < px < xf:
        # on the MR knee, an ankle ahead of its path but short of the placement coasts on (no forward
        # acceleration asked, a light weight): braking it back needs the swing hip's torque, which the
        # plan cannot react over the passive stance leg without pitching the trunk, so it fell to the
        # knee, whose flexion against the shank's swing-through threw the thigh on up (hip 60°, foot
        # 16 cm up, then slammed down); coasting, the shank swings through and brakes the thigh itself
        tv[nt] = -ao[foot, 0] / g
        wt[nt] = 3.0 * p[I_WBC_SWING_COAST]
    nt += 2
    if not passive[ankle]:
        # the foot's world pitch, from its toe-off pitch to wbc_swing_foot (toe up) over the way by a
        # minimum-jerk blend: the toe, the swing foot's lowest point while the shank is inclined
        # back, rises with the ankle instead of hanging below it
        th_d, thd_d, thdd_d = _path(cs[S_LIFT_PITCH], p[I_WBC_SWING_FOOT], sl, T1)
        th = 0.0
        w = 0.0
        j = foot
        while j >= 0:
            if jtype[j] == 0:
                Tm[nt, j] = L / g
                th += q[j]
                w += v[j]
            j = parent[j]
        tv[nt] = (thdd_d + ws * ws * (th_d - th) - 2.0 * ws * (w - thd_d)) * L / g
        wt[nt] = 1.0
        nt += 1
    return nt


@njit(cache=True)
def _thigh_swing(p, cs, q, v, pos, ang, com_x, com_vx, side, Tm, tv, wt, nt, g, L, ws, vpos_heel, vpos_toe, gx, gy):
    """The swing of a leg whose knee the device drives (``semi_active``, ``powered``): the hip alone
    cannot put an ankle on a path (two coordinates, one joint), so the task is the thigh's world
    angle, from its toe-off angle to the angle of the line from the hip to the placement
    (:func:`_placement`) by ``wbc_land`` of the swing time, a minimum-jerk move at rest at its end:
    the thigh accelerates forward and the shank lags (the knee flexes), then the thigh stops and the
    shank swings through (the knee extends), as a transfemoral user's swing goes (the hip flexors'
    pull-off, then the extensors' late-swing deceleration).  After it the hip extends slowly, putting
    the heel down.  Returns the task count."""
    wh, _k, _a, bt, bs, bf = leg_joints(side)
    T1 = p[I_WBC_LAND] * p[I_SWING_TIME]
    t = cs[S_TSW]
    xf = _placement(p, cs, com_x, com_vx, g, L, True)
    phi = p[I_WBC_SWING_FOOT]
    # the ankle's height at a heel strike, over the ground at the placement
    yg = -(np.sin(phi) * vpos_heel[0] + np.cos(phi) * vpos_heel[1]) + ground_height(gx, gy, xf)
    th_f = np.arctan2(xf - pos[bt, 0], pos[bt, 1] - yg)
    # past the line and back (wbc_thigh_over by wbc_thigh_at of the way) for an MR knee, whose shank
    # only the hip's deceleration throws through; a powered knee extends itself (its late-swing law)
    semi = p[I_SEMI_ACTIVE] > 0.0
    Tf = p[I_WBC_THIGH_AT] * T1 if semi else T1
    th_pk = th_f + (p[I_WBC_THIGH_OVER] if semi else 0.0)
    if t < Tf:
        th_d, thd_d, thdd_d = _path(cs[S_LIFT_THIGH], th_pk, t / Tf, Tf)
        # from the thigh's rate at the toe-off, not from rest (a quintic's velocity term: s - 6s³ +
        # 8s⁴ - 3s⁵, its rate 1 at s = 0 and the value, rate and acceleration 0 at s = 1)
        sv = t / Tf
        w0 = cs[S_LIFT_THIGH_V]
        th_d += w0 * Tf * (sv - 6.0 * sv ** 3 + 8.0 * sv ** 4 - 3.0 * sv ** 5)
        thd_d += w0 * (1.0 - 18.0 * sv * sv + 32.0 * sv ** 3 - 15.0 * sv ** 4)
        thdd_d += w0 / Tf * (-36.0 * sv + 96.0 * sv * sv - 60.0 * sv ** 3)
    elif t < T1:
        # back from the peak to the placement's line: the hip extensors decelerate the thigh, and the
        # shank, its knee free, swings on through (the knee extends before the heel strike)
        th_d, thd_d, thdd_d = _path(th_pk, th_f, (t - Tf) / (T1 - Tf), T1 - Tf)
    else:
        wdown = 0.1 * np.sqrt(g * L) / _leg_length(pos, bt, bs, bf)  # the Cartesian swing's reach-down pace
        th_d, thd_d, thdd_d = th_f - wdown * (t - T1), -wdown, 0.0
    if p[I_WBC_TOE_CLEAR] > 0.0 and (p[I_POWERED] > 0.0 or semi):
        # the toe held wbc_toe_clear·L over the ground: the thigh's target at least the angle at which the
        # leg, bent as it is now and turned about the hip as one body, holds its toe there (a transfemoral
        # user lifts a knee still flexed, or extending too slowly, by flexing the hip further).  On the MR
        # knee (round 9) only the target is raised, the path's rate and acceleration kept: the swing starts
        # from the pre-swing's thigh rate, which a target at rest would brake (the default patient then fell
        # at 2.5 s); without it the shank, thrown through, passes ~22 deg behind vertical (its toe lowest)
        # with the thigh ~32 deg forward, short of the path, and the toe scuffs ~0.1 s after every lift
        tx, ty = point_world(pos, ang, bf, vpos_toe)
        rho = np.hypot(tx - pos[bt, 0], ty - pos[bt, 1])
        c = (pos[bt, 1] - p[I_WBC_TOE_CLEAR] * L - ground_height(gx, gy, tx)) / rho
        if c < 1.0:
            th_min = q[PEL] + q[wh] + np.arccos(max(c, -1.0)) - np.arctan2(tx - pos[bt, 0], pos[bt, 1] - ty)
            if th_min > th_d:
                if semi:
                    th_d = th_min
                else:
                    th_d, thd_d, thdd_d = th_min, 0.0, 0.0
    Tm[nt, PEL] = L / g
    Tm[nt, wh] = L / g
    tv[nt] = (thdd_d + ws * ws * (th_d - q[PEL] - q[wh]) + 2.0 * ws * (thd_d - v[PEL] - v[wh])) * L / g
    wt[nt] = 3.0
    return nt + 1


@njit(cache=True)
def _swing(p, cs, model, q, v, pos, ang, ao, com_x, com_vx, side, passive, Tm, tv, wt, nt, Jx, Jy, g, L, ws,
           vpos_heel, vpos_toe):
    """The swing leg's tasks: the thigh's (:func:`_thigh_swing`) for a knee the device drives, else
    the ankle's path (:func:`_cartesian_swing`)."""
    _h, knee, ankle, _t, _s, foot = leg_joints(side)
    if passive[knee]:
        return _thigh_swing(p, cs, q, v, pos, ang, com_x, com_vx, side, Tm, tv, wt, nt, g, L, ws, vpos_heel,
                            vpos_toe, model[16], model[17])
    return _cartesian_swing(p, cs, model, q, v, pos, ang, ao, com_x, com_vx, foot, ankle, passive, Tm, tv, wt,
                            nt, Jx, Jy, g, L, ws, vpos_heel)


@njit(cache=True)
def wbc_control(p, cs, model, q, v, pos, ang, com_x, com_vx, h, tau, K, B, qref, passive):
    """Joint torques for the current state (explicit: K = B = 0 on the actuated joints).

    ``passive[j]``: joint j is driven by the device (its tau, K, B, qref already set and kept).
    Returns the plan, for tests and diagnosis: (z, the task rows Tm, their targets tv and weights wt,
    the task count, the unknowns' count); z[:n] is the planned q̈."""
    (parent, jtype, origin, axis, mass, com, inertia, lower, upper, vbody, vpos, gravity, mu, eps, vstiff, vdamp,
     gx, gy) = model
    n = q.shape[0]
    g, L = p[I_GRAVITY], p[I_LEG_LENGTH]
    w0 = np.sqrt(g / L)
    m_tot = 0.0
    for b in range(n):
        m_tot += mass[b]
    A = np.zeros((n, n))
    H = np.zeros(n)
    Jx = np.zeros(n)
    Jy = np.zeros(n)
    om = np.zeros(n)
    vo = np.zeros((n, 2))
    ao = np.zeros((n, 2))
    mass_matrix_and_bias(parent, jtype, origin, axis, mass, com, inertia, gravity, q, v, pos, ang, A, H, Jx, Jy,
                         om, vo, ao)
    st = int(cs[S_STANCE])
    o = 1 - st
    phase = int(cs[S_PHASE])
    T = p[I_STEP_TIME]
    s = cs[S_T] / T
    v_err = com_vx - p[I_V_TARGET]
    lead = o if phase == PH_LOADING else st
    trail = 1 - lead

    # ---- the supporting feet and their vertices in contact (last sub-step's contact impulses)
    support = np.zeros(2, dtype=np.bool_)
    support[st] = True
    if phase != PH_SINGLE:
        support[o] = True
    vin = np.zeros(4, dtype=np.bool_)
    nfoot_v = np.zeros(2, dtype=np.int64)
    for c in range(4):
        side = 0 if c < 2 else 1
        if support[side] and cs[S_VC + c] > 0.0:
            vin[c] = True
            nfoot_v[side] += 1

    # ---- known generalized forces: the device's joints and the pylon's spring–damper
    tk = np.zeros(n)
    for j in range(n):
        if passive[j] or j == PYL:
            tk[j] = tau[j] + K[j] * (qref[j] - q[j] - h * v[j]) - B[j] * v[j]
    act = np.zeros(6, dtype=np.int64)
    act_jj = np.zeros(6, dtype=np.int64)  # its place in ACT
    na = 0
    for jj in range(6):
        j = ACT[jj]
        if not passive[j]:
            act[na] = j
            act_jj[na] = jj
            na += 1
    # joint stops in contact
    lim_j = np.zeros(n, dtype=np.int64)
    lim_s = np.zeros(n)
    nl = 0
    for j in range(3, n):
        if q[j] - lower[j] < 2e-3 and v[j] < 0.05:
            lim_j[nl] = j
            lim_s[nl] = 1.0
            nl += 1
        elif upper[j] - q[j] < 2e-3 and v[j] > -0.05:
            lim_j[nl] = j
            lim_s[nl] = -1.0
            nl += 1

    # ---- references
    # pelvis height: lowest at wbc_phase of the step (double support), highest half a step later;
    # held once a step is late; capped by the supporting legs' reach
    Aamp = p[I_WBC_AMPLITUDE] * L
    wst = 2.0 * np.pi / T
    if s < 1.0:
        ph = wst * cs[S_T] - 2.0 * np.pi * p[I_WBC_PHASE]
        y_ref = p[I_WBC_HEIGHT] * L - Aamp * np.cos(ph)
        yd_ref = Aamp * wst * np.sin(ph)
        ydd_ref = Aamp * wst * wst * np.cos(ph)
    else:
        y_ref = p[I_WBC_HEIGHT] * L - Aamp * np.cos(2.0 * np.pi * (1.0 - p[I_WBC_PHASE]))
        yd_ref, ydd_ref = 0.0, 0.0
    if gx.shape[0] > 0:
        # over the ground: the mean of its heights under the supporting feet's ankles (docs/terrain.md)
        gsum, gnum = 0.0, 0
        for side in range(2):
            if support[side]:
                gsum += ground_height(gx, gy, pos[leg_joints(side)[5], 0])
                gnum += 1
        y_ref += gsum / gnum
    for side in range(2):
        if support[side] and nfoot_v[side] > 0:
            _h, _k, _a, bt, bs, bf = leg_joints(side)
            lmax = _leg_length(pos, bt, bs, bf)
            dx = pos[bt, 0] - pos[bf, 0]
            r2 = (0.985 * lmax) ** 2 - dx * dx
            if r2 > 0.0:
                cap = pos[bf, 1] + np.sqrt(r2) + (q[BY] - pos[bt, 1])
                if y_ref > cap:
                    y_ref, yd_ref, ydd_ref = cap, 0.0, 0.0
    wy = p[I_WBC_HEIGHT_FREQ] * w0
    ydd_d = ydd_ref + wy * wy * (y_ref - q[BY]) + 2.0 * wy * (yd_ref - v[BY])
    wp = p[I_WBC_TRUNK_FREQ] * w0
    pdd_d = wp * wp * (p[I_TRUNK_TARGET] - q[PEL]) - 2.0 * wp * v[PEL]
    ws = p[I_WBC_SWING_FREQ] * w0

    # ---- unknowns: z = [q̈ (n), τ (na), per supporting foot: f_x (at its first active vertex) and
    # f_y of each active vertex, stop reactions (nl)].  The active set: a vertex whose normal force
    # would pull leaves the set with its constraint (it may lift), a stop that would pull is released.
    active_f = vin.copy()
    active_l = np.ones(nl, dtype=np.bool_)
    lim_a = np.zeros(6)
    fixed_a = np.zeros(6)  # 0: free; ±1: held at its limit (a torque bound in the active set)
    lim6 = np.empty(6)
    torque_limits(p, lim6)
    for a in range(na):
        lim_a[a] = lim6[act_jj[a]]
    # in the loading response a leading vertex in contact carries at least what its heel pad still
    # pushes after the sub-step, its last force × exp(-h k/c) (the pad's relaxation, time constant
    # c/k): the plan's contacts are rigid and its forces free, the pads' are not, and a plan that
    # unloads a heel its pad still presses turns the foot about the ankle, lifting the heel
    # (the landing's bounce; docs/walking.md, round 6)
    floor_f = np.zeros(4)
    fixed_f = np.zeros(4, dtype=np.bool_)
    for c in range(4):
        if vin[c] and phase == PH_LOADING and (0 if c < 2 else 1) == lead:
            floor_f[c] = np.exp(-h * vstiff[c] / vdamp[c]) * cs[S_VC + c]
    z = np.zeros(MAXZ)
    iz_fx = np.full(2, -1, dtype=np.int64)
    iz_fy = np.full(4, -1, dtype=np.int64)
    iz_l = np.full(nl, -1, dtype=np.int64)
    for _it in range(16):
        nz = n + na
        for side in range(2):
            iz_fx[side] = -1
            for c in (2 * side, 2 * side + 1):
                iz_fy[c] = -1
                if active_f[c]:
                    if iz_fx[side] < 0:
                        iz_fx[side] = nz
                        nz += 1
                    iz_fy[c] = nz
                    nz += 1
        for li in range(nl):
            iz_l[li] = -1
            if active_l[li]:
                iz_l[li] = nz
                nz += 1
        C = np.zeros((MAXE, nz))
        d = np.zeros(MAXE)
        # equations of motion: A q̈ − Sᵀτ − Jᵀf − stops = τ_known − H
        for i in range(n):
            for k in range(n):
                C[i, k] = A[i, k]
            d[i] = tk[i] - H[i]
            # the stepper's implicit impedances (the pylon, a device's joints) act at the step's end:
            # (A + h²K + hB) q̈ = ... + K (q_ref − q − h q̇) − B q̇, as the stepper solves it
            C[i, i] += h * h * K[i] + h * B[i] if (passive[i] or i == PYL) else 0.0
        for a in range(na):
            C[act[a], n + a] = -1.0
        ne = n
        for side in range(2):
            first = True
            for c in (2 * side, 2 * side + 1):
                if not active_f[c]:
                    continue
                fb = _foot_body(c)
                px, py = point_world(pos, ang, fb, vpos[c])
                point_jacobian(parent, jtype, axis, pos, ang, fb, px, py, Jx, Jy)
                rx, ry = px - pos[fb, 0], py - pos[fb, 1]
                for k in range(n):
                    C[k, iz_fy[c]] = -Jy[k]
                    C[ne, k] = Jy[k]
                d[ne] = -(ao[fb, 1] - om[fb] * om[fb] * ry)
                ne += 1
                if first:
                    # the foot's tangential force and no slip, at its first active vertex
                    for k in range(n):
                        C[k, iz_fx[side]] = -Jx[k]
                        C[ne, k] = Jx[k]
                    d[ne] = -(ao[fb, 0] - om[fb] * om[fb] * rx)
                    ne += 1
                    first = False
        for li in range(nl):
            if active_l[li]:
                C[lim_j[li], iz_l[li]] = -lim_s[li]
                C[ne, lim_j[li]] = 1.0
                ne += 1
        for a in range(na):
            if fixed_a[a] != 0.0:
                C[ne, n + a] = 1.0
                d[ne] = fixed_a[a] * lim_a[a]
                ne += 1
        for c in range(4):
            if fixed_f[c] and active_f[c]:
                C[ne, iz_fy[c]] = 1.0
                d[ne] = floor_f[c]
                ne += 1

        # ---- tasks (rows normalised: accelerations by g, forces by m g)
        Tm = np.zeros((MAXT, nz))
        tv = np.zeros(MAXT)
        wt = np.zeros(MAXT)
        nt = 0
        Tm[nt, PEL] = L / g
        tv[nt] = pdd_d * L / g
        wt[nt] = 30.0
        if phase == PH_SINGLE and passive[leg_joints(st)[1]] and p[I_POWERED] > 0.0:
            # single support on a knee the powered device drives: the trunk's pitch yields to that knee's
            # stability (wbc_device_trunk, below the knee's wbc_device_knee): the residual hip's torque
            # is the one lever on both, and a knee that buckles is a fall while a trunk that leans is not
            wt[nt] = p[I_WBC_DEVICE_TRUNK]
        nt += 1
        Tm[nt, BY] = 1.0 / g
        tv[nt] = ydd_d / g
        wt[nt] = 10.0
        nt += 1
        if phase != PH_SINGLE:
            wv = p[I_WBC_SPEED_FREQ] * w0
            Tm[nt, BX] = 1.0 / g
            tv[nt] = -wv * v_err / g
            wt[nt] = 1.0
            nt += 1
        # centre of pressure of each supporting foot with both vertices in contact
        # (not under a passive foot: its centre of pressure is its spring's moment over its load, and a
        # task on it is a task on the load, against the share's and the height's)
        for side in range(2):
            if nfoot_v[side] != 2 or passive[leg_joints(side)[2]]:
                continue
            ch, ct = 2 * side, 2 * side + 1
            xh = point_world(pos, ang, _foot_body(ch), vpos[ch])[0]
            xt = point_world(pos, ang, _foot_body(ct), vpos[ct])[0]
            if phase != PH_SINGLE and side == trail:
                c_ref = xt
            else:
                lead_l = p[I_WBC_COP_LEAD] + p[I_WBC_COP_SPEED] * v_err / np.sqrt(g * L)
                c_ref = min(max(com_x + lead_l * L, xh), xt)
            if active_f[ch] and active_f[ct]:
                sc = 1.0 / (m_tot * g * (xt - xh))
                Tm[nt, iz_fy[ct]] = (xt - c_ref) * sc
                Tm[nt, iz_fy[ch]] = (xh - c_ref) * sc
                tv[nt] = 0.0
                wt[nt] = 1.0
                nt += 1
        if phase != PH_SINGLE:
            # the load's share on the leading foot rises over wbc_ds of the step
            # (never below the share it carries already: a heel strike loads the leading foot at once)
            wsh = _smooth(cs[S_T] / (p[I_WBC_DS] * T))
            lt = cs[S_LOAD_R] + cs[S_LOAD_L]
            if lt > 0.0:
                wsh = max(wsh, min(cs[S_LOAD_R + lead] / lt, 1.0))
            for c in range(4):
                if active_f[c]:
                    side = 0 if c < 2 else 1
                    Tm[nt, iz_fy[c]] = ((1.0 - wsh) if side == lead else -wsh) / (m_tot * g)
            tv[nt] = 0.0
            wt[nt] = p[I_WBC_SHARE_WEIGHT]
            nt += 1
            # a leading foot that has struck and bounced off goes on reaching for the ground (its swing's
            # last part), instead of floating in the double support's tasks
            if nfoot_v[lead] == 0:
                nt = _swing(p, cs, model, q, v, pos, ang, ao, com_x, com_vx, lead, passive, Tm, tv, wt, nt, Jx,
                            Jy, g, L, ws, vpos[2 * lead], vpos[2 * lead + 1])
            # the trailing knee flexes toward preswing_knee as it unloads
            _h, tkn, _a, _bt, _bs, _bf = leg_joints(trail)
            if not passive[tkn]:
                Tm[nt, tkn] = L / g
                tv[nt] = (ws * ws * (p[I_PRESWING_KNEE] - q[tkn]) - 2.0 * ws * v[tkn]) * L / g
                wt[nt] = p[I_WBC_TRAIL_KNEE] * wsh * wsh
                nt += 1
        else:
            nt = _swing(p, cs, model, q, v, pos, ang, ao, com_x, com_vx, o, passive, Tm, tv, wt, nt, Jx, Jy, g, L,
                        ws, vpos[2 * o], vpos[2 * o + 1])

        # each supporting leg's knee toward wbc_stance_knee of flexion, in what the pelvis tasks leave
        # free (the prosthetic leg's pylon and knee share its length); a knee the device drives is held
        # toward its extension stop through the hip and the centre of pressure (a transfemoral user's
        # voluntary knee stability: the residual hip's extension moment keeps the ground reaction in
        # front of the knee), except while it trails in double support, where it is let flex for its swing
        for side in range(2):
            if support[side] and nfoot_v[side] > 0:
                _h, skn, _a, _bt, _bs, _bf = leg_joints(side)
                if passive[skn] and phase != PH_SINGLE and side == trail:
                    continue
                wk2 = p[I_WBC_KNEE_FREQ] * w0
                kref = 0.0 if passive[skn] else -p[I_WBC_STANCE_KNEE]
                Tm[nt, skn] = L / g
                tv[nt] = (wk2 * wk2 * (kref - q[skn]) - 2.0 * wk2 * v[skn]) * L / g
                # a knee the powered device drives: its extension first (wbc_device_knee; a transfemoral user
                # keeps the knee on its stop with the hip, its stop's reaction making the leg a strut)
                wt[nt] = p[I_WBC_DEVICE_KNEE] if (passive[skn] and p[I_POWERED] > 0.0) else p[I_WBC_KNEE_WEIGHT]
                nt += 1
                if passive[skn] and p[I_POWERED] > 0.0 and p[I_WBC_DEVICE_KNEE_MAX] > 0.0 and (
                        -q[skn] > p[I_WBC_DEVICE_KNEE_MAX]):
                    # buckling past wbc_device_knee_max: held back to it (one-sided)
                    Tm[nt, skn] = L / g
                    tv[nt] = (wk2 * wk2 * (-p[I_WBC_DEVICE_KNEE_MAX] - q[skn]) - 2.0 * wk2 * min(v[skn], 0.0)) * L / g
                    wt[nt] = p[I_WBC_KNEE_WEIGHT]
                    nt += 1
        # each supporting ankle dorsiflexes at most wbc_ankle_max: beyond it the heel rises (the
        # forefoot rocker; Perry & Burnfield 2010: ~10° of dorsiflexion in terminal stance)
        for side in range(2):
            if support[side] and nfoot_v[side] > 0:
                _h, _k, san, _bt, _bs, _bf = leg_joints(side)
                over = q[san] - p[I_WBC_ANKLE_MAX]
                if not passive[san] and (over > 0.0 or (phase != PH_SINGLE and side == trail)):
                    wa2 = p[I_WBC_KNEE_FREQ] * w0
                    Tm[nt, san] = L / g
                    tv[nt] = (-wa2 * wa2 * max(over, 0.0) - 2.0 * wa2 * max(v[san], 0.0)) * L / g
                    wt[nt] = p[I_WBC_KNEE_WEIGHT]
                    nt += 1
        # every joint's motion damped in what the tasks leave free (the closed chains' internal modes)
        for j in range(3, n):
            if nt < MAXT:
                Tm[nt, j] = L / g
                tv[nt] = -2.0 * w0 * v[j] * L / g
                wt[nt] = 0.01
                nt += 1

        # ---- the KKT system of min Σ w (T z − t)² + regularisation, C z = d
        N = nz + ne
        M = np.zeros((N, N))
        rhs = np.zeros(N)
        for r in range(nt):
            for a in range(nz):
                if Tm[r, a] != 0.0:
                    for b2 in range(nz):
                        M[a, b2] += wt[r] * Tm[r, a] * Tm[r, b2]
                    rhs[a] += wt[r] * Tm[r, a] * tv[r]
        for k in range(n):
            M[k, k] += 1e-6 * (L / g) ** 2
        mgL = m_tot * g * L
        for a in range(na):
            # and the effort relative to each joint's capacity, Σ wbc_effort_reg (τ/τ_max)²
            # (Crowninshield & Brand 1981: the load shared by what each actuator can give), so that
            # no task buys its last residual with a joint at its limit
            # (the swing leg's joints at wbc_effort_swing of it: its torque moves only the leg, and
            # its path is the balance's foot placement)
            ja = act[a]
            fe = 1.0
            if phase == PH_SINGLE and ((o == 0 and (ja == HIP_R or ja == KNEE_R or ja == ANK_R)) or (
                    o == 1 and (ja == HIP_L or ja == KNEE_L or ja == ANK_L))):
                fe = p[I_WBC_EFFORT_SWING]
            M[n + a, n + a] += p[I_WBC_TORQUE_REG] / (mgL * mgL) + fe * p[I_WBC_EFFORT_REG] / (lim_a[a] * lim_a[a])
        for side in range(2):
            if iz_fx[side] >= 0:
                M[iz_fx[side], iz_fx[side]] += 1e-3 / (m_tot * g) ** 2
        for c in range(4):
            if active_f[c]:
                M[iz_fy[c], iz_fy[c]] += 1e-5 / (m_tot * g) ** 2
        for li in range(nl):
            if active_l[li]:
                M[iz_l[li], iz_l[li]] += 1e-8 / (mgL * mgL)
        for r in range(ne):
            for a in range(nz):
                M[nz + r, a] = C[r, a]
                M[a, nz + r] = C[r, a]
            M[nz + r, nz + r] = -1e-12
            rhs[nz + r] = d[r]
        sol = np.linalg.solve(M, rhs)
        for a in range(nz):
            z[a] = sol[a]
        # ---- active set: no vertex pulls on the ground, no stop pulls on its joint
        worst, wi, wkind = 0.0, -1, 0
        for c in range(4):
            if active_f[c] and not fixed_f[c] and floor_f[c] > 0.0 and (z[iz_fy[c]] - floor_f[c]) / (
                    m_tot * g) < worst:
                worst, wi, wkind = (z[iz_fy[c]] - floor_f[c]) / (m_tot * g), c, 2
            elif active_f[c] and floor_f[c] <= 0.0 and z[iz_fy[c]] / (m_tot * g) < worst:
                worst, wi, wkind = z[iz_fy[c]] / (m_tot * g), c, 0
        for li in range(nl):
            if active_l[li] and z[iz_l[li]] / mgL < worst:
                worst, wi, wkind = z[iz_l[li]] / mgL, li, 1
        if wi < 0:
            # no contact or stop pulls: hold the torque furthest beyond its limit there, the rest re-planned
            worst, wi = 1.0, -1
            for a in range(na):
                r = abs(z[n + a]) / lim_a[a]
                if fixed_a[a] == 0.0 and r > worst:
                    worst, wi = r, a
            if wi < 0:
                break
            fixed_a[wi] = 1.0 if z[n + wi] > 0.0 else -1.0
        elif wkind == 2:
            fixed_f[wi] = True
        elif wkind == 0:
            active_f[wi] = False
        else:
            active_l[wi] = False

    for a in range(na):
        j = act[a]
        tau[j] = _clip(z[n + a], lim_a[a])
        K[j] = 0.0
        B[j] = 0.0
        qref[j] = 0.0
    return z, Tm, tv, wt, nt, nz
