"""``ProsthesisWalk-v1``: set the MR damper of an above-knee prosthesis while the patient walks.

The env is here; its episode setup (config, randomisation, the reset's draw) is in
:mod:`~prosthesis_env.envs.walk_setup` and its gait-metrics infos and wrapper in
:mod:`~prosthesis_env.envs.walk_info`, whose public names this module re-exports."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any, Optional

import numpy as np
from gymnasium import spaces

from prosthesis_env.devices.mr_damper import MRDamperParams, action_to_value, value_to_action
from prosthesis_env.gait.controller import S_VCOM
from prosthesis_env.gait.metrics import STUMP_WINDOW_S
from prosthesis_env.gait.walk_kernel import SIG
from prosthesis_env.gait.walker import WalkConfig, Walker
from prosthesis_env.gait.walker_pybullet import check_walking_backend, make_walker
from prosthesis_env.physics.backend import available_backends

from .base import ProsthesisEnv
from .checks import count, finite, nonnegative, numpy_info, positive, value_range
from .walk_info import (
    GAIT_METRIC_KEYS,
    GaitMetricsAtEpisodeEnd,
    _copy_metrics,
    _empty_metrics,
    _walker_metrics,
    stump_window_mask,
)
from .walk_setup import (
    DEVICE_KEYS,
    PATIENT_KEYS,
    PATIENT_RANGES,
    RANDOMIZE_KEYS,
    _load_config,
    _randomize_ranges,
    draw_episode,
)
from .walk_step import OneWalker, row_info, walk_period
from .walk_symmetry import SI_CLIP, StepSymmetry
from .walk_terms import JOINTS, REWARD_KEYS, observation_into

__all__ = [
    "ProsthesisWalkEnv",
    "GaitMetricsAtEpisodeEnd",
    "ACTION_MODES",
    "OBSERVATION_NAMES",
    "RANDOMIZE_KEYS",
    "PATIENT_KEYS",
    "PATIENT_RANGES",
    "DEVICE_KEYS",
    "GAIT_METRIC_KEYS",
    "REWARD_KEYS",
    "stump_window_mask",
]

ACTION_MODES = ("damping", "stiffness", "both")

_PI = math.pi
#: The observation's entries, in order: (name, low, high) (units: the class docstring's table;
#: walk_terms.observation_into writes them)
OBSERVATION = (
    ("pelvis_pitch", -_PI, _PI), ("pelvis_pitch_rate", -50.0, 50.0), ("pelvis_vertical_velocity", -10.0, 10.0),
    ("pelvis_forward_velocity", -10.0, 10.0),
    *((f"q_{j}", 0.0, 1.0) if j == "pylon" else (f"q_{j}", -_PI, _PI) for j in JOINTS),
    *((f"v_{j}", -10.0, 10.0) if j == "pylon" else (f"v_{j}", -50.0, 50.0) for j in JOINTS),
    ("pylon_compression", -1.0, 1.0), ("pylon_compression_rate", -100.0, 100.0), ("stump_accel_axial_g", -50.0, 50.0),
    ("prosthetic_contact", 0.0, 1.0), ("sound_contact", 0.0, 1.0), ("prosthetic_stance", 0.0, 1.0),
    ("step_phase", 0.0, 5.0), ("beta", -3.0, 3.0), ("beta_command", -3.0, 3.0), ("k", -3.0, 3.0),
    ("k_command", -3.0, 3.0),
)
#: Names of the observation entries, in order (see the class docstring for units and bounds).
OBSERVATION_NAMES = tuple(name for name, _, _ in OBSERVATION)
#: The reference patient and device of ``observe_fitting``'s entries: the default patient (75 kg,
#: 1.75 m) and its design k and β (docs/model.md §3.4), so that each entry is 1 for that patient
FITTING_REFERENCE = {"patient_mass": 75.0, "patient_height": 1.75, "design_k": 13080.0, "design_beta": 1022.9}
#: ``observe_fitting``'s entries, appended last: (name, low, high), each a ratio to FITTING_REFERENCE
FITTING = (("patient_mass", 0.0, 4.0), ("patient_height", 0.0, 2.0), ("design_k", 0.0, 8.0),
           ("design_beta", 0.0, 8.0))

_G = 9.81
_COL = {name: i for i, name in enumerate(SIG)}
_DEFAULT_RECORD_S = 60.0
_SI_BOUNDS = (np.array([-SI_CLIP, -SI_CLIP], np.float32), np.array([SI_CLIP, SI_CLIP], np.float32))
_ONE_WALKER = OneWalker()


def _speed_range(speed) -> Optional[tuple[float, float]]:
    """The env argument ``speed``: None, a speed (m/s) or a range [lo, hi] drawn at each reset."""
    from prosthesis_env.gait.walker import check_speed

    if speed is None:
        return None
    if isinstance(speed, (list, tuple, np.ndarray)):
        if len(speed) != 2:
            raise ValueError(f"speed: a speed in m/s or a range [lo, hi], got {speed!r}")
        lo, hi = check_speed(speed[0]), check_speed(speed[1])
        if lo > hi:
            raise ValueError(f"speed: the range's low end exceeds its high end, got {speed!r}")
        return lo, hi
    v = check_speed(speed)
    return v, v


class ProsthesisWalkEnv(ProsthesisEnv):
    r"""
    ## Description

    The patient of Bravo & Rengifo (2014, §4; ``docs/model.md`` §2, §5) walks: a planar biped of 10
    coordinates (floating base, pelvis pitch, sound hip/knee/ankle, a residual-limb hip, the
    prosthesis spring–damper q2 along the thigh, prosthetic knee and ankle) on the in-house
    velocity–impulse LCP stepper at 1 ms (or on PyBullet, ``backend="pybullet"``: Backends,
    below), its feet on compliant heel pads, under its own gait
    controller — heel strike, loading response, double support, push-off, swing (docs/walking.md;
    :class:`~prosthesis_env.gait.walker.Walker`, all in one compiled loop; the patient's
    parameters come from the package's ``configs/gait/default.yaml``).  The agent is the
    prosthesis: every control period (10 ms) it commands the semi-active magnetorheological (MR)
    damper in the pylon, its damping β (and/or a variable stiffness k), to cushion each heel strike
    (the stump should not be decelerated hard: stump oedema, discomfort) while keeping the gait
    symmetric and the patient walking at the target speed.  The damper
    (:mod:`prosthesis_env.devices.mr_damper`) is bounded — β in [β_min, β_max] sized for the
    patient's design load by :meth:`MRDamperParams.for_load` — and follows its command through a
    first-order lag (τ = 15 ms), k through a rate limit, both advanced inside the physics sub-steps;
    it only dissipates (β ≥ 0).  The stump is measured like an accelerometer in the socket would
    be: a finite difference of the socket point's velocity at 1 kHz through a 30 Hz 2nd-order
    Butterworth low-pass, along the pylon (the walker's ``acc_axial`` signal).

    ## Action Space

    ``Box(-1, 1, (n,), float32)``; ``n = 1`` for ``action_mode="damping"`` (default) or
    ``"stiffness"``, ``n = 2`` for ``"both"``.  Each entry maps linearly, −1 → minimum, +1 →
    maximum (outside [−1, 1] is clipped; NaN or inf raises ``ValueError``):

    | Num | Action                                     | Control Min | Control Max | Maps to       | Unit  |
    |-----|--------------------------------------------|-------------|-------------|---------------|-------|
    | 0   | damping command β* (``damping``, ``both``) | -1          | 1           | β_min … β_max | N·s/m |
    | 0   | stiffness command k* (``stiffness``)       | -1          | 1           | k_min … k_max | N/m   |
    | 1   | stiffness command k* (``both``)            | -1          | 1           | k_min … k_max | N/m   |

    β_max = ``beta_max_factor`` (2.5) × the paper's §3.4 design β for the design load
    m1 = ``biped.design_load_kg`` (40 kg for the 75 kg default patient: β_d ≈ 1 023 N·s/m, so
    β ∈ [256, 2 557] and β_d is action ≈ −1/3), β_min = β_max / ``on_off_ratio`` (10);
    [k_min, k_max] = ``stiffness_range`` (0.5, 2) × the design k (13 080 N/m by default).  In
    ``"damping"`` mode k stays at the design value, in ``"stiffness"`` mode β does.

    ## Observation Space

    ``Box(low, high, (29,), float32)``: every entry is clipped to its bounds and is never NaN
    (after a physics failure the last valid observation is returned).  No absolute x position.

    | Num   | Observation                                                           | Min  | Max  | Unit  |
    |-------|-----------------------------------------------------------------------|------|------|-------|
    | 0     | pelvis pitch q0 (CCW +, forward lean −)                               | -π   | π    | rad   |
    | 1     | pelvis pitch rate                                                     | -50  | 50   | rad/s |
    | 2     | pelvis (hip frame) vertical velocity                                  | -10  | 10   | m/s   |
    | 3     | pelvis (hip frame) forward velocity                                   | -10  | 10   | m/s   |
    | 4     | hip_r angle (stump, flexion +)                                        | -π   | π    | rad   |
    | 5     | pylon q2: spring length, stump to prosthesis                          | 0    | 1    | m     |
    | 6     | knee_r angle (prosthetic, flexion −)                                  | -π   | π    | rad   |
    | 7     | ankle_r angle (prosthetic, dorsiflexion +)                            | -π   | π    | rad   |
    | 8     | hip_l angle (sound)                                                   | -π   | π    | rad   |
    | 9     | knee_l angle (sound)                                                  | -π   | π    | rad   |
    | 10    | ankle_l angle (sound)                                                 | -π   | π    | rad   |
    | 11–17 | velocities of entries 4–10, same order (pylon: m/s, ±10)              | -50  | 50   | rad/s |
    | 18    | pylon compression (l0 − q2) / l0                                      | -1   | 1    | –     |
    | 19    | compression rate −q2' / l0                                            | -100 | 100  | 1/s   |
    | 20    | stump acceleration along the pylon, filtered (stump deceleration +)   | -50  | 50   | g     |
    | 21    | prosthetic (right) foot in contact                                    | 0    | 1    | –     |
    | 22    | sound (left) foot in contact                                          | 0    | 1    | –     |
    | 23    | gait phase: the gait controller has the prosthetic leg in stance      | 0    | 1    | –     |
    | 24    | gait phase: time in the current step / nominal step time              | 0    | 5    | –     |
    | 25    | current β normalised to the device: 2 (β − β_min)/(β_max − β_min) − 1 | -3   | 3    | –     |
    | 26    | commanded β*, normalised the same way                                 | -3   | 3    | –     |
    | 27    | current k normalised over [k_min, k_max]                              | -3   | 3    | –     |
    | 28    | commanded k*, normalised the same way                                 | -3   | 3    | –     |

    With ``observe_symmetry=True`` (``(31,)``): 29, 30 the asymmetry term's step-length and
    step-time SI, as ``info["step_length_si"]`` / ``["step_time_si"]`` after the latest heel strike
    (0 before both sides have stepped; ±2).  The term rewards steps already taken, which the 29
    entries do not show; with them the reward is a function of what the agent observes.

    With ``observe_fitting=True`` four entries come last (after the SIs, or after a derived env's
    own): the patient's mass and height and the device's design k and β, what a prosthetist enters
    when fitting a microprocessor device, each as a ratio to the default patient's
    (``FITTING_REFERENCE``: 75 kg, 1.75 m, 13 080 N/m, 1 022.9 N·s/m; clipped to [0, 4], [0, 2],
    [0, 8], [0, 8]).  They are fixed for the episode; with ``randomize`` they tell a policy whom it
    is fitted to.

    ## Rewards

    Per control step, with N the physics sub-steps taken, ``a_f`` the filtered axial stump
    acceleration (g, deceleration +, the walker's ``acc_axial`` of each sub-step), ``w`` = 1 on a
    sub-step inside the prosthetic loading window — [HS, HS + ``deceleration_window_s``) after the
    most recent prosthetic heel strike (default 0.2 s: ``STUMP_WINDOW_S`` of
    :mod:`prosthesis_env.gait.metrics`, the window of ``peak_stump_decel_g_mean``; heel strikes are
    the walker's prosthetic touchdowns, as in ``since_prosthetic_hs_s`` of
    :meth:`~prosthesis_env.gait.walker.Walker.observation`) — and 0 elsewhere
    (``deceleration_window_s=None``: ``w`` = 1 on every sub-step, the whole stride), v̄ the mean
    forward speed of the centre of mass over the period and
    ``x⁺ = max(x, 0)``:

        reward = reward_alive + reward_speed + reward_deceleration + reward_asymmetry
                 + reward_impedance_rate + reward_failure

    - ``reward_alive = alive_weight`` (0 on the step that falls or fails);
    - ``reward_speed = -speed_weight · (v̄ - target_speed)²``;
    - ``reward_deceleration = -deceleration_weight · (1/N) Σ w · (a_f - comfort_decel_g)⁺²``: the
      stump is penalised while the prosthesis takes the weight, not for the sound foot's landing
      passing through the pelvis half a stride later.  A policy can lower the window's peak by
      moving the load later in the stride; ``deceleration_window_s=None`` penalises every sub-step
      (the quick start's and the headline's reward, ``configs/envs/quickstart.yaml``);
    - ``reward_asymmetry = -(asymmetry_weight · |SI_length| + asymmetry_time_weight · |SI_time|)``
      (``asymmetry_time_weight`` None: ``asymmetry_weight``) on a step in which a
      heel strike of either foot is detected (debounced like the gait metrics,
      :func:`~prosthesis_env.gait.metrics.clean_events`), else 0; the symmetry indices
      SI = (X_R − X_L) / (0.5 (X_R + X_L)) use the means of the last ``asymmetry_steps`` (2)
      steps of each side (step length: heel-strike x minus the other foot's previous one; step
      time likewise; more steps: an SI nearer the trial's, the gait lab's measure, but a penalty
      that lags the steps that made it), each
      clipped to |SI| ≤ 2; no penalty until both sides have a step (a contact in the first 50 ms is
      the stance foot standing at reset, not a heel strike);
    - ``reward_impedance_rate = -impedance_rate_weight · mean_i (a_i - a_prev,i)²`` on the
      (clipped) actions, ``a_prev`` at reset: the action of the design impedance;
    - ``reward_failure = -failure_penalty`` on a fall or a physics failure, else 0.

    Each term is in ``info`` under its name; their sum is the reward.  Defaults: alive 1.0,
    speed 1.0 per (m/s)², deceleration 1.0 per g² above 1.5 g, asymmetry 5.0 per unit of SI,
    impedance rate 0.1, failure 50.

    ## Starting State

    The walker's :meth:`~prosthesis_env.gait.walker.Walker.initial_state`: sound (left) foot in
    mid-stance on the ground, prosthetic leg in early swing, the body moving at
    ``config.start_speed``; every joint angle gets uniform noise of ±``reset_angle_noise`` rad and
    the speed ±``reset_speed_noise`` (a fraction), drawn from ``self.np_random``.  The damper
    starts at the design impedance (k_d, β_d clipped to the device range).  With ``randomize``
    ranges, each reset first draws the patient (mass, height, friction: the walker is rebuilt only
    when the patient changes) and the device (β range scale, lag) uniformly, in a fixed order;
    ``reset(options={key: value})`` fixes any of those keys for the episode.

    ## Episode End

    ### Termination
    - the patient falls (pelvis below ``fall_height_fraction`` of the leg length or the trunk
      pitched more than 1 rad): ``info["fell"] = True``;
    - the physics fails (:class:`~prosthesis_env.physics.backend.PhysicsError`):
      ``info["physics_error"]`` holds the message (else ``None``); ``step`` never raises it.

    ### Truncation
    ``step`` returns ``truncated=False``; the registration's ``TimeLimit`` of 2000 steps (20 s at
    the default control period) truncates.

    ### After the end
    After ``terminated`` or ``truncated`` (or a ``reset`` that raised) the caller must ``reset``:
    ``step`` raises :class:`~prosthesis_env.envs.episode.ResetNeeded` ("episode has ended; call
    reset()"; a ``RuntimeError`` and Gymnasium's ``ResetNeeded``), the same in every env of the
    package (docs/robustness.md, "Episode end").  Vector envs reset on their own.

    ### Gait metrics
    ``info["gait_metrics"]`` holds :func:`~prosthesis_env.gait.metrics.gait_metrics` of the
    episode so far (from ``metrics_warmup_s``), always with the keys ``GAIT_METRIC_KEYS``
    (``distance_m``, ``speed_m_s``, ``peak_stump_decel_g_mean``, ``step_length_si``,
    ``step_time_si``) plus ``seconds`` and ``fell``; a value not defined (yet), e.g. an SI before
    both sides have stepped, is ``None`` (gait_metrics' NaN).  It is recomputed (a few
    ms) every ``metrics_every`` steps, on termination and on the registration's last step (2000,
    where ``gymnasium.make``'s ``TimeLimit`` truncates), so the last ``info`` of an episode made
    that way carries the final figures; under a ``max_episode_steps`` of your own, wrap the env in
    :class:`GaitMetricsAtEpisodeEnd` for that (the registration cannot add it: Gymnasium refuses a
    vector entry point beside ``additional_wrappers``, docs/vector.md).  In between it is the last
    computed dict (``info["gait_metrics_time_s"]`` says when).  :meth:`gait_metrics` computes it on
    demand (use it with the bare class and a time limit of your own).  The record buffer holds
    ``record_seconds`` of signals (default: max(60 s, the registered time limit + 1 s)); beyond it
    the metrics cover the first ``record_seconds``.

    ### Info
    Every step: the ``reward_*`` terms; ``fell``, ``physics_error``; ``time_s``; ``speed_m_s``
    (v̄) and ``target_speed_m_s``; ``stump_decel_g`` (peak a_f of the period); the device now and
    commanded: ``beta_n_s_m``, ``k_n_m``, ``beta_command_n_s_m``, ``k_command_n_m``;
    ``heel_strike`` ("prosthetic", "sound" or None) and the last ``step_length_si``,
    ``step_time_si`` (None before both sides have stepped); ``gait_metrics`` and
    ``gait_metrics_time_s``.  ``reset`` returns the patient (mass, height, design load), the
    device ranges and lag, the speed target and the randomised draws (``randomized_<key>``, one
    per ``randomize`` key).  Numbers are numpy scalars (``np.float64``, ``np.bool_``; the ranges
    float64 arrays), as in Gymnasium's MuJoCo envs, so torchrl's default info reader reads them
    (name the numeric keys: undefined values are None, messages str, metrics a dict; or wrap the
    env in :class:`~prosthesis_env.envs.numeric_info.NumericInfo`, every value a number).

    ## Arguments

    ``gymnasium.make("prosthesis_env:ProsthesisWalk-v1", **kwargs)``.  The registration's kwargs
    (``prosthesis_env.WALK_TASK``) are the README's task and override the defaults below under
    ``gymnasium.make`` / ``make_vec``: ``action_mode="both"``, ``deceleration_weight=20``,
    ``comfort_decel_g=0.5``, ``deceleration_window_s=None``, ``asymmetry_weight=40``,
    ``failure_penalty=100``.  The table's defaults are the class's (``ProsthesisWalkEnv()``):

    | Parameter               | Type                | Default       | Description |
    |-------------------------|---------------------|---------------|-------------|
    | `action_mode`           | str                 | `"damping"`   | `"damping"` (β), `"stiffness"` (k), `"both"` |
    | `config`                | str, dict, WalkConfig | `None`      | walk config (below) |
    | `gait`                  | str                 | `"default"`   | the package gait a None or mapping `config` starts from (below) |
    | `backend`               | str                 | `"lcp"`       | `"lcp"` (in-house, compiled loop) or `"pybullet"` (Backends, below) |
    | `target_speed`          | float or None       | `None`        | m/s, the reward's; None: the commanded speed |
    | `speed`                 | float, [lo, hi], None | `None`      | m/s commanded to the patient's gait (a range: drawn uniformly at each reset, after the patient); None: the config's `gait.v_target` |
    | `alive_weight`          | float               | `1.0`         | per step |
    | `speed_weight`          | float               | `1.0`         | per (m/s)² |
    | `deceleration_weight`   | float               | `1.0`         | per g² |
    | `comfort_decel_g`       | float               | `1.5`         | g, penalised above this |
    | `deceleration_window_s` | float or None       | `0.2`         | s after a prosthetic heel strike in which it is penalised; None: every sub-step |
    | `asymmetry_weight`      | float               | `5.0`         | per unit of \|SI_length\| (and of \|SI_time\| unless `asymmetry_time_weight`), at each heel strike |
    | `asymmetry_steps`       | int                 | `2`           | steps of each side in the term's SI (and ``info``'s) |
    | `asymmetry_time_weight` | float or None       | `None`        | per unit of \|SI_time\|; None: `asymmetry_weight` |
    | `observe_symmetry`      | bool                | `False`       | append the two SIs to the observation (Observation Space) |
    | `observe_fitting`       | bool                | `False`       | append the patient's mass and height and the design k, β (Observation Space) |
    | `impedance_rate_weight` | float               | `0.1`         | per unit² of action change |
    | `failure_penalty`       | float               | `50.0`        | once, on a fall or physics failure |
    | `stiffness_range`       | (float, float)      | `(0.5, 2.0)`  | k_min, k_max as factors of the design k |
    | `beta_max_factor`       | float               | `2.5`         | β_max / design β |
    | `on_off_ratio`          | float               | `10.0`        | β_max / β_min (> 1) |
    | `damper_tau_s`          | float               | `0.015`       | s, MR damper lag (0: none) |
    | `k_rate_limit`          | float or None       | `None`        | N/m/s, k rate limit; None: instant |
    | `reset_angle_noise`     | float               | `0.01`        | rad, initial joint-angle noise |
    | `reset_speed_noise`     | float               | `0.02`        | fraction, initial speed noise |
    | `randomize`             | dict or None        | `None` (off)  | uniform ranges (below) |
    | `metrics_every`         | int                 | `500`         | steps between metric refreshes |
    | `metrics_warmup_s`      | float               | `0.05`        | s, start of the metrics window |
    | `record_seconds`        | float or None       | `None`        | s of signals kept (Gait metrics) |
    | `render_mode`           | str or None         | `None`        | `"rgb_array"` or `"human"` |
    | `render_width`          | int                 | `400`         | frame width, pixels |
    | `render_height`         | int                 | `300`         | frame height, pixels |

    ``config``: a YAML path (built-in defaults, then the file: ``WalkConfig.load(path)``), a
    mapping of :class:`~prosthesis_env.gait.walker.WalkConfig` fields (nested or dotted, e.g.
    ``{"gait": {"v_target": 1.0}}`` or ``{"biped.patient.mass_kg": 90}``, applied on top of the
    default), or a ``WalkConfig``; None: the package's ``configs/gait/default.yaml`` (the tuned
    gait, :func:`prosthesis_env.resources.default_walk_config_path`).  ``gait`` names the package gait
    that None and a mapping start from (``prosthesis_env.resources.GAITS``): ``"default"`` (``-v1``)
    or ``"v0"``, the earlier gait ``ProsthesisWalk-v0`` keeps (Version History); a path or a
    ``WalkConfig`` is a whole config and ignores it.  A top-level ``randomize:`` mapping in it is taken as the
    ``randomize`` argument (the argument wins).

    ``randomize``: ``{key: [low, high]}`` drawn uniformly at each reset; patient keys
    ``mass_kg``, ``height_m``, ``friction`` (ground μ) rebuild the walker (and re-size the damper
    for the new design load), device keys ``beta_scale`` (factor on β_min and β_max) and
    ``tau_s`` (lag, s) do not.  Off by default.  Patient ranges must lie inside the ones the walker
    holds, ``PATIENT_RANGES`` (mass [40, 200] kg, height [1.5, 2.2] m, μ [0.5, 1.2]; docs/walking.md,
    "Patient ranges"): a range reaching outside is refused here, at construction, naming its key.
    ``bmi`` (kg/m², in place of ``mass_kg``) draws the body-mass index and sets the mass to
    bmi · height² of the episode's height, as the population of transfemoral users is drawn
    (``{"height_m": [1.5, 2.0], "bmi": [18, 35], "friction": [0.5, 1.2]}``); the mass it gives is
    held to the walker's range at each reset, and ``info["randomized_mass_kg"]`` reports it.

    ### Backends
    ``backend="lcp"`` (default): the walker runs in the in-house compiled loop.
    ``backend="pybullet"`` (extra ``prosthesis_env[pybullet]``; without it the constructor raises
    ImportError naming it; any other name is a ValueError): the same model description, gait
    controller, MR damper and socket accelerometer, with Bullet stepping the physics
    (:func:`~prosthesis_env.gait.walker_pybullet.make_walker`,
    :class:`~prosthesis_env.gait.walker_pybullet.PyBulletWalker`: a Python loop of sub-steps).
    Everything above holds on both: the spaces, the reward and its terms, every ``randomize`` key
    (a new patient builds a new Bullet world from its model), ``info`` and the gait metrics, falls
    and physics errors, ``rgb_array`` frames, seeding (the same seed gives the same trajectory)
    and pickling mid-episode (a new Bullet world is built and restored on load; the copy
    continues bit for bit), so Gymnasium's and SB3's env checkers pass and ``AsyncVectorEnv`` /
    ``SubprocVecEnv`` (env factories) run it.  The two backends' trajectories differ (two contact
    solvers; how much: docs/walking.md, "On PyBullet"), and pybullet is many times slower.  Each
    pybullet env holds one DIRECT
    Bullet client; :meth:`close` disconnects it.  The batched vector env
    (``vectorization_mode="vector_entry_point"``) is lcp only: it refuses ``backend="pybullet"``
    (use ``vectorization_mode="sync"`` or ``"async"``).

    ## Version History

    * v1: the re-tuned gait (``configs/gait/default.yaml``; docs/walking.md): the sound ankle
      released in pre-swing plantarflexes to toe-off, the step times symmetric, a late swing
      commits to its placement (``gait.place_commit``).  The task, the spaces and the reward are
      v0's; the walk is not, so v0's results do not carry over.
    * v0: kept on its gait, frozen (``configs/gait/v0.yaml``, ``gait="v0"``), so that the results
      measured on it reproduce; ``gymnasium`` warns that it is out of date.  Initial version (walking biped on the LCP stepper with its gait controller; MR damper
      β and/or k with lag and rate limit; rewards for speed, stump deceleration, asymmetry).
      The deceleration term counts only the 0–200 ms prosthetic loading window (it counted every
      sub-step before); ``gait_metrics``' ``peak_stump_decel_g_mean`` is that window's peak.
      ``backend="pybullet"`` (it raised NotImplementedError before).
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 100}
    env_name = "ProsthesisWalk"
    #: the action modes of this env; those with two entries (envs/knee_env.py adds its own)
    ACTION_MODES = ACTION_MODES
    TWO_ACTION_MODES = ("both",)

    def __init__(
        self,
        action_mode: str = "damping",
        config: Any = None,
        gait: str = "default",
        backend: str = "lcp",
        target_speed: Optional[float] = None,
        speed: Any = None,
        alive_weight: float = 1.0,
        speed_weight: float = 1.0,
        deceleration_weight: float = 1.0,
        comfort_decel_g: float = 1.5,
        deceleration_window_s: Optional[float] = STUMP_WINDOW_S,
        asymmetry_weight: float = 5.0,
        asymmetry_steps: int = 2,
        asymmetry_time_weight: Optional[float] = None,
        observe_symmetry: bool = False,
        observe_fitting: bool = False,
        impedance_rate_weight: float = 0.1,
        failure_penalty: float = 50.0,
        stiffness_range: tuple[float, float] = (0.5, 2.0),
        beta_max_factor: float = 2.5,
        on_off_ratio: float = 10.0,
        damper_tau_s: float = 0.015,
        k_rate_limit: Optional[float] = None,
        reset_angle_noise: float = 0.01,
        reset_speed_noise: float = 0.02,
        randomize: Optional[Mapping[str, Any]] = None,
        metrics_every: int = 500,
        metrics_warmup_s: float = 0.05,
        record_seconds: Optional[float] = None,
        render_mode: Optional[str] = None,
        render_width: int = 400,
        render_height: int = 300,
    ):
        if action_mode not in self.ACTION_MODES:
            raise ValueError(f"action_mode: choose one of {self.ACTION_MODES}, got {action_mode!r}")
        if not isinstance(backend, str) or backend not in available_backends():
            raise ValueError(f"backend: unknown {backend!r}; choose one of {sorted(available_backends())}")
        check_walking_backend(backend)  # ImportError naming the extra when pybullet is missing
        self._init_render(render_mode)
        self.action_mode = action_mode
        self.backend = backend
        self.gait = gait
        self.config, cfg_randomize = _load_config(config, gait)
        self.target_speed = None if target_speed is None else finite("target_speed", target_speed)
        self.speed = _speed_range(speed)
        self.alive_weight = finite("alive_weight", alive_weight)
        self.speed_weight = nonnegative("speed_weight", speed_weight)
        self.deceleration_weight = nonnegative("deceleration_weight", deceleration_weight)
        self.comfort_decel_g = finite("comfort_decel_g", comfort_decel_g)
        self.deceleration_window_s = (None if deceleration_window_s is None
                                      else positive("deceleration_window_s", deceleration_window_s))
        self.asymmetry_weight = nonnegative("asymmetry_weight", asymmetry_weight)
        self.asymmetry_steps = count("asymmetry_steps", asymmetry_steps)
        # None: asymmetry_weight, read at each step (so a changed asymmetry_weight moves both)
        self.asymmetry_time_weight = (None if asymmetry_time_weight is None
                                      else nonnegative("asymmetry_time_weight", asymmetry_time_weight))
        if not isinstance(observe_symmetry, (bool, np.bool_)):
            raise ValueError(f"observe_symmetry: expected True or False, got {observe_symmetry!r}")
        self.observe_symmetry = bool(observe_symmetry)
        if not isinstance(observe_fitting, (bool, np.bool_)):
            raise ValueError(f"observe_fitting: expected True or False, got {observe_fitting!r}")
        self.observe_fitting = bool(observe_fitting)
        self.impedance_rate_weight = nonnegative("impedance_rate_weight", impedance_rate_weight)
        self.failure_penalty = nonnegative("failure_penalty", failure_penalty)
        self.stiffness_range = value_range("stiffness_range", stiffness_range, lower=0.0, distinct=True)
        self.beta_max_factor = positive("beta_max_factor", beta_max_factor)
        self.on_off_ratio = positive("on_off_ratio", on_off_ratio)
        if self.on_off_ratio <= 1.0:
            raise ValueError(f"on_off_ratio: must be > 1, got {on_off_ratio!r}")
        self.damper_tau_s = nonnegative("damper_tau_s", damper_tau_s)
        self.k_rate_limit = None if k_rate_limit is None else positive("k_rate_limit", k_rate_limit)
        self.reset_angle_noise = nonnegative("reset_angle_noise", reset_angle_noise)
        self.reset_speed_noise = nonnegative("reset_speed_noise", reset_speed_noise)
        self.randomize = _randomize_ranges(randomize if randomize is not None else cfg_randomize)
        self.metrics_every = count("metrics_every", metrics_every)
        self.metrics_warmup_s = nonnegative("metrics_warmup_s", metrics_warmup_s)
        self.record_seconds = None if record_seconds is None else positive("record_seconds", record_seconds)
        self.render_width, self.render_height = int(render_width), int(render_height)
        self.control_period_s = float(self.config.control_dt)

        n_act = 2 if action_mode in self.TWO_ACTION_MODES else 1
        self.action_space = spaces.Box(-1.0, 1.0, shape=(n_act,), dtype=np.float32)
        self._obs_low = np.array([lo for _, lo, _ in OBSERVATION], dtype=np.float32)
        self._obs_high = np.array([hi for _, _, hi in OBSERVATION], dtype=np.float32)
        low, high = self._obs_low, self._obs_high
        if self.observe_symmetry:
            low, high = np.append(low, _SI_BOUNDS[0]), np.append(high, _SI_BOUNDS[1])
        self.observation_space = self._space_with_fitting(low, high)

        # episode state (set by reset)
        self._walker: Optional[Walker] = None
        self._episode_config: Optional[WalkConfig] = None
        self._damper: Optional[MRDamperParams] = None
        self._episode_draw: dict[str, float] = {}
        self._k_range = (0.0, 1.0)
        self._k_hold = self._beta_hold = 0.0
        self._k_cmd = self._beta_cmd = 0.0
        self._v_target = 0.0
        self._step_time = 1.0
        self._prev_action = np.zeros(n_act)
        self._last_obs = np.zeros(self.observation_space.shape, dtype=np.float32)
        self._steps = 0
        self._time_limit: Optional[int] = None
        self._symmetry = StepSymmetry()
        self._fitting = np.zeros(len(FITTING) if self.observe_fitting else 0, np.float32)
        self._metrics: dict[str, Any] = {}
        self._metrics_time = None
        self._walker_record_s: Optional[float] = None
        self._canvas = None

    # ---- gymnasium API -------------------------------------------------------------------------

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        self._reset_begins()
        super().reset(seed=seed)
        cfg, draw = draw_episode(self.config, self.randomize, options, self.np_random)
        record_s = self._record_seconds()
        w = self._walker
        if w is None or w.closed or w.config != cfg or self._walker_record_s != record_s:
            if w is not None:
                w.close()
            w = make_walker(cfg, self.backend, record=True, max_seconds=record_s)
            self._walker_record_s = record_s
        self._walker = w
        self._episode_config = cfg
        self._episode_draw = draw
        b = cfg.biped
        dp = MRDamperParams.for_load(
            b.design_load_kg, b.prosthesis.rest_length_m, b.gravity,
            beta_max_factor=self.beta_max_factor, on_off_ratio=self.on_off_ratio,
            tau_s=draw.get("tau_s", self.damper_tau_s),
            k_min=self.stiffness_range[0] * w.k_design, k_max=self.stiffness_range[1] * w.k_design,
            k_rate_limit=self.k_rate_limit,
        )
        if "beta_scale" in draw:
            s = positive("beta_scale", draw["beta_scale"])
            dp = dataclasses.replace(dp, beta_min=s * dp.beta_min, beta_max=s * dp.beta_max)
        self._damper = dp
        self._k_range = (dp.k_min, dp.k_max)
        self._k_hold = float(w.k_design)
        self._beta_hold = float(min(max(w.beta_design, dp.beta_min), dp.beta_max))
        self._k_cmd, self._beta_cmd = self._k_hold, self._beta_hold
        if self.observe_fitting:  # what a prosthetist enters at fitting: the patient and the design
            ref = FITTING_REFERENCE
            self._fitting = np.clip(np.array(
                [b.patient.mass_kg / ref["patient_mass"], b.patient.height_m / ref["patient_height"],
                 w.k_design / ref["design_k"], w.beta_design / ref["design_beta"]], np.float32),
                [lo for _, lo, _ in FITTING], [hi for _, _, hi in FITTING]).astype(np.float32)
        self._v_target = float(cfg.gait.v_target if self.target_speed is None else self.target_speed)
        self._step_time = float(cfg.gait.step_time)

        w.reset(rng=self.np_random, angle_noise=self.reset_angle_noise, speed_noise=self.reset_speed_noise)
        if self.speed is not None:  # the commanded speed, drawn after everything else (None: no draw)
            lo, hi = self.speed
            v = lo if lo == hi else float(self.np_random.uniform(lo, hi))
            w.set_speed(v)
            if self.target_speed is None:
                self._v_target = v
        w.start_device(self._k_hold, self._beta_hold)  # the first command is lagged like every other
        self._prev_action = self._action_of_commands()
        self._steps = 0
        self._time_limit = self.registered_time_limit()
        self._symmetry.reset(w.n_events)
        self._metrics = _empty_metrics()
        self._metrics_time = None
        obs = self._observation()
        self._last_obs = obs.copy()
        info = {
            "patient_mass_kg": float(b.patient.mass_kg),
            "patient_height_m": float(b.patient.height_m),
            "design_load_kg": float(b.design_load_kg),
            "beta_range_n_s_m": (float(dp.beta_min), float(dp.beta_max)),
            "k_range_n_m": (float(dp.k_min), float(dp.k_max)),
            "damper_tau_s": float(dp.tau_s),
            "target_speed_m_s": self._v_target,
            **{f"randomized_{key}": value for key, value in draw.items()},
        }
        if self.render_mode == "human":
            self.render()
        self._reset_done()
        return obs, numpy_info(info)

    def step(self, action):
        self._step_allowed()
        a = self._check_action(action)
        # the walk's period over one row (envs/walk_step.py), as the batched env runs it over N
        obs = np.zeros((1, *self.observation_space.shape), np.float32)
        res = walk_period([self], [0], a[None], _ONE_WALKER, obs)
        terminated = bool(res.terminated[0])
        info = row_info(res, 0, _copy_metrics(self._metrics))
        if self.render_mode == "human":
            self.render()
        self._step_done(terminated)
        return obs[0], float(res.rewards[0]), terminated, False, info

    def close(self):
        """Close the viewer and release the walker's backend (PyBullet's client; nothing on lcp).
        Gait metrics and frames stay readable; a later :meth:`reset` builds a new walker where
        the old one was released."""
        super().close()
        if self._walker is not None:
            self._walker.close()

    # ---- public helpers ------------------------------------------------------------------------

    @property
    def walker(self) -> Optional[Walker]:
        """The walking patient of the current episode (None before the first reset)."""
        return self._walker

    @property
    def damper_params(self) -> Optional[MRDamperParams]:
        """The MR damper of the current episode (bounds, lag, k range)."""
        return self._damper

    @property
    def dt(self) -> float:
        """s, the control period (one ``step``): the walker's ``control_dt``."""
        return self.control_period_s

    @property
    def k_design(self) -> float:
        """N/m, the prosthesis spring's design stiffness for the current patient (§3.4)."""
        return float((self._episode_config or self.config).biped.spring_stiffness)

    @property
    def beta_design(self) -> float:
        """N·s/m, the paper's design damping for the current patient (§3.4)."""
        return float((self._episode_config or self.config).biped.spring_damping)

    def controller_observation(self) -> dict:
        """The named sensors a classical prosthesis controller reads
        (:meth:`~prosthesis_env.gait.walker.Walker.observation`)."""
        if self._walker is None:
            raise RuntimeError(f"{self.env_name}: call reset() before controller_observation()")
        return self._walker.observation()

    def impedance_to_action(self, k: float, beta: float) -> np.ndarray:
        """The action (float32, clipped to [-1, 1]) that commands stiffness ``k`` (N/m) and damping
        ``beta`` (N·s/m) in this env's action mode (the other one is ignored where it is held)."""
        if self._damper is None:
            raise RuntimeError(f"{self.env_name}: call reset() before impedance_to_action()")
        if self.action_mode == "damping":
            a = [self._norm_beta(float(beta))]
        elif self.action_mode == "stiffness":
            a = [self._norm_k(float(k))]
        else:
            a = [self._norm_beta(float(beta)), self._norm_k(float(k))]
        return np.clip(np.array(a, dtype=np.float32), -1.0, 1.0)

    def gait_metrics(self) -> dict:
        """:func:`~prosthesis_env.gait.metrics.gait_metrics` of the episode so far, computed now."""
        if self._walker is None:
            return _empty_metrics()
        self._refresh_metrics()
        return _copy_metrics(self._metrics)

    # ---- internals -----------------------------------------------------------------------------

    def _record_seconds(self) -> float:
        if self.record_seconds is not None:
            return self.record_seconds
        limit = self.registered_time_limit()
        return max(_DEFAULT_RECORD_S, float(limit or 0) * self.control_period_s + 1.0)

    def _set_commands(self, a: np.ndarray) -> None:
        """The device commands β*, k* of the (checked) action ``a``."""
        dp = self._damper
        if self.action_mode == "damping":
            self._beta_cmd = action_to_value(float(a[0]), dp.beta_min, dp.beta_max)
            self._k_cmd = self._k_hold
        elif self.action_mode == "stiffness":
            self._k_cmd = action_to_value(float(a[0]), dp.k_min, dp.k_max)
            self._beta_cmd = self._beta_hold
        else:
            self._beta_cmd = action_to_value(float(a[0]), dp.beta_min, dp.beta_max)
            self._k_cmd = action_to_value(float(a[1]), dp.k_min, dp.k_max)

    # the hooks of a derived env (envs/knee_env.py); the batched vector env (envs/walk_vector.py)
    # calls them per env around its one compiled call, as ``step`` does, so the two agree

    def _walker_commands(self) -> dict:
        """Further commands of the period for ``Walker.step`` / ``Walker.begin_period`` (the
        semi-active knee's: knee_env.py)."""
        return {}

    def set_asymmetry_weights(self, length: float, time: Optional[float] = None) -> None:
        """The asymmetry term's weights from the next step on: ``asymmetry_weight`` = ``length``,
        ``asymmetry_time_weight`` = ``time`` (None: ``length``).  A constrained learner's Lagrange
        multipliers (agents/constraint.py) set them through ``VecEnv.env_method``, which reaches the
        env under its wrappers (an attribute set on a wrapper would not)."""
        self.asymmetry_weight = nonnegative("asymmetry_weight", length)
        self.asymmetry_time_weight = None if time is None else nonnegative("asymmetry_time_weight", time)

    def _space_with_fitting(self, low: np.ndarray, high: np.ndarray) -> spaces.Box:
        """The observation space of the entries ``low``/``high``, with ``observe_fitting``'s last."""
        if self.observe_fitting:
            low = np.append(low, [lo for _, lo, _ in FITTING])
            high = np.append(high, [hi for _, _, hi in FITTING])
        return spaces.Box(low.astype(np.float32), high.astype(np.float32), dtype=np.float32)

    def observation_tail(self) -> Optional[np.ndarray]:
        """Every entry after the walk's 29 (the derived env's or the SIs, then the fitting's), read
        after the period; None: none.  The single and the batched step both append it."""
        extra = self._observation_extra()
        if not self.observe_fitting:
            return extra
        return self._fitting.copy() if extra is None else np.concatenate([extra, self._fitting])

    def _observation_extra(self) -> Optional[np.ndarray]:
        """The entries after the 29 of the walk's observation (float32, clipped), read after the
        period (``_steps`` counted); None: none.  The walk's: the two SIs with ``observe_symmetry``."""
        if not self.observe_symmetry:
            return None
        si = [0.0 if x is None else x for x in self._symmetry.si]
        return np.clip(np.array(si, dtype=np.float32), _SI_BOUNDS[0], _SI_BOUNDS[1])

    def _step_extra(self) -> tuple[float, dict]:
        """(reward, infos) a derived env adds to the step's, of the period just stepped (after the
        walker's period, its observation and gait metrics; called once per step, also after a fall
        or a physics error; the same info keys every step, numpy scalars); the walk's: (0.0, {}) —
        nothing is added."""
        return 0.0, {}

    def _norm_beta(self, beta: float) -> float:
        lo, hi = self._damper.beta_min, self._damper.beta_max
        return value_to_action(beta, lo, hi)

    def _norm_k(self, k: float) -> float:
        lo, hi = self._k_range
        return value_to_action(k, lo, hi)

    def _action_of_commands(self) -> np.ndarray:
        if self.action_mode == "damping":
            a = [self._norm_beta(self._beta_cmd)]
        elif self.action_mode == "stiffness":
            a = [self._norm_k(self._k_cmd)]
        else:
            a = [self._norm_beta(self._beta_cmd), self._norm_k(self._k_cmd)]
        return np.clip(np.array(a, dtype=np.float64), -1.0, 1.0)

    def _device_now(self):
        w = self._walker
        if w.device_started:
            return w.device_state
        return self._k_cmd, self._beta_cmd

    def _observation(self) -> np.ndarray:
        w = self._walker
        sig = w.last_signals if self._steps > 0 else None
        acc = sig[-1, _COL["acc_axial"]] / _G if sig is not None and len(sig) else 0.0
        k_now, b_now = self._device_now()
        obs = np.empty(len(OBSERVATION_NAMES), dtype=np.float32)
        observation_into(obs, w.sim.q, w.sim.v, w.cs, w.rest, acc, self._step_time, self._device_ranges(),
                         np.array([b_now, self._beta_cmd, k_now, self._k_cmd]), self._obs_low, self._obs_high)
        extra = self.observation_tail()
        return obs if extra is None else np.concatenate([obs, extra])

    def _device_ranges(self) -> np.ndarray:
        """β_min, β_max, k_min, k_max of the episode's device (the observation's normalisation)."""
        return np.array([self._damper.beta_min, self._damper.beta_max, *self._k_range], dtype=np.float64)

    def _decel_window(self) -> float:
        """The deceleration term's window (s) for :func:`~.walk_terms.period_terms`; inf: every sub-step."""
        return np.inf if self.deceleration_window_s is None else self.deceleration_window_s

    def _asymmetry(self, si) -> float:
        """The asymmetry term's penalty (before its sign) for the SIs ``si`` = (length, time)."""
        if self.asymmetry_time_weight is None:  # one weight: the sum's arithmetic as it always was
            return self.asymmetry_weight * (abs(si[0]) + abs(si[1]))
        return self.asymmetry_weight * abs(si[0]) + self.asymmetry_time_weight * abs(si[1])

    def _refresh_metrics(self) -> None:
        w = self._walker
        cfg = self._episode_config
        self._metrics = _walker_metrics(w, cfg.biped.patient.mass_kg, self.metrics_warmup_s)
        self._metrics_time = float(w.time)

    def _frame(self) -> np.ndarray:
        w = self._walker
        if w is None:
            raise RuntimeError(f"{self.env_name}: call reset() before render()")
        from .render import Canvas, HudState, draw_walker_frame

        if self._canvas is None or self._canvas.image.shape[:2] != (self.render_height, self.render_width):
            self._canvas = Canvas(self.render_width, self.render_height)
        sim = w.sim  # the kinematic model (on pybullet too: it carries Bullet's state)
        pn, pt = w.contact_impulses  # the walking loop's last sub-step impulses (N·s)
        forces = np.column_stack([pt, pn]) / w.h
        k_now, b_now = self._device_now()
        last = self._last_obs
        hud = HudState(
            time_s=float(w.time), speed_m_s=float(w.cs[S_VCOM]) if np.isfinite(w.cs[S_VCOM]) else 0.0,
            beta=float(last[25]), beta_command=float(last[26]), beta_n_s_m=float(b_now),
            k=float(last[27]), k_command=float(last[28]), k_n_m=float(k_now),
            stump_accel_g=float(last[20]), fell=bool(w.fell),
            extra=[f"STANCE {'PROSTH' if last[23] > 0.5 else 'SOUND'}"],
        )
        ground_row = 0.9 * self.render_height
        pixels_per_m = 0.78 * ground_row / max(self._episode_config.biped.patient.height_m, 1.0)
        img = draw_walker_frame(self._canvas, w.model, sim.body_poses(), sim.vertex_positions(), forces, hud,
                                pixels_per_m=pixels_per_m, ground_row=ground_row)
        return img.copy()

    # ---- pickling: the walker pickles itself (its config and state arrays; the model and the
    # backend, a new Bullet world on pybullet, are rebuilt on load: Walker.__getstate__)

    def __getstate__(self):
        state = self.__dict__.copy()
        state["_viewer"] = None
        state["_canvas"] = None
        return state
