"""The swing's committed placement (``GaitParams.place_commit``, gait/controller.py, docs/walking.md)."""

import pathlib

import pytest

from prosthesis_env.commands.walk import run_walk
from prosthesis_env.config import ConfigError
from prosthesis_env.gait.walker import GaitParams

CANDIDATE = str(pathlib.Path(__file__).resolve().parents[1] / "configs" / "gait" / "candidate_bars.yaml")


def _start(seed, commit, config=CANDIDATE):
    out, w, *_ = run_walk(8.0, "constant", {"gait.place_commit": commit}, config=config, seed=seed,
                          angle_noise=0.05, speed_noise=0.05)
    return out, w


def test_committed_placement_keeps_a_late_swing_from_chasing_the_body():
    # candidate_bars.yaml (no commit) falls in the robustness table's perturbed start of seed 6: its
    # late sound swing waited above an ever further target while the prosthetic leg pushed on;
    # committed at 1.3 swing times the same start walks
    free, w = _start(6, 0.0)
    assert free["fell"] and 4.0 < w.time < 4.5
    committed, _ = _start(6, 1.3)
    assert not committed["fell"]


def test_commit_leaves_a_swing_that_keeps_its_plan_alone():
    # the default patient's swings, from the nominal start on, end before 1.3 swing times: committed
    # or not (0: never), the walk is the same to the bit; a commit early in the swing is not
    base, *_ = run_walk(10.0, "constant", {"gait.place_commit": 0.0})
    same, *_ = run_walk(10.0, "constant")  # the default gait's 1.3
    early, *_ = run_walk(10.0, "constant", {"gait.place_commit": 0.9})
    skip = {"sim_s_per_wall_s"}
    assert {k: v for k, v in same.items() if k not in skip} == {k: v for k, v in base.items() if k not in skip}
    assert early["peak_stump_decel_g_mean"] != base["peak_stump_decel_g_mean"]


@pytest.mark.parametrize("value", [-1.0, 0.5, float("nan")])
def test_bad_commit_is_refused(value):
    with pytest.raises(ConfigError, match="place_commit"):
        GaitParams(place_commit=value)
