"""The patient's gait controller: a state machine of the human gait cycle with a planned swing (numba).

One leg *holds the trunk* (``S_STANCE``); a step runs through three phases (docs/walking.md):

* **single support** (``PH_SINGLE``): the other leg swings.  Its ankle follows a planned path from
  its toe-off point to a placement target — a world angle of the leg at touchdown, θ = ``place_angle``
  + ``c_d``·d + ``c_v``·(v − v_target) (SIMBICON's balance feedback); with ``place_com`` the target
  is the point ``leg_length``·sin θ ahead of the centre of mass, the same for both legs whatever
  their length now (the prosthetic leg is longer in swing, its spring at rest) — rising by
  ``swing_clearance`` and reaching the ground height at ``land_phase`` of ``swing_time``, then
  reaching on down at the same speed (continuous targets: no step in the plan).  While the hip is
  too high for the leg to reach the target, the ankle waits above it at ``place_reach`` of the
  leg's length (the knee does not snap straight and fling the foot past it); the prosthetic
  swing ankle aims higher by ``prosthetic_length_comp`` × its spring's extension above nominal, so
  it lands in the geometry of a loaded leg.  Hip and knee targets come from the leg's
  inverse kinematics (the prosthetic thigh's length includes the spring's current length), tracked by
  PD loops with the swing leg's gravity compensated; the swing hip tracks a *world* thigh angle.  The
  swing ankle returns from its toe-off angle to near neutral (``swing_ankle``).  Once the swing
  has lasted ``place_commit`` × ``swing_time`` (0: never) the placement is committed: the
  feedback no longer moves its angle.
* **loading response** (``PH_LOADING``): from the swing foot's heel strike (after
  ``min_swing_fraction`` of ``swing_time``), both feet are on the ground.  The leading leg holds its
  thigh where it landed; its knee and ankle get the stance loops (the knee yields under the load
  toward ``stance_knee``, the ankle plantarflexes to foot flat against ``kp_stance_ankle``).  The
  trailing leg still holds the trunk and pushes off.  The trunk is handed to the leading leg once its
  foot carries ``handover_fraction`` of the load (the stance role follows the load transfer, not the
  first contact), or after ``max_loading_time``.
* **pre-swing** (``PH_PRESWING``): the trailing leg keeps pushing (its ankle plantarflexing toward
  ``pushoff_ankle``; a sound ankle with its loop × ``sound_preswing_ankle_gain`` and its push-off ×
  ``sound_preswing_pushoff``), its hip
  pulls toward ``preswing_thigh`` and its knee flexes toward ``preswing_knee``; its toe-off (or
  ``max_preswing_time``) starts its swing.

Throughout: the **trunk** (the pelvis, carrying the lumped upper body) is held at a world pitch
target through the hip of the leg holding it, τ = −τ_trunk − τ_other_hip (Yin, Loken & van de Panne
2007).  **Stance ankle**: a compliant PD (the ankle rockers) plus a push-off torque once the centre
of mass is ``pushoff_distance`` ahead of the ankle after ``pushoff_phase`` of ``step_time``, with a
speed term ``speed_gain``·(v_target − v); optionally (``heelrise_moment`` > 0, off by default) a
**heel rise** in terminal stance: a feed-forward plantarflexion moment over a window of the leg's own
gait cycle with the ankle's PD released (:func:`heel_rise`).  **Speed**: besides the placement feedback, a slow
per-step integral of the speed error shifts the placement.

Knee and ankle PD loops are handed to the stepper as implicit impedances (the light prosthetic
joints would blow up explicitly at 1 ms) unless the predicted torque exceeds the limit, when the
joint gets the saturated torque explicitly; hip torques are explicit and clipped.  Every torque
stays within its configured limit.  The prosthesis spring–damper (coordinate 4) is not set here:
its impedance belongs to the prosthesis controller or the agent.  The phase changes happen in
:func:`prosthesis_env.gait.walk_kernel.post_step`, from the feet's contact impulses.
"""

