"""The batched ``ProsthesisWalk-v1`` and ``ProsthesisKnee-v0`` (envs/walk_vector.py, docs/vector.md):
the same episodes as ``SyncVectorEnv`` over ``gymnasium.make`` envs, step for step."""

import gymnasium as gym
import numpy as np
import pytest
from _helpers import same_batched
from gymnasium.vector import AutoresetMode, VectorEnv

import prosthesis_env  # noqa: F401
from prosthesis_env.envs.walk_env import GaitMetricsAtEpisodeEnd
from prosthesis_env.envs.walk_vector import ProsthesisKneeVectorEnv, ProsthesisWalkVectorEnv

ENV_ID = "prosthesis_env:ProsthesisWalk-v1"
KNEE_ID = "prosthesis_env:ProsthesisKnee-v0"
# patients across the ranges that hold (docs/walking.md), started far off the gait cycle (a large
# reset_angle_noise): some fall (terminations); short episodes: truncations too
RANDOMIZE = {"mass_kg": [55.0, 100.0], "height_m": [1.70, 1.90], "friction": [0.6, 1.0],
             "beta_scale": [0.5, 1.5], "tau_s": [0.005, 0.03]}
ANGLE_NOISE = 0.3
LIMIT = 120


def _sync(n, mode, env_id=ENV_ID, **kw):
    def make():
        return GaitMetricsAtEpisodeEnd(gym.make(env_id, max_episode_steps=LIMIT, **kw))
    return gym.vector.SyncVectorEnv([make for _ in range(n)], autoreset_mode=mode)


def _run_against_sync(env_id, n, steps, mode, parallel, kw, seed=11, action_seed=5):
    """Step the batched env and the SyncVectorEnv reference with the same random actions; every
    output and info array equal exactly, dtypes included.  Returns the counts of terminations and
    truncations."""
    ref = _sync(n, mode, env_id, **kw)
    vec = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", max_episode_steps=LIMIT,
                       autoreset_mode=mode, parallel=parallel, **kw)
    rng = np.random.default_rng(action_seed)
    obs_r, info_r = ref.reset(seed=seed)
    obs_v, info_v = vec.reset(seed=seed)
    assert np.array_equal(obs_r, obs_v)
    same_batched(info_v, info_r, "reset: ")
    ends = {"terminated": 0, "truncated": 0}
    for t in range(steps):
        a = rng.uniform(-1.0, 1.0, size=vec.action_space.shape).astype(np.float32)
        out_r, out_v = ref.step(a), vec.step(a)
        assert np.array_equal(out_r[0], out_v[0]), f"step {t}: observations differ"
        assert out_v[0].dtype == np.float32
        for k, name in ((1, "rewards"), (2, "terminated"), (3, "truncated")):
            assert np.array_equal(out_r[k], out_v[k]), f"step {t}: {name} differ: {out_r[k]} vs {out_v[k]}"
        same_batched(out_v[4], out_r[4], f"step {t}: ")
        ends["terminated"] += int(out_v[2].sum())
        ends["truncated"] += int(out_v[3].sum())
    ref.close()
    vec.close()
    return vec, ends


def test_a_weight_set_on_one_env_holds_for_that_env_only():
    """Each row's reward uses its own env's weights and thresholds (SB3's ``set_attr(..., indices=[1])``):
    the batch equals a SyncVectorEnv whose env 1 carries the same change, and env 1's reward moved."""
    n, kw = 3, {"asymmetry_weight": 40.0}
    ref = _sync(n, AutoresetMode.NEXT_STEP, **kw)
    vec = gym.make_vec(ENV_ID, num_envs=n, vectorization_mode="vector_entry_point", max_episode_steps=LIMIT,
                       parallel=False, **kw)
    ref.envs[1].unwrapped.deceleration_weight = 0.0
    ref.envs[1].unwrapped.speed_weight = 7.0
    ref.envs[2].unwrapped.comfort_decel_g = 0.1
    vec.envs[1].deceleration_weight = 0.0
    vec.envs[1].speed_weight = 7.0
    vec.envs[2].comfort_decel_g = 0.1
    assert np.array_equal(ref.reset(seed=3)[0], vec.reset(seed=3)[0])
    rng = np.random.default_rng(0)
    for t in range(60):
        a = rng.uniform(-1.0, 1.0, size=vec.action_space.shape).astype(np.float32)
        out_ref, out_vec = ref.step(a), vec.step(a)
        assert np.array_equal(out_ref[1], out_vec[1]), f"step {t}"
        assert out_vec[4]["reward_deceleration"][1] == 0.0
    assert vec.envs[0].speed_weight != 7.0 and out_vec[4]["reward_speed"][1] != 0.0
    ref.close()
    vec.close()


@pytest.mark.parametrize("mode,parallel", [(AutoresetMode.NEXT_STEP, False), (AutoresetMode.SAME_STEP, True)])
def test_batched_env_equals_sync_vector_env(mode, parallel):
    kw = {"randomize": RANDOMIZE, "metrics_every": 50, "reset_angle_noise": ANGLE_NOISE,
          # the registered task (both, the whole stride) on one; damping in the loading window, the
          # step-time SI's own weight and the SIs observed on the other
          **({"deceleration_window_s": 0.2, "action_mode": "damping", "asymmetry_time_weight": 10.0,
              "observe_symmetry": True, "observe_fitting": True} if parallel else {})}
    n = 4
    vec, ends = _run_against_sync(ENV_ID, n, 300, mode, parallel, kw)
    assert isinstance(vec.unwrapped, ProsthesisWalkVectorEnv) and vec.unwrapped.parallel is parallel
    assert vec.single_observation_space.shape == ((35,) if parallel else (29,))
    # the run must have had both kinds of episode end inside it, or it compared too little
    assert ends["truncated"] >= n and ends["terminated"] >= 1, ends


