"""The powered knee–ankle prosthesis: its own finite-state impedance controller.

Each joint's torque is the impedance law of its phase, τ = K (θ_eq − θ) − B θ̇, with the phase
switched on the pylon's load cell and the joint angles, as powered prostheses run (the Open Source
Leg's walking FSM; docs/physics.md, "The powered knee–ankle").  Four phases, each with its exit:

=============  =================================  ===========================================
phase          law                                exit (to the next phase)
=============  =================================  ===========================================
early stance   stiff knee near extension          load > ``load_late_stance_bw`` and ankle
                                                  dorsiflexed > ``ankle_late_stance_deg``
late stance    ankle toward plantarflexion        load < ``load_swing_bw`` (toe-off)
early swing    knee toward 60° flexion            knee > ``knee_late_swing_deg`` and flexing
                                                  slower than ``knee_rate_late_swing_deg_s``
late swing     knee toward extension              load > ``load_stance_bw`` or knee <
                                                  ``knee_stance_deg``
=============  =================================  ===========================================

Each phase is left no sooner than its ``min_time_s`` (late stance 0.1 s), a foot loaded in early
swing goes back to early stance (``swing_load_to_stance``) and a swing's load exits need the load held
``load_hold_s`` (0.02 s): hysteresis the OSL's table lacks (design choices; docs/physics.md).

Angles here are the device's: knee flexion +, ankle dorsiflexion +; the model's knee is flexion −
(docs/model.md §2), so :func:`powered_joints` writes the knee's reference as −θ_eq.  The gains are
given for the OSL example's 60-kg user (``gains_mass_kg``; 1.75 m) and fitted to the patient by dynamic similarity
(``fit_to_patient``: stiffness × m·L, damping × m·L^1.5, as the semi-active knee's fit), as a
prosthetist sets a device up for its user; the thresholds are in body weights and degrees.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np
from numba import njit

from ..errors import ConfigError

__all__ = ["PHASES", "ImpedanceFSM", "NFSM", "FSM_NAMES", "powered_joints", "fsm_phase_step"]

PHASES = ("early_stance", "late_stance", "early_swing", "late_swing")
EARLY_STANCE, LATE_STANCE, EARLY_SWING, LATE_SWING = range(4)


_PER_PHASE = tuple[float, float, float, float]


@dataclass(frozen=True)
class ImpedanceFSM:
    """The powered device's phases (K N·m/rad, B N·m·s/rad, θ_eq deg; one entry per phase in
    :data:`PHASES` order) and exits.  Defaults: the Open Source Leg's walking FSM
    (``neurobionics/opensourceleg`` ``examples/fsm_walking_python_controller.py``; the same table
    in MyoSuite's OSL controller; docs/physics.md)."""

    knee_k: _PER_PHASE = (99.4, 99.4, 39.7, 15.9)
    knee_b: _PER_PHASE = (3.18, 1.27, 0.063, 3.82)
    knee_eq_deg: _PER_PHASE = (5.0, 8.0, 60.0, 5.0)
    ankle_k: _PER_PHASE = (19.9, 79.5, 7.95, 7.95)
    ankle_b: _PER_PHASE = (0.0, 0.063, 0.0, 0.0)
    ankle_eq_deg: _PER_PHASE = (-2.0, -20.0, 25.0, 15.0)
    load_late_stance_bw: float = 0.25
    ankle_late_stance_deg: float = 6.0
    load_swing_bw: float = 0.15
    knee_late_swing_deg: float = 50.0
    knee_rate_late_swing_deg_s: float = 3.0  # MyoSuite: deg2rad(3) rad/s, the flexion turning
    load_stance_bw: float = 0.4
    knee_stance_deg: float = 30.0
    knee_torque_limit_n_m: float = 142.0  # the OSL knee's peak torque (MyoSuite)
    ankle_torque_limit_n_m: float = 168.0
    fit_to_patient: bool = True
    # the user mass the gains were set for (kg): the OSL example's table is taken as its 60-kg user's (its
    # thresholds are set from ``BODY_WEIGHT = 60.0  # kg``; docs/physics.md); the fit scales the gains by the
    # patient's mass over it (the torque limits, the device's, by the reference patient's 75 kg)
    gains_mass_kg: float = 60.0
    # hysteresis (design choices; the OSL walking example has none): the least time in each phase
    # before any of its exits (s; the Open Source Leg's FSM ``State(minimum_time_in_state=...)``,
    # opensourceleg control/fsm.py, a state left only after it).  Late stance 0.1 s: a heel that
    # touches and bounces off (the foot flapping on the undamped early-stance ankle) stays in
    # stance instead of dropping to early swing within 20 ms; 0.1 s is short of any real late
    # stance (terminal stance + pre-swing, ~30 % of a ~1-s stride; Perry & Burnfield 2010)
    min_time_s: _PER_PHASE = (0.0, 0.1, 0.0, 0.0)
    # a foot loaded in early swing (load > ``load_stance_bw``) is back in early stance: the knee's
    # 60-deg early-swing law would fold under the load (design choice; False: the OSL's table alone)
    swing_load_to_stance: bool = True
    # a swing's load exits (late swing's load > ``load_stance_bw``, and the one above) need the load held
    # over it this long (s; 0: at once, the OSL's; design choice 0.02): the distal mass, whipped through
    # the swing by the thigh, loads the pylon ~580 N (0.7 BW) for ~18 ms in the air, which read as a
    # heel strike and sent the FSM through both stance phases mid-swing; a heel strike's load stays
    load_hold_s: float = 0.02

    def __post_init__(self):
        for f in fields(self):
            val = getattr(self, f.name)
            if isinstance(val, tuple):
                if len(val) != len(PHASES) or not all(isinstance(x, (int, float)) and math.isfinite(x)
                                                       for x in val):
                    raise ConfigError(f"{f.name}: {len(PHASES)} finite numbers, one per phase {PHASES}, got {val!r}")
                if f.name.endswith(("_k", "_b", "_s")) and min(val) < 0.0:
                    raise ConfigError(f"{f.name}: gains and times must be >= 0, got {val!r}")
            elif isinstance(val, float) and not (math.isfinite(val) and val >= 0.0):
                raise ConfigError(f"{f.name}: must be finite and >= 0, got {val!r}")
        if not self.gains_mass_kg > 0.0:
            raise ConfigError(f"gains_mass_kg: the gains' user mass must be > 0 kg, got {self.gains_mass_kg!r}")

    def vector(self, mass_kg: float, height_m: float, body_weight_n: float) -> np.ndarray:
        """The packed parameters (:data:`FSM_NAMES`) for this patient: gains fitted, angles in rad."""
        r, s = (mass_kg / 75.0, height_m / 1.75) if self.fit_to_patient else (1.0, 1.0)
        g = r * 75.0 / self.gains_mass_kg if self.fit_to_patient else 1.0  # the gains' mass scale
        out = []
        out += [k * g * s for k in self.knee_k] + [b * g * s ** 1.5 for b in self.knee_b]
        out += [math.radians(x) for x in self.knee_eq_deg]
        out += [k * g * s for k in self.ankle_k] + [b * g * s ** 1.5 for b in self.ankle_b]
        out += [math.radians(x) for x in self.ankle_eq_deg]
        out += [self.load_late_stance_bw, math.radians(self.ankle_late_stance_deg), self.load_swing_bw,
                math.radians(self.knee_late_swing_deg), math.radians(self.knee_rate_late_swing_deg_s),
                self.load_stance_bw, math.radians(self.knee_stance_deg),
                self.knee_torque_limit_n_m * r * s, self.ankle_torque_limit_n_m * r * s, body_weight_n,
                float(self.swing_load_to_stance), self.load_hold_s, *self.min_time_s]
        return np.array(out, dtype=np.float64)


#: the packed vector's slots, in order (:meth:`ImpedanceFSM.vector`)
FSM_NAMES = (tuple(f"knee_k_{p}" for p in PHASES) + tuple(f"knee_b_{p}" for p in PHASES)
             + tuple(f"knee_eq_{p}" for p in PHASES) + tuple(f"ankle_k_{p}" for p in PHASES)
             + tuple(f"ankle_b_{p}" for p in PHASES) + tuple(f"ankle_eq_{p}" for p in PHASES)
             + ("load_late_stance", "ankle_late_stance", "load_swing", "knee_late_swing", "knee_rate_late_swing",
                "load_stance", "knee_stance", "knee_torque_limit", "ankle_torque_limit", "body_weight",
                "swing_load_to_stance", "load_hold")
             + tuple(f"min_time_{p}" for p in PHASES))
NFSM = len(FSM_NAMES)
_F = {name: i for i, name in enumerate(FSM_NAMES)}
_KNEE_K, _KNEE_B, _KNEE_EQ = _F["knee_k_early_stance"], _F["knee_b_early_stance"], _F["knee_eq_early_stance"]
_ANK_K, _ANK_B, _ANK_EQ = _F["ankle_k_early_stance"], _F["ankle_b_early_stance"], _F["ankle_eq_early_stance"]
_LOAD_LS, _ANK_LS, _LOAD_SW = _F["load_late_stance"], _F["ankle_late_stance"], _F["load_swing"]
_KNEE_LSW, _RATE_LSW, _LOAD_ST, _KNEE_ST = (_F["knee_late_swing"], _F["knee_rate_late_swing"], _F["load_stance"],
                                            _F["knee_stance"])
_BW = _F["body_weight"]
_MIN_T, _SWING_LOAD, _LOAD_HOLD = _F["min_time_early_stance"], _F["swing_load_to_stance"], _F["load_hold"]
I_FSM_KNEE_LIMIT, I_FSM_ANKLE_LIMIT = _F["knee_torque_limit"], _F["ankle_torque_limit"]
I_FSM_LOAD_STANCE, I_FSM_BW = _LOAD_ST, _BW


@njit(cache=True)
def fsm_phase_step(f, o, phase, load_n, knee_flex, knee_flex_rate, ankle_dorsi, time_in_phase=math.inf,
                   loaded_time=math.inf):
    """The phase after this sub-step's exits (``f[o:o + NFSM]`` the packed parameters;
    ``time_in_phase`` s: none of its exits before the phase's ``min_time``; ``loaded_time`` s: how long
    the load has stayed over ``load_stance_bw``, the swing's load exits need ``load_hold``)."""
    load = load_n / f[o + _BW]
    landed = load > f[o + _LOAD_ST] and loaded_time >= f[o + _LOAD_HOLD]
    if time_in_phase < f[o + _MIN_T + phase]:
        return phase
    if phase == EARLY_STANCE:
        if load > f[o + _LOAD_LS] and ankle_dorsi > f[o + _ANK_LS]:
            return LATE_STANCE
    elif phase == LATE_STANCE:
        if load < f[o + _LOAD_SW]:
            return EARLY_SWING
    elif phase == EARLY_SWING:
        if f[o + _SWING_LOAD] > 0.0 and landed:
            return EARLY_STANCE
        if knee_flex > f[o + _KNEE_LSW] and knee_flex_rate < f[o + _RATE_LSW]:
            return LATE_SWING
    else:
        if landed or knee_flex < f[o + _KNEE_ST]:
            return EARLY_STANCE
    return phase


@njit(cache=True)
def powered_joints(f, o, phase, knee, ankle, tau, K, B, qref):
    """The device's impedance of ``phase`` at the model's prosthetic ``knee`` and ``ankle``
    coordinates (implicit PD inputs: τ = K (qref − q) − B q̇, the stepper's)."""
    p = int(phase)
    K[knee] = f[o + _KNEE_K + p]
    B[knee] = f[o + _KNEE_B + p]
    qref[knee] = -f[o + _KNEE_EQ + p]  # the model's knee is flexion −
    tau[knee] = 0.0
    K[ankle] = f[o + _ANK_K + p]
    B[ankle] = f[o + _ANK_B + p]
    qref[ankle] = f[o + _ANK_EQ + p]
    tau[ankle] = 0.0
