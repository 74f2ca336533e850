"""The clinic visit's task, in one place: which knee parameters a tuner sets and over which ranges, the
prosthetist's default fit, the patient population, the trial (one walk) and the clinical objective
(docs/personalize.md).  ``ProsthesisTune-v0`` (:mod:`~prosthesis_env.envs.tune_env`), the ask/tell
tuners and ``prosthesis personalize`` (:mod:`prosthesis_agents.personalize`) and its benchmark all
read it from here.

The device is the semi-active knee under the finite-state knee controller
(:class:`~prosthesis_env.controllers.knee.FiniteStateKnee`); its parameters are the reference
patient's (75 kg, 1.75 m) and the controller fits its damping levels to the patient itself
(``fit_to_patient``), so a setting means the same thing for every patient.  The default fit is
:class:`~prosthesis_env.controllers.knee.FiniteStateKneeParams`'s defaults, fitted that way.

Nothing heavy is imported at the top: a trial imports the walk (:func:`prosthesis_env.envs.walk_run.run_walk`)
when it runs.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass

import numpy as np

from prosthesis_env.controllers.knee import FiniteStateKneeParams

__all__ = ["KNEE_PARAMS", "PARAM_NAMES", "DEFAULT_FIT", "POPULATION", "PATIENT_SPLITS", "FIGURES",
           "OBJECTIVE_WEIGHTS", "KNEE_SWING_TARGET_DEG", "ParamSpace", "Patient", "patient", "walk_seeds",
           "trial", "objective", "objective_terms"]


@dataclass(frozen=True)
class KneeParam:
    """One tunable parameter of the fsm knee: the range the action's [-1, 1] spans, on a log scale
    (the damping levels: a factor matters, not a difference) or a linear one."""

    name: str
    low: float
    high: float
    log: bool
    unit: str

    def value(self, a: float) -> float:
        u = 0.5 * (float(np.clip(a, -1.0, 1.0)) + 1.0)
        if self.log:
            return float(math.exp(math.log(self.low) + u * (math.log(self.high) - math.log(self.low))))
        return float(self.low + u * (self.high - self.low))

    def action(self, value: float) -> float:
        v = float(value)
        if self.log:
            u = (math.log(v) - math.log(self.low)) / (math.log(self.high) - math.log(self.low))
        else:
            u = (v - self.low) / (self.high - self.low)
        return float(np.clip(2.0 * u - 1.0, -1.0, 1.0))


#: The tunable parameters (the reference patient's values; the damping levels are fitted to the
#: patient by the controller).  The damping ranges span ×1/4 … ×4 of the default fit (the stance
#: level ×1/4 … ×2: the damper saturates at 40 N·m·s/rad, and the default 30 is fitted up to ×2.3
#: for the heaviest patients); the thresholds span what a microprocessor knee's fitting software
#: offers around its defaults.
KNEE_PARAMS: dict[str, KneeParam] = {p.name: p for p in (
    KneeParam("stance_damping", 7.5, 60.0, True, "N·m·s/rad"),
    KneeParam("swing_flexion_damping", 0.375, 6.0, True, "N·m·s/rad"),
    KneeParam("swing_extension_damping", 0.375, 6.0, True, "N·m·s/rad"),
    KneeParam("terminal_damping", 2.0, 32.0, True, "N·m·s/rad"),
    KneeParam("load_on", 0.1, 0.5, False, "BW"),
    KneeParam("load_off", 0.2, 0.7, False, "BW"),
    KneeParam("terminal_angle", 0.1, 0.7, False, "rad"),
)}
PARAM_NAMES = tuple(KNEE_PARAMS)

#: The prosthetist's default fit: the fsm knee's own defaults (fitted to the patient by the controller).
DEFAULT_FIT = FiniteStateKneeParams()

#: The patient population (the walking envs' ``randomize`` keys, drawn by
#: :func:`prosthesis_env.envs.walk_setup.draw_episode`): height 1.50–2.00 m and BMI 18–35 kg/m² as
#: ``scripts/population.py`` draws transfemoral users, and the ground's friction μ 0.5–1.2.  The
#: tuner is told the mass and height; μ stays hidden.
POPULATION = {"height_m": (1.5, 2.0), "bmi": (18.0, 35.0), "friction": (0.5, 1.2)}

#: Patient seeds by split: ``"test"`` (the benchmark's held-out patients, ``prosthesis personalize
#: --patient-seed``) and ``"train"`` (the patients the RL tuner is trained on), disjoint.
PATIENT_SPLITS = {"test": (0, 10_000), "train": (10_000, 2**31 - 1)}

#: The trial's clinical figures, in the observation's order: (name, the walk's figure of
#: :func:`prosthesis_env.envs.walk_run.run_walk`, unit).
FIGURES = (
    ("stump_decel_g", "peak_stump_decel_g_mean", "g"),
    ("step_length_si", "step_length_si", "-"),
    ("step_time_si", "step_time_si", "-"),
    ("knee_swing_flexion_deg", "peak_knee_flexion_deg_r_mean", "deg"),
    ("sound_loading_rate_bw_s", "loading_rate_bw_s_l", "BW/s"),
    ("fell", "fell", "-"),
)
FIGURE_NAMES = tuple(f[0] for f in FIGURES)

#: The clinical objective's weights (lower is better; docs/personalize.md, "The objective"): each
#: term's weight makes a clinically noticeable change cost about 0.1 — 0.1 g of stump deceleration
#: at the prosthetic heel strike, 5 % of step-length or step-time asymmetry, 2° of the prosthetic
#: knee's swing flexion away from :data:`KNEE_SWING_TARGET_DEG`, 5 BW/s of the sound limb's loading
#: rate (Senatore et al. 2023's target) — and a fall costs 10, more than any setting that walks.
OBJECTIVE_WEIGHTS = {
    "stump_decel_g": 1.0,
    "step_length_si": 2.0,
    "step_time_si": 2.0,
    "knee_swing_flexion_deg": 0.05,
    "sound_loading_rate_bw_s": 0.02,
    "fell": 10.0,
}
#: deg: a person's peak swing knee flexion (gait/targets.py holds the prosthetic knee to 50–70°)
KNEE_SWING_TARGET_DEG = 60.0
#: Each term's largest value (a figure the walk could not measure, NaN, counts as this): the
#: objective stays bounded whatever the setting.
TERM_CAPS = {"stump_decel_g": 5.0, "step_length_si": 1.0, "step_time_si": 1.0, "knee_swing_flexion_deg": 60.0,
             "sound_loading_rate_bw_s": 100.0, "fell": 1.0}


def objective_terms(figures: Mapping[str, float]) -> dict[str, float]:
    """{name: weight · term} of the trial's ``figures`` (:data:`FIGURE_NAMES`): the stump deceleration
    (g), |step-length SI|, |step-time SI|, |knee swing flexion − 60°| (deg), the sound loading rate
    (BW/s), fell (0/1); each term capped at :data:`TERM_CAPS`, a NaN at its cap."""
    out = {}
    for name, w in OBJECTIVE_WEIGHTS.items():
        x = float(figures[name])
        if name in ("step_length_si", "step_time_si"):
            x = abs(x)
        elif name == "knee_swing_flexion_deg":
            x = abs(x - KNEE_SWING_TARGET_DEG)
        cap = TERM_CAPS[name]
        x = cap if not math.isfinite(x) else min(max(x, 0.0), cap)
        out[name] = w * x
    return out


def objective(figures: Mapping[str, float]) -> float:
    """The clinical objective of a trial (lower is better): the sum of :func:`objective_terms`."""
    return float(sum(objective_terms(figures).values()))


#: The objective's largest value (every term at its cap)
OBJECTIVE_MAX = float(sum(OBJECTIVE_WEIGHTS[k] * TERM_CAPS[k] for k in OBJECTIVE_WEIGHTS))


class ParamSpace:
    """The tuner's space: the named subset ``names`` of :data:`KNEE_PARAMS` as a vector in [-1, 1]
    (the others held at the default fit).  ``ValueError`` names an unknown or repeated parameter."""

    def __init__(self, names: Sequence[str] | None = None):
        if isinstance(names, str) or (names is not None and not len(names)):
            raise ValueError(f"params: expected a non-empty list of names from {', '.join(PARAM_NAMES)}, got {names!r}")
        names = PARAM_NAMES if names is None else tuple(names)
        unknown = [n for n in names if n not in KNEE_PARAMS]
        if unknown:
            raise ValueError(f"params: unknown {unknown} (known: {', '.join(PARAM_NAMES)})")
        if len(set(names)) != len(names):
            raise ValueError(f"params: each name once, got {list(names)}")
        self.names = names
        self.dim = len(names)

    def check(self, x) -> np.ndarray:
        """``x`` as a float64 vector of this space, clipped to [-1, 1]; ValueError on a wrong shape or
        a NaN/inf."""
        a = np.asarray(x, dtype=np.float64).reshape(-1) if np.ndim(x) else np.array([x], dtype=np.float64)
        if a.shape != (self.dim,):
            raise ValueError(f"setting: expected {self.dim} values ({', '.join(self.names)}), got shape {np.shape(x)}")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"setting: every value must be finite, got {a.tolist()}")
        return np.clip(a, -1.0, 1.0)

    def params(self, x) -> FiniteStateKneeParams:
        """The fsm knee's parameters of setting ``x``: the default fit with this space's names set."""
        a = self.check(x)
        values = asdict(DEFAULT_FIT)
        values.update({n: KNEE_PARAMS[n].value(v) for n, v in zip(self.names, a)})
        return FiniteStateKneeParams(**values)

    def named(self, x) -> dict[str, float]:
        """{name: value} of this space's parameters at setting ``x`` (units: :data:`KNEE_PARAMS`)."""
        p = self.params(x)
        return {n: float(getattr(p, n)) for n in self.names}

    def action(self, params: FiniteStateKneeParams | Mapping[str, float] = DEFAULT_FIT) -> np.ndarray:
        """The setting (in [-1, 1]) of ``params`` (default: the default fit), clipped to the ranges."""
        get = params.get if isinstance(params, Mapping) else lambda n: getattr(params, n)
        return np.array([KNEE_PARAMS[n].action(get(n)) for n in self.names], dtype=np.float64)


