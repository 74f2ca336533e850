"""The patient's motor noise: a band-limited random torque at each of its own joints.

People do not repeat a stride exactly (stride-time CV about 1.5–3 %, Hausdorff's gait-variability
literature); part of it is noise in the muscles' output.  With ``patient.motor_noise`` = σ > 0 each
patient joint (the residual hip, the sound hip, knee and ankle) gets an added torque, a first-order
low-pass (time constant :data:`NOISE_TAU_S`) of white noise whose standing deviation is σ·m·g·L
(m the body mass, L the leg length: the torque unit of dynamic similarity).  The noise is a
counter-based hash (splitmix64) of the walker's seed and the sub-step, so a walk is a function of
its seed, pickles and batches bit for bit, and σ = 0 leaves the walk as it is.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..model.biped import IDX

__all__ = ["NOISE_TAU_S", "NOISE_JOINTS", "noise_torques"]

#: s, the noise's low-pass time constant (a muscle's activation dynamics, tens of ms)
NOISE_TAU_S = 0.05
#: the model's coordinates of the patient's own joints (docs/model.md §2)
NOISE_JOINTS = tuple(IDX[name] for name in ("hip_r", "hip_l", "knee_l", "ankle_l"))

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)
_S30, _S27, _S31, _S11 = np.uint64(30), np.uint64(27), np.uint64(31), np.uint64(11)
_INV53 = 1.0 / 9007199254740992.0  # 2^-53


@njit(cache=True)
def _uniform(seed, counter):
    """A uniform in [0, 1) from (seed, counter): splitmix64's output function."""
    z = np.uint64(seed) + np.uint64(counter) * _GOLDEN
    z = (z ^ (z >> _S30)) * _M1
    z = (z ^ (z >> _S27)) * _M2
    z = z ^ (z >> _S31)
    return float(z >> _S11) * _INV53


@njit(cache=True)
def noise_torques(seed, step, sigma, h, state, tau):
    """Advance the joints' noise ``state`` (4,) one sub-step ``h`` (the walk's ``step``-th) and add
    it to ``tau`` at :data:`NOISE_JOINTS`; ``sigma``: the standing deviation (N·m)."""
    a = math.exp(-h / NOISE_TAU_S)
    b = sigma * math.sqrt(1.0 - a * a)
    for k in range(4):
        c = (step * 4 + k) * 2
        u1 = 1.0 - _uniform(seed, c)  # (0, 1]
        u2 = _uniform(seed, c + 1)
        z = math.sqrt(-2.0 * math.log(u1)) * math.cos(2.0 * math.pi * u2)
        state[k] = a * state[k] + b * z
        tau[NOISE_JOINTS[k]] += state[k]
