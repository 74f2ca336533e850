"""Issue 31: every env refuses non-real and None actions (ValueError naming the env), as it refuses a
wrong shape or a NaN.  The shared checker is ``prosthesis_env.envs.checks.check_action``; today it
casts with ``np.array(action, dtype=float64)``, which drops an imaginary part (a ComplexWarning) and
parses a string, so every env (the walk env too, when the shape is right) takes them.  Those cases
were strict xfails until the checker refused them (``checks.real_array``)."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest

import prosthesis_env  # noqa: F401  (registers the ids)

ENVS = [("ProsthesisDrop-v0", "damping"), ("ProsthesisDrop-v0", "both"), ("ProsthesisWalk-v1", "damping"),
        ("ProsthesisWalk-v1", "both")]
#: (name, action builder for n entries, whether today's checker already refuses it)
BAD = [
    ("none", lambda n: None, True),
    ("list-of-none", lambda n: [None] * n, True),
    ("complex", lambda n: np.full(n, 0.5 + 0.5j), False),
    ("complex-real-valued", lambda n: np.full(n, 0.5 + 0j), False),
    ("string", lambda n: "0.5" if n == 1 else ["0.5"] * n, False),
]


@pytest.mark.parametrize("name, make, refused_today", BAD, ids=[b[0] for b in BAD])
@pytest.mark.parametrize("env_id, mode", ENVS, ids=[f"{e}-{m}" for e, m in ENVS])
def test_every_env_refuses_non_real_and_none_actions(env_id, mode, name, make, refused_today, request):
    env = gym.make(env_id, action_mode=mode)
    n = env.action_space.shape[0]
    env.reset(seed=0)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # numpy's ComplexWarning: the point is whether it raises
            with pytest.raises(ValueError, match=env.unwrapped.env_name):
                env.step(make(n))
    finally:
        env.close()
