"""scripts/robustness.py's fall count over many perturbed starts (``--starts``)."""

import pathlib

import pytest
from _helpers import load_script

REPO = pathlib.Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def robustness():
    return load_script("robustness")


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
