"""The walking patient's configuration: the gait controller's parameters (:class:`GaitParams`,
packed for the compiled controller by :meth:`GaitParams.vector`), everything a walk needs
(:class:`WalkConfig`) and the commanded speeds it takes (:func:`check_speed`).  docs/walking.md."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

import numpy as np

from ..config import ConfigError, check_nonnegative, check_positive, load_config
from ..model.biped import BipedConfig


@dataclass(frozen=True)
class GaitParams:
    """Gait controller parameters (angles rad, world pitch CCW +; gains for the 75 kg / 1.75 m
    reference patient, scaled by mass × height² for others; torque limits in N·m per kg)."""

    v_target: float = 1.2
    step_time: float = 0.55  # nominal: normalises the stance phase (push-off timing, observation)
    swing_time: float = 0.42  # nominal swing duration of the planned swing path
    min_swing_fraction: float = 0.6  # of swing_time, before a contact counts as a heel strike
    trunk_target: float = -0.05
    kp_trunk: float = 1000.0
    kd_trunk: float = 100.0
    place_angle: float = 0.35
    c_d: float = 0.3
    c_v: float = 0.2
    swing_clearance: float = 0.1  # how high the swing ankle rises above its flat-foot height (m)
    swing_peak: float = 0.35  # where in the swing (fraction of land_phase) it is highest
    land_phase: float = 0.85
    pushoff_distance: float = 0.12
    kp_swing_hip: float = 600.0
    kd_swing_hip: float = 50.0
    kp_swing_knee: float = 300.0
    kd_swing_knee: float = 15.0
    swing_ankle: float = 0.0  # swing ankle target (dorsiflexion +): near neutral
    pushoff_ankle: float = -0.3  # the trailing ankle's target in pre-swing (plantarflexion -)
    kp_swing_ankle: float = 100.0
    kd_swing_ankle: float = 5.0
    stance_knee: float = -0.15
    kp_stance_knee: float = 400.0
    kd_stance_knee: float = 50.0
    stance_ankle: float = 0.0
    kp_stance_ankle: float = 200.0
    kd_stance_ankle: float = 10.0
    pushoff_torque: float = 100.0
    pushoff_phase: float = 0.3
    speed_gain: float = 100.0
    handover_fraction: float = 0.5  # of the total foot load on the leading foot
    max_loading_time: float = 0.15
    max_preswing_time: float = 0.15
    preswing_thigh: float = 0.0  # world thigh angle the trailing hip pulls toward (flexion +)
    preswing_knee: float = -0.6
    kp_preswing_knee: float = 100.0
    speed_integral_gain: float = 0.05
    speed_integral_limit: float = 0.2
    hip_torque_limit: float = 2.0  # N·m/kg
    knee_torque_limit: float = 1.5
    ankle_torque_limit: float = 2.5
    prosthetic_hip_scale: float = 1.0  # the prosthetic leg's swing hip gains, × (it is lighter)
    prosthetic_knee_scale: float = 1.0
    prosthetic_ankle_scale: float = 1.0
    prosthetic_pushoff_scale: float = 1.0  # the prosthetic ankle's push-off torque, ×
    prosthetic_place_offset: float = 0.0  # rad added to the prosthetic leg's placement angle
    # 0: the placement target is the swing leg's world angle at touchdown; 1: a point on the ground
    # leg_length·sin(angle) ahead of the centre of mass (the same for both legs, whatever their length)
    place_com: float = 0.0
    prosthetic_length_comp: float = 0.0  # × the spring's extension above its nominal length, added to the
    # prosthetic swing ankle's touchdown height (1: plan the touchdown as for a leg of the stance length)
    place_reach: float = 0.99  # place_com: the swing leg's hip–ankle reach, fraction of its length
    # the heel rise of terminal stance (gait.controller.heel_rise; off while heelrise_moment is 0): a
    # feed-forward plantarflexion moment (N·m/kg) of the stance ankle rising from heelrise_start to
    # heelrise_peak and falling to 0 at heelrise_end (fractions of the nominal cycle 2·step_time from the
    # leg's heel strike), its PD gains released by heelrise_release (fraction) over the rise
    heelrise_moment: float = 0.0
    heelrise_start: float = 0.40
    heelrise_peak: float = 0.52
    heelrise_end: float = 0.65
    heelrise_release: float = 0.8
    heelrise_pushoff: float = 1.0  # the share of its push-off (pushoff_torque, speed term) a heel-rise ankle keeps
    prosthetic_heelrise_scale: float = 0.0  # the prosthetic ankle's heel rise (moment and release), ×
    # the prosthetic trailing leg's longest pre-swing, × max_preswing_time (its foot, unloading on the
    # extending pylon spring, stays on the ground until then; gait.controller.preswing_time)
    prosthetic_preswing_scale: float = 1.0
    # the sound trailing ankle in pre-swing (it no longer holds the trunk): its stance PD gains × the
    # gain, its push-off × the share; 1, 1: as in stance.  Released, the unloading foot plantarflexes
    # to toe-off as a person's does (docs/walking.md); the prosthetic ankle keeps its loop
    sound_preswing_ankle_gain: float = 1.0
    sound_preswing_pushoff: float = 1.0
    # the placement target committed once the swing has lasted this many swing_times (0: never, the v0
    # gait): a swing delayed past its plan keeps its target instead of chasing the body (docs/walking.md)
    place_commit: float = 0.0
    # the hips' muscle activation lag (s; 0: none, the v0 and v1 gaits): their torques follow their
    # commands through a first-order lag of this time constant (docs/walking.md)
    activation_time: float = 0.0
    # the whole-body controller (gait/wbc.py; a prototype, 0: off): inverse dynamics with the
    # contacts, the pelvis height y = L (wbc_height - wbc_amplitude cos 2π(s - wbc_phase)) over the
    # step phase s, natural frequencies in √(g/L), the double support's load hand-over over wbc_ds
    # of the step, the stance centre of pressure at the centre of mass + (wbc_cop_lead +
    # wbc_cop_speed · Δv/√(gL)) L within the foot; wbc_swing_acc: the bound on the swing ankle's
    # path feedback acceleration, in g (0: none; the catch-up saturates there, so that the swing
    # leg's reaction stays within what the stance hip can hold against the trunk); wbc_effort_reg:
    # the weight of Σ (τ/τ_max)² among the tasks (each joint's effort relative to its torque limit);
    # wbc_land_reach > 0: the swing ankle's target kept within the leg's reach at wbc_land_knee of
    # knee flexion (the leg lands off its extension stop); wbc_effort_swing: the factor on
    # wbc_effort_reg for the swing leg's joints in single support; the swing ankle rises to
    # wbc_clearance·L over its landing height by wbc_clear_at of its path, then comes down, the foot's
    # world pitch turning from its toe-off pitch to wbc_swing_foot; the placement's half step is at
    # the stride's mean speed (a low-pass over two steps); the trailing foot leaves the ground
    # wbc_ds_end of the step after the leading heel strike, on either side (not when it unloads: the
    # prosthetic leg's soft pylon takes the load slower than the sound leg, and a load-timed toe-off
    # makes the two double supports unequal)
    wbc: float = 0.0
    wbc_height: float = 1.034
    wbc_amplitude: float = 0.026
    wbc_phase: float = 0.0
    wbc_height_freq: float = 3.0
    wbc_trunk_freq: float = 4.0
    wbc_swing_freq: float = 5.0
    wbc_ds: float = 0.2
    wbc_cop_lead: float = 0.04
    wbc_cop_speed: float = 2.0
    wbc_speed_freq: float = 1.0
    wbc_trail_knee: float = 1.0
    wbc_torque_reg: float = 0.1
    wbc_land_knee: float = 0.1
    wbc_stance_knee: float = 0.15
    wbc_knee_freq: float = 3.0
    wbc_knee_weight: float = 1.0
    wbc_place_lead: float = 0.5
    wbc_place_gain: float = 0.3
    wbc_clearance: float = 0.1
    wbc_land: float = 0.85
    wbc_swing_foot: float = 0.15
    wbc_share_weight: float = 3.0
    wbc_ankle_max: float = 0.2
    wbc_swing_acc: float = 0.0
    wbc_effort_reg: float = 0.0
    wbc_land_reach: float = 0.0
    wbc_effort_swing: float = 1.0
    wbc_clear_at: float = 0.3
    wbc_ds_end: float = 0.3
    # a knee the device drives (semi_active, powered; gait/wbc.py's thigh swing, docs/walking.md, round 7):
    # on the MR knee the thigh passes the placement's line by wbc_thigh_over (rad) at wbc_thigh_at of the way
    # and comes back to it by the landing (the hip extensors' late-swing deceleration throws the shank
    # through; a powered knee extends itself, its thigh goes straight to the line); with wbc_land_ext > 0 a
    # device leg's touch is a heel strike only within wbc_land_ext (rad) of extension, and a swing begun by
    # the clock with the foot still down starts again when the foot lifts (0: neither)
    wbc_thigh_at: float = 1.0
    wbc_thigh_over: float = 0.0
    wbc_land_ext: float = 0.0
    # a stance knee the powered device drives: its extension task's weight (vs wbc_knee_weight for a knee
    # the patient drives) and the trunk pitch task's weight in single support on it (30 otherwise): the
    # residual hip holds the knee on its extension stop before it holds the trunk upright
    wbc_device_knee: float = 100.0
    wbc_device_trunk: float = 3.0
    # the powered knee's thigh-driven swing keeps its toe at least wbc_toe_clear·L over the ground: the
    # thigh's target is at least the angle at which the leg, bent as it is now, clears the toe (a transfemoral
    # user's added hip flexion over a knee its device extends slowly: the OSL's late-swing law, 15.9 N·m/rad
    # with 3.82 N·m·s/rad, a 0.24-s time constant, landed the toe at 60° of flexion; 0: off).  On the MR
    # knee (semi_active) too, its thigh's target raised but the path's rate and acceleration kept: the
    # thrown shank passes its toe's lowest point with the thigh short of its path, and the toe scuffed
    wbc_toe_clear: float = 0.0
    # wbc_swing_coast > 0 (semi_active only): the sound swing ankle, ahead of its path but short of the
    # placement, coasts on (its forward acceleration's target 0, the task's weight x wbc_swing_coast)
    # instead of being braked back to the path.  Over the MR knee's straight leg and passive foot the
    # plan cannot pitch the trunk against the swing hip's braking (the trunk's weight 30 wins over the
    # path's 3; the stance hip's counter-torque flexes the MR knee), so the braking the path asks for
    # falls to the swing knee: it flexes against the shank's swing-through, which throws the thigh on
    # up (hip 60 deg, the foot 16 cm up late in the swing), and the late catch-up then slams the foot
    # down on an extending knee (2.4 BW).  Let coast, the shank swings through and brakes the thigh
    # from within the leg, as in a person's terminal swing (Winter 2009: the thigh stops near 25-30 deg
    # while the knee extends); 0: braked back to the path
    wbc_swing_coast: float = 0.0
    # a stance knee the powered device drives, flexed past wbc_device_knee_max (rad) in single support or
    # while it leads: held back to it through the hip (weight wbc_knee_weight; a one-sided task like
    # wbc_ankle_max's: the device's own stance stiffness keeps it below, the user's residual hip only
    # stops it buckling; 0: off)
    wbc_device_knee_max: float = 0.0
    # wbc_sound_land in [0, 1] (semi_active only): the sound swing's ankle path reaches the placement by this
    # fraction of the swing time instead of wbc_land, and so reaches down sooner.  Over the MR knee's straight
    # leg and passive foot the body slows all through the single support (0.93 -> 0.50 m/s, the passive
    # foot's centre of pressure at its toe, the ground's force braking at 0.1 BW), and the sound swing,
    # thrown at its lift, is past the placement within ~0.25 s and then flails over the ground (thigh to
    # 80 deg, toe 0.3 m up) for 0.3-0.5 s more before it lands: the sound foot set down sooner shortens the
    # single support over the prosthesis, as a transfemoral user's shorter prosthetic stance (0: wbc_land)
    wbc_sound_land: float = 0.0
    # the placement's lead for a powered leg's landing (in place of wbc_place_lead; 0: off, wbc_place_lead)
    wbc_device_lead: float = 0.0
    # wbc_lift_rest in [0, 1] (semi_active only): the sound swing's ankle path starts at this fraction of the
    # stride's mean speed behind the centre of mass (1: the foot at rest in the world at its toe-off, as it
    # is), a quintic blend bringing it to rest at the placement; 0: the path starts at rest in the centre of
    # mass's frame, moving forward with the body from the lift, so the toe-off's foot (at rest on the ground)
    # lags it by the body's speed and the path's feedback throws it forward at the lift (the toe dragging
    # under the swing hip's pull)
    wbc_lift_rest: float = 0.0
    # how the parameters above, the reference patient's (75 kg, 1.75 m, v_ref), carry over to another
    # patient and speed (docs/walking.md, "One gait for every patient"): 0, the gains × mass × height²
    # and nothing else (the v0 and v1 gaits); 1, dynamic similarity (Hof 1996): with s the height
    # ratio and r the mass ratio to the reference, times × √s, lengths × s, PD stiffnesses and torques
    # × r·s (m·g·L), dampings × r·s^1.5, the speed gain × r·√s, c_d / s, c_v / √s, torque limits per
    # kg × s; then times × (v_ref / v_target)^cadence_exponent, so that cadence rises with speed
    similarity: float = 0.0
    v_ref: float = 1.2
    cadence_exponent: float = 0.0

    def __post_init__(self):
        for name in ("step_time", "swing_time", "hip_torque_limit", "knee_torque_limit", "ankle_torque_limit",
                     "land_phase", "pushoff_phase", "max_loading_time", "max_preswing_time",
                     "prosthetic_preswing_scale"):
            check_positive(name, getattr(self, name))
        for f in fields(self):
            if f.name.startswith(("kp_", "kd_")) and getattr(self, f.name) < 0:
                raise ConfigError(f"{f.name}: gains must be >= 0, got {getattr(self, f.name)!r}")
        if not 0.05 <= self.swing_peak <= 0.95:
            raise ConfigError(f"swing_peak: must be in [0.05, 0.95], got {self.swing_peak!r}")
        if not 0.0 < self.wbc_clear_at < 1.0:
            raise ConfigError(f"wbc_clear_at: must be in (0, 1), got {self.wbc_clear_at!r}")
        if not 0.0 < self.wbc_thigh_at <= 1.0:
            raise ConfigError(f"wbc_thigh_at: must be in (0, 1] (a fraction of the path), got {self.wbc_thigh_at!r}")
        for name in ("wbc_thigh_over", "wbc_land_ext", "wbc_device_knee", "wbc_device_trunk", "wbc_toe_clear",
                     "wbc_swing_coast", "wbc_device_knee_max", "wbc_device_lead"):
            check_nonnegative(name, getattr(self, name))
        if not 0.0 <= self.wbc_lift_rest <= 1.0:
            raise ConfigError(f"wbc_lift_rest: must be in [0, 1] (of the mean speed), got {self.wbc_lift_rest!r}")
        if not 0.0 <= self.wbc_sound_land <= 1.0:
            raise ConfigError(f"wbc_sound_land: must be in [0, 1] (of the swing), got {self.wbc_sound_land!r}")
        if self.wbc_ds_end <= 0.0:
            raise ConfigError(f"wbc_ds_end: must be > 0 (a fraction of the step), got {self.wbc_ds_end!r}")
        if not 0.0 < self.land_phase < 1.0:
            raise ConfigError(f"land_phase: must be in (0, 1), got {self.land_phase!r}")
        if not 0.0 < self.handover_fraction <= 1.0:
            raise ConfigError(f"handover_fraction: must be in (0, 1], got {self.handover_fraction!r}")
        if self.heelrise_moment < 0.0:
            raise ConfigError(f"heelrise_moment: must be >= 0 (N·m/kg), got {self.heelrise_moment!r}")
        if not 0.0 <= self.heelrise_start < self.heelrise_peak < self.heelrise_end:
            raise ConfigError("heelrise_start < heelrise_peak < heelrise_end (>= 0) is required, got "
                              f"{self.heelrise_start!r}, {self.heelrise_peak!r}, {self.heelrise_end!r}")
        if not 0.0 <= self.heelrise_release <= 1.0:
            raise ConfigError(f"heelrise_release: must be in [0, 1], got {self.heelrise_release!r}")
        for name in ("sound_preswing_ankle_gain", "sound_preswing_pushoff"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ConfigError(f"{name}: must be in [0, 1], got {getattr(self, name)!r}")
        if self.place_commit != 0.0 and not (self.land_phase < self.place_commit < math.inf):
            raise ConfigError(f"place_commit: must be 0 (never) or finite and > land_phase ({self.land_phase!r}): "
                              f"the target is committed after the foot has reached the ground height, got "
                              f"{self.place_commit!r}")
        if self.heelrise_pushoff < 0.0:
            raise ConfigError(f"heelrise_pushoff: must be >= 0, got {self.heelrise_pushoff!r}")
        if self.prosthetic_heelrise_scale < 0.0:
            raise ConfigError(f"prosthetic_heelrise_scale: must be >= 0, got {self.prosthetic_heelrise_scale!r}")
        if not 0.0 <= self.activation_time <= 0.2:
            raise ConfigError(f"activation_time: must be in [0, 0.2] s (muscle activation lags by tens of ms), "
                              f"got {self.activation_time!r}")

    def vector(self, mass_kg: float, height_m: float, gravity: float, ankle_height_m: float,
               leg_length_m: float, spring_nominal_m: float) -> np.ndarray:
        """The packed parameters for this patient, with the model's geometry the controller plans
        with (the model description's ``meta``): the ankle's height above the ground with the foot
        flat, the sound leg's length, the prosthesis spring's nominal (loaded) length."""
        from . import controller as gc  # the vector's layout (its names are this class's fields)

        factor = self._similar_factor if self.similarity else self._legacy_factor
        vec = np.zeros(gc.NPARAM)
        vec[gc.I_GRAVITY] = gravity
        vec[gc.I_ANKLE_HEIGHT] = ankle_height_m
        vec[gc.I_LEG_LENGTH] = leg_length_m
        vec[gc.I_SPRING_NOMINAL] = spring_nominal_m
        for name, idx in gc.P.items():
            if name not in gc.MODEL_PARAMS:
                vec[idx] = getattr(self, name) * factor(name, mass_kg, height_m)
        return vec

    #: the fields that say how the others are applied, not packed into the controller's vector
    CONFIG_ONLY = ("similarity", "v_ref", "cadence_exponent")
    _TIMES = ("step_time", "swing_time", "max_loading_time", "max_preswing_time", "activation_time")
    _LENGTHS = ("swing_clearance", "pushoff_distance")

    @staticmethod
    def _legacy_factor(name: str, mass_kg: float, height_m: float) -> float:
        """The v0 / v1 gaits' carry-over, frozen with their results: the PD gains and the push-off
        torque × mass × height², the torque limits per kg.  Their ``speed_gain`` is not scaled (it
        was meant to be: a field of another name was scaled in its place); the held-out results
        kept on them depend on it, so it is fixed in dynamic similarity's carry-over only."""
        if name.startswith(("kp_", "kd_")) or name == "pushoff_torque":
            return (mass_kg / 75.0) * (height_m / 1.75) ** 2
        if name.endswith("_torque_limit") or name == "heelrise_moment":
            return mass_kg
        return 1.0

    def _similar_factor(self, name: str, mass_kg: float, height_m: float) -> float:
        """Dynamic similarity's factor of the field ``name`` (the class docstring's list)."""
        r, s = mass_kg / 75.0, height_m / 1.75
        if name in self._TIMES:
            return math.sqrt(s) * (self.v_ref / max(self.v_target, 0.1)) ** self.cadence_exponent
        if name in self._LENGTHS:
            return s
        if name.startswith("kp_") or name == "pushoff_torque":
            return r * s
        if name.startswith("kd_"):
            return r * s ** 1.5
        if name == "speed_gain":
            return r * math.sqrt(s)
        if name == "c_d":
            return 1.0 / s
        if name == "c_v":
            return 1.0 / math.sqrt(s)
        if name.endswith("_torque_limit") or name == "heelrise_moment":
            return mass_kg * s
        return 1.0


@dataclass(frozen=True)
class WalkConfig:
    """Everything the walking patient needs: patient model, gait controller, stepping."""

    biped: BipedConfig = field(default_factory=BipedConfig)
    gait: GaitParams = field(default_factory=GaitParams)
    h: float = 1e-3
    control_dt: float = 0.01
    start_speed: float = 1.0
    fall_height_fraction: float = 0.7  # fall: pelvis below this fraction of the leg length

    def __post_init__(self):
        check_positive("h", self.h)
        check_positive("control_dt", self.control_dt)
        if abs(self.control_dt / self.h - round(self.control_dt / self.h)) > 1e-9:
            raise ConfigError("control_dt: must be a whole number of physics steps h")

    @classmethod
    def load(cls, path=None, overrides=None) -> WalkConfig:
        """Defaults, then the YAML file ``path`` (if given), then dotted ``overrides``.

        Patient-model paths may be given as every other command takes them (``patient.mass_kg``,
        ``contact.mu``, ...): they mean ``biped.patient.mass_kg`` and so on."""
        biped = {f.name for f in fields(BipedConfig)}
        overrides = {(f"biped.{k}" if k.split(".")[0] in biped else k): v for k, v in (overrides or {}).items()}
        return load_config(cls, path, overrides)


#: m/s: the commanded walking speeds a walker takes (:meth:`Walker.set_speed`)
SPEED_RANGE = (0.3, 2.5)


def check_speed(v) -> float:
    """``v`` as a commanded walking speed (m/s), or a ValueError naming the range."""
    try:
        x = float(v)
    except (TypeError, ValueError):
        x = math.nan
    lo, hi = SPEED_RANGE
    if not (math.isfinite(x) and lo <= x <= hi):
        raise ValueError(f"speed: the commanded walking speed must be a number in [{lo}, {hi}] m/s, got {v!r}")
    return x
