"""One episode-end contract for every env (prosthesis_env.envs.episode): after terminated or
truncated, or after a reset that raised, step raises ResetNeeded until reset; vector envs that
autoreset and the checkers still work."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import prosthesis_env  # noqa: F401  (registers the ids)
from prosthesis_env.envs.drop_env import ProsthesisDropEnv
from prosthesis_env.envs.episode import EPISODE_ENDED, ResetNeeded
from prosthesis_env.envs.walk_env import ProsthesisWalkEnv
from prosthesis_env.gait.controller import S_FELL

ENV_IDS = ("ProsthesisWalk-v1", "ProsthesisDrop-v0")


def _terminate(env) -> None:
    """Step ``env`` (bare or wrapped) to a termination: a fall of the walker, an over-compression
    of the drop."""
    u = env.unwrapped
    if isinstance(u, ProsthesisWalkEnv):
        env.reset(seed=0)
        u.walker.cs[S_FELL] = 1.0
        action = np.zeros(env.action_space.shape, np.float32)
    else:
        env.reset(seed=0, options={"drop_height": 0.15, "load_mass": 50.0})
        action = np.array([-1.0], np.float32)
    for _ in range(100):
        _, _, term, trunc, _ = env.step(action)
        if term or trunc:
            break
    assert term and not trunc


@pytest.mark.parametrize("make", [ProsthesisWalkEnv, ProsthesisDropEnv,
                                  lambda: gym.make(ENV_IDS[0]), lambda: gym.make(ENV_IDS[1])])
def test_step_after_termination_raises_until_reset(make):
    env = make()
    _terminate(env)
    a = env.action_space.sample()
    with pytest.raises(ResetNeeded, match="episode has ended; call reset"):
        env.step(a)
    with pytest.raises(RuntimeError):  # also a RuntimeError, and Gymnasium's ResetNeeded
        env.step(a)
    env.reset(seed=1)
    env.step(a)  # a fresh episode steps again


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_step_after_truncation_raises_until_reset(env_id):
    """At the registration's limit the env itself ends the episode (it counts its steps: no extra
    wrapper, which Gymnasium's vector_entry_point mode forbids)."""
    env = gym.make(env_id)
    limit = gym.spec(env_id).max_episode_steps
    env.reset(seed=0)
    a = np.zeros(env.action_space.shape, np.float32)
    for i in range(limit):
        *_, term, trunc, _ = env.step(a)
        assert trunc == (i == limit - 1) and not term
    with pytest.raises(gym.error.ResetNeeded, match=EPISODE_ENDED):
        env.step(a)
    env.reset()
    env.step(a)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_a_time_limit_of_your_own_with_enforce_episode_end(env_id):
    from prosthesis_env.envs.episode import EnforceEpisodeEnd

    env = EnforceEpisodeEnd(gym.make(env_id, max_episode_steps=3))
    env.reset(seed=0)
    a = np.zeros(env.action_space.shape, np.float32)
    for _ in range(3):
        *_, term, trunc, _ = env.step(a)
    assert trunc and not term
    with pytest.raises(gym.error.ResetNeeded, match=EPISODE_ENDED):
        env.step(a)
    env.reset()
    env.step(a)


@pytest.mark.parametrize("env_id, bad", [
    ("ProsthesisWalk-v1", {"height_m": 1.0}),  # below the range the walker can be built at
    ("ProsthesisDrop-v0", {"load_mass": -1.0}),
])
def test_a_failed_reset_inside_gym_make_leaves_a_usable_error(env_id, bad):
    env = gym.make(env_id)  # PassiveEnvChecker, OrderEnforcing, TimeLimit, ... around the env
    env.reset(seed=0)
    env.step(env.action_space.sample())
    with pytest.raises(ValueError):
        env.reset(options=bad)
    # not the old episode stepped on silently, not a TypeError: the reset that failed is named
    with pytest.raises(ResetNeeded, match="reset"):
        env.step(env.action_space.sample())
    env.reset(seed=0)
    env.step(env.action_space.sample())


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_vector_envs_autoreset_across_episode_ends(env_id):
    n_steps = 8
    venv = gym.make_vec(env_id, num_envs=2, vectorization_mode="sync", max_episode_steps=3)
    venv.reset(seed=0)
    for _ in range(n_steps):  # several truncations each: the autoreset resets, never steps on
        venv.step(np.zeros((2, *venv.single_action_space.shape), np.float32))
    venv.close()
    pytest.importorskip("stable_baselines3")  # the extra `train`: SB3's own vector env next
    from stable_baselines3.common.env_util import make_vec_env

    sb3 = make_vec_env(env_id, n_envs=2, env_kwargs={"max_episode_steps": 3})
    sb3.seed(0)
    sb3.reset()
    for _ in range(n_steps):
        sb3.step(np.zeros((2, *sb3.action_space.shape), np.float32))
    sb3.close()


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_checkers_pass(env_id):
    from gymnasium.utils.env_checker import check_env

    check_env(gym.make(env_id).unwrapped)
    pytest.importorskip("stable_baselines3")  # the extra `train`
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    sb3_check_env(gym.make(env_id), warn=False)
