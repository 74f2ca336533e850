"""The classical prosthesis controllers as policies, so they are evaluated like a trained agent.

A *policy* here is any object with ``predict(obs, deterministic=True) -> (action, state)`` (the
stable-baselines3 signature; ``state`` is None) and optionally ``reset()``, called at the start of
every episode.  :func:`make_baseline` builds the classical controller ``name`` for an env from a
factory keyed by ``(env id, controller name)``:

``ProsthesisDrop-v0``
    * ``constant``: the paper's passive device, β = 2 ξ sqrt(m1 k) of the env's ``params``
      (§3.4: ≈ 1 022.9 N·s/m for 40 kg) held for the whole drop, as the action that maps to it over
      the env's damper bounds (≈ -1/3 by default); in ``action_mode="both"`` also the paper's
      k = m1 g / (0.2 l0) over the env's stiffness range.  ``ConstantParams`` factors scale both.
    * ``fsm``: finite-state impedance (:class:`prosthesis_env.controllers.impedance.FSMParams`,
      factors of the paper's k and β): "swing" in the air, "early stance" from the first contact
      while the spring is being compressed and for at most ``early_stance_s``, then "late stance"
      to the end (latched, like the walking FSM).

Every env also has ``random``: uniform actions over its action space (:class:`RandomPolicy`, seeded
per episode), the row that shows whether the action matters at all.

Other envs (the walking env ``ProsthesisWalk-v1``), in this order:

1. a factory registered with :func:`register_baseline` (``@register_baseline(env_id, name)``);
2. the env's own hook ``env.unwrapped.classical_policy(name, config) -> policy``;
3. the generic adapter :class:`ImpedanceControllerPolicy` around
   :func:`prosthesis_env.controllers.impedance.make_controller`, when the env provides
   ``env.unwrapped.controller_observation() -> dict`` (the keys of
   :meth:`prosthesis_env.gait.walker.Walker.observation`), ``impedance_to_action(k, beta)`` and
   the attributes ``k_design`` and ``beta_design`` (N/m, N·s/m).

No torch here.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any, Optional

import numpy as np

from prosthesis_env.config import ConfigError, apply_mapping
from prosthesis_env.devices.mr_damper import value_to_action

from .run_config import load_yaml

__all__ = [
    "CONTROLLER_NAMES",
    "BASELINE_NAMES",
    "RandomPolicy",
    "ConstantActionPolicy",
    "DropFiniteStatePolicy",
    "ImpedanceControllerPolicy",
    "register_baseline",
    "make_baseline",
    "available_baselines",
    "paper_action",
]

#: The classical controllers every env is expected to offer.
CONTROLLER_NAMES = ("constant", "fsm")
#: ... and the baselines every env has: those and uniformly random actions.
BASELINE_NAMES = CONTROLLER_NAMES + ("random",)

Factory = Callable[[Any, Optional[Mapping[str, Any]]], Any]
_REGISTRY: dict[tuple[str, str], Factory] = {}


def register_baseline(env_id: str, name: str):
    """Decorator: ``factory(env, params_mapping_or_None) -> policy`` for ``(env_id, name)``."""

    def deco(factory: Factory) -> Factory:
        _REGISTRY[(env_id, name)] = factory
        return factory

    return deco


def _env_id(env) -> str:
    spec = getattr(env, "spec", None) or getattr(env.unwrapped, "spec", None)
    return spec.id if spec is not None else type(env.unwrapped).__name__


def available_baselines(env) -> list[str]:
    env_id = _env_id(env)
    names = sorted(n for (e, n) in _REGISTRY if e == env_id)
    u = env.unwrapped
    if not names and (hasattr(u, "classical_policy") or _has_impedance_hooks(u)):
        names = list(CONTROLLER_NAMES)
    return names + ["random"]


def _params_for(name: str, config) -> Optional[Mapping[str, Any]]:
    """A controller's parameter mapping from a YAML path or mapping (``{name: {...}}`` or flat)."""
    if config is None:
        return None
    data = load_yaml(config) if not isinstance(config, Mapping) else config
    sub = data.get(name, None) if isinstance(data, Mapping) else None
    if sub is None and isinstance(data, Mapping) and any(k in CONTROLLER_NAMES for k in data):
        return None  # a file for several controllers, none for this one
    return sub if sub is not None else data


def make_baseline(name: str, env, config=None):
    """The classical controller ``name`` for ``env`` as a policy (see the module docstring).

    ``config``: a YAML path or a mapping of the controller's parameters (the package's
    ``prosthesis_env/configs/controllers/default.yaml`` has one entry per controller).  Unknown names raise ConfigError.
    """
    env_id = _env_id(env)
    params = _params_for(name, config)
    if name == "random":
        seed = (params or {}).get("seed", 0)
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise ConfigError(f"random.seed: expected an int >= 0, got {seed!r}")
        return RandomPolicy(env.action_space, int(seed))
    factory = _REGISTRY.get((env_id, name))
    if factory is not None:
        return factory(env, params)
    u = env.unwrapped
    if hasattr(u, "classical_policy"):
        return u.classical_policy(name, params)
    if _has_impedance_hooks(u):
        from prosthesis_env.controllers.impedance import make_controller

        ctrl = make_controller(name, float(u.k_design), float(u.beta_design), params)
        return ImpedanceControllerPolicy(u, ctrl)
    offered = sorted(n for (e, n) in _REGISTRY if e == env_id)
    if offered:
        raise ConfigError(f"--controller: {name!r} is not defined for {env_id}; choose one of {offered}")
    raise ConfigError(
        f"--controller: no classical controllers for {env_id} (it offers neither "
        "classical_policy(name, config) nor controller_observation() + impedance_to_action(k, beta) "
        "+ k_design/beta_design, and prosthesis_agents.baselines registers none)"
    )


