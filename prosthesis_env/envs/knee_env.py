"""``ProsthesisKnee-v0``: set the MR-damper knee of a semi-active above-knee prosthesis while the
patient walks (docs/physics.md, "The semi-active prosthesis")."""

from __future__ import annotations

from typing import Any, Optional

import numpy as np
from numba import njit

from prosthesis_env.config import apply_overrides
from prosthesis_env.devices.mr_damper import action_to_value, value_to_action
from prosthesis_env.gait.walk_kernel import SIG, SIG_GRF, SIG_Q
from prosthesis_env.model.biped import IDX

from .checks import nonnegative, positive
from .walk_env import OBSERVATION_NAMES as WALK_OBSERVATION_NAMES
from .walk_env import ProsthesisWalkEnv

__all__ = ["ProsthesisKneeEnv", "ACTION_MODES", "KNEE_ACTION_MODES", "OBSERVATION_NAMES", "KneeControllerPolicy"]

KNEE_ACTION_MODES = ("knee", "knee_pylon")
ACTION_MODES = KNEE_ACTION_MODES  # as every env module names them (scripts/soak.py reads it)
#: ``ProsthesisWalk``'s observation, then the knee damper and the pylon's load cell
OBSERVATION_NAMES = WALK_OBSERVATION_NAMES + ("knee_damping", "knee_damping_command", "pylon_load_bw")

_KNEE_Q = SIG_Q + IDX["knee_r"]
_LOAD_R = SIG_GRF + 1  # the prosthetic foot's vertical load (N)
_SOCKET = SIG.index("socket_force")
#: rad: within this of full extension a knee still extending fast is an extension-stop impact
_NEAR_EXTENSION = 0.05


# the knee's terms, compiled: the env calls them once a step, the batched vector env once a step
# per env (envs/walk_vector.py), so the two agree bit for bit


@njit(cache=True)
def knee_instability(sig, q_prev, h, buckling_angle, impact_speed):
    """(buckle + impact, the last knee angle) of a period's signals ``sig`` (class docstring,
    Rewards); ``q_prev``: the knee angle before the period.  The knee's rate is the stepper's own
    update, q⁺ = q + h v⁺; a NaN propagates (as ``np.maximum`` does)."""
    n = sig.shape[0]
    if n == 0:
        return 0.0, q_prev
    buckle = 0.0
    impact = 0.0
    prev = q_prev
    for s in range(n):
        q = sig[s, _KNEE_Q]
        qd = (q - prev) / h
        prev = q
        if sig[s, _LOAD_R] > 0.0:
            x = -q - buckling_angle
            if not x <= 0.0:
                buckle += x * x
        if q > -_NEAR_EXTENSION:
            x = qd - impact_speed
            if not x <= 0.0:
                impact += x * x
    return buckle / n + impact / n, prev


@njit(cache=True)
def knee_observation(b_now, b_cmd, load, low, high):
    """Observation entries 29–31 (float32) of the normalised knee damping now and commanded and the
    pylon's load (BW): NaN or inf (in float32) read as 0, then clipped to ``low``, ``high``."""
    out = np.empty(3, np.float32)
    out[0] = b_now
    out[1] = b_cmd
    out[2] = load
    for j in range(3):
        x = out[j]
        if not np.isfinite(x):
            x = np.float32(0.0)
        if x < low[j]:
            x = low[j]
        if x > high[j]:
            x = high[j]
        out[j] = x
    return out


