"""The one model description: YAML, dotted overrides, validation that names the field."""

import math
import subprocess
import sys

import pytest

from prosthesis_env.config import ConfigError, parse_assignments
from prosthesis_env.model.biped import BipedConfig
from prosthesis_env.resources import config_path

DEFAULT_YAML = config_path("patient")


def test_default_yaml_equals_builtin_defaults():
    assert BipedConfig.load(DEFAULT_YAML).build().bodies == BipedConfig().build().bodies


def test_default_patient_numbers():
    cfg = BipedConfig()
    m = cfg.build()
    assert m.ndof == 10 and len(m.vertices) == 4
    assert cfg.spring_stiffness == pytest.approx(40 * 9.81 / (0.2 * 0.15))  # the paper's k
    assert cfg.spring_damping == pytest.approx(2 * math.sqrt(0.5) * math.sqrt(40 * cfg.spring_stiffness))
    pelvis = m.bodies[m.body_index("pelvis")]
    assert pelvis.mass == pytest.approx(0.678 * 75)
    thigh = m.bodies[m.body_index("thigh_l")]
    assert thigh.mass == pytest.approx(7.5)
    prosthesis = sum(m.bodies[m.body_index(n)].mass for n in ("prosthesis_link", "prosthetic_shank", "prosthetic_foot"))
    assert prosthesis < 0.5 * (0.0465 + 0.0145) * 75 + 2.0  # lighter than the lost segments


def test_overrides_change_the_patient():
    cfg = BipedConfig.load(overrides=parse_assignments(["patient.mass_kg=95", "patient.height_m=1.82"]))
    m = cfg.build()
    assert cfg.patient.mass_kg == 95 and m.meta["height_m"] == 1.82
    assert m.bodies[m.body_index("pelvis")].mass == pytest.approx(0.678 * 95)
    assert m.meta["spring_stiffness_n_m"] == pytest.approx(BipedConfig().spring_stiffness * 95 / 75)


@pytest.mark.parametrize(
    "override, field",
    [
        ({"patient.mass_kg": -5}, "patient.mass_kg"),
        ({"patient.mass": 80}, "patient.mass"),
        ({"prosthesis.rest_length_m": float("nan")}, "prosthesis.rest_length_m"),
        ({"prosthesis.damping_n_s_m": float("inf")}, "prosthesis.damping_n_s_m"),
        ({"contact.mu": "slippery"}, "contact.mu"),
        ({"patient.segments.foot_mass": 0}, "patient.segments.foot_mass"),
        ({"limits.knee_max": -3.0}, "limits.knee_min"),
        ({"nonsense": 1}, "nonsense"),
    ],
)
def test_bad_overrides_name_the_field(override, field):
    with pytest.raises(ConfigError, match=field.replace(".", r"\.")):
        BipedConfig.load(overrides=override)


def test_bad_yaml_files(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("patient:\n  mass_kg: 75\n  wings: 2\n")
    with pytest.raises(ConfigError, match=r"patient\.wings"):
        BipedConfig.load(bad)
    with pytest.raises(ConfigError, match="not found"):
        BipedConfig.load(tmp_path / "missing.yaml")
    broken = tmp_path / "broken.yaml"
    broken.write_text("patient: [1, 2\n")
    with pytest.raises(ConfigError, match="YAML"):
        BipedConfig.load(broken)
    with pytest.raises(ConfigError, match="key=value"):
        parse_assignments(["patient.mass_kg"])


def test_cli_reports_bad_override_with_field_name():
    r = subprocess.run([sys.executable, "-m", "prosthesis_env.cli", "stand", "--seconds", "0.01",
                        "--set", "patient.mass_kg=-3"], capture_output=True, text=True)
    assert r.returncode == 2
    assert "patient.mass_kg" in r.stderr


def test_import_is_light():
    code = ("import sys, prosthesis_env, prosthesis_env.model.biped, prosthesis_env.physics.lcp_backend;"
            "bad=[m for m in ('torch','stable_baselines3','pybullet') if m in sys.modules]; print(bad)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert r.stdout.strip() == "[]"


@pytest.mark.parametrize("key, ranged", [("patient.mass_kg", "MASS_RANGE_KG"), ("patient.height_m", "HEIGHT_RANGE_M"),
                                         ("contact.mu", "FRICTION_RANGE")])
def test_patient_ranges_are_the_documented_ones(key, ranged):
    """The config accepts exactly the ranges that hold (scripts/patient_ranges.py; docs/walking.md)."""
    from prosthesis_env.model import biped

    lo, hi = getattr(biped, ranged)
    for ok in (lo, hi):
        BipedConfig.load(overrides={key: ok})
    for bad in (lo * 0.98, hi * 1.02):
        with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
            BipedConfig.load(overrides={key: bad})
