"""``ProsthesisTune-v0``: fitting the semi-active knee to one patient in a clinic visit
(docs/personalize.md)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, Optional

import gymnasium as gym
import numpy as np

from . import tune_task as task
from .checks import check_action, count, positive

__all__ = ["ProsthesisTuneEnv", "OBSERVATION_NAMES"]

#: (observation entry, scale, low, high) of the trial's figures: entry = figure / scale, clipped
_FIGURE_OBS = (
    ("stump_decel_g", 1.0, 0.0, 5.0),
    ("step_length_si", 1.0, -2.0, 2.0),
    ("step_time_si", 1.0, -2.0, 2.0),
    ("knee_swing_flexion_deg", 100.0, 0.0, 1.5),
    ("sound_loading_rate_bw_s", 100.0, 0.0, 1.0),
    ("fell", 1.0, 0.0, 1.0),
)
#: the figures' observation when the walk measured none (NaN): the worst value of the entry
_FIGURE_NAN = {"stump_decel_g": 5.0, "step_length_si": 2.0, "step_time_si": 2.0, "knee_swing_flexion_deg": 0.0,
               "sound_loading_rate_bw_s": 1.0, "fell": 1.0}
OBSERVATION_NAMES = tuple(f[0] for f in _FIGURE_OBS) + ("objective",)  # then the setting, then the patient


class ProsthesisTuneEnv(gym.Env):
    r"""
    ## Description

    The clinic visit: a prosthetist (the agent, or any tuner) fits the semi-active knee
    (``ProsthesisKnee-v0``'s MR-damper knee under the finite-state knee controller,
    :class:`~prosthesis_env.controllers.knee.FiniteStateKnee`) to one patient in ``visit_trials``
    trials.  Each episode is one patient drawn from the population (``tune_task.POPULATION``:
    height 1.50–2.00 m, BMI 18–35, friction μ 0.5–1.2); the tuner is told the mass and height, μ
    stays hidden.  Each step is one trial: the patient walks ``trial_seconds`` with the knee set by
    the action, and the observation is what a gait lab measures of that walk.  Every trial of a
    visit walks the same seeded start (the patient's trial walk seed,
    ``tune_task.walk_seeds``), so two settings are compared on the same walk;
    :meth:`heldout_trial` re-measures a setting on the patient's held-out walk seed.

    ## Action Space

    ``Box(-1, 1, (n,), float32)``: one entry per parameter of ``params`` (default all seven), in
    this order, −1 → min, +1 → max (outside [−1, 1] clipped, NaN or inf refused).  The ranges are
    the reference patient's (75 kg, 1.75 m) values; the controller fits the damping levels to the
    patient by (m/75)(H/1.75)^1.5 itself.  The default fit (``tune_task.DEFAULT_FIT``) is
    :meth:`default_action`.

    | Num | Parameter               | Min   | Max  | Default | Scale  | Unit      |
    |-----|-------------------------|-------|------|---------|--------|-----------|
    | 0   | stance_damping          | 7.5   | 60   | 30      | log    | N·m·s/rad |
    | 1   | swing_flexion_damping   | 0.375 | 6    | 1.5     | log    | N·m·s/rad |
    | 2   | swing_extension_damping | 0.375 | 6    | 1.5     | log    | N·m·s/rad |
    | 3   | terminal_damping        | 2     | 32   | 8       | log    | N·m·s/rad |
    | 4   | load_on                 | 0.1   | 0.5  | 0.25    | linear | BW        |
    | 5   | load_off                | 0.2   | 0.7  | 0.4     | linear | BW        |
    | 6   | terminal_angle          | 0.1   | 0.7  | 0.35    | linear | rad       |

    ## Observation Space

    ``Box(low, high, (7 + n + 3,), float32)``, the trial just walked (zeros after ``reset``):

    | Num       | Observation                                                         | Min | Max | Unit        |
    |-----------|---------------------------------------------------------------------|-----|-----|-------------|
    | 0         | stump deceleration at the prosthetic heel strike (0–200 ms peak)    | 0   | 5   | g           |
    | 1         | step-length symmetry index                                          | -2  | 2   | –           |
    | 2         | step-time symmetry index                                            | -2  | 2   | –           |
    | 3         | prosthetic knee peak swing flexion / 100                            | 0   | 1.5 | 100 deg     |
    | 4         | sound-side vertical loading rate / 100                              | 0   | 1   | 100 BW/s    |
    | 5         | fell (1) or walked the trial (0)                                    | 0   | 1   | –           |
    | 6         | the trial's objective / 10                                          | 0   | 2.4 | –           |
    | 7…7+n−1   | the trial's setting (the action as applied)                         | -1  | 1   | –           |
    | 7+n       | the patient's mass / 75 kg                                          | 0.5 | 2.7 | –           |
    | 8+n       | the patient's height / 1.75 m                                       | 0.8 | 1.3 | –           |
    | 9+n       | trials walked / ``visit_trials``                                    | 0   | 1   | –           |

    A figure the walk could not measure (no stride: an early fall) reads as its worst value.

    ## Rewards

    ``reward = −objective``, the clinical objective of ``tune_task`` (docs/personalize.md, "The
    objective"; the weights ``tune_task.OBJECTIVE_WEIGHTS`` are its only copy):

        objective = 1.0·decel_g + 2.0·|SI_step_length| + 2.0·|SI_step_time|
                    + 0.05·|knee_swing_deg − 60| + 0.02·sound_loading_rate_bw_s + 10·fell

    each term capped (``tune_task.TERM_CAPS``); ``info["reward_<term>"]`` holds each term's negative and
    they sum to the reward.

    ## Starting State

    ``reset(seed=s)`` draws the patient's seed from the ``patient_split`` range
    (``tune_task.PATIENT_SPLITS``: ``"test"`` 0–9999, the benchmark's held-out patients; ``"train"``
    from 10 000 on, the RL tuner's) with ``self.np_random``; ``options={"patient_seed": S}`` picks
    patient S instead (any int >= 0).  The patient and both walk seeds follow from its seed alone.

    ## Episode End

    A fall ends the trial, not the visit (``terminated`` is always False: the patient stands up and
    walks the next trial); the visit is truncated after ``visit_trials`` trials (this env counts
    them itself; the registration sets no step limit).  ``step`` after the end raises.

    ## Arguments

    | Argument        | Default | Meaning                                                               |
    |-----------------|---------|-----------------------------------------------------------------------|
    | params          | all 7   | the parameters the action sets, a subset of the table above, in order |
    | trial_seconds   | 20.0    | the length of one trial's walk (s); its figures are taken from 3 s on  |
    | visit_trials    | 20      | trials per visit                                                      |
    | patient_split   | "test"  | the patient seeds ``reset`` draws from: "test" or "train"             |
    | gait            | "v0"    | the patient's gait (``ProsthesisKnee-v0``'s)                          |

    ## Info

    ``figures`` (the trial's figures, raw: ``tune_task.FIGURES``), ``objective``, ``reward_*``, ``params``
    (the named values set), ``trial`` (1-based), ``walk_seed``; after ``reset`` and every step,
    ``patient`` ({seed, mass_kg, height_m}, μ left out: the tuner does not know it).

    ## Version History

    * v0: initial version, on today's semi-active knee and the v0 gait.
    """

    metadata = {"render_modes": []}
    env_name = "ProsthesisTune"

    def __init__(self, params: Optional[Sequence[str]] = None, trial_seconds: float = 20.0, visit_trials: int = 20,
                 patient_split: str = "test", gait: str = "v0", render_mode: Optional[str] = None):
        from prosthesis_env.resources import gait_config_path

        if render_mode is not None:
            raise ValueError(f"render_mode: {self.env_name} renders nothing (None only), got {render_mode!r}")
        self.render_mode = None
        self.space = task.ParamSpace(params)
        self.trial_seconds = positive("trial_seconds", trial_seconds)
        self.visit_trials = count("visit_trials", visit_trials)
        if patient_split not in task.PATIENT_SPLITS:
            raise ValueError(f"patient_split: choose one of {', '.join(task.PATIENT_SPLITS)}, got {patient_split!r}")
        self.patient_split = patient_split
        gait_config_path(gait)  # an unknown gait is refused here, not at the first trial
        self.gait = gait
        n = self.space.dim
        self.action_space = gym.spaces.Box(-1.0, 1.0, (n,), np.float32)
        low = [f[2] for f in _FIGURE_OBS] + [0.0] + [-1.0] * n + [0.5, 0.8, 0.0]
        high = [f[3] for f in _FIGURE_OBS] + [task.OBJECTIVE_MAX / 10.0] + [1.0] * n + [2.7, 1.3, 1.0]
        self.observation_space = gym.spaces.Box(np.array(low, np.float32), np.array(high, np.float32), dtype=np.float32)
        self.patient: Optional[task.Patient] = None
        self.trials = 0

    # ---- the visit ------------------------------------------------------------------------------

    def reset(self, *, seed: Optional[int] = None, options: Optional[Mapping[str, Any]] = None):
        super().reset(seed=seed)
        options = dict(options or {})
        unknown = set(options) - {"patient_seed"}
        if unknown:
            raise ValueError(f"reset options: unknown {sorted(unknown)} (known: patient_seed)")
        if "patient_seed" in options:
            ps = options["patient_seed"]
        else:
            ps = int(self.np_random.integers(*task.PATIENT_SPLITS[self.patient_split]))
        self.patient = task.patient(ps, self.gait)
        self.walk_seed, self.heldout_seed = task.walk_seeds(self.patient.seed)
        self.trials = 0
        zeros = {name: 0.0 for name in task.FIGURE_NAMES}
        return self._observation(zeros, 0.0, np.zeros(self.space.dim)), {"patient": self._patient_info()}

    def step(self, action):
        if self.patient is None:
            raise RuntimeError(f"{self.env_name}: call reset() before step()")
        if self.trials >= self.visit_trials:
            raise RuntimeError(f"{self.env_name}: the visit's {self.visit_trials} trials are walked; call reset()")
        x = check_action(action, self.action_space.shape, self.env_name, "params")
        figures = self.walk(x)
        terms = task.objective_terms(figures)
        obj = float(sum(terms.values()))
        self.trials += 1
        info = {"figures": figures, "objective": obj, **{f"reward_{k}": -v for k, v in terms.items()},
                "params": self.space.named(x), "trial": self.trials, "walk_seed": self.walk_seed,
                "patient": self._patient_info()}
        truncated = self.trials >= self.visit_trials
        return self._observation(figures, obj, x), -obj, False, truncated, info

    def walk(self, x, heldout: bool = False) -> dict[str, float]:
        """The figures of setting ``x`` (this env's action) on the patient's trial walk (or, with
        ``heldout``, its held-out walk), outside the visit's count."""
        if self.patient is None:
            raise RuntimeError(f"{self.env_name}: call reset() before a walk")
        return task.trial(self.patient, self.space.params(x), self.heldout_seed if heldout else self.walk_seed,
                          self.trial_seconds, self.gait)

    def heldout_trial(self, x) -> tuple[float, dict[str, float]]:
        """(objective, figures) of setting ``x`` on the patient's held-out walk seed: a fresh walk on
        which a tuner's chosen setting is confirmed."""
        figures = self.walk(x, heldout=True)
        return task.objective(figures), figures

    def default_action(self) -> np.ndarray:
        """The prosthetist's default fit (``tune_task.DEFAULT_FIT``) as this env's action, in float64:
        it sets the default fit's values exactly (a float32 rounds them by a few ulps)."""
        return self.space.action()

    # ---- helpers --------------------------------------------------------------------------------

    def _patient_info(self) -> dict:
        p = self.patient
        return {"seed": p.seed, "mass_kg": p.mass_kg, "height_m": p.height_m}

    def _observation(self, figures: Mapping[str, float], obj: float, x: np.ndarray) -> np.ndarray:
        vals = []
        for name, scale, _, _ in _FIGURE_OBS:
            v = figures[name]
            vals.append(_FIGURE_NAN[name] if not np.isfinite(v) else v / scale)
        p = self.patient
        vals += [obj / 10.0, *np.asarray(x, float), p.mass_kg / 75.0, p.height_m / 1.75, self.trials / self.visit_trials]
        obs = np.asarray(vals, dtype=np.float32)
        return np.clip(obs, self.observation_space.low, self.observation_space.high)