from __future__ import annotations

from dataclasses import fields

import numpy as np
from numba import njit

from ..devices.powered_knee_ankle import FSM_NAMES, I_FSM_ANKLE_LIMIT, I_FSM_KNEE_LIMIT
from ..model.biped import COORDINATES, IDX
from .params import GaitParams

# ---- parameter vector layout (GaitParams packs into this order) ----------------------------
#: entries of the vector that come from the model description, not from GaitParams
MODEL_PARAMS = ("gravity", "ankle_height", "leg_length", "spring_nominal",
                "semi_active", "knee_assist", "foot_stiffness", "foot_damping", "powered", "motor_noise",
                ) + tuple(f"fsm_{name}" for name in FSM_NAMES)  # the powered device's (devices/powered_knee_ankle.py)
#: the packed vector's slots: GaitParams' fields in their order (gait/params.py), then the model's
PARAM_NAMES = tuple(f.name for f in fields(GaitParams) if f.name not in GaitParams.CONFIG_ONLY) + MODEL_PARAMS
P = {name: i for i, name in enumerate(PARAM_NAMES)}
NPARAM = len(PARAM_NAMES)
(I_V_TARGET, I_STEP_TIME, I_SWING_TIME, I_MIN_SWING_FRACTION,
 I_TRUNK_TARGET, I_KP_TRUNK, I_KD_TRUNK,
 I_PLACE_ANGLE, I_C_D, I_C_V, I_SWING_CLEARANCE, I_SWING_PEAK, I_LAND_PHASE, I_PUSHOFF_DISTANCE,
 I_KP_SWING_HIP, I_KD_SWING_HIP, I_KP_SWING_KNEE, I_KD_SWING_KNEE,
 I_SWING_ANKLE, I_PUSHOFF_ANKLE, I_KP_SWING_ANKLE, I_KD_SWING_ANKLE,
 I_STANCE_KNEE, I_KP_STANCE_KNEE, I_KD_STANCE_KNEE,
 I_STANCE_ANKLE, I_KP_STANCE_ANKLE, I_KD_STANCE_ANKLE,
 I_PUSHOFF_TORQUE, I_PUSHOFF_PHASE, I_SPEED_GAIN,
 I_HANDOVER_FRACTION, I_MAX_LOADING_TIME, I_MAX_PRESWING_TIME,
 I_PRESWING_THIGH, I_PRESWING_KNEE, I_KP_PRESWING_KNEE,
 I_SPEED_INTEGRAL_GAIN, I_SPEED_INTEGRAL_LIMIT,
 I_HIP_TORQUE_LIMIT, I_KNEE_TORQUE_LIMIT, I_ANKLE_TORQUE_LIMIT,
 I_PROSTHETIC_HIP_SCALE, I_PROSTHETIC_KNEE_SCALE, I_PROSTHETIC_ANKLE_SCALE, I_PROSTHETIC_PUSHOFF_SCALE,
 I_PROSTHETIC_PLACE_OFFSET, I_PLACE_COM, I_PROSTHETIC_LENGTH_COMP, I_PLACE_REACH,
 I_HEELRISE_MOMENT, I_HEELRISE_START, I_HEELRISE_PEAK, I_HEELRISE_END, I_HEELRISE_RELEASE,
 I_HEELRISE_PUSHOFF, I_PROSTHETIC_HEELRISE_SCALE, I_PROSTHETIC_PRESWING_SCALE,
 I_SOUND_PRESWING_ANKLE_GAIN, I_SOUND_PRESWING_PUSHOFF, I_PLACE_COMMIT,
 I_ACTIVATION_TIME,
 I_WBC, I_WBC_HEIGHT, I_WBC_AMPLITUDE, I_WBC_PHASE, I_WBC_HEIGHT_FREQ, I_WBC_TRUNK_FREQ, I_WBC_SWING_FREQ,
 I_WBC_DS, I_WBC_COP_LEAD, I_WBC_COP_SPEED, I_WBC_SPEED_FREQ, I_WBC_TRAIL_KNEE, I_WBC_TORQUE_REG, I_WBC_LAND_KNEE,
 I_WBC_STANCE_KNEE, I_WBC_KNEE_FREQ, I_WBC_KNEE_WEIGHT, I_WBC_PLACE_LEAD, I_WBC_PLACE_GAIN,
 I_WBC_CLEARANCE, I_WBC_LAND, I_WBC_SWING_FOOT, I_WBC_SHARE_WEIGHT, I_WBC_ANKLE_MAX,
 I_WBC_SWING_ACC, I_WBC_EFFORT_REG, I_WBC_LAND_REACH,
 I_WBC_EFFORT_SWING, I_WBC_CLEAR_AT, I_WBC_DS_END, I_WBC_THIGH_AT,
 I_WBC_THIGH_OVER, I_WBC_LAND_EXT, I_WBC_DEVICE_KNEE, I_WBC_DEVICE_TRUNK, I_WBC_TOE_CLEAR, I_WBC_SWING_COAST,
 I_WBC_DEVICE_KNEE_MAX, I_WBC_SOUND_LAND, I_WBC_DEVICE_LEAD, I_WBC_LIFT_REST,
 I_GRAVITY, I_ANKLE_HEIGHT, I_LEG_LENGTH, I_SPRING_NOMINAL,
 I_SEMI_ACTIVE, I_KNEE_ASSIST, I_FOOT_STIFFNESS, I_FOOT_DAMPING, I_POWERED, I_MOTOR_NOISE) = range(
     NPARAM - len(FSM_NAMES))
