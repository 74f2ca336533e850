"""The batched ``ProsthesisDrop-v0`` (envs/drop_vector.py, docs/vector.md): the same episodes as
``SyncVectorEnv`` over ``gymnasium.make`` envs, step for step and bit for bit; spaces, seeds,
bad actions, render, and the vector entry point."""

import gymnasium as gym
import numpy as np
import pytest
from _helpers import RecordingSync, same_info
from gymnasium.vector import AutoresetMode, VectorEnv

import prosthesis_env  # noqa: F401
from prosthesis_env.envs.drop_vector import ProsthesisDropVectorEnv

ENV_ID = "prosthesis_env:ProsthesisDrop-v0"
# higher drops and heavier loads than the defaults: random soft actions over-compress the spring
# (terminations), the others land and are truncated at the time limit
HARSH = {"drop_height_range": (0.05, 0.3), "load_mass_range": (35.0, 60.0)}


def _run_against_sync(n, steps, mode, parallel, kw, limit=None, seed=11, action_seed=5, nan_at=None):
    """Step the batched env and the SyncVectorEnv reference with the same random actions; every
    output and info equal exactly.  ``nan_at``: (step, env) whose backend gets NaN velocities
    before that step in both (a physics failure).  Returns the counts of episode ends."""
    lim = {} if limit is None else {"max_episode_steps": limit}
    ref = RecordingSync([lambda: gym.make(ENV_ID, **lim, **kw) for _ in range(n)], autoreset_mode=mode)
    vec = gym.make_vec(ENV_ID, num_envs=n, vectorization_mode="vector_entry_point", autoreset_mode=mode,
                       parallel=parallel, **lim, **kw)
    assert isinstance(vec.unwrapped, ProsthesisDropVectorEnv) and vec.unwrapped.parallel is parallel
    rng = np.random.default_rng(action_seed)
    obs_r, _ = ref.reset(seed=seed)
    obs_v, info_v = vec.reset(seed=seed)
    assert obs_r.tobytes() == obs_v.tobytes()
    for i in range(n):
        same_info(info_v, ref.raw[i], i, "reset: ")
    ends = {"terminated": 0, "truncated": 0, "physics_error": 0}
    for t in range(steps):
        if nan_at is not None and t == nan_at[0]:
            ref.envs[nan_at[1]].unwrapped._backend.v[:] = np.nan
            vec.unwrapped.envs[nan_at[1]]._backend.v[:] = np.nan
        a = rng.uniform(-1.0, 1.0, size=vec.action_space.shape).astype(np.float32)
        out_r, out_v = ref.step(a), vec.step(a)
        assert out_r[0].tobytes() == out_v[0].tobytes(), f"step {t}: observations differ"
        assert out_v[0].dtype == np.float32
        for k, name in ((1, "rewards"), (2, "terminated"), (3, "truncated")):
            assert out_r[k].tobytes() == out_v[k].tobytes(), f"step {t}: {name} differ: {out_r[k]} vs {out_v[k]}"
        for i in range(n):
            same_info(out_v[4], ref.raw[i], i, f"step {t}: ")
        ends["terminated"] += int(out_v[2].sum())
        ends["truncated"] += int(out_v[3].sum())
        info = out_v[4].get("final_info", out_v[4])
        if "physics_error" in info:
            errors = info["physics_error"][info["_physics_error"]]
            ends["physics_error"] += sum(e is not None for e in errors)
    ref.close()
    vec.close()
    return ends


@pytest.mark.parametrize("mode,action_mode,parallel,limit", [
    (AutoresetMode.NEXT_STEP, "damping", False, None),  # the registered limit, 100 steps
    (AutoresetMode.SAME_STEP, "both", True, 60),
    (AutoresetMode.SAME_STEP, "damping", False, 40),
    (AutoresetMode.NEXT_STEP, "both", True, None),
])
def test_batched_env_equals_sync_vector_env(mode, action_mode, parallel, limit):
    n = 4
    ends = _run_against_sync(n, 400, mode, parallel, {"action_mode": action_mode, **HARSH}, limit=limit,
                             nan_at=(37, 2))
    # the run must have had every kind of episode end inside it, or it compared too little
    assert ends["truncated"] >= n and ends["terminated"] >= 2 and ends["physics_error"] == 1, ends


def test_batched_env_with_the_registered_arguments():
    """The registration's own task (default ranges, damping), 3 envs × 300 steps."""
    ends = _run_against_sync(3, 300, AutoresetMode.NEXT_STEP, False, {}, seed=3, action_seed=1)
    assert ends["truncated"] >= 3, ends