@dataclass(frozen=True)
class Patient:
    """One patient of the population: its seed, the drawn values, and the walk config's overrides."""

    seed: int
    mass_kg: float
    height_m: float
    friction: float
    overrides: dict


def _seed(name: str, value) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not 0 <= int(value) < 2**63:
        raise ValueError(f"{name}: expected an int in [0, 2**63), got {value!r}")
    return int(value)


def patient(seed, gait: str = "v0", population: Mapping[str, tuple[float, float]] = POPULATION) -> Patient:
    """Patient ``seed`` (an int >= 0) of ``population``, drawn as the walking envs draw theirs
    (:func:`~prosthesis_env.envs.walk_setup.draw_episode`) from ``numpy.random.default_rng(seed)``."""
    from .walk_setup import PATIENT_KEYS, _load_config, _randomize_ranges, draw_episode

    seed = _seed("patient seed", seed)
    cfg, _ = _load_config(None, gait)
    _, draw = draw_episode(cfg, _randomize_ranges(population), {}, np.random.default_rng(seed))
    P, C = cfg.biped.patient, cfg.biped.contact
    overrides = {PATIENT_KEYS[k]: v for k, v in draw.items() if k in PATIENT_KEYS}
    return Patient(seed, float(draw.get("mass_kg", P.mass_kg)), float(draw.get("height_m", P.height_m)),
                   float(draw.get("friction", C.mu)), overrides)