@pytest.mark.parametrize("action_mode,mode,parallel", [("knee", AutoresetMode.NEXT_STEP, False),
                                                       ("knee_pylon", AutoresetMode.SAME_STEP, True)])
def test_batched_knee_env_equals_sync_vector_env(action_mode, mode, parallel):
    """ProsthesisKnee batched: the knee's damping command reaches each walker, its observation
    entries, ``reward_knee`` and infos are the single env's.  On the v0 gait random knee actions make
    the patient fall within ~1 s (9 falls in each run), so the run holds falls' autoresets (on the
    v1 gait the patient mostly walks on through them: its runs end by truncation)."""
    kw = {"action_mode": action_mode, "randomize": {k: RANDOMIZE[k] for k in ("mass_kg", "beta_scale", "tau_s")},
          "metrics_every": 50, "gait": "v0", **({"observe_fitting": True} if parallel else {})}
    vec, ends = _run_against_sync(KNEE_ID, 3, 300, mode, parallel, kw)
    assert isinstance(vec.unwrapped, ProsthesisKneeVectorEnv) and vec.unwrapped.parallel is parallel
    assert vec.single_observation_space.shape == ((36,) if parallel else (32,))
    assert ends["terminated"] >= 3, ends


def test_knee_vector_env_refuses_pybullet():
    with pytest.raises(ValueError, match="ProsthesisKneeVectorEnv.*pybullet.*lcp"):
        gym.make_vec(KNEE_ID, num_envs=2, vectorization_mode="vector_entry_point", backend="pybullet")


def test_spaces_seeds_and_render():
    n = 3
    vec = gym.make_vec(ENV_ID, num_envs=n, vectorization_mode="vector_entry_point", render_mode="rgb_array")
    assert isinstance(vec, VectorEnv) and vec.num_envs == n
    single = gym.make(ENV_ID)
    assert vec.single_observation_space == single.observation_space
    assert vec.single_action_space == single.action_space
    assert vec.observation_space.shape == (n, 29) and vec.observation_space.dtype == np.float32
    assert vec.action_space.shape == (n, 2) and vec.action_space.dtype == np.float32
    assert vec.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    o1, _ = vec.reset(seed=7)
    assert o1 in vec.observation_space
    assert not np.array_equal(o1[0], o1[1])  # env i is seeded 7 + i
    o_single, _ = single.reset(seed=8)
    assert np.array_equal(o1[1], o_single)
    obs, rew, term, trunc, _ = vec.step(vec.action_space.sample())
    assert obs in vec.observation_space and rew.shape == (n,) and rew.dtype == np.float64
    assert term.dtype == np.bool_ and trunc.dtype == np.bool_
    frames = vec.render()
    assert len(frames) == n and frames[0].ndim == 3
    with pytest.raises(ValueError, match="actions"):
        vec.step(np.full((n, 1), np.nan, np.float32))
    with pytest.raises(ValueError, match="actions"):
        vec.step(np.zeros((n + 1, 1), np.float32))
    o2, _ = vec.reset(seed=7)
    assert np.array_equal(o1, o2)
    vec.close()



@pytest.mark.parametrize("env_id", [ENV_ID, KNEE_ID])
@pytest.mark.parametrize("how", ["deepcopy", "pickle"])
def test_a_copy_of_the_batched_env_continues_bit_for_bit(env_id, how):
    """A copy (``copy.deepcopy`` or a pickle round trip) taken mid-episode steps exactly as the
    original: its walkers are bound to its own batch again (they had left it, and diverged)."""
    import copy
    import pickle

    vec = gym.make_vec(env_id, num_envs=3, vectorization_mode="vector_entry_point").unwrapped
    vec.reset(seed=4)
    rng = np.random.default_rng(0)
    for _ in range(60):
        vec.step(rng.uniform(-1, 1, vec.action_space.shape).astype(np.float32))
    twin = copy.deepcopy(vec) if how == "deepcopy" else pickle.loads(pickle.dumps(vec))
    for e_twin, e in zip(twin.envs, vec.envs):
        assert e_twin.walker is not e.walker
    for t in range(80):
        a = rng.uniform(-1, 1, vec.action_space.shape).astype(np.float32)
        out, out_twin = vec.step(a), twin.step(a)
        assert np.array_equal(out[0], out_twin[0]), f"step {t}: observations differ"
        for k in (1, 2, 3):
            assert np.array_equal(out[k], out_twin[k]), f"step {t}"
        same_batched(out_twin[4], out[4], f"step {t}: ")
    # the copy's walkers are rows of its own batch: its state arrays share their memory
    for i, e in enumerate(twin.envs):
        assert np.shares_memory(e.walker.sim.q, twin._physics.batch.arrays["q"][i])


def test_num_envs_is_bounded():
    with pytest.raises(ValueError, match="num_envs: at most 4096"):
        ProsthesisWalkVectorEnv(num_envs=100_000)
