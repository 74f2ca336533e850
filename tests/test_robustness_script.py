"""scripts/robustness.py's fall count over many perturbed starts (``--starts``)."""

import importlib.util
import pathlib

import pytest

REPO = pathlib.Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def robustness():
    spec = importlib.util.spec_from_file_location("robustness", REPO / "scripts" / "robustness.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_falls_are_counted_by_seed_with_their_time(robustness):
    # candidate_bars.yaml falls in the table's perturbed start of seed 6 at 4.2 s (docs/walking.md);
    # both package gaits walk all eight
    cand = str(REPO / "configs" / "gait" / "candidate_bars.yaml")
    fell = robustness.count_falls(8, 6.0, config=cand)
    assert [s for s, _ in fell] == [6] and 4.0 < fell[0][1] < 4.5
    from prosthesis_env.resources import GAITS, gait_config_path

    for gait in GAITS:
        assert robustness.count_falls(8, 6.0, config=gait_config_path(gait)) == [], gait


def test_bad_starts_refused(robustness, capsys):
    with pytest.raises(SystemExit):
        robustness.main(["--starts", "-1"])
    assert "--starts must be >= 0" in capsys.readouterr().err
