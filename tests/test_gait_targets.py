"""The gait targets (gait/targets.py) and the population script that counts them."""

import math
import subprocess
import sys
from pathlib import Path

from prosthesis_env.gait.targets import TARGETS, check, misses

ROOT = Path(__file__).resolve().parents[1]
PERSON = {  # a walk as a person's: inside every band
    "fell": False, "physics_error": None, "min_total_vgrf_bw": 0.7, "early_unloading_pct_r": 0.0,
    "early_unloading_pct_l": 0.0, "double_support_pct": 20.0, "stance_pct_l": 62.0, "stance_pct_r": 60.0,
    "grf_first_peak_bw_l": 1.15, "grf_time_to_first_peak_ms_l": 130.0, "stance_time_l_s": 0.65,
    "grf_valley_bw_l": 0.75, "grf_second_peak_bw_l": 1.1, "loading_rate_bw_s_r": 12.0, "loading_rate_bw_s_l": 14.0,
    "knee_at_contact_deg_l": 4.0, "knee_loading_flexion_deg_l": 14.0, "knee_peak_flexion_deg_l": 62.0,
    "rom_hip_deg_l": 42.0, "ankle_toe_off_deg_l": -15.0, "corr_hip_l": 0.97, "corr_knee_l": 0.95,
    "corr_ankle_l": 0.8, "knee_peak_flexion_deg_r": 60.0, "swing_ground_contact_pct_r": 0.0,
    "swing_ground_contact_pct_l": 0.0, "min_toe_clearance_m_r": 0.02, "min_toe_clearance_m_l": 0.015,
    "stump_peak_in_window_fraction": 0.95, "mech_cot_patient": 0.06,
    **{f"at_torque_limit_{j}_pct_{s}": 0.0 for j in ("hip", "knee", "ankle") for s in "rl"},
    **{f"max_torque_change_5ms_{j}_nm_per_kg_{s}": 0.2 for j in ("hip", "knee", "ankle") for s in "rl"},
    "step_length_si": 0.02, "step_time_si": -0.03,
}


def test_a_persons_walk_meets_every_target_of_each_kind():
    for kind in ("ideal", "powered", "semi_active"):
        assert misses(PERSON, kind) == [], kind
    assert len(check(PERSON, "semi_active")) == len(TARGETS) - 2  # the SIs are reported, not bounded
    assert len(check(PERSON, "ideal")) == len(TARGETS) - 2  # the prosthetic knee's swing is the gait's own


def test_a_foot_that_drags_in_swing_misses_on_either_side():
    drag = {**PERSON, "swing_ground_contact_pct_l": 100.0, "min_toe_clearance_m_l": -0.0002}
    got = misses(drag, "ideal")
    assert "no foot touches the ground in swing (either side): 100.0" in got
    assert "toe clearance >= 1 cm in mid-swing (either side): -0.0" in got


def test_each_miss_is_named_with_its_value():
    hop = {**PERSON, "min_total_vgrf_bw": 0.11, "step_length_si": -0.3, "fell": True}
    got = misses(hop, "ideal")
    assert any(m.startswith("no fall") for m in got)
    assert "total vGRF never below 0.6 BW: 0.11" in got
    assert "step-length SI within ±5 %: 30.0" in got
    assert "step-length SI within ±5 %: 30.0" not in misses(hop, "semi_active")
    # a figure the walk could not measure is a miss, not a pass
    assert any(m.startswith("sound knee r") for m in misses({**PERSON, "corr_knee_l": math.nan}, "ideal"))
    assert any(m.startswith("sound knee r") for m in misses({k: v for k, v in PERSON.items() if k != "corr_knee_l"},
                                                            "ideal"))


def test_the_population_script_counts_the_targets():
    out = subprocess.run([sys.executable, str(ROOT / "scripts" / "population.py"), "--patients", "2", "--seconds",
                          "4"], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert "2 patients, 4 s on ideal" in out.stdout
    assert "no fall  2/2" in out.stdout
    assert "seconds walked: median 4.00, mean 4.00 (4.0 4.0)" in out.stdout
    assert out.stdout.count("kg / ") == 5  # the four corners and the default patient
