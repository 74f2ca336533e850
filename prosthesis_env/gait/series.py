"""The per-physics-step time series of a walk as a CSV (``prosthesis walk --series FILE.csv``).

One row per physics step; the columns ``SERIES_COLUMNS`` come first, in this order (then
``EXTRA_COLUMNS``):

* ``t_s``: time (s);
* the ten coordinates ``x, y, pelvis, hip_r, pylon, knee_r, ankle_r, hip_l, knee_l, ankle_l``
  (m / rad; hip flexion +, knee flexion −, ankle dorsiflexion +; ``pylon`` is the prosthesis
  spring's length; r = prosthetic, l = sound side);
* ``grf_x_r, grf_y_r, grf_x_l, grf_y_l``: each foot's ground reaction force (N: the contact
  impulse of its vertices over the step / h; x forward, y up);
* ``stump_accel_axial_g``: the socket accelerometer along the pylon, 30 Hz-filtered (g,
  deceleration +), the signal the stump metrics use;
* ``tau_hip_r … tau_ankle_l``: the actuator / device torque applied at each joint (N·m, joint stops
  excluded);

then ``EXTRA_COLUMNS``: ``stump_accel_vertical_g``, ``socket_force_n``, ``com_x`` (the centre of
mass's x, m), ``stance_leg`` (0 prosthetic, 1 sound: the leg holding the trunk), and
``toe_clearance_r``, ``toe_clearance_l``: each foot's lowest point above the ground (m; the lower of
its heel and toe contact vertices — the sole is the straight segment between them, so no point of
it is lower —, the walker's ``clear_r`` / ``clear_l`` signals; negative while the compliant sole is
loaded, by its deflection).

:func:`read_series_csv` reads it back into the arrays :func:`~prosthesis_env.gait.cycle.gait_cycle`
takes, and :func:`cycle_from_csv` runs the cycle analysis on the file.
"""

from __future__ import annotations

import numpy as np

from ..atomic import atomic_write
from .cycle import CycleAnalysis, gait_cycle

G = 9.81
COORDINATES = ("x", "y", "pelvis", "hip_r", "pylon", "knee_r", "ankle_r", "hip_l", "knee_l", "ankle_l")
GRF = ("grf_x_r", "grf_y_r", "grf_x_l", "grf_y_l")
TORQUES = ("tau_hip_r", "tau_knee_r", "tau_ankle_r", "tau_hip_l", "tau_knee_l", "tau_ankle_l")
SERIES_COLUMNS = ("t_s",) + COORDINATES + GRF + ("stump_accel_axial_g",) + TORQUES
EXTRA_COLUMNS = ("stump_accel_vertical_g", "socket_force_n", "com_x", "stance_leg", "toe_clearance_r",
                 "toe_clearance_l")
#: signal name (Walker.signals) of each column, and the factor applied
_SOURCE = {"t_s": ("time", 1.0), "pylon": ("q_pylon", 1.0), "stump_accel_axial_g": ("acc_axial", 1.0 / G),
           "stump_accel_vertical_g": ("acc_vertical", 1.0 / G), "socket_force_n": ("socket_force", 1.0),
           "stance_leg": ("stance", 1.0), "toe_clearance_r": ("clear_r", 1.0), "toe_clearance_l": ("clear_l", 1.0)}


def series_table(signals: dict) -> tuple[tuple[str, ...], np.ndarray]:
    """(column names, array (n, columns)) of the walker's signals."""
    cols = SERIES_COLUMNS + EXTRA_COLUMNS
    data = np.empty((len(signals["time"]), len(cols)))
    for i, c in enumerate(cols):
        name, factor = _SOURCE.get(c, (c, 1.0))
        data[:, i] = np.asarray(signals[name], float) * factor
    return cols, data


def write_series_csv(signals: dict, path) -> int:
    """Write the series CSV atomically; returns the number of rows."""
    cols, data = series_table(signals)
    with atomic_write(path, "w") as fh:
        # 10 significant digits: the round trip reproduces the cycle figures to ~1e-9
        np.savetxt(fh, data, delimiter=",", header=",".join(cols), comments="", fmt="%.10g")
    return len(data)


def read_series_csv(path) -> dict:
    """The CSV's columns as arrays, keyed by column name, plus ``time`` (= ``t_s``)."""
    with open(path, encoding="utf-8") as fh:
        header = fh.readline().strip().split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    out = {c: data[:, i] for i, c in enumerate(header)}
    out["time"] = out["t_s"]
    return out


def cycle_from_csv(path, body_weight_n: float, t_start: float = 0.0, t_end: float | None = None, *,
                   mass_kg: float | None = None, torque_limits: dict | None = None) -> CycleAnalysis:
    """:func:`~prosthesis_env.gait.cycle.gait_cycle` of a ``--series`` CSV (``mass_kg``: the
    patient's, for the N·m/kg figures; ``torque_limits``: N·m/kg per joint, for the time at them)."""
    return gait_cycle(read_series_csv(path), body_weight_n, t_start=t_start, t_end=t_end, mass_kg=mass_kg,
                      torque_limits=torque_limits)
