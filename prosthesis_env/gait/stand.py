"""Quiet standing: the paper's §4 setting (PD posture control with gravity compensation, and a PD
loop on the prosthesis coordinate q2 that adds stiffness to the spring).

The PD loops are handed to the stepper as an impedance (integrated implicitly, so the light
prosthetic joints stay stable at h = 1 ms); the gravity compensation is the feed-forward
G(q_des) of the set-point posture, the classical "PD + gravity at the set point" law.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..config import ConfigError, check_nonnegative
from ..model.biped import IDX


@dataclass(frozen=True)
class StandParams:
    """Standing posture (rad) and PD gains (N·m/rad, N·m·s/rad; pylon N/m, N·s/m)."""

    hip: float = 0.03
    knee: float = -0.06
    ankle: float = 0.03
    kp_hip: float = 600.0
    kd_hip: float = 60.0
    kp_knee: float = 600.0
    kd_knee: float = 60.0
    kp_ankle: float = 1500.0
    kd_ankle: float = 100.0
    kp_pylon: float = 13080.0  # the paper's PD loop on q2: doubles the spring's stiffness
    kd_pylon: float = 500.0

    def __post_init__(self):
        for name in self.__dataclass_fields__:
            if name.startswith(("kp_", "kd_")):
                check_nonnegative(name, getattr(self, name))
        if self.knee > 0:
            raise ConfigError(f"knee: flexion is negative; {self.knee} would hyperextend")


class StandingController:
    """Joint-space PD + gravity compensation for standing on both feet."""

    def __init__(self, backend, params: StandParams | None = None):
        self.backend = backend
        self.params = p = params or StandParams()
        n = backend.n
        model = backend.model
        self.q_des = np.zeros(n)
        for side in ("r", "l"):
            self.q_des[IDX[f"hip_{side}"]] = p.hip
            self.q_des[IDX[f"knee_{side}"]] = p.knee
            self.q_des[IDX[f"ankle_{side}"]] = -(p.hip + p.knee)  # feet flat with the pelvis upright
        self.q_des[IDX["pylon"]] = model.meta["q2_nominal_m"]
        self.K = np.zeros(n)
        self.B = np.zeros(n)
        for side in ("r", "l"):
            self.K[IDX[f"hip_{side}"]], self.B[IDX[f"hip_{side}"]] = p.kp_hip, p.kd_hip
            self.K[IDX[f"knee_{side}"]], self.B[IDX[f"knee_{side}"]] = p.kp_knee, p.kd_knee
            self.K[IDX[f"ankle_{side}"]], self.B[IDX[f"ankle_{side}"]] = p.kp_ankle, p.kd_ankle
        self.K[IDX["pylon"]], self.B[IDX["pylon"]] = p.kp_pylon, p.kd_pylon
        G = backend.gravity_vector(self.initial_state(0.0)[0])
        self.tau = np.zeros(n)
        self.tau[3:] = G[3:]  # the base is not actuated: B = [0; I]
        # the pylon's spring already carries its share; gravity comp there is the PD's job
        self.tau[IDX["pylon"]] = 0.0

    def initial_state(self, clearance: float = 0.0):
        """Standing posture with the lowest foot vertex ``clearance`` m above the ground."""
        q = self.q_des.copy()
        q[IDX["base_y"]] = 1.0
        low = self.backend.vertex_positions(q)[:, 1].min()
        q[IDX["base_y"]] += clearance - low
        return q, np.zeros_like(q)

    def inputs(self):
        """(tau, stiffness, damping, q_ref) for ``Backend.step``."""
        return self.tau, self.K, self.B, self.q_des