I_FSM = P[f"fsm_{FSM_NAMES[0]}"]  # the first of the powered device's slots

# ---- controller state slots ----------------------------------------------------------------
# S_STANCE: the leg that holds the trunk (0 right, 1 left); S_T: time since its heel strike (in
# PH_LOADING: since the leading leg's); S_TSW: time since the swing leg's toe-off; S_TPH: time in
# the phase; S_LIFT_*: the swing leg at its toe-off (world leg angle, ankle height, ankle angle);
# S_HOLD: the leading leg's world thigh angle at its heel strike; S_LOAD_*: vertical foot loads (N)
S_STANCE, S_T, S_LIFT_X, S_LIFT_Y, S_STEPS, S_VINT, S_VCOM, S_TIME, S_COMX, S_FELL = range(10)
S_NEVENTS, S_STEP_X, S_CONTACT_R, S_CONTACT_L, S_TARGET_X = 10, 11, 12, 13, 14
S_PHASE, S_TSW, S_TPH, S_LIFT_A, S_HOLD, S_LOAD_R, S_LOAD_L = 15, 16, 17, 18, 19, 20, 21
S_PRE_KNEE, S_PRE_THIGH = 22, 23  # the trailing leg's knee and world thigh angle at the hand-over
S_TOUCH_R = 24  # time of the prosthetic foot's latest touchdown (-inf before the first)
S_TRAIL_T = 25  # the trailing leg's time from its own heel strike to the leading leg's (heel rise)
S_NOISE_SEED, S_NOISE_STEP = 26, 27  # the motor noise's seed and sub-step count (gait/motor_noise.py)
S_NOISE = 28  # its four joints' filtered states, S_NOISE .. S_NOISE + 3
S_ACT_R, S_ACT_L = 32, 33  # the hips' activated torques (activation_time > 0)
S_LIFT_AX = 34  # the swing leg's ankle x at its toe-off
S_LIFT_PITCH = 35  # the swing foot's world pitch at its toe-off (gait/wbc.py)
S_VBAR = 36  # the centre of mass's speed, low-passed over a stride (gait/wbc.py's placement)
S_LIFT_COM = 37  # the centre of mass's x at the swing leg's toe-off (gait/wbc.py)
S_LIFT_THIGH = 38  # the swing thigh's world angle at its toe-off (gait/wbc.py, a knee the device drives)
S_LIFT_THIGH_V = 39  # the swing thigh's world angular rate at its toe-off (gait/wbc.py, a knee the device drives)
S_LIFT_WAIT = 40  # 1: the device leg's swing began (by its time) with its foot still down; restarted when it lifts
S_VC = 41  # each foot vertex's normal force on the last sub-step (heel_r, toe_r, heel_l, toe_l; N, 0: off)
NSTATE = 45
# phases of a step (docs/walking.md): single support (the other leg swings), double support
# before the trunk is handed to the leading leg (loading response), and after it (pre-swing)
PH_SINGLE, PH_LOADING, PH_PRESWING = 0, 1, 2

