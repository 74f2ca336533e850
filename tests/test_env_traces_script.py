"""scripts/env_traces.py: the hashes it prints repeat, and they see a change of the walk."""


import pytest
from _helpers import load_script


@pytest.fixture(scope="module")
def traces():
    return load_script("env_traces")


def test_a_trace_repeats_and_a_changed_walk_changes_it(traces):
    a = traces.single("ProsthesisWalk-v1", 60, {})
    assert a == traces.single("ProsthesisWalk-v1", 60, {}) and len(a) == 16
    assert traces.single("ProsthesisWalk-v1", 60, {"config": {"gait.activation_time": 0.01}}) != a
    b = traces.batched("ProsthesisWalk-v1", 20, {})
    assert b == traces.batched("ProsthesisWalk-v1", 20, {})


def test_the_script_prints_one_line_a_case_and_refuses_unknown_ones(traces, capsys):
    assert traces.main(["walk_v0", "batched_knee", "--scale", "0.02"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert [line.split()[0] for line in lines] == ["walk_v0", "batched_knee"]
    with pytest.raises(SystemExit):
        traces.main(["no_such_case"])