def test_spaces_seeds_and_render():
    n = 3
    vec = gym.make_vec(ENV_ID, num_envs=n, vectorization_mode="vector_entry_point", render_mode="rgb_array")
    assert isinstance(vec, VectorEnv) and isinstance(vec.unwrapped, ProsthesisDropVectorEnv) and vec.num_envs == n
    assert vec.unwrapped.max_episode_steps == 100  # the registration's
    single = gym.make(ENV_ID)
    assert vec.single_observation_space == single.observation_space
    assert vec.single_action_space == single.action_space
    assert vec.observation_space.shape == (n, 13) and vec.observation_space.dtype == np.float32
    assert vec.action_space.shape == (n, 1) and vec.action_space.dtype == np.float32
    assert vec.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    o1, info = vec.reset(seed=7)
    assert o1 in vec.observation_space and info["_drop_height_m"].all()
    assert not np.array_equal(o1[0], o1[1])  # env i is seeded 7 + i
    o_single, info_single = single.reset(seed=8)
    assert o1[1].tobytes() == o_single.tobytes() and info["load_mass_kg"][1] == info_single["load_mass_kg"]
    obs, rew, term, trunc, info = vec.step(vec.action_space.sample())
    assert obs in vec.observation_space and rew.shape == (n,) and rew.dtype == np.float64
    assert term.dtype == np.bool_ and trunc.dtype == np.bool_
    assert info["physics_error"].dtype == object and info["_physics_error"].all()
    frames = vec.render()
    assert len(frames) == n and frames[0].shape == (240, 320, 3) and frames[0].dtype == np.uint8
    o2, _ = vec.reset(seed=7)
    assert o1.tobytes() == o2.tobytes()
    o3, _ = vec.reset(seed=[8, 9, 10])  # a seed per env
    assert o3[0].tobytes() == o1[1].tobytes()
    vec.close()


def test_bad_actions_and_arguments():
    vec = gym.make_vec(ENV_ID, num_envs=2, vectorization_mode="vector_entry_point", action_mode="both")
    with pytest.raises(RuntimeError, match="reset"):
        vec.step(np.zeros((2, 2), np.float32))
    vec.reset(seed=0)
    for bad in (np.nan, np.inf):
        a = np.zeros((2, 2), np.float32)
        a[1, 1] = bad
        with pytest.raises(ValueError, match="ProsthesisDropVectorEnv: actions must be finite"):
            vec.step(a)
    with pytest.raises(ValueError, match=r"actions must have shape \(2, 2\)"):
        vec.step(np.zeros((2, 1), np.float32))
    with pytest.raises(ValueError, match=r"actions \(an array of shape \(2, 2\)\) must be real numbers"):
        vec.step("nonsense")
    with pytest.raises(ValueError, match="must be real numbers"):
        vec.step(np.full((2, 2), 0.5 + 0.5j))
    obs, *_ = vec.step(np.full((2, 2), 5.0, np.float32))  # clipped to +1, as the single env clips
    assert np.all(np.isfinite(obs))
    vec.close()
    with pytest.raises(ValueError, match="num_envs"):
        ProsthesisDropVectorEnv(num_envs=0)
    with pytest.raises(ValueError, match="autoreset_mode"):
        ProsthesisDropVectorEnv(num_envs=2, autoreset_mode="Disabled")
    with pytest.raises(ValueError, match="action_mode"):
        ProsthesisDropVectorEnv(num_envs=2, action_mode="stiffness")
    with pytest.raises(ValueError, match="render_mode"):
        ProsthesisDropVectorEnv(num_envs=2, render_mode="human")


def test_a_weight_set_on_one_env_holds_for_its_row():
    """set_attr on one env of the batch (SB3's, through agents/vec.py): its row's next step uses it."""
    vec = ProsthesisDropVectorEnv(num_envs=3)
    vec.reset(seed=0)
    vec.envs[1].alive_weight = 0.7
    _, rewards, _, _, info = vec.step(np.zeros((3, 1), np.float32))
    assert info["reward_alive"].tolist() == [0.1, 0.7, 0.1]
    vec.close()


def test_step_refuses_envs_never_reset():
    """A first reset with a reset_mask leaves the other envs without an episode: step says so
    (vector_base.BatchedVectorEnv), instead of running the compiled period on empty rows."""
    vec = ProsthesisDropVectorEnv(num_envs=2)
    vec.reset(seed=0, options={"reset_mask": np.array([True, False])})
    with pytest.raises(RuntimeError, match=r"never reset"):
        vec.step(np.zeros((2, 1), np.float32))
    vec.reset(options={"reset_mask": np.array([False, True])})
    obs, *_ = vec.step(np.zeros((2, 1), np.float32))
    assert np.all(np.isfinite(obs))
    vec.close()


def test_reset_mask_resets_only_those_envs():
    vec = ProsthesisDropVectorEnv(num_envs=3)
    vec.reset(seed=0)
    for _ in range(5):
        obs, *_ = vec.step(np.zeros((3, 1), np.float32))
    o, info = vec.reset(options={"reset_mask": np.array([False, True, False])})
    assert o[0].tobytes() == obs[0].tobytes() and o[2].tobytes() == obs[2].tobytes()
    assert o[1][12] == 0.0 and info["_load_mass_kg"].tolist() == [False, True, False]
    vec.close()


def test_vector_env_passes_gymnasiums_vector_checks():
    """What Gymnasium checks of a vector env's outputs (its own vector tests' data checks)."""
    from gymnasium.utils.env_checker import data_equivalence

    vec = gym.make_vec(ENV_ID, num_envs=2, vectorization_mode="vector_entry_point")
    vec.action_space.seed(0)
    a = vec.action_space.sample()
    o1, i1 = vec.reset(seed=5)
    s1 = vec.step(a)
    o2, i2 = vec.reset(seed=5)
    s2 = vec.step(a)
    assert data_equivalence((o1, i1, s1), (o2, i2, s2))  # same seed, same everything
    assert o1 in vec.observation_space and s1[0] in vec.observation_space
    vec.close()


def test_bench_measures_the_batched_drop_env():
    from prosthesis_env.commands.bench import SCENARIOS

    r = SCENARIOS["drop_vector_env"](n_envs=(2,), env_steps=20, repeats=1, sb3=False)
    assert r["n2"]["serial"] > 0 and r["n2"]["parallel"] > 0
