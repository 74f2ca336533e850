"""The heel rise of terminal stance (gait.controller.heel_rise): off by default, its profile, its checks."""

import numpy as np
import pytest

from prosthesis_env.commands.walk import default_walk_config_path
from prosthesis_env.config import ConfigError
from prosthesis_env.gait import controller as gc
from prosthesis_env.gait.walker import GaitParams, WalkConfig, Walker


def _vec(**kw):
    return GaitParams(step_time=0.5, **kw).vector(75.0, 1.75, 9.81, 0.08, 0.9, 0.1)


def test_off_by_default_passes_the_push_off_through():
    assert GaitParams().heelrise_moment == 0.0
    p = _vec()
    for t in (0.0, 0.45, 0.55, 0.9):
        for ankle in (gc.ANK_L, gc.ANK_R):
            assert gc.heel_rise(p, t, ankle, 37.5) == (37.5, 1.0)


def test_profile_rises_peaks_and_falls_with_the_pd_released():
    # nominal cycle 2 x 0.5 s: start 0.4 -> 0.4 s, peak 0.52 -> 0.52 s, end 0.65 -> 0.65 s
    p = _vec(heelrise_moment=1.5, heelrise_release=0.8, heelrise_pushoff=0.5)
    peak = 1.5 * 75.0
    tau, rel = gc.heel_rise(p, 0.3, gc.ANK_L, 10.0)
    assert tau == pytest.approx(5.0) and rel == 1.0  # before the start: half the push-off, PD intact
    tau, rel = gc.heel_rise(p, 0.52, gc.ANK_L, 0.0)
    assert tau == pytest.approx(peak) and rel == pytest.approx(0.2)
    tau, rel = gc.heel_rise(p, 0.46, gc.ANK_L, 0.0)
    assert 0.0 < tau < peak and 0.2 < rel < 1.0
    tau, rel = gc.heel_rise(p, 0.7, gc.ANK_L, 0.0)
    assert tau == 0.0 and rel == pytest.approx(0.2)  # after the end: no moment, the PD stays released
    # the prosthetic ankle: none unless prosthetic_heelrise_scale > 0
    assert gc.heel_rise(p, 0.52, gc.ANK_R, 10.0) == (10.0, 1.0)
    q = _vec(heelrise_moment=1.5, heelrise_release=0.8, heelrise_pushoff=0.5, prosthetic_heelrise_scale=0.5)
    tau, rel = gc.heel_rise(q, 0.52, gc.ANK_R, 10.0)
    assert tau == pytest.approx(5.0 + 0.5 * peak) and rel == pytest.approx(0.6)


@pytest.mark.parametrize("kw", [{"heelrise_moment": -0.1}, {"heelrise_release": 1.5},
                                {"heelrise_start": 0.6, "heelrise_peak": 0.5},
                                {"heelrise_peak": 0.7, "heelrise_end": 0.65}, {"heelrise_pushoff": -1.0},
                                {"prosthetic_heelrise_scale": -0.5}])
def test_bad_settings_are_refused(kw):
    with pytest.raises(ConfigError):
        GaitParams(**kw)


def test_the_other_settings_do_nothing_while_the_moment_is_zero():
    runs = []
    for ov in ({}, {"gait.heelrise_release": 1.0, "gait.heelrise_pushoff": 0.0, "gait.heelrise_start": 0.1,
                    "gait.prosthetic_heelrise_scale": 1.0}):
        w = Walker(WalkConfig.load(default_walk_config_path(), ov), max_seconds=3)
        w.reset()
        assert w.run(2.5)
        runs.append(np.concatenate([w.sim.q, w.sim.v, w.signals()["tau_ankle_l"]]))
    assert np.array_equal(runs[0], runs[1])
