"""Every command refuses bad input up front: a table of bad arguments, files and overrides over
walk, stand, drop, bench and sweep (train and evaluate: tests/test_agents.py).  Each must exit
non-zero (2) with one line naming the bad field, no traceback, and leave the folder it runs in
exactly as it was."""

from __future__ import annotations

import hashlib
import os
import pathlib
import subprocess
import sys

import pytest

from prosthesis_env.cli import main


def _tree_hash(root) -> str:
    """Names, kinds and contents of everything under ``root``."""
    h = hashlib.sha256()
    for folder, dirs, files in sorted(os.walk(root)):
        dirs.sort()
        h.update(f"D {os.path.relpath(folder, root)}\n".encode())
        for name in sorted(files):
            path = os.path.join(folder, name)
            h.update(f"F {os.path.relpath(path, root)}\n".encode())
            if not os.path.isfile(path):  # a FIFO of the table: its name only (a read would block)
                continue
            with open(path, "rb") as fh:
                h.update(fh.read())
    return h.hexdigest()


@pytest.fixture
def workdir(tmp_path, monkeypatch):
    """A folder with the bad files of the table, the cwd of the command."""
    (tmp_path / "binary.yaml").write_bytes(b"\x00\xff\xfe\x89PNG\r\n\x1a\n\x00\x00")
    (tmp_path / "malformed.yaml").write_text("patient: {mass_kg: [75, \n")
    (tmp_path / "list.yaml").write_text("- 1\n- 2\n")
    (tmp_path / "unknown.yaml").write_text("patient:\n  shoe_size: 42\n")
    (tmp_path / "a_folder").mkdir()
    (tmp_path / "a_file").write_text("not a folder\n")
    (tmp_path / "existing.png").write_bytes(b"old figure")
    # sweep --eval-envs files: a set that is no mapping, a bad value, a range the walker does not hold
    (tmp_path / "eval_scalar.yaml").write_text("train: {}\nheavy: 3\n")
    (tmp_path / "eval_value.yaml").write_text("heavy: {load_mass_range: [50, 30]}\n")
    (tmp_path / "eval_space.yaml").write_text("both: {action_mode: both}\n")
    (tmp_path / "eval_walk.yaml").write_text("heldout: {randomize: {mass_kg: [100.0, 250.0]}}\n")
    # issue 31: an alias bomb (9**10 values once expanded), a 100 000-deep nesting, a FIFO
    bomb = ["a0: &a0 [x, x, x, x, x, x, x, x, x]"]
    bomb += [f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 9) + "]" for i in range(1, 10)]
    (tmp_path / "bomb.yaml").write_text("\n".join(bomb) + "\nenv_id: ProsthesisDrop-v0\n")
    (tmp_path / "deep.yaml").write_text("env_kwargs: " + "[" * 100_000 + "]" * 100_000 + "\n")
    os.mkfifo(tmp_path / "fifo.yaml")
    monkeypatch.chdir(tmp_path)
    return tmp_path