# coordinate (= body) indices of the biped, short names for model.biped.IDX in the kernels
BX, BY, PEL, HIP_R, PYL, KNEE_R, ANK_R, HIP_L, KNEE_L, ANK_L = (IDX[name] for name in COORDINATES)


ACT = (HIP_R, KNEE_R, ANK_R, HIP_L, KNEE_L, ANK_L)  # the actuated sound and prosthetic joints (not the pylon)


@njit(cache=True)
def torque_limits(gp, limits):
    """The actuated joints' torque limits (N·m): the patient's, and a powered device's own."""
    powered = gp[I_POWERED] > 0.0
    for jj in range(6):
        j = ACT[jj]
        if powered and j == 5:
            limits[jj] = gp[I_FSM + I_FSM_KNEE_LIMIT]
        elif powered and j == 6:
            limits[jj] = gp[I_FSM + I_FSM_ANKLE_LIMIT]
        else:
            limits[jj] = gp[I_HIP_TORQUE_LIMIT] if (j == 3 or j == 7) else (
                gp[I_KNEE_TORQUE_LIMIT] if (j == 5 or j == 8) else gp[I_ANKLE_TORQUE_LIMIT])


@njit(cache=True)
def _clip(x, lim):
    if x > lim:
        return lim
    if x < -lim:
        return -lim
    return x


@njit(cache=True)
def preswing_time(p, side):
    """The longest pre-swing of a trailing leg (s): ``max_preswing_time``, × ``prosthetic_preswing_scale``
    on the prosthetic side (0); the hand-over's targets ramp over it and its swing starts at it if the
    foot has not left the ground."""
    return p[I_MAX_PRESWING_TIME] * (p[I_PROSTHETIC_PRESWING_SCALE] if side == 0 else 1.0)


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
def _pscale(p, j):
    """The factor of joint j's loops: the prosthetic leg is lighter than the sound one and its ankle
    is a device, so its hip, knee and ankle loops (and push-off) may be scaled."""
    if j == HIP_R:
        return p[I_PROSTHETIC_HIP_SCALE]
    if j == KNEE_R:
        return p[I_PROSTHETIC_KNEE_SCALE]
    if j == ANK_R:
        return p[I_PROSTHETIC_ANKLE_SCALE]
    return 1.0


@njit(cache=True)
def _push(p, d, phi, v_err, ankle):
    """Push-off torque of ``ankle`` (plantarflexion +) once the centre of mass is
    ``pushoff_distance`` ahead of it, late in the stance (phi: stance time / step_time); a
    prosthetic ankle pushes off ``prosthetic_pushoff_scale`` as hard as a sound one."""
    push = (p[I_PUSHOFF_TORQUE] - p[I_SPEED_GAIN] * v_err) * _smooth((d - p[I_PUSHOFF_DISTANCE]) / 0.05)
    push *= _smooth(phi / p[I_PUSHOFF_PHASE])
    if push < 0.0:
        push = 0.0
    return push * p[I_PROSTHETIC_PUSHOFF_SCALE] if ankle == ANK_R else push


