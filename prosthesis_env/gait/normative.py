"""Adult normative sagittal gait curves: joint angles over the cycle, vertical GRF over stance.

Joint angles (degrees; hip flexion +, knee flexion +, ankle dorsiflexion +) over the normalised
gait cycle, 0–100 % from heel strike to the next heel strike of the same foot, every 2 %, as the
mean and ±1 SD across subjects; the vertical ground reaction force over stance (0–100 % of stance,
body weights).  Adults walking at their natural cadence (about 1.3–1.4 m/s, ~105 steps/min), from

    Winter DA (2009). *Biomechanics and Motor Control of Human Movement*, 4th ed., Wiley — the
    sagittal joint angles and the vertical GRF of normal walking at natural cadence, the ensemble
    averages (mean ± 1 SD over 19 adults, every 2 % of the stride) of
    Winter DA (1991). *The Biomechanics and Motor Control of Human Gait: Normal, Elderly and
    Pathological*, 2nd ed., University of Waterloo Press, the natural-cadence tables of its
    appendix;

    Perry J, Burnfield JM (2010). *Gait Analysis: Normal and Pathological Function*, 2nd ed., SLACK:
    the event values of the sagittal hip, knee and ankle arcs and of the vertical GRF.

**How the numbers were entered.**  The tables' printed pages were not at hand here: the values
below are entered from knowledge of those publications at the curves' events — initial contact,
the loading-response peaks, mid-stance, the push-off, toe off near 60 %, the swing peaks — each
within the published ranges, and joined at every 2 % by a monotone piecewise-cubic (PCHIP)
interpolant, so they are *not* a digit-by-digit transcription of Winter's 2 % table, and the
tables' numbers and pages could not be checked here (docs/physics.md, "Normative data"): check the
values against the book before quoting a digit.  What they reproduce (the figures the cycle
analysis is compared on):

* knee: 4° at initial contact, a loading-response flexion to 18.5° at 14 % (+14.5° after
  contact), 5° at 38 % (mid/terminal stance), 37° at toe off (60 %), the swing peak 63° at 72 %;
* hip: 21° of flexion at initial contact, the peak extension −12° at 50 %, the peak flexion 25° at
  86 %, a range of 37°;
* ankle: 0° at initial contact, −5.5° at 8 % (heel rocker), 10° of dorsiflexion at 46 % (ankle
  rocker), −18.5° at 64 % (just after toe off), ~1° in swing;
* SD: hip 5–6°, knee 5–6.5° (largest in swing), ankle 3.5–6° (largest at push-off), Winter's
  orders at natural cadence;
* vGRF (body weights over stance): the first peak 1.12 BW at 26 % of stance, the valley 0.75 BW at
  52 %, the second peak 1.10 BW at 79 %, the loading rate (20–80 % of the first peak) ~10 BW/s at a
  0.65-s stance; its mean over stance is 0.832 BW, the impulse of steady walking with stance at
  60 % of the cycle (the two feet carry BW × T_stride, one stance half of it: BW / (2 × 0.60) =
  0.833 BW), so the shape is consistent with the cycle's timing.

Until 2026-12-24 the curves were Schwartz et al. (2008)'s (typically developing children) and the
vGRF Pataky et al. (2008)'s, rescaled from platform units; ``band`` / ``curve`` / ``grf_shape`` stay the
interface.
"""

from __future__ import annotations

import numpy as np

#: % of the gait cycle of the joint-angle tables
PERCENT = np.arange(0.0, 101.0, 2.0)
#: % of stance of the vertical GRF table
STANCE_PERCENT = np.arange(0.0, 101.0, 2.0)