# ---- policies ------------------------------------------------------------------------------------


class ConstantActionPolicy:
    """Always the same action (a passive device)."""

    def __init__(self, action, name: str = "constant"):
        self.action = np.asarray(action, dtype=np.float32).copy()
        self.name = name

    def reset(self) -> None:
        pass

    def predict(self, obs, state=None, episode_start=None, deterministic: bool = True):
        return self.action.copy(), None

    def __repr__(self) -> str:
        return f"ConstantActionPolicy({self.action.tolist()})"


class RandomPolicy:
    """Uniform actions over ``action_space``; episode i (the i-th ``reset``) draws from the
    generator seeded (seed, i), so every evaluation of it sees the same actions."""

    name = "random"

    def __init__(self, action_space, seed: int = 0):
        self.space = action_space
        self.seed = int(seed)
        self.episodes = 0
        self.rng = np.random.default_rng([self.seed, 0])

    def reset(self) -> None:
        self.rng = np.random.default_rng([self.seed, self.episodes])
        self.episodes += 1

    def predict(self, obs, state=None, episode_start=None, deterministic: bool = True):
        lo, hi = self.space.low, self.space.high
        return self.rng.uniform(lo, hi).astype(self.space.dtype), None


def _to_action(value: float, lo: float, hi: float) -> float:
    """Inverse of the env's linear map -1 -> lo, +1 -> hi, clipped to [-1, 1]."""
    return float(np.clip(value_to_action(value, lo, hi), -1.0, 1.0))


def paper_action(env, k_factor: float = 1.0, beta_factor: float = 1.0) -> np.ndarray:
    """The drop env's action for the paper's design β (and k in ``"both"`` mode), from the env's
    own ``params`` and damper / stiffness bounds (≈ [-1/3] by default)."""
    u = env.unwrapped
    p = u.params
    dp = u.damper_params
    a = [_to_action(beta_factor * p.beta_value, dp.beta_min, dp.beta_max)]
    if u.action_mode == "both":
        a.append(_to_action(k_factor * p.k_value, *u.stiffness_range))
    return np.array(a, dtype=np.float32)


@register_baseline("ProsthesisDrop-v0", "constant")
def _drop_constant(env, params):
    from prosthesis_env.controllers.impedance import ConstantParams

    p = apply_mapping(ConstantParams(), params or {}, prefix="constant.")
    return ConstantActionPolicy(paper_action(env, p.k_factor, p.beta_factor), name="constant")


class DropFiniteStatePolicy:
    """Finite-state impedance on the drop: swing (air), early stance (compressing, first
    ``early_stance_s`` after the impact), late stance (latched to the end); per phase the factors of
    ``FSMParams`` times the paper's k and β, as actions over the env's bounds."""

    name = "fsm"
    PHASES = ("early_stance", "late_stance", "swing")

    def __init__(self, env, params=None):
        from prosthesis_env.controllers.impedance import FSMParams
        from prosthesis_env.envs.drop_env import OBSERVATION_NAMES

        self.params = params if params is not None else FSMParams()
        u = env.unwrapped
        idx = {n: i for i, n in enumerate(OBSERVATION_NAMES)}
        self._i_contact = idx["contact"]
        self._i_rate = idx["compression_rate"]
        self._i_since = idx["time_since_impact"]
        self._actions = {
            ph: paper_action(env, getattr(self.params, f"{ph}_k"), getattr(self.params, f"{ph}_beta"))
            for ph in self.PHASES
        }
        self._both = u.action_mode == "both"
        self.reset()

    def reset(self) -> None:
        self.phase = "swing"
        self._landed = False

    def phase_of(self, obs) -> str:
        obs = np.asarray(obs, dtype=np.float64).reshape(-1)
        contact = obs[self._i_contact] > 0.5
        if contact:
            self._landed = True
        if not self._landed:
            return "swing"
        if self.phase == "late_stance":
            return "late_stance"
        if contact and obs[self._i_since] < self.params.early_stance_s and obs[self._i_rate] >= 0.0:
            return "early_stance"
        if not contact and self.phase == "swing":
            return "swing"
        return "late_stance"

    def predict(self, obs, state=None, episode_start=None, deterministic: bool = True):
        self.phase = self.phase_of(obs)
        return self._actions[self.phase].copy(), None


@register_baseline("ProsthesisDrop-v0", "fsm")
def _drop_fsm(env, params):
    from prosthesis_env.controllers.impedance import FSMParams

    return DropFiniteStatePolicy(env, apply_mapping(FSMParams(), params or {}, prefix="fsm."))


def _has_impedance_hooks(u) -> bool:
    return all(hasattr(u, a) for a in ("controller_observation", "impedance_to_action", "k_design", "beta_design"))


class ImpedanceControllerPolicy:
    """A classical impedance controller (``ctrl(obs_dict) -> (k, β)``) driving an env that exposes
    ``controller_observation()`` and ``impedance_to_action(k, beta)``.  The controller reads its own
    named sensors from the env (what the real device's sensors give), not the agent's vector."""

    def __init__(self, env_unwrapped, controller):
        self.env = env_unwrapped
        self.controller = controller
        self.name = getattr(controller, "name", type(controller).__name__)

    def reset(self) -> None:
        """Call after the env's reset: the device is sized for the episode's patient (a randomised
        env draws a new one), as a prosthetist fits it to its user."""
        fit = getattr(self.controller, "fit", None)
        if callable(fit):
            fit(float(self.env.k_design), float(self.env.beta_design))
        self.controller.reset()

    def predict(self, obs, state=None, episode_start=None, deterministic: bool = True):
        k, beta = self.controller(self.env.controller_observation())
        return np.asarray(self.env.impedance_to_action(k, beta), dtype=np.float32), None
