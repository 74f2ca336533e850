"""The patient's gait controller: a SIMBICON-style state machine with a planned swing foot (numba).

Per step one leg is the *stance* leg and the other the *swing* leg; the roles swap at the swing
foot's contact after a minimum swing time.  With φ = time in the step / ``step_time`` (the
cadence is set by ``step_time``):

* **Trunk**: the pelvis (carrying the lumped upper body) is held at a world pitch target through the
  stance hip, τ_stance_hip = −τ_trunk − τ_swing_hip (Yin, Loken & van de Panne 2007).
* **Swing foot**: the ankle follows a planned path from its lift-off point to the placement target
  x_T = x_com + ``place_gain``·v·T/2 + ``c_v``·(v − v_target) + ``place_offset`` (the inverted-pendulum
  placement with SIMBICON-like velocity feedback, re-evaluated every step of the swing), rising to
  ``swing_clearance`` above its lift-off height and descending to the ground after ``land_phase``.
  Hip and knee targets come from the leg's inverse kinematics (the prosthetic thigh's length includes
  the spring's current length), tracked by PD loops with the swing leg's gravity compensated; the
  swing hip tracks a *world* thigh angle.  The swing ankle holds the foot's world angle.
* **Stance knee**: a stiff PD near extension; **stance ankle**: a compliant PD (the ankle rocker)
  plus a push-off torque after ``pushoff_phase`` and a speed term ``speed_gain``·(v_target − v).
* **Speed**: besides the placement feedback, a slow per-step integral of the speed error shifts the
  placement.

Knee and ankle PD loops are handed to the stepper as implicit impedances (the light prosthetic
joints would blow up explicitly at 1 ms) unless the predicted torque exceeds the limit, when the
joint gets the saturated torque explicitly; hip torques are explicit and clipped.  Every torque
stays within its configured limit.  The prosthesis spring–damper (coordinate 4) is not set here:
its impedance belongs to the prosthesis controller or the agent.
"""

from __future__ import annotations

import numpy as np
from numba import njit

# ---- parameter vector layout (GaitParams packs into this order) ----------------------------
PARAM_NAMES = (
    "v_target", "step_time", "min_swing_fraction",
    "trunk_target", "kp_trunk", "kd_trunk",
    "place_angle", "c_d", "c_v", "swing_clearance", "land_phase", "pushoff_distance",
    "kp_swing_hip", "kd_swing_hip", "kp_swing_knee", "kd_swing_knee",
    "swing_foot_angle", "land_foot_angle", "kp_swing_ankle", "kd_swing_ankle",
    "stance_knee", "kp_stance_knee", "kd_stance_knee",
    "stance_ankle", "kp_stance_ankle", "kd_stance_ankle",
    "pushoff_torque", "pushoff_phase", "speed_gain",
    "speed_integral_gain", "speed_integral_limit",
    "hip_torque_limit", "knee_torque_limit", "ankle_torque_limit",
    "prosthetic_knee_scale", "prosthetic_ankle_scale", "gravity",
)
P = {name: i for i, name in enumerate(PARAM_NAMES)}
NPARAM = len(PARAM_NAMES)
(I_V_TARGET, I_STEP_TIME, I_MIN_SWING_FRACTION,
 I_TRUNK_TARGET, I_KP_TRUNK, I_KD_TRUNK,
 I_PLACE_ANGLE, I_C_D, I_C_V, I_SWING_CLEARANCE, I_LAND_PHASE, I_PUSHOFF_DISTANCE,
 I_KP_SWING_HIP, I_KD_SWING_HIP, I_KP_SWING_KNEE, I_KD_SWING_KNEE,
 I_SWING_FOOT_ANGLE, I_LAND_FOOT_ANGLE, I_KP_SWING_ANKLE, I_KD_SWING_ANKLE,
 I_STANCE_KNEE, I_KP_STANCE_KNEE, I_KD_STANCE_KNEE,
 I_STANCE_ANKLE, I_KP_STANCE_ANKLE, I_KD_STANCE_ANKLE,
 I_PUSHOFF_TORQUE, I_PUSHOFF_PHASE, I_SPEED_GAIN,
 I_SPEED_INTEGRAL_GAIN, I_SPEED_INTEGRAL_LIMIT,
 I_HIP_TORQUE_LIMIT, I_KNEE_TORQUE_LIMIT, I_ANKLE_TORQUE_LIMIT,
 I_PROSTHETIC_KNEE_SCALE, I_PROSTHETIC_ANKLE_SCALE, I_GRAVITY) = range(NPARAM)

