"""Small helpers shared by the test modules (pytest puts tests/ on sys.path)."""

from __future__ import annotations

import importlib.util
import math
import pathlib

import gymnasium as gym
import numpy as np


def same(a, b) -> bool:
    """Equal, NaN == NaN, recursively over dicts (infos and gait metrics compared step for step)."""
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
    if isinstance(a, float) and isinstance(b, float):
        return (math.isnan(a) and math.isnan(b)) or a == b
    return a == b


def load_script(name: str):
    """The module of ``scripts/<name>.py`` (the scripts are not a package), run once."""
    path = pathlib.Path(__file__).resolve().parents[1] / "scripts" / f"{name}.py"
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


# --- a batched vector env against SyncVectorEnv (tests/test_walk_vector.py, tests/test_drop_vector.py) ---

#: keys another installed library's patch of gymnasium's TimeLimit adds to the reference's infos
#: (seen once torchrl's GymEnv has run in the same process: the legacy "TimeLimit.truncated")
FOREIGN_KEYS = ("TimeLimit.truncated",)


class RecordingSync(gym.vector.SyncVectorEnv):
    """SyncVectorEnv keeping each env's own info dicts of the last call (its batching cannot put
    a value that is None in one env beside a number in another, e.g. a walk's SI, a drop's
    impact time, so it is not used here)."""

    def reset(self, **kw):
        self.raw = [{} for _ in range(self.num_envs)]
        return super().reset(**kw)

    def step(self, actions):
        self.raw = [{} for _ in range(self.num_envs)]
        return super().step(actions)

    def _add_info(self, vector_infos, env_info, env_num):
        self.raw[env_num].update(env_info)
        return vector_infos


def same_value(got, want, where):
    if isinstance(want, np.ndarray):
        assert isinstance(got, np.ndarray) and np.array_equal(got, want), where
    elif want is None:
        assert got is None, where
    elif isinstance(want, str):
        assert got == want, where
    else:
        assert got == want or (np.isnan(want) and np.isnan(got)), (where, got, want)


def same_batched(got: dict, want: dict, where=""):
    """Two batched infos are the same: the same keys, and each array of the same dtype and shape
    with the same entries (NaN == NaN; an object array's entries of the same type)."""
    keys_g = {k for k in got if k not in FOREIGN_KEYS and k.lstrip("_") not in FOREIGN_KEYS}
    keys_w = {k for k in want if k not in FOREIGN_KEYS and k.lstrip("_") not in FOREIGN_KEYS}
    assert keys_g == keys_w, f"{where}keys differ: {sorted(keys_g ^ keys_w)}"
    for key in keys_w:
        g, w = got[key], want[key]
        if isinstance(w, dict):
            same_batched(g, w, f"{where}{key}.")
            continue
        assert isinstance(g, np.ndarray) and g.dtype == w.dtype and g.shape == w.shape, \
            (f"{where}{key}", getattr(g, "dtype", type(g)), w.dtype)
        if w.dtype == object:
            for j, (x, y) in enumerate(zip(g, w)):
                assert type(x) is type(y), (f"{where}{key}[{j}]", type(x), type(y))
                same_value(x, y, f"{where}{key}[{j}]")
        else:
            assert np.array_equal(g, w, equal_nan=w.dtype.kind in "fc"), f"{where}{key}: {g} vs {w}"


def same_info(vec: dict, raw: dict, i: int, where=""):
    """Env ``i``'s part of the batched info ``vec`` is exactly its own info ``raw``."""
    for key, want in raw.items():
        if key in FOREIGN_KEYS:
            continue
        assert vec.get(f"_{key}") is not None and vec[f"_{key}"][i], f"{where}{key} missing for env {i}"
        if isinstance(want, dict):
            same_info(vec[key], want, i, f"{where}{key}.")
        else:
            same_value(vec[key][i], want, f"{where}{key}[{i}]")
    extra = [k for k, m in vec.items() if k.startswith("_") and m[i] and k[1:] not in raw]
    assert not extra, f"{where}: env {i} has keys its own info has not: {extra}"
