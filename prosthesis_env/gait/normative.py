"""Approximate normative sagittal joint angles of adult walking at a self-selected speed, for plots.

Values (degrees, every 10 % of the gait cycle from heel strike) read off the standard normative
curves (Winter, *Biomechanics and Motor Control of Human Movement*; Perry, *Gait Analysis*): hip
flexion +, knee flexion +, ankle dorsiflexion +.  Only for visual comparison; no test depends on
them.
"""

import numpy as np

CYCLE = np.linspace(0.0, 100.0, 11)
HIP = np.array([30, 26, 18, 10, 2, -6, -8, 5, 22, 30, 30], float)
KNEE = np.array([5, 15, 18, 12, 6, 5, 35, 60, 55, 25, 5], float)
ANKLE = np.array([0, -5, 3, 7, 10, 8, -10, -15, -5, 0, 0], float)


def curve(name: str, percent):
    table = {"hip": HIP, "knee": KNEE, "ankle": ANKLE}[name]
    return np.interp(percent, CYCLE, table)
