"""The episode setup of ``ProsthesisWalk``: its config (:func:`_load_config`), the
domain-randomisation ranges (:func:`_randomize_ranges`, :data:`RANDOMIZE_KEYS`,
:data:`PATIENT_RANGES`) and the patient and device drawn at each reset (:func:`draw_episode`).
:mod:`~prosthesis_env.envs.walk_env` re-exports the public names."""

from __future__ import annotations

import os
from collections.abc import Mapping
from typing import Any

import numpy as np

from prosthesis_env.config import ConfigError, apply_overrides, check_range, load_yaml
from prosthesis_env.gait.walker import WalkConfig
from prosthesis_env.model.biped import FRICTION_RANGE, HEIGHT_RANGE_M, MASS_RANGE_KG
from prosthesis_env.resources import gait_config_path

from .checks import finite, value_range

#: Domain-randomisation keys: patient keys rebuild the walker, device keys only re-size the damper.
PATIENT_KEYS = {
    "mass_kg": "biped.patient.mass_kg",
    "height_m": "biped.patient.height_m",
    "friction": "biped.contact.mu",
}
#: The ranges the patient keys may take: the ones the walker holds (docs/walking.md, "Patient ranges")
PATIENT_RANGES = {"mass_kg": (MASS_RANGE_KG, "kg"), "height_m": (HEIGHT_RANGE_M, "m"), "friction": (FRICTION_RANGE, "")}
DEVICE_KEYS = ("beta_scale", "tau_s")
#: ``bmi`` (kg/m²) sets the mass from the height, mass = bmi · height², as the population of
#: transfemoral users is drawn (height and BMI: docs/walking.md, "The patient issue"); drawn after
#: the patient keys, so a range without it draws as before
BMI_KEY = "bmi"
RANDOMIZE_KEYS = tuple(PATIENT_KEYS) + (BMI_KEY,) + DEVICE_KEYS


def draw_episode(config: WalkConfig, randomize: Mapping[str, tuple[float, float]], options: Mapping[str, Any],
                 rng: np.random.Generator) -> tuple[WalkConfig, dict[str, float]]:
    """(the episode's WalkConfig, the drawn values by key) for a reset: each key of ``randomize``
    drawn uniformly from ``rng`` (in :data:`RANDOMIZE_KEYS` order), then the reset ``options``
    put over them (a patient key checked against :data:`PATIENT_RANGES`); the patient keys are
    applied to ``config``, the device keys are left to the damper."""
    options = dict(options or {})
    unknown = set(options) - set(RANDOMIZE_KEYS)
    if unknown:
        raise ValueError(f"reset options: unknown {sorted(unknown)} (known: {', '.join(RANDOMIZE_KEYS)})")
    draw = {key: float(rng.uniform(*randomize[key])) for key in RANDOMIZE_KEYS if key in randomize}
    for key, value in options.items():
        draw[key] = finite(key, value)
        if key in PATIENT_RANGES:
            (lo, hi), unit = PATIENT_RANGES[key]
            check_range(f"reset options: {key}", draw[key], lo, hi, unit)
    if BMI_KEY in draw:
        if "mass_kg" in options:
            raise ValueError("reset options: give mass_kg or bmi, not both (bmi sets the mass from the height)")
        h = draw.get("height_m", float(config.biped.patient.height_m))
        draw["mass_kg"] = draw[BMI_KEY] * h * h
        (lo, hi), unit = PATIENT_RANGES["mass_kg"]
        check_range(f"bmi {draw[BMI_KEY]:g} at {h:g} m: the mass", draw["mass_kg"], lo, hi, unit)
    patient = {PATIENT_KEYS[k]: v for k, v in draw.items() if k in PATIENT_KEYS}
    cfg = apply_overrides(config, patient) if patient else config
    return cfg, draw


def _load_config(config, gait: str = "default") -> tuple[WalkConfig, Mapping[str, Any]]:
    """(WalkConfig, randomize mapping from the config or {}) from None, a path, a mapping or a WalkConfig;
    None and a mapping start from the package gait ``gait`` (resources.GAITS; an unknown one is refused
    whatever the config, though a path or a WalkConfig does not use it)."""
    gait_path = gait_config_path(gait)
    if isinstance(config, WalkConfig):
        return config, {}
    if config is None or isinstance(config, Mapping):
        data = dict(config or {})
        randomize = data.pop("randomize", None) or {}
        return apply_overrides(WalkConfig.load(gait_path), data), randomize
    if isinstance(config, (str, os.PathLike)):
        data = load_yaml(config)
        randomize = data.pop("randomize", None) or {}
        return apply_overrides(WalkConfig(), data), randomize
    raise ConfigError(f"config: expected a YAML path, a mapping or a WalkConfig, got {type(config).__name__}")


def _randomize_ranges(spec) -> dict[str, tuple[float, float]]:
    if spec is None:
        return {}
    if not isinstance(spec, Mapping):
        raise ValueError(f"randomize: expected a mapping of key -> [low, high], got {spec!r}")
    out = {}
    for key, rng in spec.items():
        if key not in RANDOMIZE_KEYS:
            raise ValueError(f"randomize: unknown key {key!r} (known: {', '.join(RANDOMIZE_KEYS)})")
        lo, hi = value_range(f"randomize.{key}", rng, lower=0.0 if key != "beta_scale" else 1e-12)
        if key in PATIENT_RANGES:  # refused here, not at a reset deep in a training run
            (low, high), unit = PATIENT_RANGES[key]
            if lo < low or hi > high:
                raise ConfigError(f"randomize.{key}: [{lo:g}, {hi:g}] reaches outside [{low:g}, {high:g}]"
                                  f"{' ' + unit if unit else ''}, the range the walker holds (docs/walking.md, "
                                  "\"Patient ranges\")")
        out[key] = (lo, hi)
    if BMI_KEY in out and "mass_kg" in out:
        raise ValueError("randomize: give mass_kg or bmi, not both (bmi sets the mass from the height)")
    return out
