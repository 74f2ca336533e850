"""The gait a person walks, as bands a walk's figures are held to (docs/walking.md, "Targets").

Each target names a figure of ``prosthesis walk --json`` (:func:`prosthesis_env.commands.walk.run_walk`:
the per-stride gait metrics and the gait-cycle figures), the band it must lie in and the kinds of
prosthesis it applies to.  The bands are adults' walking at about 1.2 m/s (Winter 2009; Perry &
Burnfield 2010; a person's single-support valley of 0.6–0.85 BW, a mechanical cost of transport of
about 0.05, Collins et al. 2005) with the margins of the project's patient issue; the semi-active
prosthesis is held to a transfemoral user's (its asymmetry is reported, not bounded).
:func:`check` says which a walk meets; ``scripts/population.py`` counts them over patients.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["Target", "TARGETS", "check", "misses"]

_ALL = ("ideal", "powered", "semi_active")
_POWERED = ("ideal", "powered")


@dataclass(frozen=True)
class Target:
    name: str          # what is held, in words
    figure: str        # the figure's key (a callable of the figures for a derived one)
    lo: float = -math.inf
    hi: float = math.inf
    kinds: tuple = _ALL

    def value(self, m: dict):
        v = _DERIVED[self.figure](m) if self.figure in _DERIVED else m.get(self.figure)
        return None if v is None or (isinstance(v, float) and math.isnan(v)) else v


def _share_of_stance(m, ms_key, stance_key):
    t, st = m.get(ms_key), m.get(stance_key)
    return None if t is None or not st else 100.0 * (t / 1000.0) / st


def _max_of(m, keys):
    vals = [m.get(k) for k in keys if m.get(k) is not None]
    return max(vals) if vals else None


def _min_of(m, keys):
    vals = [m.get(k) for k in keys if m.get(k) is not None]
    return min(vals) if vals else None


# the patient's own joints (the residual hip and the sound leg's; r prosthetic side, l sound)
_PATIENT = (("hip", "r"), ("hip", "l"), ("knee", "l"), ("ankle", "l"))
_DERIVED = {
    "no_fall": lambda m: 0.0 if m.get("fell") or m.get("physics_error") else 1.0,
    "first_peak_stance_pct_l": lambda m: _share_of_stance(m, "grf_time_to_first_peak_ms_l", "stance_time_l_s"),
    "stance_r_minus_l_pct": lambda m: (None if m.get("stance_pct_r") is None or m.get("stance_pct_l") is None
                                       else m["stance_pct_r"] - m["stance_pct_l"]),
    "loading_rate_max_bw_s": lambda m: _max_of(m, ("loading_rate_bw_s_r", "loading_rate_bw_s_l")),
    "early_unloading_max_pct": lambda m: _max_of(m, ("early_unloading_pct_r", "early_unloading_pct_l")),
    "swing_ground_contact_max_pct": lambda m: _max_of(m, ("swing_ground_contact_pct_r", "swing_ground_contact_pct_l")),
    "min_toe_clearance_min_m": lambda m: _min_of(m, ("min_toe_clearance_m_r", "min_toe_clearance_m_l")),
    "abs_step_length_si_pct": lambda m: None if m.get("step_length_si") is None else 100 * abs(m["step_length_si"]),
    "abs_step_time_si_pct": lambda m: None if m.get("step_time_si") is None else 100 * abs(m["step_time_si"]),
    "at_torque_limit_max_pct": lambda m: _max_of(m, [f"at_torque_limit_{j}_pct_{s}" for j, s in _PATIENT]),
    "torque_change_5ms_max_nm_per_kg": lambda m: _max_of(
        m, [f"max_torque_change_5ms_{j}_nm_per_kg_{s}" for j, s in _PATIENT]),
    "stump_peak_in_window_pct": lambda m: (None if m.get("stump_peak_in_window_fraction") is None
                                           else 100 * m["stump_peak_in_window_fraction"]),
}

#: the targets (figures from 3 s on of a walk at 1.2 m/s; docs/walking.md, "Targets")
TARGETS = (
    Target("no fall", "no_fall", 1.0, 1.0),
    Target("total vGRF never below 0.6 BW", "min_total_vgrf_bw", 0.6),
    Target("one loading per stance (no foot unloads below 0.5 BW before 60 % of stance)",
           "early_unloading_max_pct", hi=0.0),
    Target("double support 14-26 %", "double_support_pct", 14.0, 26.0),
    Target("sound stance 58-68 %", "stance_pct_l", 58.0, 68.0),
    Target("prosthetic stance no longer than sound", "stance_r_minus_l_pct", hi=0.0),
    Target("sound vGRF first peak 1.0-1.35 BW", "grf_first_peak_bw_l", 1.0, 1.35),
    Target("sound first peak at 15-30 % of stance", "first_peak_stance_pct_l", 15.0, 30.0),
    Target("sound vGRF valley 0.6-0.9 BW", "grf_valley_bw_l", 0.6, 0.9),
    Target("sound vGRF second peak 1.0-1.35 BW", "grf_second_peak_bw_l", 1.0, 1.35),
    Target("loading rate <= 20 BW/s both sides", "loading_rate_max_bw_s", hi=20.0),
    Target("sound knee <= 10 deg at contact", "knee_at_contact_deg_l", hi=10.0),
    Target("sound knee flexes 8-20 deg after contact", "knee_loading_flexion_deg_l", 8.0, 20.0),
    Target("sound knee swing peak 55-68 deg", "knee_peak_flexion_deg_l", 55.0, 68.0),
    Target("sound hip range 35-50 deg", "rom_hip_deg_l", 35.0, 50.0),
    Target("sound ankle at toe-off <= -10 deg", "ankle_toe_off_deg_l", hi=-10.0),
    Target("sound hip r >= 0.9", "corr_hip_l", 0.9),
    Target("sound knee r >= 0.9", "corr_knee_l", 0.9),
    Target("sound ankle r >= 0.7", "corr_ankle_l", 0.7),
    Target("prosthetic knee swing peak 50-70 deg", "knee_peak_flexion_deg_r", 50.0, 70.0, ("semi_active",)),
    Target("no foot touches the ground in swing (either side)", "swing_ground_contact_max_pct", hi=0.0),
    Target("toe clearance >= 1 cm in mid-swing (either side)", "min_toe_clearance_min_m", 0.01),
    Target("stump peak in the 0-200 ms window in >= 90 % of strides", "stump_peak_in_window_pct", 90.0,
           kinds=("semi_active",)),
    Target("mechanical cost of transport <= 0.10", "mech_cot_patient", hi=0.10),
    Target("no patient joint > 1 % of the time at its torque limit", "at_torque_limit_max_pct", hi=1.0),
    Target("no patient torque change > 0.5 N·m/kg within 5 ms", "torque_change_5ms_max_nm_per_kg", hi=0.5),
    Target("step-length SI within ±5 %", "abs_step_length_si_pct", hi=5.0, kinds=_POWERED),
    Target("step-time SI within ±5 %", "abs_step_time_si_pct", hi=5.0, kinds=_POWERED),
)


def check(m: dict, kind: str) -> list[tuple[Target, object, bool]]:
    """(target, measured value, met) for each target that applies to ``kind``; a figure the walk
    could not measure (None) is not met."""
    out = []
    for t in TARGETS:
        if kind not in t.kinds:
            continue
        v = t.value(m)
        out.append((t, v, v is not None and t.lo <= v <= t.hi))
    return out


def misses(m: dict, kind: str) -> list[str]:
    """The names of the targets a walk misses, with what it measured."""
    return [f"{t.name}: {v if v is None else round(v, 3)}" for t, v, ok in check(m, kind) if not ok]
