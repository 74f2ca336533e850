"""The short soak (scripts/soak.py): random, bang-bang and extreme actions over every registered
env id and action mode with randomised patients, no NaN, no exception, no physics error."""

from __future__ import annotations

import pytest
from _helpers import load_script


@pytest.fixture(scope="module")
def soak():
    return load_script("soak")


def test_short_soak_finds_nothing(soak):
    res = soak.soak(1500, seed=0)
    t = res["total"]
    combos = {(r["env_id"], r["action_mode"], r["policy"]) for r in res["runs"]}
    assert {"ProsthesisWalk-v1", "ProsthesisDrop-v0", "ProsthesisKnee-v0"} == {c[0] for c in combos}
    assert {("ProsthesisWalk-v1", m) for m in ("damping", "stiffness", "both")} <= {c[:2] for c in combos}
    assert t["steps"] >= 1400 and t["episodes"] > 0
    assert t["nonfinite_obs"] == t["nonfinite_reward"] == t["obs_outside_space"] == 0
    assert t["exceptions"] == 0, [r["exception_kinds"] for r in res["runs"] if r["exceptions"]]
    assert t["physics_errors"] == 0
    assert res["ok"]


def test_soak_counts_what_goes_wrong(soak, monkeypatch):
    """The counters can fail: an env whose step raises is counted as exceptions, and not ok."""
    from prosthesis_env.envs.drop_env import ProsthesisDropEnv

    def broken(self, action):
        raise FloatingPointError("boom")

    monkeypatch.setattr(ProsthesisDropEnv, "step", broken)
    r = soak.soak_one("ProsthesisDrop-v0", "damping", "uniform", 5, seed=0)
    assert r["exceptions"] == 5 and r["steps"] == 0 and "FloatingPointError: boom" in r["exception_kinds"]