class ProsthesisKneeEnv(ProsthesisWalkEnv):
    r"""
    ## Description

    ``ProsthesisWalk-v1``'s patient on the **semi-active prosthesis** (``prosthesis.kind:
    semi_active``, docs/physics.md): the prosthetic knee has no motor, only an MR rotary damper,
    τ = −b(t)·θ̇ with b in [b_min, b_max] (0.5 … 40 N·m·s/rad) through a 10 ms lag, and an
    extension-assist spring; the ankle is a passive spring–damper foot; the pylon keeps the
    paper's spring–damper.  The patient actuates only the residual-limb hip, the trunk and the sound
    leg.  The agent is the knee's microprocessor: every control period (10 ms) it sets the knee
    damping — resist flexion in stance (or the knee buckles), let it flex in swing, damp the
    extension before the heel strike — and, in ``"knee_pylon"`` mode, the pylon damper's β too.
    The classical reference is the finite-state knee (:class:`~prosthesis_env.controllers.knee.FiniteStateKnee`,
    ``prosthesis evaluate --env ProsthesisKnee-v0 --controller fsm``).

    ## Action Space

    ``Box(-1, 1, (n,), float32)``, −1 → minimum, +1 → maximum, linear (outside [−1, 1] clipped,
    NaN or inf refused): ``"knee"`` (default, n = 1) the knee damping command b* in
    [b_min, b_max]; ``"knee_pylon"`` (n = 2) b* and the pylon damper's β* as in ``ProsthesisWalk-v1``.
    In ``"knee"`` mode the pylon holds the paper's design β.

    ## Observation Space

    ``Box(low, high, (32,), float32)``: the 29 entries of ``ProsthesisWalk-v1`` (the knee's angle
    and rate, entries 6 and 13, as its encoder reads them), then

    | Num | Observation                                                        | Min | Max | Unit |
    |-----|--------------------------------------------------------------------|-----|-----|------|
    | 29  | knee damping now, 2 (b − b_min)/(b_max − b_min) − 1                | -3  | 3   | –    |
    | 30  | knee damping command b*, normalised the same way                   | -3  | 3   | –    |
    | 31  | pylon load: the spring–damper's force / body weight (compression +) | -1  | 5   | BW   |

    With ``observe_fitting=True``, 32–35 are the walk's fitting entries (the patient's mass and
    height, the design k and β, as ratios to the default patient's: ``ProsthesisWalk``'s manual).

    ## Rewards

    ``ProsthesisWalk-v1``'s terms (alive, speed, the stump's deceleration in the prosthetic loading
    window, asymmetry, action rate, failure), plus knee stability:

        reward_knee = -knee_stability_weight · (buckle + impact)

    with, over the period's N physics sub-steps, ``buckle = (1/N) Σ [prosthetic foot loaded] ·
    (−θ − buckling_angle)⁺²`` (the loaded knee flexed past ``buckling_angle``, rad²) and ``impact =
    (1/N) Σ [θ > −0.05 rad] · (θ̇ − extension_impact_speed)⁺²`` (the shank reaching the extension
    stop faster than ``extension_impact_speed``, (rad/s)²).  Each term is in ``info``.

    ## Starting State, Episode End, Info

    As ``ProsthesisWalk-v1`` (a fall terminates; the registration's 2000 steps truncate; the same
    episode-end contract and ``gait_metrics``), with ``info["knee_damping_n_m_s_rad"]`` and
    ``info["knee_damping_command_n_m_s_rad"]``; the knee damper starts at ``initial_knee_damping``.

    ## Arguments

    ``ProsthesisWalk``'s (``config``, the reward weights, ``randomize``, ``render_mode`` …; the
    ``randomize`` ranges are the walker's, validated on the ideal prosthesis; on this knee, under
    the fsm knee controller, nine patients of 1.50–1.65 m and 40–100 kg walked 20 s without a
    fall; a ``config`` is always run with
    ``prosthesis.kind: semi_active``; ``gait`` defaults to ``"v0"``,
    Version History), plus ``action_mode`` (``"knee"``,
    ``"knee_pylon"``), ``knee_stability_weight`` (1.0), ``buckling_angle`` (0.35 rad: 20°, past the
    10–20° of a stance-flexion knee's yield), ``extension_impact_speed`` (2.0 rad/s) and
    ``initial_knee_damping`` (1.5 N·m·s/rad: the prosthetic leg starts in swing).  ``backend``:
    ``"lcp"`` only — the semi-active knee is not validated on PyBullet (the fsm knee that walks
    20 s in-house fell at 7.3 s there, seed 0), so ``backend="pybullet"`` raises NotImplementedError.

    ## Vector env

    ``gymnasium.make_vec("prosthesis_env:ProsthesisKnee-v0", num_envs=N,
    vectorization_mode="vector_entry_point")`` is batched, as ``ProsthesisWalk-v1``'s is:
    :class:`~prosthesis_env.envs.walk_vector.ProsthesisKneeVectorEnv` steps the N semi-active
    walkers in one compiled call, each row's knee damper in its device state, and takes this env's
    own terms (the knee command, observation entries 29–31, ``reward_knee`` and the knee infos)
    from its hooks (``_walker_commands``, ``_observation_extra``, ``_step_extra``), so it returns
    what ``SyncVectorEnv`` over N ``gymnasium.make`` envs returns, step for step (docs/vector.md).

    ## Version History

    * v0: on the walking envs' v0 gait (``gait="v0"``, this class's default, frozen in
      ``configs/gait/v0.yaml``).  The re-tuned default gait of ``ProsthesisWalk-v1`` (``gait="default"``)
      is not this env's yet: under the fsm knee it walks the default patient (step lengths
      symmetric) but falls in 6 of the 29 robustness scenarios (docs/walking.md, "The semi-active
      prosthesis"), where the v0 gait falls in one.  Initial version.  The batched vector env (it
      was a ``SyncVectorEnv`` fallback);
      ``reward_knee`` is compiled, its sums taken in order (a few ulps from numpy's pairwise sums before).
    """

    env_name = "ProsthesisKnee"
    ACTION_MODES = KNEE_ACTION_MODES
    TWO_ACTION_MODES = ("knee_pylon",)

    def __init__(self, action_mode: str = "knee", config: Any = None, gait: str = "v0",
                 knee_stability_weight: float = 1.0, buckling_angle: float = 0.35,
                 extension_impact_speed: float = 2.0, initial_knee_damping: float = 1.5, **kwargs):
        backend = kwargs.get("backend", "lcp")
        if backend == "pybullet":
            raise NotImplementedError(
                "ProsthesisKnee: backend='pybullet' is not supported yet: the semi-active knee is validated "
                "on the in-house LCP stepper only (the fsm knee walks 20 s there and fell at 7.3 s on "
                "Bullet, seed 0); use backend='lcp'")
        if kwargs.get("observe_symmetry"):
            raise ValueError("observe_symmetry: ProsthesisWalk's option (its observation entries 29-30); "
                             "ProsthesisKnee's 29-31 are the knee's")
        super().__init__(action_mode=action_mode, config=config, gait=gait, **kwargs)
        self.config = apply_overrides(self.config, {"biped.prosthesis.kind": "semi_active"})
        self.knee_stability_weight = nonnegative("knee_stability_weight", knee_stability_weight)
        self.buckling_angle = positive("buckling_angle", buckling_angle)
        self.extension_impact_speed = nonnegative("extension_impact_speed", extension_impact_speed)
        R = self.config.biped.prosthesis
        self.knee_damping_range = (float(R.knee_damping_min), float(R.knee_damping_max))
        self.initial_knee_damping = positive("initial_knee_damping", initial_knee_damping)
        self._knee_low = np.array([-3.0, -3.0, -1.0], dtype=np.float32)
        self._knee_high = np.array([3.0, 3.0, 5.0], dtype=np.float32)
        self.observation_space = self._space_with_fitting(np.concatenate([self._obs_low, self._knee_low]),
                                                          np.concatenate([self._obs_high, self._knee_high]))
        self._knee_cmd = self.initial_knee_damping
        self._knee_q_prev = 0.0
        self._bw = 1.0  # the patient's body weight (N), set by reset

    # ---- the base env's hooks -------------------------------------------------------------------

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        self._knee_cmd = float(np.clip(self.initial_knee_damping, *self.knee_damping_range))
        obs, info = super().reset(seed=seed, options=options)  # its observation reads no load (no period yet)
        self._bw = self._body_weight()
        self._knee_q_prev = float(self._walker.sim.q[IDX["knee_r"]])
        return obs, info

    def _set_commands(self, a: np.ndarray) -> None:
        self._k_cmd = self._k_hold
        self._knee_cmd = action_to_value(float(a[0]), *self.knee_damping_range)
        if self.action_mode == "knee_pylon":
            self._beta_cmd = action_to_value(float(a[1]), self._damper.beta_min, self._damper.beta_max)
        else:
            self._beta_cmd = self._beta_hold

    def knee_to_action(self, b: float, beta: Optional[float] = None) -> np.ndarray:
        """The action that commands knee damping ``b`` (and, in ``"knee_pylon"`` mode, the pylon's
        ``beta``; default its design value), clipped to [-1, 1]."""
        a = [value_to_action(b, *self.knee_damping_range)]
        if self.action_mode == "knee_pylon":
            a.append(self._norm_beta(self._beta_hold if beta is None else beta))
        return np.clip(np.array(a, dtype=np.float64), -1.0, 1.0)

    def _action_of_commands(self) -> np.ndarray:
        return self.knee_to_action(self._knee_cmd, self._beta_cmd)

    def _body_weight(self) -> float:
        return self._walker.model.total_mass * self.config.biped.gravity

    def _patient(self) -> tuple[float, float]:
        """(mass kg, height m) of the episode's patient: what a knee controller is fitted to."""
        P = self._walker.config.biped.patient
        return P.mass_kg, P.height_m

    def _walker_commands(self) -> dict:
        return {"knee_damping": self._knee_cmd}

    def _observation_extra(self) -> np.ndarray:
        """Entries 29–31: the knee damping now and commanded, the pylon's load."""
        w = self._walker
        b_now = w.knee_damping if w.knee_damping > 0.0 else self._knee_cmd  # 0: before the first period
        sig = w.last_signals if self._steps > 0 else None
        load = float(sig[-1, _SOCKET]) / self._bw if sig is not None and len(sig) else 0.0
        lo, hi = self.knee_damping_range
        return knee_observation(value_to_action(b_now, lo, hi), value_to_action(self._knee_cmd, lo, hi), load,
                                self._knee_low, self._knee_high)

    def _step_extra(self) -> tuple[float, dict]:
        """``reward_knee`` and the knee's infos of the period just stepped."""
        r_knee = -self.knee_stability_weight * self._knee_instability()
        return r_knee, {"reward_knee": np.float64(r_knee),
                        "knee_damping_n_m_s_rad": np.float64(self._walker.knee_damping),
                        "knee_damping_command_n_m_s_rad": np.float64(self._knee_cmd)}

    # ---- knee stability ---------------------------------------------------------------------------

    def _knee_instability(self) -> float:
        """buckle + impact of the period just stepped (class docstring, Rewards)."""
        w = self._walker
        sig = w.last_signals
        if sig is None or not len(sig):
            return 0.0
        x, self._knee_q_prev = knee_instability(sig, self._knee_q_prev, w.h, self.buckling_angle,
                                                self.extension_impact_speed)
        return x

    # ---- classical controllers (prosthesis_agents.baselines) --------------------------------------

    def classical_policy(self, name: str, params=None):
        """The classical knee controller ``name`` ("fsm", "constant"; controllers/knee.py) as a policy."""
        from prosthesis_env.controllers.knee import make_knee_controller

        if self._walker is None:
            self.reset()
        return KneeControllerPolicy(self, make_knee_controller(name, self._body_weight(), params,
                                                               patient=self._patient()))


class KneeControllerPolicy:
    """A knee controller (``ctrl(obs_dict) -> b``) as a policy of :class:`ProsthesisKneeEnv`: it reads
    the device's own sensors (``controller_observation()``), the pylon at the design β."""

    def __init__(self, env: ProsthesisKneeEnv, controller):
        self.env = env
        self.controller = controller
        self.name = getattr(controller, "name", type(controller).__name__)

    def reset(self) -> None:
        """Call after the env's reset: the controller is fitted to the episode's patient."""
        self.controller.fit(self.env._body_weight(), self.env._patient())
        self.controller.reset()

    def predict(self, obs, state=None, episode_start=None, deterministic: bool = True):
        b = self.controller(self.env.controller_observation())
        return self.env.knee_to_action(b).astype(np.float32), None
