"""Classical controllers of the semi-active (MR-damper) knee (docs/physics.md, "The semi-active
prosthesis").

Called once per control period with :meth:`prosthesis_env.gait.walker.Walker.observation` (the
pylon's load, the knee's angle and rate: what a microprocessor knee's own sensors read), a knee
controller returns the knee damper's damping command b (N·m·s/rad); the device model bounds and
lags it.

* :class:`ConstantKnee`: one damping throughout (a knee with a fixed hydraulic valve).
* :class:`FiniteStateKnee`: the damping schedule of microprocessor knees (C-Leg, Rheo Knee; Herr &
  Wilkenfeld 2003, Zlatnik et al. 2002): **stance** (the pylon loaded above ``load_on`` of body
  weight): high flexion resistance, the knee yields slowly under load instead of buckling;
  **swing flexion** (the pylon unloaded below ``load_off`` late in the stance, or off the
  ground): low damping, the knee flexes freely; **swing extension** (unloaded, the knee
  extending): moderate damping, then high within ``terminal_angle`` of full extension so the shank
  does not slam into the extension stop before heel strike.  Its damping levels are given for the
  reference patient (75 kg, 1.75 m) and, with ``fit_to_patient`` (default), fitted to the patient
  as a prosthetist fits the device to its user: scaled by (m/75 kg)·(H/1.75 m)^1.5, the dynamic
  similarity of a damping (:func:`prosthesis_env.model.biped.knee_fit_factors`).
"""

from __future__ import annotations

from dataclasses import dataclass

from ..config import check_nonnegative, check_positive
from ..model.biped import knee_fit_factors
from .impedance import controller_params


@dataclass(frozen=True)
class ConstantKneeParams:
    damping: float = 8.0  # N·m·s/rad

    def __post_init__(self):
        check_positive("damping", self.damping)


@dataclass(frozen=True)
class FiniteStateKneeParams:
    """Damping per state (N·m·s/rad) and the thresholds that switch them."""

    stance_damping: float = 30.0
    swing_flexion_damping: float = 1.5
    swing_extension_damping: float = 1.5
    terminal_damping: float = 8.0
    load_on: float = 0.25  # pylon load (fraction of body weight) that starts the stance state
    load_off: float = 0.4  # below it, after the load's peak, the knee is released for pre-swing
    terminal_angle: float = 0.35  # rad from full extension: terminal-swing damping inside it
    # the damping levels above are the reference patient's (75 kg, 1.75 m); True: scaled to the
    # patient by (m/75)(H/1.75)^1.5 (model.biped.knee_fit_factors), False: the same for everyone
    fit_to_patient: bool = True

    def __post_init__(self):
        for name in ("stance_damping", "swing_flexion_damping", "swing_extension_damping", "terminal_damping"):
            check_positive(name, getattr(self, name))
        for name in ("load_on", "load_off", "terminal_angle"):
            check_nonnegative(name, getattr(self, name))


class ConstantKnee:
    """One damping throughout (a fixed valve).  ``body_weight_n`` and ``patient`` are taken for the
    signature the knee controllers share and not used: a fixed valve is not fitted to the patient
    (its ``damping`` is the same for everyone; :class:`FiniteStateKnee` is fitted)."""

    name = "constant"

    def __init__(self, body_weight_n: float, params: ConstantKneeParams | None = None, patient=None):
        self.params = params or ConstantKneeParams()

    def fit(self, body_weight_n: float, patient=None) -> None:
        """Nothing to fit (class docstring)."""

    def reset(self):
        pass

    def __call__(self, obs: dict) -> float:
        return self.params.damping


class FiniteStateKnee:
    name = "fsm"
    STATES = ("stance", "swing_flexion", "swing_extension", "terminal")

    def __init__(self, body_weight_n: float, params: FiniteStateKneeParams | None = None, patient=None):
        """``patient``: (mass kg, height m) the damping levels are fitted to (``fit_to_patient``);
        None: the reference patient's levels as they are."""
        self.params = params or FiniteStateKneeParams()
        self.fit(body_weight_n, patient)
        self.reset()

    def fit(self, body_weight_n: float, patient=None) -> None:
        """Fit the controller to a patient: its body weight (the load thresholds' unit) and, with
        ``fit_to_patient``, its (mass kg, height m) for the damping levels."""
        self.bw = float(body_weight_n)
        fit = 1.0
        if patient is not None and self.params.fit_to_patient:
            fit = knee_fit_factors(*patient)[0]
        #: the damping of each state (N·m·s/rad) as fitted to the patient
        self.damping = {s: fit * getattr(self.params, f"{s}_damping") for s in self.STATES}

    def reset(self):
        self.state = "swing_extension"
        self.peak_load = 0.0
        self.lifted = True  # the foot has been off the ground since the knee left its stance state

    def state_of(self, obs: dict) -> str:
        p = self.params
        load = obs["socket_force_n"] / self.bw
        on_ground = obs["prosthetic_contact"] > 0.5
        if self.state == "stance":
            self.peak_load = max(self.peak_load, load)
            # released in pre-swing, once the load falls below load_off after its peak, or off the ground
            if not on_ground or (self.peak_load > p.load_off + 0.1 and load < p.load_off):
                return "swing_flexion"
            return "stance"
        # a new loading of the prosthesis (after a touchdown) starts the stance; in pre-swing the foot
        # is still on the ground, unloading, and stays released, also once the knee turns to extend
        # (before, a foot that had not lifted went back to stance on a load above load_on as soon as
        # the knee's rate turned positive: the knee then flexed slowly under the hip's pull-off and
        # the toe dragged, the semi-active kind's most common fall under the whole-body gait)
        if not on_ground:
            self.lifted = True
        if on_ground and load > p.load_on and (obs["since_prosthetic_hs_s"] < 0.1 or (
                self.state != "swing_flexion" and self.lifted)):
            self.peak_load = load
            self.lifted = False
            return "stance"
        if self.state == "swing_flexion" and obs["knee_velocity_rad_s"] <= 0.0:
            return "swing_flexion"
        return "terminal" if obs["knee_angle_rad"] > -p.terminal_angle else "swing_extension"

    def __call__(self, obs: dict) -> float:
        self.state = self.state_of(obs)
        return self.damping[self.state]


KNEE_CONTROLLERS = {"constant": (ConstantKnee, ConstantKneeParams), "fsm": (FiniteStateKnee, FiniteStateKneeParams)}


def make_knee_controller(name: str, body_weight_n: float, config=None, patient=None):
    """Build knee controller ``name`` ("constant" or "fsm"); ``config``: a YAML path or mapping;
    ``patient``: (mass kg, height m) to fit the fsm's damping levels to (None: the reference's;
    the constant knee is never fitted)."""
    cls, params = controller_params(name, KNEE_CONTROLLERS, config, what="knee controller")
    return cls(body_weight_n, params, patient=patient)
