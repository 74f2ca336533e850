"""The prosthesis device as the walking loop carries it: one state row, named slots.

The pylon's MR spring–damper (β follows its command through the damper's first-order lag, k moves
toward its command at a bounded rate: :func:`~prosthesis_env.devices.mr_damper.damper_step`) and,
on a semi-active prosthesis, the MR knee damper (the same lag, its own time constant).  The
walker loads a control period's commands with :func:`load_period`; the compiled loop advances
the device one physics sub-step with :func:`device_substep`.  docs/model.md §3.4, docs/physics.md.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .mr_damper import damper_step, first_order_lag

__all__ = ["DEV", "NDEV", "DEV_K", "DEV_K_TARGET", "DEV_BETA", "DEV_BETA_TARGET", "DEV_REST", "DEV_TAU",
           "DEV_K_RATE", "DEV_KNEE_B", "DEV_KNEE_B_TARGET", "DEV_KNEE_TAU", "DEV_FSM_PHASE",
           "DEV_FSM_TIME", "DEV_FSM_LOADED",
           "device_substep", "load_period", "start_device"]

#: The slots of the device state ``dev`` (one float64 row per walker), in order: the pylon's
#: stiffness now and commanded (N/m), its damping now and commanded (N·s/m), the spring's rest
#: length (m), the damper's lag (s), the stiffness rate limit (N/m/s; inf: none); the knee
#: damper's damping now and commanded (N·m·s/rad) and its lag (s); the powered knee–ankle's phase
#: (devices/powered_knee_ankle.PHASES) and the time it has been in it (s), and the time its load
#: cell has read over the device's load_stance_bw (s).
DEV = ("k", "k_target", "beta", "beta_target", "rest", "tau", "k_rate", "knee_b", "knee_b_target", "knee_tau",
       "fsm_phase", "fsm_time", "fsm_loaded")
(DEV_K, DEV_K_TARGET, DEV_BETA, DEV_BETA_TARGET, DEV_REST, DEV_TAU, DEV_K_RATE,
 DEV_KNEE_B, DEV_KNEE_B_TARGET, DEV_KNEE_TAU, DEV_FSM_PHASE, DEV_FSM_TIME, DEV_FSM_LOADED) = range(len(DEV))
NDEV = len(DEV)


@njit(cache=True)
def device_substep(dev, h, knee):
    """Advance the device over one physics sub-step ``h``: the pylon's damper (β lagged, k
    rate-limited) and, with ``knee``, the knee damper's lag."""
    beta, k = damper_step(dev[DEV_BETA], dev[DEV_BETA_TARGET], dev[DEV_K], dev[DEV_K_TARGET], h, dev[DEV_TAU],
                          0.0, math.inf, dev[DEV_K_RATE])
    dev[DEV_BETA] = beta
    dev[DEV_K] = k
    if knee:
        dev[DEV_KNEE_B] = first_order_lag(dev[DEV_KNEE_B], dev[DEV_KNEE_B_TARGET], h, dev[DEV_KNEE_TAU])


def start_device(dev: np.ndarray, k: float, beta: float) -> None:
    """The pylon's device holds stiffness ``k`` and damping ``beta`` now (no lag to them)."""
    dev[DEV_K] = dev[DEV_K_TARGET] = k
    dev[DEV_BETA] = dev[DEV_BETA_TARGET] = beta


def load_period(dev: np.ndarray, k: float, beta: float, rest: float, tau: float, k_rate: float,
                knee_b: float | None = None, knee_tau: float = 0.0) -> None:
    """A control period's commands: the pylon's ``k``, ``beta`` (reached through the lag and the
    rate limit), its rest length, lag and rate limit; ``knee_b``: the knee damper's command (its
    first one is where it starts)."""
    dev[DEV_K_TARGET], dev[DEV_BETA_TARGET], dev[DEV_REST], dev[DEV_TAU], dev[DEV_K_RATE] = k, beta, rest, tau, k_rate
    if knee_b is not None:
        if dev[DEV_KNEE_B] == 0.0:  # the first period (b >= b_min > 0 after it): start there
            dev[DEV_KNEE_B] = knee_b
        dev[DEV_KNEE_B_TARGET] = knee_b
        dev[DEV_KNEE_TAU] = knee_tau