#: (% of the cycle, degrees) at the curves' events (module docstring); the 2 % tables below are
#: their monotone cubic (PCHIP) interpolation
KEYPOINTS = {
    "hip": ((0, 21.0), (6, 20.0), (12, 17.0), (20, 10.0), (30, 1.0), (40, -6.5), (50, -12.0), (56, -9.5),
            (62, -2.0), (70, 10.5), (78, 20.0), (86, 25.0), (92, 24.5), (100, 21.0)),
    "knee": ((0, 4.0), (4, 9.0), (8, 14.5), (14, 18.5), (20, 16.0), (26, 11.0), (32, 7.0), (38, 5.0), (42, 5.5),
             (48, 10.5), (54, 21.0), (60, 37.0), (66, 54.0), (72, 63.0), (78, 58.0), (84, 42.0), (90, 22.0),
             (96, 7.0), (100, 4.0)),
    "ankle": ((0, 0.0), (4, -4.0), (8, -5.5), (14, -1.5), (20, 2.5), (30, 6.0), (40, 8.5), (46, 10.0), (50, 8.5),
              (54, 3.0), (58, -7.0), (62, -17.0), (64, -18.5), (68, -14.0), (74, -6.0), (80, -1.0), (86, 1.5),
              (92, 1.0), (100, 0.0)),
}
SD_KEYPOINTS = {
    "hip": ((0, 5.5), (50, 6.0), (70, 6.0), (86, 5.0), (100, 5.5)),
    "knee": ((0, 5.0), (14, 5.5), (40, 5.0), (60, 6.0), (72, 6.5), (90, 6.5), (100, 5.0)),
    "ankle": ((0, 4.0), (10, 3.5), (46, 3.5), (62, 6.0), (72, 5.0), (86, 3.5), (100, 4.0)),
}
#: (% of stance, body weights) of the vertical GRF at its events
VGRF_KEYPOINTS = ((0, 0.0), (4, 0.30), (8, 0.60), (12, 0.85), (17, 1.03), (22, 1.11), (26, 1.12), (32, 1.04),
                  (40, 0.88), (48, 0.76), (52, 0.75), (58, 0.79), (66, 0.93), (74, 1.06), (79, 1.10), (85, 1.01),
                  (90, 0.75), (95, 0.38), (100, 0.0))


def _pchip(points, at):
    from scipy.interpolate import PchipInterpolator

    x, y = np.array(points, float).T
    return np.round(PchipInterpolator(x, y)(at), 3)


HIP_MEAN, KNEE_MEAN, ANKLE_MEAN = (_pchip(KEYPOINTS[j], PERCENT) for j in ("hip", "knee", "ankle"))
HIP_SD, KNEE_SD, ANKLE_SD = (_pchip(SD_KEYPOINTS[j], PERCENT) for j in ("hip", "knee", "ankle"))
#: vertical GRF over stance, body weights (module docstring)
VGRF_BW = _pchip(VGRF_KEYPOINTS, STANCE_PERCENT)

JOINTS = ("hip", "knee", "ankle")
_TABLES = {"hip": (HIP_MEAN, HIP_SD), "knee": (KNEE_MEAN, KNEE_SD), "ankle": (ANKLE_MEAN, ANKLE_SD)}
#: the source, for figure legends
SOURCE = "adult, natural cadence (Winter 2009; Perry & Burnfield 2010)"


def band(name: str, percent):
    """(mean, sd) of joint ``name`` ("hip", "knee", "ankle"; degrees, flexion/dorsiflexion +) at
    ``percent`` of the gait cycle (linear interpolation between the 2 % samples)."""
    if name not in _TABLES:
        raise KeyError(f"normative: unknown joint {name!r} (known: {', '.join(JOINTS)})")
    mean, sd = _TABLES[name]
    return np.interp(percent, PERCENT, mean), np.interp(percent, PERCENT, sd)


def curve(name: str, percent):
    """The normative mean of joint ``name`` at ``percent`` of the gait cycle (degrees)."""
    return band(name, percent)[0]


def grf_shape(percent_stance):
    """The normative vertical GRF (body weights) at ``percent_stance`` of stance (0–100)."""
    return np.interp(percent_stance, STANCE_PERCENT, VGRF_BW)
