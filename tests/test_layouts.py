"""Every packed array is laid out once, by name: the order of each layout is pinned here, so a
slot moved in one place and not in its readers fails a test instead of a walk."""

import numpy as np
import pytest

from prosthesis_env.devices import device_state as ds
from prosthesis_env.gait import controller as gc
from prosthesis_env.gait.walker import GaitParams, WalkConfig, Walker


def test_device_slots_are_named_in_order():
    assert ds.DEV == ("k", "k_target", "beta", "beta_target", "rest", "tau", "k_rate", "knee_b", "knee_b_target",
                      "knee_tau", "fsm_phase", "fsm_time", "fsm_loaded")
    for i, name in enumerate(ds.DEV):
        assert getattr(ds, f"DEV_{name.upper()}") == i
    assert ds.NDEV == len(ds.DEV)


def test_the_walker_loads_its_device_through_the_named_slots():
    w = Walker(WalkConfig.load(overrides={"biped.prosthesis.kind": "semi_active"}))
    w.reset()
    w.start_device(12000.0, 900.0)
    assert w.device_state == (12000.0, 900.0)
    w.step(13000.0, 1000.0, damper_tau=0.015, k_rate=5.0e4, knee_damping=2.0)
    dev = w._dev
    assert dev[ds.DEV_K_TARGET] == 13000.0 and dev[ds.DEV_BETA_TARGET] == 1000.0
    assert dev[ds.DEV_TAU] == 0.015 and dev[ds.DEV_K_RATE] == 5.0e4
    # 10 sub-steps of 1 ms: k moved 10 x 50 N/m; beta lagged toward its command; the knee at its command
    assert dev[ds.DEV_K] == pytest.approx(12500.0)
    assert 900.0 < dev[ds.DEV_BETA] < 1000.0
    assert dev[ds.DEV_KNEE_B_TARGET] == 2.0 and dev[ds.DEV_KNEE_B] == 2.0
    assert w.device_state == (dev[ds.DEV_K], dev[ds.DEV_BETA]) and w.knee_damping == 2.0


def test_the_speed_gain_scales_with_the_patient_under_similarity():
    """``speed_gain`` (N·m per m/s) is a gain like the others: dynamic similarity scales it (× r·√s); the
    frozen v0 / v1 carry-over keeps it as their kept results were measured (unscaled)."""
    from dataclasses import replace

    g = GaitParams()
    i, k = gc.P["speed_gain"], gc.P["kp_trunk"]
    ref, big = g.vector(75.0, 1.75, 9.81, 0.08, 0.9, 0.4), g.vector(150.0, 1.75, 9.81, 0.08, 0.9, 0.4)
    assert ref[i] == big[i] == g.speed_gain and big[k] == pytest.approx(2.0 * ref[k])
    s = replace(g, similarity=1.0)
    ref, big = s.vector(75.0, 1.75, 9.81, 0.08, 0.9, 0.4), s.vector(150.0, 1.75, 9.81, 0.08, 0.9, 0.4)
    assert big[i] == pytest.approx(2.0 * g.speed_gain) and big[k] / ref[k] == pytest.approx(big[i] / ref[i])


def test_the_gait_parameter_vector_follows_the_dataclass():
    """The packed gait vector's named slots (controller.P) are the dataclass's fields, each put where
    its name says (a value written to the wrong slot fails here)."""
    from dataclasses import fields

    names = [f.name for f in fields(GaitParams) if f.name not in GaitParams.CONFIG_ONLY]
    assert set(names) <= set(gc.P), sorted(set(names) - set(gc.P))
    g = GaitParams()
    vec = g.vector(75.0, 1.75, 9.81, 0.08, 0.9, 0.4)
    for name in names:
        if not name.startswith(("kp_", "kd_")) and name != "pushoff_torque" \
                and not name.endswith("_torque_limit") and name != "heelrise_moment":
            assert vec[gc.P[name]] == getattr(g, name), name
    assert len(set(gc.P.values())) == len(gc.P)  # no two names share a slot
    assert np.isfinite(vec).all()


def test_each_named_index_of_the_gait_vector_is_its_slot():
    """The packed vector's slots are GaitParams' fields, then the model's (controller.PARAM_NAMES);
    the kernels read them by the I_* constants: each is the slot of the name it spells."""
    for name, i in gc.P.items():
        const = getattr(gc, f"I_{name.upper()}", None)
        if name.startswith("fsm_"):
            assert const is None or const == i
            continue
        assert const == i, name
    assert gc.I_FSM == gc.P["fsm_" + gc.FSM_NAMES[0]] and gc.NPARAM == len(gc.PARAM_NAMES)


def test_the_controller_state_slots_are_distinct():
    slots = {k: v for k, v in vars(gc).items() if k.startswith("S_") and isinstance(v, int)}
    width = {k: 4 if k in ("S_NOISE", "S_VC") else 1 for k in slots}  # four joints' states, four vertices
    cells = [i for k, v in slots.items() for i in range(v, v + width[k])]
    assert len(set(cells)) == len(cells)  # no two slots overlap
    assert 0 <= min(cells) and max(cells) < gc.NSTATE
    assert gc.S_VC == gc.NSTATE - 4  # the vertices' contact flags, last