@njit(cache=True)
def heel_rise(p, t_own, ankle, push):
    """The heel rise of a stance ankle ``t_own`` after its own heel strike, whose push-off torque
    (:func:`_push`) is ``push``: (plantarflexion torque ≥ 0, factor of the stance ankle's PD gains).

    Off (push, 1) unless ``heelrise_moment`` > 0; on, the ankle keeps ``heelrise_pushoff`` of its
    push-off and adds the heel rise's feed-forward moment.  With s = t_own / (2 ``step_time``), the nominal
    fraction of the gait cycle, the torque rises smoothly from 0 at ``heelrise_start`` to
    ``heelrise_moment`` at ``heelrise_peak`` and falls back to 0 at ``heelrise_end`` (the ankle
    moment of late stance, Winter 2009); over the same rise the PD's stiffness and damping are
    released by ``heelrise_release`` (1: a torque-driven ankle), and stay released until toe-off.
    A prosthetic ankle gets ``prosthetic_heelrise_scale`` of both (0: none)."""
    m = p[I_HEELRISE_MOMENT]
    if m <= 0.0:
        return push, 1.0
    scale = p[I_PROSTHETIC_HEELRISE_SCALE] if ankle == ANK_R else 1.0
    if scale <= 0.0:
        return push, 1.0
    s = t_own / (2.0 * p[I_STEP_TIME])
    up = _smooth((s - p[I_HEELRISE_START]) / (p[I_HEELRISE_PEAK] - p[I_HEELRISE_START]))
    down = _smooth((s - p[I_HEELRISE_PEAK]) / (p[I_HEELRISE_END] - p[I_HEELRISE_PEAK]))
    release = min(1.0, p[I_HEELRISE_RELEASE] * scale)
    return p[I_HEELRISE_PUSHOFF] * push + scale * m * up * (1.0 - down), 1.0 - release * up


@njit(cache=True)
def leg_joints(side):
    """(hip, knee, ankle) coordinates and (thigh, shank, foot) bodies of a side (0 right, 1 left)."""
    if side == 0:
        return HIP_R, KNEE_R, ANK_R, 3, 5, 6
    return HIP_L, KNEE_L, ANK_L, 7, 8, 9