# ---- controller state slots ----------------------------------------------------------------
S_STANCE, S_T, S_LIFT_X, S_LIFT_Y, S_STEPS, S_VINT, S_VCOM, S_TIME, S_COMX, S_FELL = range(10)
S_NEVENTS, S_STEP_X, S_CONTACT_R, S_CONTACT_L, S_TARGET_X = 10, 11, 12, 13, 14
NSTATE = 20

# coordinate (= body) indices of the biped (model.biped.COORDINATES)
BX, BY, PEL, HIP_R, PYL, KNEE_R, ANK_R, HIP_L, KNEE_L, ANK_L = range(10)


@njit(cache=True)
def _clip(x, lim):
    if x > lim:
        return lim
    if x < -lim:
        return -lim
    return x


@njit(cache=True)
def _smooth(s):
    """Smoothstep of s clamped to [0, 1]."""
    if s <= 0.0:
        return 0.0
    if s >= 1.0:
        return 1.0
    return s * s * (3.0 - 2.0 * s)


@njit(cache=True)
def _pd_joint(j, target, kp, kd, limit, q, v, tau, K, B, qref, h, ff):
    """Implicit PD (+ explicit feed-forward ff) on joint j, or the saturated torque explicitly."""
    pred = kp * (target - q[j] - h * v[j]) - kd * v[j] + ff
    if abs(pred) <= limit:
        K[j] = kp
        B[j] = kd
        qref[j] = target
        tau[j] = ff
    else:
        K[j] = 0.0
        B[j] = 0.0
        qref[j] = 0.0
        tau[j] = _clip(pred, limit)