def test_the_signal_columns_the_loop_writes_are_named_in_order():
    from prosthesis_env.gait import walk_kernel as wk

    named = {"time": wk.SIG_TIME, "acc_axial": wk.SIG_ACC_AXIAL, "acc_vertical": wk.SIG_ACC_VERTICAL,
             "socket_force": wk.SIG_SOCKET_FORCE, "pylon_rate": wk.SIG_PYLON_RATE, "com_x": wk.SIG_COM_X,
             "com_vx": wk.SIG_COM_VX, "pelvis_y": wk.SIG_PELVIS_Y, "tau_hip_r": wk.SIG_TAU,
             "clear_r": wk.SIG_CLEAR_R, "clear_l": wk.SIG_CLEAR_L, "stance": wk.SIG_STANCE, "x": wk.SIG_Q,
             "grf_x_r": wk.SIG_GRF, "phase": wk.SIG_PHASE}
    for name, col in named.items():
        assert wk.SIG[col] == name
    assert wk.SIG[wk.SIG_TAU:wk.SIG_TAU + 6] == tuple(f"tau_{j}" for j in ("hip_r", "knee_r", "ankle_r", "hip_l",
                                                                             "knee_l", "ankle_l"))
    from prosthesis_env.model.biped import COORDINATES
    renamed = {"base_x": "x", "base_y": "y", "pylon": "q_pylon"}  # the series' names of the coordinates
    assert wk.SIG[wk.SIG_Q:wk.SIG_Q + len(COORDINATES)] == tuple(renamed.get(c, c) for c in COORDINATES)
    assert wk.SIG[wk.SIG_GRF:wk.SIG_GRF + 4] == ("grf_x_r", "grf_y_r", "grf_x_l", "grf_y_l")


def test_the_walk_observation_is_one_table():
    """Names and bounds come from one table (walk_env.OBSERVATION); the compiled writer fills as many
    entries, and the space's bounds are the table's."""
    from prosthesis_env.envs import walk_terms
    from prosthesis_env.envs.walk_env import OBSERVATION, OBSERVATION_NAMES, ProsthesisWalkEnv

    assert len(OBSERVATION) == len(OBSERVATION_NAMES) == walk_terms._NOBS == 29
    assert OBSERVATION_NAMES[5] == "q_pylon" and OBSERVATION[5][1:] == (0.0, 1.0)
    assert OBSERVATION_NAMES[20] == "stump_accel_axial_g" and OBSERVATION_NAMES[-1] == "k_command"
    env = ProsthesisWalkEnv()
    assert np.array_equal(env.observation_space.low, np.array([lo for _, lo, _ in OBSERVATION], np.float32))
    assert np.array_equal(env.observation_space.high, np.array([hi for _, _, hi in OBSERVATION], np.float32))


def test_the_step_tuples_and_counters_are_read_by_name():
    """The positions in model_views' and ws_views' tuples that code reads outside their unpacking,
    and the step counters: a 0.2-s walk counts its steps in C_STEPS, and nothing else there."""
    from prosthesis_env.commands.walk import run_walk
    from prosthesis_env.physics import stepper as sp

    _, w, *_ = run_walk(0.2)
    mf, mi, wsf, wsi = w.sim.kernel_arrays()
    model = sp.model_views(mf, mi)
    assert model[sp.MODEL_MU] == w.sim.arrays.mu
    ws = sp.ws_views(wsf, wsi)
    n, nv = w.sim.n, w.sim.nv
    assert ws[sp.WS_POS].shape == (n, 2) and ws[sp.WS_ANG].shape == (n,)
    assert ws[sp.WS_JX].shape == ws[sp.WS_JY].shape == (n,) and ws[sp.WS_GAP].shape == (nv,)
    assert not w.fell and w.counts.shape == (sp.NCOUNTS,)
    assert w.counts[sp.C_STEPS] == round(0.2 / w.h)
    assert w.counts[sp.C_PIVOTS] > 0 and w.counts[sp.C_SATURATED] == 0


def test_the_manual_s_observation_table_is_the_observation_table():
    """The class docstring's Observation Space table (its rows, bounds) is walk_env.OBSERVATION's."""
    import math
    import re

    from prosthesis_env.envs.walk_env import OBSERVATION, PATIENT_RANGES, ProsthesisWalkEnv

    def number(text):
        return {"-π": -math.pi, "π": math.pi}.get(text) or float(text)

    doc = ProsthesisWalkEnv.__doc__
    section = doc[doc.index("## Observation Space"):doc.index("## Rewards")]
    seen = []
    for m in re.finditer(r"^\s*\| (\d+)(?:–(\d+))?\s*\|[^|]*\|\s*(\S+)\s*\|\s*(\S+)\s*\|", section, re.M):
        first, last = int(m[1]), int(m[2] or m[1])
        for i in range(first, last + 1):
            name, low, high = OBSERVATION[i]
            if first != last and "pylon" in name:
                continue  # the velocities' row names its pylon exception in words
            assert (number(m[3]), number(m[4])) == (low, high), (i, name)
            seen.append(i)
    assert sorted(seen) == [i for i, (name, *_) in enumerate(OBSERVATION) if name != "v_pylon"]
    # the randomize ranges the manual states are the ones refused outside
    (m_lo, m_hi), _ = PATIENT_RANGES["mass_kg"]
    (h_lo, h_hi), _ = PATIENT_RANGES["height_m"]
    (f_lo, f_hi), _ = PATIENT_RANGES["friction"]
    assert f"mass [{m_lo:g}, {m_hi:g}] kg, height [{h_lo:g}, {h_hi:g}] m, μ [{f_lo:g}, {f_hi:g}]" in doc


def test_the_kernels_coordinate_names_are_the_model_s():
    from prosthesis_env.gait.motor_noise import NOISE_JOINTS
    from prosthesis_env.model.biped import COORDINATES, IDX

    short = ("BX", "BY", "PEL", "HIP_R", "PYL", "KNEE_R", "ANK_R", "HIP_L", "KNEE_L", "ANK_L")
    assert [getattr(gc, s) for s in short] == [IDX[n] for n in COORDINATES] == list(range(len(COORDINATES)))
    assert [COORDINATES[i] for i in NOISE_JOINTS] == ["hip_r", "hip_l", "knee_l", "ankle_l"]