@njit(cache=True)
def swing_targets(p, cs, q, pos, com_x, v_err, st_foot, wh, o_thigh, o_shank, o_foot, th_o):
    """The swing leg's targets in single support: (world thigh angle, knee angle, ankle angle).

    A planned ankle path from the toe-off point to the placement target (the module docstring),
    put into joint angles by the leg's inverse kinematics; the ankle returns from its toe-off angle
    to ``swing_ankle``.  Writes the placement angle to ``cs[S_TARGET_X]``."""
    hx, hy = pos[o_thigh, 0], pos[o_thigh, 1]
    l1 = np.hypot(pos[o_shank, 0] - hx, pos[o_shank, 1] - hy)
    l2 = np.hypot(pos[o_foot, 0] - pos[o_shank, 0], pos[o_foot, 1] - pos[o_shank, 1])
    d = com_x - pos[st_foot, 0]
    # placement: a world angle of the swing leg at touchdown, with SIMBICON balance feedback
    th0 = p[I_PLACE_ANGLE] + (p[I_PROSTHETIC_PLACE_OFFSET] if wh == HIP_R else 0.0)
    th_place = th0 + p[I_C_D] * d + p[I_C_V] * v_err + cs[S_VINT]
    th_place = min(th0 + 0.2, max(th0 - 0.2, th_place))
    Tsw = p[I_SWING_TIME]
    land = p[I_LAND_PHASE]
    s_sw = cs[S_TSW] / Tsw
    if p[I_PLACE_COMMIT] > 0.0 and s_sw > p[I_PLACE_COMMIT]:
        # committed: a swing that outlasts its plan keeps its placement angle (the feedback is
        # frozen; with place_com the point still rides with the centre of mass).  Chasing the
        # body with the feedback, a late foot waited above an ever further target while the
        # stance leg pushed on, faster each step — a few perturbed starts in a hundred fell so
        # (docs/walking.md)
        th_place = cs[S_TARGET_X]
    cs[S_TARGET_X] = th_place
    sig = _smooth(s_sw / land)
    th_leg = cs[S_LIFT_X] + (th_place - cs[S_LIFT_X]) * sig
    ground = p[I_ANKLE_HEIGHT]
    if wh == HIP_R:
        # the prosthetic leg swings with its spring at rest length, longer than the loaded leg it
        # will stand on: aim its ankle higher by that extension (× prosthetic_length_comp), so it
        # touches down in the geometry of a sound leg, not earlier and further ahead
        ground += p[I_PROSTHETIC_LENGTH_COMP] * (q[PYL] - p[I_SPRING_NOMINAL]) * np.cos(th_o)
    clear = p[I_SWING_CLEARANCE]
    s_pk = p[I_SWING_PEAK] * land
    if s_sw < land:
        # from the toe-off height up by the clearance (highest at ``swing_peak`` of the way: the
        # knee flexes early in the swing, as in people), down to the ground height at `land`
        if s_sw < s_pk:
            bump = np.sin(0.5 * np.pi * s_sw / s_pk)
        else:
            bump = np.cos(0.5 * np.pi * (s_sw - s_pk) / (land - s_pk))
        ay_d = ground + (cs[S_LIFT_Y] - ground) * (1.0 - _smooth(s_sw / s_pk)) + clear * bump
    else:
        # then on down at the bump's final speed (continuous in position and speed): the leg
        # reaches for the ground instead of stepping its target
        ay_d = ground - 0.5 * np.pi * clear / ((land - s_pk) * Tsw) * (cs[S_TSW] - land * Tsw)
    if p[I_PLACE_COM] > 0.0:
        # placement as a point on the ground: the ankle lands leg_length·sin(th_place) ahead of
        # the centre of mass, whatever this leg's length now (the prosthetic leg is longer in
        # swing, its spring at rest length); the path blends from the toe-off leg angle to it and
        # then reaches straight down
        ax_d = hx + (1.0 - sig) * (hy - ay_d) * np.tan(cs[S_LIFT_X]) + sig * (
            com_x + p[I_LEG_LENGTH] * np.sin(th_place) - hx)
        # a reachable target: while the hip is too high for the leg (of its length now) to
        # reach the ground there, the ankle waits above that point with the knee a little
        # flexed (place_reach of the leg's length) instead of the knee snapping straight and
        # flinging the foot past it; the hip's descent then brings the foot down
        dx = ax_d - hx
        reach = p[I_PLACE_REACH] * (l1 + l2)
        if dx * dx + (hy - ay_d) ** 2 > reach * reach and abs(dx) < reach:
            ay_d = hy - np.sqrt(reach * reach - dx * dx)
    else:
        ax_d = hx + (hy - ay_d) * np.tan(th_leg)
    th_d, knee_d = leg_ik(hx, hy, ax_d, ay_d, l1, l2)
    # the swing ankle: from its toe-off angle back to near neutral (``swing_ankle``) in the
    # first 30 % of the swing, then held (clearance comes from the hip and knee, as in people)
    a_d = cs[S_LIFT_A] + (p[I_SWING_ANKLE] - cs[S_LIFT_A]) * _smooth(s_sw / 0.3)
    return th_d, knee_d, a_d, l1, l2