@njit(cache=True)
def leg_ik(hx, hy, ax, ay, l1, l2):
    """World thigh angle and knee angle (flexion −) putting the ankle at (ax, ay) from hip (hx, hy).

    Angles from the downward vertical, CCW positive (a thigh swung forward is positive).
    """
    rx, ry = ax - hx, ay - hy
    d = np.sqrt(rx * rx + ry * ry)
    dmax = 0.999 * (l1 + l2)
    dmin = 1.05 * abs(l1 - l2) + 1e-6
    if d > dmax:
        d = dmax
    if d < dmin:
        d = dmin
    alpha = np.arctan2(rx, -ry)
    c = (d * d - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
    c = min(1.0, max(-1.0, c))
    flex = np.arccos(c)
    beta = np.arcsin(min(1.0, l2 * np.sin(flex) / d))
    return alpha + beta, -flex


@njit(cache=True)
def _leg_gravity(p, pos, ang, mass, com, hip_body, bodies_from, bodies_to, knee_body, g):
    """Gravity torques (hip, knee) of a leg's bodies [bodies_from, bodies_to] to compensate."""
    th, tk = 0.0, 0.0
    hx = pos[hip_body, 0]
    kx = pos[knee_body, 0]
    for b in range(bodies_from, bodies_to + 1):
        c, s = np.cos(ang[b]), np.sin(ang[b])
        x = pos[b, 0] + c * com[b, 0] - s * com[b, 1]
        th += mass[b] * g * (x - hx)
        if b >= knee_body:
            tk += mass[b] * g * (x - kx)
    return th, tk


@njit(cache=True)
def gait_control(p, cs, q, v, pos, ang, mass, com, com_x, com_vx, h, tau, K, B, qref):
    """Joint inputs for the current state.  Writes tau, K, B, qref for joints 3 and 5..9."""
    stance = int(cs[S_STANCE])
    t = cs[S_T]
    T = p[I_STEP_TIME]
    phi = t / T
    if stance == 0:
        sh, sk, sa, wh, wk, wa = HIP_R, KNEE_R, ANK_R, HIP_L, KNEE_L, ANK_L
        st_foot, sw_hipb, sw_kneeb, sw_foot = 6, 7, 8, 9
    else:
        sh, sk, sa, wh, wk, wa = HIP_L, KNEE_L, ANK_L, HIP_R, KNEE_R, ANK_R
        st_foot, sw_hipb, sw_kneeb, sw_foot = 9, 3, 5, 6
    hip_lim = p[I_HIP_TORQUE_LIMIT]
    knee_lim = p[I_KNEE_TORQUE_LIMIT]
    ankle_lim = p[I_ANKLE_TORQUE_LIMIT]
    pel, wpel = q[PEL], v[PEL]
    v_err = com_vx - p[I_V_TARGET]
    g = p[I_GRAVITY]

    # ---- trunk (world pitch of the pelvis), through the stance hip
    tau_trunk = p[I_KP_TRUNK] * (p[I_TRUNK_TARGET] - pel) - p[I_KD_TRUNK] * wpel

    # ---- swing foot plan and leg inverse kinematics
    hx, hy = pos[sw_hipb, 0], pos[sw_hipb, 1]
    l1 = np.hypot(pos[sw_kneeb, 0] - hx, pos[sw_kneeb, 1] - hy)
    l2 = np.hypot(pos[sw_foot, 0] - pos[sw_kneeb, 0], pos[sw_foot, 1] - pos[sw_kneeb, 1])
    d = com_x - pos[st_foot, 0]
    # placement: a world angle of the swing leg at touchdown, with SIMBICON balance feedback
    th_place = p[I_PLACE_ANGLE] + p[I_C_D] * d + p[I_C_V] * v_err + cs[S_VINT]
    th_place = min(p[I_PLACE_ANGLE] + 0.2, max(p[I_PLACE_ANGLE] - 0.2, th_place))
    cs[S_TARGET_X] = th_place
    land = p[I_LAND_PHASE]
    s_x = _smooth(phi / land)
    th_lift = cs[S_LIFT_X]
    th_leg = th_lift + (th_place - th_lift) * s_x
    ground_y = cs[S_LIFT_Y]
    if phi < land:
        ay_d = ground_y + p[I_SWING_CLEARANCE] * np.sin(np.pi * min(1.0, phi / land)) ** 0.5
    else:
        ay_d = ground_y - 0.1  # reach down: the leg straightens at its placement angle
    # the ankle on the ray from the hip at the leg angle, at the planned height (IK flexes the knee
    # when that is closer than the leg is long: the lift)
    ax_d = hx + (hy - ay_d) * np.tan(th_leg)
    th_d, knee_d = leg_ik(hx, hy, ax_d, ay_d, l1, l2)
    gh, gk = _leg_gravity(p, pos, ang, mass, com, sw_hipb, sw_hipb, sw_foot, sw_kneeb, g)

    th_sw = pel + q[wh]
    w_sw = wpel + v[wh]
    tau_sw = p[I_KP_SWING_HIP] * (th_d - th_sw) - p[I_KD_SWING_HIP] * w_sw + gh
    tau_sw = _clip(tau_sw, hip_lim)
    tau_st = _clip(-tau_trunk - tau_sw, hip_lim)
    K[sh] = 0.0
    B[sh] = 0.0
    qref[sh] = 0.0
    K[wh] = 0.0
    B[wh] = 0.0
    qref[wh] = 0.0
    tau[sh] = tau_st
    tau[wh] = tau_sw

    ks = p[I_PROSTHETIC_KNEE_SCALE] if wk == KNEE_R else 1.0
    _pd_joint(wk, knee_d, ks * p[I_KP_SWING_KNEE], ks * p[I_KD_SWING_KNEE], knee_lim, q, v, tau, K, B, qref, h, gk)
    # swing ankle: the foot's world angle (pelvis + hip + knee + ankle)
    fa = p[I_SWING_FOOT_ANGLE] + (p[I_LAND_FOOT_ANGLE] - p[I_SWING_FOOT_ANGLE]) * _smooth((phi - 0.5 * land) / (0.5 * land))
    foot_rel = fa - (pel + q[wh] + q[wk])
    as_ = p[I_PROSTHETIC_ANKLE_SCALE] if wa == ANK_R else 1.0
    _pd_joint(wa, foot_rel, as_ * p[I_KP_SWING_ANKLE], as_ * p[I_KD_SWING_ANKLE], ankle_lim, q, v, tau, K, B, qref, h, 0.0)

    # ---- stance knee: stiff, near extension
    ks = p[I_PROSTHETIC_KNEE_SCALE] if sk == KNEE_R else 1.0
    _pd_joint(sk, p[I_STANCE_KNEE], ks * p[I_KP_STANCE_KNEE], ks * p[I_KD_STANCE_KNEE], knee_lim, q, v, tau, K, B, qref, h, 0.0)
    # ---- stance ankle: compliant PD, push-off (plantarflexion is a negative torque), speed term
    # push-off once the centre of mass is ahead of the stance ankle (late stance)
    push = (p[I_PUSHOFF_TORQUE] - p[I_SPEED_GAIN] * v_err) * _smooth((d - p[I_PUSHOFF_DISTANCE]) / 0.05)
    push *= _smooth(phi / p[I_PUSHOFF_PHASE])
    if push < 0.0:
        push = 0.0
    as_ = p[I_PROSTHETIC_ANKLE_SCALE] if sa == ANK_R else 1.0
    _pd_joint(sa, p[I_STANCE_ANKLE], as_ * p[I_KP_STANCE_ANKLE], as_ * p[I_KD_STANCE_ANKLE], ankle_lim, q, v, tau, K, B, qref, h, -push)
