"""One gait for every patient: ``gait.similarity`` carries the reference patient's parameters to
another size by dynamic similarity (Hof 1996), and ``cadence_exponent`` to another speed."""

import math
from dataclasses import replace

import numpy as np
import pytest

from prosthesis_env.gait import controller as gc
from prosthesis_env.gait.walker import GaitParams

GEOM = (9.81, 0.08, 0.9, 0.4)  # gravity, ankle height, leg length, spring nominal: the model's, not scaled


def test_the_reference_patient_walks_the_same_vector_either_way():
    g = GaitParams()
    assert np.array_equal(g.vector(75.0, 1.75, *GEOM), replace(g, similarity=1.0).vector(75.0, 1.75, *GEOM))


def test_dynamic_similarity_scales_each_field_by_its_dimension():
    g = replace(GaitParams(), similarity=1.0)
    ref, vec = g.vector(75.0, 1.75, *GEOM), g.vector(60.0, 1.50, *GEOM)
    r, s = 60.0 / 75.0, 1.50 / 1.75
    ratio = {name: vec[i] / ref[i] for name, i in gc.P.items() if ref[i] != 0.0}
    assert ratio["swing_time"] == pytest.approx(math.sqrt(s)) and ratio["step_time"] == pytest.approx(math.sqrt(s))
    assert ratio["swing_clearance"] == pytest.approx(s) and ratio["pushoff_distance"] == pytest.approx(s)
    assert ratio["kp_swing_hip"] == pytest.approx(r * s) and ratio["pushoff_torque"] == pytest.approx(r * s)
    assert ratio["kd_swing_hip"] == pytest.approx(r * s ** 1.5)
    assert ratio["speed_gain"] == pytest.approx(r * math.sqrt(s))
    assert ratio["c_d"] == pytest.approx(1 / s) and ratio["c_v"] == pytest.approx(1 / math.sqrt(s))
    assert ratio["hip_torque_limit"] == pytest.approx(r * s)  # N·m: × mass (per kg) × s
    for name in ("place_angle", "land_phase", "v_target", "stance_knee", "handover_fraction"):
        assert ratio[name] == 1.0, name


def test_cadence_rises_with_the_commanded_speed():
    g = replace(GaitParams(), similarity=1.0, cadence_exponent=0.5)
    slow, fast = replace(g, v_target=0.8).vector(75.0, 1.75, *GEOM), replace(g, v_target=1.4).vector(75.0, 1.75, *GEOM)
    i = gc.P["swing_time"]
    assert slow[i] / fast[i] == pytest.approx((1.4 / 0.8) ** 0.5)
    # without similarity the speed changes the target only (the v0 / v1 gaits)
    legacy = replace(GaitParams(), cadence_exponent=0.5)
    assert replace(legacy, v_target=0.8).vector(75.0, 1.75, *GEOM)[i] == GaitParams().swing_time
