"""The compiled walking loop: gait controller + prosthesis device + physics step, every sub-step.

Running the controller inside the compiled loop (at the physics rate, 1 kHz) is what lets the
explicit hip loops stay stable and the whole patient run many times faster than real time; the
prosthesis device's targets (k, β, rest) are held for the call, as an agent's action is for a
control period.  Gait events, the socket accelerometer and the signals the metrics need are
recorded here.

A sub-step is :func:`pre_step` (controller and device → joint inputs), the backend's step, and
:func:`post_step` (accelerometer, gait events, the stance swap, recording, fall detection).  The
in-house loop :func:`walk_kernel` runs them with the LCP stepper; another backend (PyBullet) calls
the same two functions around its own step, so there is one gait logic for every backend.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..devices.device_state import (
    DEV_BETA,
    DEV_FSM_LOADED,
    DEV_FSM_PHASE,
    DEV_FSM_TIME,
    DEV_K,
    DEV_KNEE_B,
    DEV_REST,
    device_substep,
)
from ..devices.powered_knee_ankle import I_FSM_BW, I_FSM_LOAD_STANCE, fsm_phase_step, powered_joints
from ..physics.dynamics import (
    com_position,
    forward_kinematics,
    ground_contact,
    ground_height,
    point_jacobian,
    point_world,
)
from ..physics.stepper import (
    C_PIVOTS,
    FAILED,
    WS_ANG,
    WS_JX,
    WS_JY,
    WS_POS,
    count_step,
    model_views,
    step_kernel,
    ws_views,
)
from ..signals import biquad_step
from .controller import (
    ACT,
    ANK_R,
    BX,
    BY,
    I_FSM,
    I_HANDOVER_FRACTION,
    I_MAX_LOADING_TIME,
    I_MIN_SWING_FRACTION,
    I_MOTOR_NOISE,
    I_POWERED,
    I_SEMI_ACTIVE,
    I_SPEED_INTEGRAL_GAIN,
    I_SPEED_INTEGRAL_LIMIT,
    I_STEP_TIME,
    I_SWING_TIME,
    I_V_TARGET,
    I_WBC,
    I_WBC_DS_END,
    I_WBC_LAND_EXT,
    KNEE_R,
    PEL,
    PH_LOADING,
    PH_PRESWING,
    PH_SINGLE,
    PYL,
    S_COMX,
    S_CONTACT_R,
    S_FELL,
    S_HOLD,
    S_LIFT_A,
    S_LIFT_AX,
    S_LIFT_COM,
    S_LIFT_PITCH,
    S_LIFT_THIGH,
    S_LIFT_THIGH_V,
    S_LIFT_WAIT,
    S_LIFT_X,
    S_LIFT_Y,
    S_LOAD_L,
    S_LOAD_R,
    S_NEVENTS,
    S_NOISE,
    S_NOISE_SEED,
    S_NOISE_STEP,
    S_PHASE,
    S_PRE_KNEE,
    S_PRE_THIGH,
    S_STANCE,
    S_STEP_X,
    S_STEPS,
    S_T,
    S_TIME,
    S_TOUCH_R,
    S_TPH,
    S_TRAIL_T,
    S_TSW,
    S_VBAR,
    S_VC,
    S_VCOM,
    S_VINT,
    gait_control,
    leg_joints,
    preswing_time,
    semi_active_joints,
    torque_limits,
)
from .motor_noise import noise_torques
from .wbc import wbc_control

# recorded signals per sub-step (columns of ``sig``)
# pylon_rate: the spring–damper's rate q̇2 (m/s), the velocity the damper resists (its length is q_pylon)
SIG = ("time", "acc_axial", "acc_vertical", "socket_force", "pylon_rate", "com_x", "com_vx", "pelvis_y",
       "tau_hip_r", "tau_knee_r", "tau_ankle_r", "tau_hip_l", "tau_knee_l", "tau_ankle_l",
       "clear_r", "clear_l", "stance",
       # the ten coordinates (model.biped.COORDINATES), then each foot's ground reaction force (N:
       # the contact impulse of its vertices over the step / h; x forward, y up)
       "x", "y", "pelvis", "hip_r", "q_pylon", "knee_r", "ankle_r", "hip_l", "knee_l", "ankle_l",
       "grf_x_r", "grf_y_r", "grf_x_l", "grf_y_l",
       "phase")  # the gait controller's phase (controller.PH_*)
# the columns the loop writes, by name (tests/test_layouts.py pins them to SIG)
(SIG_TIME, SIG_ACC_AXIAL, SIG_ACC_VERTICAL, SIG_SOCKET_FORCE, SIG_PYLON_RATE, SIG_COM_X, SIG_COM_VX,
 SIG_PELVIS_Y) = range(8)
SIG_TAU = SIG.index("tau_hip_r")  # the six actuated joints' torques, in ACT order
SIG_CLEAR_R, SIG_CLEAR_L, SIG_STANCE = SIG.index("clear_r"), SIG.index("clear_l"), SIG.index("stance")
SIG_Q = SIG.index("x")  # the first coordinate
SIG_GRF = SIG.index("grf_x_r")  # grf_x_r, grf_y_r, grf_x_l, grf_y_l
SIG_PHASE = SIG.index("phase")
NSIG = len(SIG)
# event types
HEEL_STRIKE, TOE_OFF = 0, 1


@njit(cache=True)
def _device_joints(gp, q, v, dev, h, semi_active, tau, K, B, qref):
    """The device's sub-step and its joints' inputs: the pylon's impedance, and the MR knee's or the
    powered knee–ankle's (which replace the gait controller's at the prosthetic knee and ankle)."""
    device_substep(dev, h, semi_active)
    if semi_active:
        semi_active_joints(gp, q, dev[DEV_KNEE_B], tau, K, B, qref)
    elif gp[I_POWERED] > 0.0:
        # the powered knee-ankle's own controller: its phase from the pylon's load cell and the joint
        # angles, then that phase's impedance at the knee and the ankle
        load = dev[DEV_K] * (dev[DEV_REST] - q[PYL]) - dev[DEV_BETA] * v[PYL]
        dev[DEV_FSM_TIME] += h
        # how long the load cell has read over the device's stance load (its swing's load exits)
        loaded = load > gp[I_FSM + I_FSM_LOAD_STANCE] * gp[I_FSM + I_FSM_BW]
        dev[DEV_FSM_LOADED] = dev[DEV_FSM_LOADED] + h if loaded else 0.0
        phase = fsm_phase_step(gp, I_FSM, int(dev[DEV_FSM_PHASE]), load, -q[KNEE_R], -v[KNEE_R], q[ANK_R],
                               dev[DEV_FSM_TIME], dev[DEV_FSM_LOADED])
        if phase != dev[DEV_FSM_PHASE]:
            dev[DEV_FSM_TIME] = 0.0
        dev[DEV_FSM_PHASE] = phase
        powered_joints(gp, I_FSM, dev[DEV_FSM_PHASE], KNEE_R, ANK_R, tau, K, B, qref)
    tau[PYL] = 0.0
    K[PYL] = dev[DEV_K]
    B[PYL] = dev[DEV_BETA]
    qref[PYL] = dev[DEV_REST]


@njit(cache=True)
def pre_step(model, pos, ang, q, v, gp, cs, dev, h, first, tau, K, B, qref):
    """Controller and device for the coming sub-step: writes tau, K, B, qref (all coordinates).

    pos/ang must hold the kinematics of q except on the ``first`` sub-step of a call: every later
    one follows a :func:`post_step`, which has just computed them for this q."""
    (parent, jtype, origin, axis, mass, com, inertia, lower, upper, vbody, vpos, gravity, mu, eps, vstiff, vdamp,
     _gx, _gy) = model
    if first:
        forward_kinematics(parent, jtype, origin, axis, q, pos, ang)
    cx, cy, mt = com_position(jtype, mass, com, pos, ang)
    if cs[S_COMX] != cs[S_COMX]:  # NaN = first call
        cs[S_COMX] = cx
    vcom = (cx - cs[S_COMX]) / h if (not first) or cs[S_TIME] > 0.0 else cs[S_VCOM]
    cs[S_COMX] = cx
    cs[S_VCOM] = vcom
    wbc = gp[I_WBC] > 0.0
    if wbc:
        cs[S_VBAR] += h / (2.0 * gp[I_STEP_TIME]) * (vcom - cs[S_VBAR])
    else:
        gait_control(gp, cs, q, v, pos, ang, mass, com, cx, vcom, h, tau, K, B, qref)
        _motor_noise(gp, cs, h, tau)
    for j in range(3):  # the floating base is not actuated
        tau[j] = 0.0
        K[j] = 0.0
        B[j] = 0.0
    # the prosthesis device (devices/device_state.py): the pylon's damper, the MR knee's
    semi_active = gp[I_SEMI_ACTIVE] > 0.0
    _device_joints(gp, q, v, dev, h, semi_active, tau, K, B, qref)
    if wbc:
        # the whole-body controller (gait/wbc.py) plans with the device's joints as the device set them
        passive = np.zeros(q.shape[0], dtype=np.bool_)
        if semi_active or gp[I_POWERED] > 0.0:
            passive[KNEE_R] = True
            passive[ANK_R] = True
        wbc_control(gp, cs, model, q, v, pos, ang, cx, vcom, h, tau, K, B, qref, passive)
        _motor_noise(gp, cs, h, tau)


@njit(cache=True)
def _motor_noise(gp, cs, h, tau):
    """The patient's motor noise (gait/motor_noise.py), added to its joints' torques."""
    if gp[I_MOTOR_NOISE] > 0.0:
        noise_torques(cs[S_NOISE_SEED], cs[S_NOISE_STEP], gp[I_MOTOR_NOISE], h, cs[S_NOISE:S_NOISE + 4], tau)
        cs[S_NOISE_STEP] += 1.0


@njit(cache=True)
def _vertex_gap(pos, ang, body, local, gx, gy):
    px, py = point_world(pos, ang, body, local)
    return ground_contact(gx, gy, px, py)[0]


@njit(cache=True)
def post_step(model, pos, ang, Jx, Jy, q, v, gp, cs, dev, h, pn_out, pt_out, filt, fstate, sock, sig, s, events,
              tau, K, B, qref, socket_local, fall_height):
    """After a sub-step: accelerometer, gait events, stance swap, signals row ``s``; True if fallen."""
    (parent, jtype, origin, axis, mass, com, inertia, lower, upper, vbody, vpos, gravity, mu, eps, vstiff, vdamp,
     gx, gy) = model
    n = q.shape[0]
    cs[S_TIME] += h
    cs[S_T] += h
    forward_kinematics(parent, jtype, origin, axis, q, pos, ang)
    cx, cy, mt = com_position(jtype, mass, com, pos, ang)
    # ---- socket accelerometer: the stump's distal end, finite difference, low-pass
    px, py = point_world(pos, ang, 3, socket_local)
    point_jacobian(parent, jtype, axis, pos, ang, 3, px, py, Jx, Jy)
    svx, svy = 0.0, 0.0
    for k in range(n):
        svx += Jx[k] * v[k]
        svy += Jy[k] * v[k]
    if sock[2] > 0.0:
        ax = (svx - sock[0]) / h
        ay = (svy - sock[1]) / h
    else:
        ax, ay = 0.0, 0.0
        sock[2] = 1.0
    sock[0], sock[1] = svx, svy
    th = ang[3]
    # the pylon points down the thigh, (sin th, -cos th); the stump's deceleration along it is the
    # upward component, along (-sin th, cos th)
    a_ax = -np.sin(th) * ax + np.cos(th) * ay
    f_ax = biquad_step(a_ax, filt, fstate[0])
    f_vy = biquad_step(ay, filt, fstate[1])
    # ---- gait events from foot contacts
    for side in range(2):
        c0 = 2 * side
        incontact = 1.0 if (pn_out[c0] > 0.0 or pn_out[c0 + 1] > 0.0) else 0.0
        slot = S_CONTACT_R + side
        if incontact != cs[slot]:
            if side == 0 and incontact > 0.0:
                cs[S_TOUCH_R] = cs[S_TIME]
            ne = int(cs[S_NEVENTS])
            if ne < events.shape[0]:
                events[ne, 0] = cs[S_TIME]
                events[ne, 1] = HEEL_STRIKE if incontact > 0.0 else TOE_OFF
                events[ne, 2] = side
                foot = 6 if side == 0 else 9
                ex, ey = point_world(pos, ang, foot, vpos[c0] if incontact > 0.0 else vpos[c0 + 1])
                events[ne, 3] = ex  # heel x at a touch, toe x at a lift
                cs[S_NEVENTS] = ne + 1
            cs[slot] = incontact
            if side == 0 and incontact == 0.0 and cs[S_LIFT_WAIT] > 0.0:
                # the device leg's foot leaves the ground after its swing began by the clock: the swing
                # (its thigh's path, the heel strike's earliest time) starts again from here, so that it
                # is not spent on the ground (the MR knee held the leg until the load fell)
                cs[S_LIFT_WAIT] = 0.0
                if int(cs[S_PHASE]) == PH_SINGLE and int(cs[S_STANCE]) == 1:
                    cs[S_TSW] = 0.0
                    cs[S_LIFT_THIGH] = q[PEL] + q[leg_joints(0)[0]]
                    cs[S_LIFT_THIGH_V] = v[PEL] + v[leg_joints(0)[0]]
    # ---- the phases of the step (gait.controller): heel strike -> loading response -> hand-over
    # of the trunk -> pre-swing -> toe-off -> swing
    for side in range(2):
        c0 = 2 * side
        cs[S_LOAD_R + side] = (pn_out[c0] + pn_out[c0 + 1]) / h
    for c in range(4):
        cs[S_VC + c] = pn_out[c] / h if pn_out[c] > 0.0 else 0.0  # its normal force (N)
    cs[S_TPH] += h
    cs[S_TSW] += h
    st = int(cs[S_STANCE])
    o = 1 - st
    o_on = pn_out[2 * o] > 0.0 or pn_out[2 * o + 1] > 0.0
    phase = int(cs[S_PHASE])
    # a prosthetic knee the device drives, under the whole-body controller (its landing and lift rules)
    device = gp[I_WBC] > 0.0 and (gp[I_SEMI_ACTIVE] > 0.0 or gp[I_POWERED] > 0.0)
    if phase == PH_SINGLE:
        # (a device leg's touch is the heel strike only within wbc_land_ext of extension; a flexed MR
        # knee cannot take the load)
        if o_on and cs[S_TSW] > gp[I_MIN_SWING_FRACTION] * gp[I_SWING_TIME] and not (
                device and o == 0 and gp[I_WBC_LAND_EXT] > 0.0 and q[KNEE_R] < -gp[I_WBC_LAND_EXT]):
            # heel strike of the other leg: it leads; the trunk stays on the trailing leg for now
            cs[S_HOLD] = q[PEL] + q[leg_joints(o)[0]]
            cs[S_PHASE] = PH_LOADING
            cs[S_TPH] = 0.0
            stepdur = cs[S_T]
            cs[S_TRAIL_T] = stepdur  # the trailing leg's time since its own heel strike, at this one
            vstep = (cx - cs[S_STEP_X]) / stepdur if stepdur > 0 else 0.0
            cs[S_STEP_X] = cx
            if cs[S_STEPS] >= 1:
                # too fast -> place the foot further ahead (brake); too slow -> closer
                cs[S_VINT] += gp[I_SPEED_INTEGRAL_GAIN] * (vstep - gp[I_V_TARGET])
                lim = gp[I_SPEED_INTEGRAL_LIMIT]
                if cs[S_VINT] > lim:
                    cs[S_VINT] = lim
                elif cs[S_VINT] < -lim:
                    cs[S_VINT] = -lim
            cs[S_T] = 0.0
            cs[S_STEPS] += 1
    elif phase == PH_LOADING:
        # hand the trunk over once the leading foot carries its share of the load
        total = cs[S_LOAD_R] + cs[S_LOAD_L]
        if cs[S_LOAD_R + o] >= gp[I_HANDOVER_FRACTION] * total or cs[S_TPH] > gp[I_MAX_LOADING_TIME]:
            cs[S_STANCE] = o
            cs[S_PHASE] = PH_PRESWING
            hip, knee, _a, _t, _s, _f = leg_joints(st)  # the trailing (old st) leg's knee and thigh
            cs[S_PRE_KNEE] = q[knee]
            cs[S_PRE_THIGH] = q[PEL] + q[hip]
            cs[S_TPH] = 0.0
    else:
        # (the whole-body controller's: at wbc_ds_end of the step after the leading heel strike, on
        # either side alike; the v0/v1 gaits': once unloaded, or at the longest pre-swing)
        if (cs[S_T] >= gp[I_WBC_DS_END] * gp[I_STEP_TIME]) if gp[I_WBC] > 0.0 else (
                not o_on or cs[S_TPH] > preswing_time(gp, o)):
            # toe-off of the trailing leg: its swing starts from here
            hip, _k, _a, _t, _s, foot = leg_joints(o)
            cs[S_LIFT_X] = np.arctan2(pos[foot, 0] - pos[hip, 0], pos[hip, 1] - pos[foot, 1])
            cs[S_LIFT_Y] = pos[foot, 1]
            cs[S_LIFT_AX] = pos[foot, 0]
            cs[S_LIFT_A] = q[foot]  # its ankle angle (coordinate = foot body)
            cs[S_LIFT_PITCH] = ang[foot]
            cs[S_LIFT_COM] = cx
            cs[S_LIFT_THIGH] = q[PEL] + q[hip]  # its thigh's world angle
            cs[S_LIFT_THIGH_V] = v[PEL] + v[hip]  # and rate
            cs[S_LIFT_WAIT] = 1.0 if (device and o == 0 and o_on and gp[I_WBC_LAND_EXT] > 0.0) else 0.0
            cs[S_PHASE] = PH_SINGLE
            cs[S_TPH] = 0.0
            cs[S_TSW] = 0.0
    # ---- record
    sig[s, SIG_TIME] = cs[S_TIME]
    sig[s, SIG_ACC_AXIAL] = f_ax
    sig[s, SIG_ACC_VERTICAL] = f_vy
    sig[s, SIG_SOCKET_FORCE] = dev[DEV_K] * (dev[DEV_REST] - q[PYL]) - dev[DEV_BETA] * v[PYL]
    sig[s, SIG_PYLON_RATE] = v[PYL]
    sig[s, SIG_COM_X] = cx
    sig[s, SIG_COM_VX] = cs[S_VCOM]
    sig[s, SIG_PELVIS_Y] = q[BY]
    for jj in range(6):
        j = ACT[jj]
        sig[s, SIG_TAU + jj] = tau[j] + K[j] * (qref[j] - q[j]) - B[j] * v[j]
    # the lowest foot vertex's distance to the ground (its height on flat ground)
    sig[s, SIG_CLEAR_R] = min(_vertex_gap(pos, ang, 6, vpos[0], gx, gy), _vertex_gap(pos, ang, 6, vpos[1], gx, gy))
    sig[s, SIG_CLEAR_L] = min(_vertex_gap(pos, ang, 9, vpos[2], gx, gy), _vertex_gap(pos, ang, 9, vpos[3], gx, gy))
    sig[s, SIG_STANCE] = cs[S_STANCE]
    for i in range(n):
        sig[s, SIG_Q + i] = q[i]
    for side in range(2):
        c0 = 2 * side
        sig[s, SIG_GRF + 2 * side] = (pt_out[c0] + pt_out[c0 + 1]) / h
        sig[s, SIG_GRF + 2 * side + 1] = cs[S_LOAD_R + side]  # its vertical load, from above
    sig[s, SIG_PHASE] = cs[S_PHASE]
    # ---- fall: pelvis too low over the ground under it, or trunk too far from upright
    if q[BY] - ground_height(gx, gy, q[BX]) < fall_height or abs(q[PEL]) > 1.0:
        cs[S_FELL] = 1.0
        return True
    return False


@njit(cache=True)
def walk_kernel(mf, mi, wsf, wsi, q, v, gp, cs, dev, nsteps, h, gap_tol, erp,
                max_pivots, lcp_tol, fall_height, filt, fstate, sock, sig, events,
                pn_out, pt_out, plim_out, tau, K, B, qref, vref, counts, socket_local):
    """Walk ``nsteps`` sub-steps on the LCP stepper.  Returns (status, steps done).

    dev (NDEV,): the prosthesis device over the call, its slots named in
    :data:`~prosthesis_env.devices.device_state.DEV` (advanced each sub-step by ``device_substep``:
    β lagged, k rate-limited, the MR knee's damping lagged); it holds the values reached.  sock
    (4,): socket point velocity of the previous step and a primed flag; fstate (2, 2):
    accelerometer filter states; sig (nsteps, NSIG): signals; events (m, 4): (time, type, side, x)
    appended at cs[S_NEVENTS].  Stops early on a fall (cs[S_FELL] = 1) or a solver failure.
    """
    model = model_views(mf, mi)
    ws = ws_views(wsf, wsi)
    pos, ang, Jx, Jy = ws[WS_POS], ws[WS_ANG], ws[WS_JX], ws[WS_JY]
    n = q.shape[0]
    for i in range(n):
        vref[i] = 0.0
    q0 = np.empty(n)  # the state before a step, for a redo
    v0 = np.empty(n)
    limits = np.empty(6)
    torque_limits(gp, limits)
    for s in range(nsteps):
        pre_step(model, pos, ang, q, v, gp, cs, dev, h, s == 0, tau, K, B, qref)
        for i in range(n):
            q0[i] = q[i]
            v0[i] = v[i]
        st, piv, rows, res = step_kernel(model, ws, q, v, tau, K, B, qref, vref, h, gap_tol, erp,
                                         False, max_pivots, lcp_tol, pn_out, pt_out, plim_out)
        # an implicit PD loop acts during the whole step, impacts included: if its realised torque
        # broke the joint's limit, redo the step with that joint saturated explicitly
        redo = False
        for jj in range(6):
            j = ACT[jj]
            if K[j] > 0.0 or B[j] > 0.0:
                real = tau[j] + K[j] * (qref[j] - q[j]) - B[j] * v[j]
                lim = limits[jj]
                if abs(real) > lim:
                    tau[j] = lim if real > 0.0 else -lim
                    K[j] = 0.0
                    B[j] = 0.0
                    redo = True
        if redo and st < FAILED:
            counts[C_PIVOTS] += piv
            for i in range(n):
                q[i] = q0[i]
                v[i] = v0[i]
            st, piv, rows, res = step_kernel(model, ws, q, v, tau, K, B, qref, vref, h, gap_tol, erp,
                                             False, max_pivots, lcp_tol, pn_out, pt_out, plim_out)
        count_step(counts, st, piv)
        if st >= FAILED:
            return st, s
        if post_step(model, pos, ang, Jx, Jy, q, v, gp, cs, dev, h, pn_out, pt_out, filt, fstate, sock, sig, s,
                     events, tau, K, B, qref, socket_local, fall_height):
            return 0, s + 1
    return 0, nsteps