@njit(cache=True)
def gait_control(p, cs, q, v, pos, ang, mass, com, com_x, com_vx, h, tau, K, B, qref):
    """Joint inputs for the current state.  Writes tau, K, B, qref for joints 3 and 5..9.

    ``st`` is the leg holding the trunk, ``o`` the other; what each does depends on the phase
    (module docstring, docs/walking.md)."""
    st = int(cs[S_STANCE])
    phase = int(cs[S_PHASE])
    sh, sk, sa, _sth, _ssh, st_foot = leg_joints(st)
    wh, wk, wa, o_thigh, o_shank, o_foot = leg_joints(1 - st)
    hip_lim = p[I_HIP_TORQUE_LIMIT]
    knee_lim = p[I_KNEE_TORQUE_LIMIT]
    ankle_lim = p[I_ANKLE_TORQUE_LIMIT]
    pel, wpel = q[PEL], v[PEL]
    v_err = com_vx - p[I_V_TARGET]
    phi = cs[S_T] / p[I_STEP_TIME]

    # ---- trunk (world pitch of the pelvis), through the hip of the leg that holds it
    tau_trunk = p[I_KP_TRUNK] * (p[I_TRUNK_TARGET] - pel) - p[I_KD_TRUNK] * wpel
    th_o = pel + q[wh]  # the other thigh's world angle
    w_o = wpel + v[wh]
    ohs, oks, oas = _pscale(p, wh), _pscale(p, wk), _pscale(p, wa)
    sks, sas = _pscale(p, sk), _pscale(p, sa)

    if phase == PH_SINGLE:
        # ---- swing: a planned ankle path from the toe-off point to the placement target
        th_d, knee_d, a_d, l1, l2 = swing_targets(p, cs, q, pos, com_x, v_err, st_foot, wh, o_thigh, o_shank,
                                                  o_foot, th_o)
        gh, gk = _leg_gravity(p, pos, ang, mass, com, o_thigh, o_thigh, o_foot, o_shank, p[I_GRAVITY])
        tau_o = ohs * (p[I_KP_SWING_HIP] * (th_d - th_o) - p[I_KD_SWING_HIP] * w_o) + gh
        _pd_joint(wk, knee_d, oks * p[I_KP_SWING_KNEE], oks * p[I_KD_SWING_KNEE], knee_lim, q, v, tau, K, B, qref,
                  h, gk)
        _pd_joint(wa, a_d, oas * p[I_KP_SWING_ANKLE], oas * p[I_KD_SWING_ANKLE], ankle_lim, q, v, tau, K, B, qref,
                  h, 0.0)
    elif phase == PH_LOADING:
        # ---- the leading leg has landed: it holds its thigh, its knee and ankle take the load
        tau_o = p[I_KP_SWING_HIP] * (cs[S_HOLD] - th_o) - p[I_KD_SWING_HIP] * w_o
        _pd_joint(wk, p[I_STANCE_KNEE], oks * p[I_KP_STANCE_KNEE], oks * p[I_KD_STANCE_KNEE], knee_lim, q, v, tau,
                  K, B, qref, h, 0.0)
        _pd_joint(wa, p[I_STANCE_ANKLE], oas * p[I_KP_STANCE_ANKLE], oas * p[I_KD_STANCE_ANKLE], ankle_lim, q, v,
                  tau, K, B, qref, h, 0.0)
    else:
        # ---- pre-swing: the trailing leg pushes off; its hip starts the swing, its knee flexes
        # (targets move there from where the leg was at the hand-over: no snap of the knee)
        ramp = _smooth(cs[S_TPH] / preswing_time(p, 1 - st))
        th_pre = cs[S_PRE_THIGH] + (p[I_PRESWING_THIGH] - cs[S_PRE_THIGH]) * ramp
        tau_o = p[I_KP_SWING_HIP] * (th_pre - th_o) - p[I_KD_SWING_HIP] * w_o
        k_pre = cs[S_PRE_KNEE] + (p[I_PRESWING_KNEE] - cs[S_PRE_KNEE]) * ramp
        _pd_joint(wk, k_pre, oks * p[I_KP_PRESWING_KNEE], oks * p[I_KD_SWING_KNEE], knee_lim, q, v,
                  tau, K, B, qref, h, 0.0)
        # the unloading foot plantarflexes toward ``pushoff_ankle`` (heel rise to toe-off)
        push = _push(p, com_x - pos[o_foot, 0], 10.0, v_err, wa)
        push, rel = heel_rise(p, cs[S_T] + cs[S_TRAIL_T], wa, push)
        if wa != ANK_R:
            # the sound ankle no longer holds the trunk: its stance loop released (× the gain) and
            # what is left of its push-off plantarflex it as the foot unloads (a person's ankle
            # reaches −15…−20° at toe-off with a falling moment); the prosthetic ankle keeps its loop
            push *= p[I_SOUND_PRESWING_PUSHOFF]
            rel *= p[I_SOUND_PRESWING_ANKLE_GAIN]
        _pd_joint(wa, p[I_PUSHOFF_ANKLE], rel * oas * p[I_KP_STANCE_ANKLE], rel * oas * p[I_KD_STANCE_ANKLE],
                  ankle_lim, q, v, tau, K, B, qref, h, -push)

    tau_o = _clip(tau_o, hip_lim)
    tau_st = _clip(-tau_trunk - tau_o, hip_lim)
    if p[I_ACTIVATION_TIME] > 0.0:
        # muscle activation: the hips' torques follow their commands through a first-order lag
        a = h / (p[I_ACTIVATION_TIME] + h)
        i_st, i_o = (S_ACT_R, S_ACT_L) if st == 0 else (S_ACT_L, S_ACT_R)
        cs[i_st] += a * (tau_st - cs[i_st])
        cs[i_o] += a * (tau_o - cs[i_o])
        tau_st, tau_o = cs[i_st], cs[i_o]
    for j in (sh, wh):
        K[j] = 0.0
        B[j] = 0.0
        qref[j] = 0.0
    tau[sh] = tau_st
    tau[wh] = tau_o

    # ---- the leg holding the trunk: knee near extension (it yields under load), compliant ankle
    # (the rockers) with the push-off late in its stance (plantarflexion is a negative torque)
    _pd_joint(sk, p[I_STANCE_KNEE], sks * p[I_KP_STANCE_KNEE], sks * p[I_KD_STANCE_KNEE], knee_lim, q, v, tau, K, B,
              qref, h, 0.0)
    push = _push(p, com_x - pos[st_foot, 0], 10.0 if phase == PH_LOADING else phi, v_err, sa)
    # the heel rise (off by default): in loading response this leg trails, S_T counts from the
    # leading leg's heel strike
    push, rel = heel_rise(p, cs[S_T] + (cs[S_TRAIL_T] if phase == PH_LOADING else 0.0), sa, push)
    _pd_joint(sa, p[I_STANCE_ANKLE], rel * sas * p[I_KP_STANCE_ANKLE], rel * sas * p[I_KD_STANCE_ANKLE], ankle_lim,
              q, v, tau, K, B, qref, h, -push)


@njit(cache=True)
def semi_active_joints(p, q, b_knee, tau, K, B, qref):
    """The semi-active prosthesis (docs/physics.md): no motor at the prosthetic knee or ankle.

    Replaces the gait controller's inputs of the prosthetic knee and ankle: the knee gets the MR
    damper's torque −b·θ̇ (implicit, b ≥ 0 its lagged damping now) plus the optional
    extension-assist spring about full extension; the ankle is the passive foot, a spring–damper
    about neutral.  The joint stops (extension stop, ankle limits) stay the stepper's constraints."""
    K[KNEE_R] = p[I_KNEE_ASSIST]
    B[KNEE_R] = b_knee
    qref[KNEE_R] = 0.0
    tau[KNEE_R] = 0.0
    K[ANK_R] = p[I_FOOT_STIFFNESS]
    B[ANK_R] = p[I_FOOT_DAMPING]
    qref[ANK_R] = 0.0
    tau[ANK_R] = 0.0
