"""The trailing leg's pre-swing (gait.controller.preswing_time) and its prosthetic scale."""

import numpy as np
import pytest

from prosthesis_env.config import ConfigError
from prosthesis_env.gait import controller as gc
from prosthesis_env.gait.walker import GaitParams, WalkConfig, Walker
from prosthesis_env.resources import gait_config_path


def _preswing_by_trailing_side(overrides, seconds=8.0, t_start=3.0):
    """Mean pre-swing duration (s) of each trailing leg (0 prosthetic, 1 sound), from the phase signal."""
    w = Walker(WalkConfig.load(gait_config_path("v0"), overrides), max_seconds=seconds + 1)
    w.reset()
    assert w.run(seconds)
    s = w.signals()
    t, ph, st = s["time"], s["phase"], s["stance"]
    out = {0: [], 1: []}
    start = None
    for k in range(1, len(t)):
        if ph[k] == gc.PH_PRESWING and ph[k - 1] != gc.PH_PRESWING:
            start = t[k]
        elif ph[k] == gc.PH_SINGLE and ph[k - 1] == gc.PH_PRESWING and start is not None and t[k] > t_start:
            # in pre-swing the trunk is on the leading leg: the trailing one is the other
            out[1 - int(st[k - 1])].append(t[k] - start)
    return {side: float(np.mean(v)) for side, v in out.items()}, w.config.gait.max_preswing_time


def test_scale_sets_the_prosthetic_side_only():
    p = GaitParams(max_preswing_time=0.12, prosthetic_preswing_scale=0.75).vector(75.0, 1.75, 9.81, 0.08, 0.9, 0.1)
    assert gc.preswing_time(p, 0) == pytest.approx(0.09)
    assert gc.preswing_time(p, 1) == pytest.approx(0.12)


def test_prosthetic_foot_leaves_at_the_timeout_and_the_scale_moves_it():
    # the v0 gait's prosthetic trailing foot, unloading on its extending pylon spring, stays on the
    # ground until the timeout (its pre-swing lasts max_preswing_time, the sound one's ends earlier at
    # the toe-off): the step-time asymmetry of docs/walking.md; the scale lengthens that side's only
    base, tmax = _preswing_by_trailing_side({})
    assert base[0] == pytest.approx(tmax, abs=2e-3)
    assert base[1] < tmax - 0.02
    longer, _ = _preswing_by_trailing_side({"gait.prosthetic_preswing_scale": 1.1})
    assert longer[0] == pytest.approx(1.1 * tmax, abs=2e-3)


@pytest.mark.parametrize("value", [0.0, -0.5, float("nan")])
def test_bad_scale_is_refused(value):
    with pytest.raises(ConfigError, match="prosthetic_preswing_scale"):
        GaitParams(prosthetic_preswing_scale=value)


def test_released_sound_ankle_plantarflexes_to_toe_off():
    # on the v0 gait (the settings at 1), held by its stance loop the sound ankle leaves the ground
    # near neutral; released in pre-swing (gain 0.1, a third of its push-off) the unloading foot
    # plantarflexes as a person's does (the default gait is tuned with it released)
    from prosthesis_env.commands.walk import run_walk

    v0 = gait_config_path("v0")
    held, *_ = run_walk(10.0, "constant", config=v0)
    released, *_ = run_walk(10.0, "constant",
                            {"gait.sound_preswing_ankle_gain": 0.1, "gait.sound_preswing_pushoff": 0.3}, config=v0)
    assert not held["fell"] and not released["fell"]
    assert held["ankle_toe_off_deg_l"] > -4.0
    assert released["ankle_toe_off_deg_l"] < -10.0


def _preswing_inputs(trailing, gain=1.0, push=1.0):
    """The controller's (tau, K, B, qref) rows in pre-swing, ``trailing`` the trailing leg (0
    prosthetic, 1 sound), from a fixed quiet state with the centre of mass ahead of the feet (so the
    push-off is on and the ankle loops are not saturated)."""
    rng = np.random.default_rng(0)
    q, v = rng.normal(0, 0.05, 10), rng.normal(0, 0.05, 10)
    pos, ang = np.zeros((10, 2)), np.zeros(10)
    pos[:, 1] = np.linspace(1.0, 0.1, 10)
    p = GaitParams(sound_preswing_ankle_gain=gain, sound_preswing_pushoff=push).vector(75.0, 1.75, 9.81, 0.08, 0.9, 0.1)
    cs = np.zeros(gc.NSTATE)
    cs[gc.S_STANCE] = 1 - trailing  # in pre-swing the trunk is on the leading leg
    cs[gc.S_PHASE] = gc.PH_PRESWING
    cs[gc.S_TPH] = 0.05
    tau, K, B, qref = (np.zeros(10) for _ in range(4))
    gc.gait_control(p, cs, q, v, pos, ang, np.full(10, 5.0), np.zeros((10, 2)), 0.5, 1.2, 1e-3, tau, K, B, qref)
    return np.stack([tau, K, B, qref])


@pytest.mark.parametrize("trailing", [0, 1])
def test_sound_preswing_settings_act_on_the_sound_trailing_ankle_only(trailing):
    base = _preswing_inputs(trailing)
    ankle = gc.ANK_L if trailing == 1 else None
    # the gain scales the sound ankle's loop (stiffness, damping), the share its push-off torque
    for kwargs, rows in (({"gain": 0.1}, [1, 2]), ({"push": 0.1}, [0])):
        changed = np.argwhere(_preswing_inputs(trailing, **kwargs) != base)
        if ankle is None:  # the prosthetic trailing ankle (a device) keeps its loop
            assert changed.size == 0, kwargs
        else:
            assert sorted(set(changed[:, 1])) == [ankle] and sorted(set(changed[:, 0])) == rows, kwargs


@pytest.mark.parametrize("name", ["sound_preswing_ankle_gain", "sound_preswing_pushoff"])
@pytest.mark.parametrize("value", [-0.1, 1.5, float("nan")])
def test_bad_sound_preswing_setting_is_refused(name, value):
    with pytest.raises(ConfigError, match=name):
        GaitParams(**{name: value})