def walk_seeds(patient_seed) -> tuple[int, int]:
    """(the trial walk's seed, the held-out walk's seed) of patient ``patient_seed``: every trial of
    every tuner walks the first (fairness); a tuner's chosen setting is re-measured on the second."""
    s = _seed("patient seed", patient_seed)
    trial_seed, heldout_seed = (int(np.random.SeedSequence([s, k]).generate_state(1)[0]) for k in (1, 2))
    if trial_seed == heldout_seed:  # a 1-in-2**32 collision: the held-out walk must be a fresh one
        heldout_seed += 1
    return trial_seed, heldout_seed


#: The start perturbation of a seeded walk (``prosthesis walk --seed``'s)
WALK_NOISE = (0.05, 0.05)


def trial(pat: Patient, params: FiniteStateKneeParams, walk_seed: int, seconds: float = 20.0,
          gait: str = "v0") -> dict[str, float]:
    """Walk patient ``pat`` ``seconds`` on the semi-active knee under the fsm knee with ``params``,
    from the start perturbed by ``walk_seed``; {figure name: value} (:data:`FIGURES`; NaN where the
    walk measured none, ``fell`` 1.0 on a fall or a physics error)."""
    from prosthesis_env.resources import gait_config_path

    from .walk_run import run_walk

    m, *_ = run_walk(seconds, controller="fsm", overrides=pat.overrides, config=gait_config_path(gait),
                     controller_config={"fsm": asdict(params)}, seed=walk_seed, angle_noise=WALK_NOISE[0],
                     speed_noise=WALK_NOISE[1], prosthesis="semi_active")
    out = {}
    for name, key, _ in FIGURES:
        if name == "fell":
            out[name] = 1.0 if (m["fell"] or m["physics_error"]) else 0.0
        else:
            v = m.get(key)
            out[name] = float(v) if v is not None else float("nan")
    return out