# (argv, text the one line must contain: the bad field, option or file)
BAD = [
    # walk
    ("walk --seconds nan", "--seconds"),
    ("walk --seconds inf", "--seconds"),
    ("walk --seconds -1", "--seconds"),
    ("walk --seconds 0", "--seconds"),
    ("walk --seconds 1e9", "--seconds"),
    ("walk --seconds 0.001", "seconds"),  # less than one control period: nothing to walk
    ("walk --seconds ten", "--seconds"),
    ("walk --seed -1", "--seed"),
    ("walk --seed 1.5", "--seed"),
    ("walk --controller pid", "--controller"),
    ("walk --backend nonsense", "--backend"),
    ("walk --config missing.yaml", "missing.yaml"),
    ("walk --config binary.yaml", "binary.yaml"),
    ("walk --config malformed.yaml", "malformed.yaml"),
    ("walk --config list.yaml", "list.yaml"),
    ("walk --config a_folder", "a_folder"),
    ("walk --controller-config binary.yaml", "binary.yaml"),
    ("walk --set unknown.key=1", "unknown"),
    ("walk --set patient.mass_kg=-3", "patient.mass_kg"),
    ("walk --set patient.mass_kg=1e6", "patient.mass_kg"),
    ("walk --set patient.height_m=1.0", "patient.height_m"),
    ("walk --set contact.mu=0.05", "contact.mu"),
    ("walk --set gait.step_time=0", "step_time"),
    ("walk --set gait.v_target=.nan", "gait.v_target"),
    ("walk --set novalue", "novalue"),
    ("walk --plot a_folder", "--plot"),
    ("walk --plot a_file/fig.png", "--plot"),
    ("walk --plot no_such_folder/fig.png", "--plot"),
    ("walk --plot fig.xyz", "--plot"),
    ("walk --series a_folder", "--series"),
    ("walk --series a_file/s.csv", "--series"),
    ("walk --seconds 2 --plot existing.png --set patient.mass_kg=-3", "patient.mass_kg"),
    # stand
    ("stand --h 0", "--h"),
    ("stand --h -1e-3", "--h"),
    ("stand --h 1", "--h"),
    ("stand --backend nonsense", "--backend"),
    ("stand --clearance -0.05", "--clearance"),
    ("stand --clearance nan", "--clearance"),
    ("stand --clearance 100", "--clearance"),
    ("stand --seconds nan", "--seconds"),
    ("stand --seconds 1e9", "--seconds"),
    ("stand --config binary.yaml", "binary.yaml"),
    ("stand --config unknown.yaml", "shoe_size"),
    ("stand --set unknown.key=1", "unknown"),
    ("stand --set patient.mass_kg=-3", "patient.mass_kg"),
    ("stand --set prosthesis.rest_length_m=0.5", "rest_length_m"),
    # drop
    ("drop --method rk4", "--method"),
    ("drop --method lcp --h 0", "--h"),
    ("drop --method lcp --h nan", "--h"),
    ("drop --h 0.001", "--h"),
    ("drop --set eps=.nan", "eps"),
    ("drop --set m1=-3", "m1"),
    ("drop --set nope=1", "nope"),
    ("drop --plot a_folder", "--plot"),
    ("drop --plot a_file/fig.png", "--plot"),
    ("drop --plot fig.xyz", "--plot"),
    # bench takes flags only
    ("bench --repeats 3", "--repeats"),
    ("bench --quick extra", "extra"),
    # sweep (refused before Ray starts or anything is written)
    ("sweep --config missing.yaml", "missing.yaml"),
    ("sweep --config binary.yaml", "binary.yaml"),
    ("sweep --config DROP --seeds 0", "--seeds"),
    ("sweep --config DROP --grid nonsense", "--grid"),
    ("sweep --config DROP --episodes 0", "--episodes"),
    ("sweep --config DROP --cpus-per-trial -1", "--cpus-per-trial"),
    ("sweep --config DROP --bootstrap-reps 0", "--bootstrap-reps"),
    ("sweep --config DROP --num-cpus 0", "--num-cpus"),
    ("sweep --config DROP --eval-seed -2", "--eval-seed"),
    ("sweep --config DROP --set ppo.lerning_rate=1", "ppo.lerning_rate"),
    ("sweep --config DROP --eval-envs missing.yaml", "missing.yaml"),
    ("sweep --config DROP --eval-envs binary.yaml", "binary.yaml"),
    ("sweep --config DROP --eval-envs list.yaml", "list.yaml"),
    ("sweep --config DROP --eval-envs a_folder", "a_folder"),
    ("sweep --config DROP --eval-envs eval_scalar.yaml", "[heavy]"),
    ("sweep --config DROP --eval-envs unknown.yaml", "[patient]: env_kwargs: unknown key 'shoe_size'"),
    ("sweep --config DROP --eval-envs eval_value.yaml", "[heavy]: env_kwargs.load_mass_range"),
    ("sweep --config DROP --eval-envs eval_space.yaml", "[both]"),
    ("sweep --config DROP --grid env_kwargs.action_mode=damping,stiffness --eval-envs eval_value.yaml",
     "[heavy] (configuration env_kwargs.action_mode=damping): env_kwargs.load_mass_range"),
    ("sweep --config WALK --eval-envs eval_walk.yaml", "[heldout]: randomize.mass_kg"),
    # issue 31: bounded configs and seeds, refused before Ray starts
    ("sweep --config bomb.yaml", "bomb.yaml: more than 100000 values once its aliases"),
    ("sweep --config deep.yaml", "deep.yaml: nested deeper than 64 levels"),
    ("sweep --config fifo.yaml", "fifo.yaml: is a FIFO"),
    ("sweep --config DROP --eval-envs bomb.yaml", "bomb.yaml: more than 100000 values"),
    ("sweep --config DROP --eval-envs fifo.yaml", "fifo.yaml: is a FIFO"),
    ("sweep --config DROP --set seed=4294967295 --seeds 2", "--seeds: the trials' seeds"),
    ("sweep --config DROP --set n_envs=100000", "n_envs: must be in [1, 1024]"),
    ("sweep --config DROP --eval-seed 4294967296", "--eval-seed"),
    ("sweep --config DROP --out a_file/sweep", "--out: cannot create"),
]


@pytest.mark.parametrize("argv, field", BAD, ids=[a for a, _ in BAD])
def test_bad_input_is_one_line_and_exit_2(argv, field, workdir, capsys):
    before = _tree_hash(workdir)
    envs = pathlib.Path(__file__).resolve().parents[1] / "configs" / "envs"
    argv = argv.replace("DROP", str(envs / "drop.yaml")).replace("WALK", str(envs / "walk_headline.yaml"))
    try:
        rc = main(argv.split())
    except SystemExit as exc:  # argparse's own refusals
        rc = exc.code
    # anything else propagating from main() would be a traceback for the user: the test fails on it
    out, err = capsys.readouterr()
    assert rc == 2, (rc, out, err)
    assert "Traceback" not in err + out
    lines = [line for line in err.splitlines() if line and not line.startswith("usage:")
             and not line.startswith(" ")]
    assert len(lines) == 1, err
    assert field in lines[0], lines[0]
    assert _tree_hash(workdir) == before, "the folder changed"


def test_the_installed_command_prints_no_traceback(workdir):
    """The real entry point, in its own process (one case: the table runs in-process)."""
    before = _tree_hash(workdir)
    res = subprocess.run([sys.executable, "-m", "prosthesis_env.cli", "stand", "--config", "binary.yaml"],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 2 and "Traceback" not in res.stderr
    assert res.stderr.strip().count("\n") == 0 and "binary.yaml" in res.stderr
    assert _tree_hash(workdir) == before
