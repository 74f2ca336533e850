"""Classical prosthesis impedance controllers, behind the interface an agent uses.

A controller is called once per control period with the observation of
:meth:`prosthesis_env.gait.walker.Walker.observation` (a dict of named quantities) and returns the
prosthesis spring–damper's targets ``(k N/m, β N·s/m)``; the MR damper model then bounds and lags
them.  Values are given as factors of the paper's design (§3.4) for the patient, so a configuration
is valid for every body mass.

* :class:`ConstantImpedance`: the paper's passive device, k = m1 g / (0.2 l0), β = 2 ξ sqrt(m1 k).
* :class:`FiniteStateImpedance`: finite-state impedance control, the standard scheme of powered and
  semi-active prostheses: per gait phase — early stance (loading response, from the prosthetic heel
  strike for ``early_stance_s`` or until the spring starts to extend), late stance (the rest of the
  contact) and swing (no contact) — its own k and β.  The paper's conclusion (§5) is the default:
  absorbing at the impact, returning to equilibrium gently, rigid in swing.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..config import ConfigError, apply_mapping, check_nonnegative, check_positive, load_yaml


@dataclass(frozen=True)
class ConstantParams:
    """Constant impedance as factors of the paper's design k and β."""

    k_factor: float = 1.0
    beta_factor: float = 1.0

    def __post_init__(self):
        check_positive("k_factor", self.k_factor)
        check_nonnegative("beta_factor", self.beta_factor)


@dataclass(frozen=True)
class FSMParams:
    """Finite-state impedance: per phase, factors of the design k and β."""

    early_stance_k: float = 1.0
    early_stance_beta: float = 1.6
    late_stance_k: float = 1.0
    late_stance_beta: float = 0.6
    swing_k: float = 1.5
    swing_beta: float = 2.4
    early_stance_s: float = 0.15

    def __post_init__(self):
        for name in self.__dataclass_fields__:
            check_nonnegative(name, getattr(self, name))
        for name in ("early_stance_k", "late_stance_k", "swing_k"):
            check_positive(name, getattr(self, name))


class ConstantImpedance:
    name = "constant"

    def __init__(self, k_design: float, beta_design: float, params: ConstantParams | None = None):
        self.params = params or ConstantParams()
        self.fit(k_design, beta_design)

    def fit(self, k_design: float, beta_design: float) -> None:
        """Size the device for a patient: its design k (N/m) and β (N·s/m), §3.4."""
        p = self.params
        self.k = p.k_factor * k_design
        self.beta = p.beta_factor * beta_design

    def reset(self):
        pass

    def __call__(self, obs: dict):
        return self.k, self.beta


class FiniteStateImpedance:
    name = "fsm"
    PHASES = ("early_stance", "late_stance", "swing")

    def __init__(self, k_design: float, beta_design: float, params: FSMParams | None = None):
        self.params = params or FSMParams()
        self.fit(k_design, beta_design)
        self.reset()

    def fit(self, k_design: float, beta_design: float) -> None:
        """Size the device for a patient: its design k (N/m) and β (N·s/m), §3.4."""
        self.k_design, self.beta_design = k_design, beta_design

    def reset(self):
        self.phase = "swing"

    def phase_of(self, obs: dict) -> str:
        """swing without contact; after touch-down early stance while the spring is still being
        compressed within ``early_stance_s``; then late stance until the foot leaves."""
        if obs["prosthetic_contact"] < 0.5:
            return "swing"
        if self.phase == "late_stance":
            return "late_stance"
        if obs["since_prosthetic_hs_s"] < self.params.early_stance_s and obs["pylon_rate"] <= 0.0:
            return "early_stance"
        return "late_stance"

    def __call__(self, obs: dict):
        self.phase = self.phase_of(obs)
        p = self.params
        kf = getattr(p, f"{self.phase}_k")
        bf = getattr(p, f"{self.phase}_beta")
        return kf * self.k_design, bf * self.beta_design


CONTROLLERS = {"constant": (ConstantImpedance, ConstantParams), "fsm": (FiniteStateImpedance, FSMParams)}


def controller_params(name: str, registry: dict, config=None, what: str = "prosthesis controller"):
    """(class, params) of controller ``name`` in ``registry`` ({name: (class, params class)}), the
    params from ``config``: a YAML path or a mapping, ``{name: {...}}`` or flat."""
    if name not in registry:
        raise ConfigError(f"unknown {what} {name!r}; choose one of {sorted(registry)}")
    cls, params_cls = registry[name]
    params = params_cls()
    if config is not None:
        data = load_yaml(config) if not isinstance(config, dict) else config
        params = apply_mapping(params, data.get(name, data) if isinstance(data, dict) else data, prefix=f"{name}.")
    return cls, params


def make_controller(name: str, k_design: float, beta_design: float, config=None):
    """Build controller ``name`` ("constant" or "fsm"); ``config``: a YAML path or a mapping of its params."""
    cls, params = controller_params(name, CONTROLLERS, config)
    return cls(k_design, beta_design, params)
