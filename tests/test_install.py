"""Installed = editable: the wheel ships what the code reads at run time.

A wheel built from a copy of the checkout is installed into a fresh virtual environment that borrows
the dependencies already installed (a ``.pth`` line pointing at this interpreter's site-packages, so
nothing is downloaded) and, from a folder outside the checkout, the patient walks 15 s without a
fall, every registered env id is made, reset and stepped, and ``prosthesis quickstart`` finds its
packaged run config and hyperparameters, shows its whole ``--help`` and runs on a tiny budget.
"""

from __future__ import annotations

import json
import os
import pathlib
import shutil
import site
import subprocess
import sys
import sysconfig

import pytest

from prosthesis_env.resources import CONFIG_KINDS, config_path, run_config_path

ROOT = pathlib.Path(__file__).resolve().parents[1]
_NOT_SOURCES = (".git", ".venv", "runs", "build", "dist", "*.egg-info", "__pycache__", ".pytest_cache",
                ".hypothesis", "*.nbi", "*.nbc", "out", "docs")


def test_default_configs_are_package_resources():
    pkg = ROOT / "prosthesis_env"
    for kind in CONFIG_KINDS:
        p = config_path(kind)
        assert p.is_file() and p.resolve() == (pkg / "configs" / kind / "default.yaml").resolve()
    with pytest.raises(ValueError, match="config kind"):
        config_path("envs")


def test_package_code_does_not_look_for_the_repository_configs():
    """Nothing in the package finds a file through ``__file__/../../configs`` any more."""
    offenders = [str(p.relative_to(ROOT)) for p in (ROOT / "prosthesis_env").rglob("*.py")
                 if '"..", "..", "configs"' in p.read_text(encoding="utf-8")]
    assert not offenders, offenders


def test_every_package_folder_is_listed_in_pyproject():
    """pyproject lists the packages (agents/ is mapped to prosthesis_agents): a new sub-package
    folder must be added there, or the wheel silently lacks it."""
    import tomllib

    listed = set(tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["tool"]["setuptools"]["packages"])
    found = {".".join(p.parent.relative_to(ROOT).parts) for p in (ROOT / "prosthesis_env").rglob("__init__.py")}
    configs = ROOT / "prosthesis_env" / "configs"  # data folders, listed so setuptools ships them knowingly
    found |= {".".join(p.relative_to(ROOT).parts) for p in [configs, *configs.iterdir()] if p.is_dir()}
    found.add("prosthesis_agents")  # agents/, mapped by [tool.setuptools.package-dir]
    assert found == listed, f"missing from pyproject: {sorted(found - listed)}; stale: {sorted(listed - found)}"


def test_training_code_imports_as_prosthesis_agents():
    import prosthesis_agents
    import prosthesis_agents.cli

    assert pathlib.Path(prosthesis_agents.__file__).resolve() == (ROOT / "agents" / "__init__.py").resolve()


def _run(cmd, **kw):
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=600, **kw)
    assert out.returncode == 0, f"{cmd}\nstdout:\n{out.stdout[-3000:]}\nstderr:\n{out.stderr[-3000:]}"
    return out


@pytest.mark.slow
def test_wheel_installed_outside_the_checkout_walks_and_makes_every_env(tmp_path):
    # build from a copy, so that no stale build/ of the checkout leaks into the wheel
    src = tmp_path / "src"
    shutil.copytree(ROOT, src, ignore=shutil.ignore_patterns(*_NOT_SOURCES))
    dist = tmp_path / "dist"
    _run([sys.executable, "-m", "pip", "wheel", str(src), "--no-deps", "--no-build-isolation",
          "--no-index", "-q", "-w", str(dist)])
    (wheel,) = dist.glob("prosthesis_env-*.whl")
    names = subprocess.run([sys.executable, "-m", "zipfile", "-l", str(wheel)], capture_output=True,
                           text=True, check=True).stdout
    for kind in CONFIG_KINDS:
        assert f"prosthesis_env/configs/{kind}/default.yaml" in names
    for name in ("quickstart.yaml", "ppo.yaml"):  # prosthesis quickstart's defaults
        assert f"prosthesis_env/configs/training/{name}" in names
    assert "dist-info/licenses/LICENSE" in names  # PEP 639: license-files
    assert "prosthesis_agents/train.py" in names
    assert not [n for n in names.split() if n.startswith("agents/")]  # no generic top-level name

    # a fresh venv; its .pth borrows this interpreter's installed packages (pip, numpy, gymnasium, ...)
    venv = tmp_path / "venv"
    _run([sys.executable, "-m", "venv", "--without-pip", str(venv)])
    py = venv / "bin" / "python"
    purelib = pathlib.Path(_run([str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"])
                           .stdout.strip())
    borrowed = [sysconfig.get_paths()["purelib"], *site.getsitepackages()]
    (purelib / "_borrowed_deps.pth").write_text("\n".join(dict.fromkeys(borrowed)) + "\n")
    # --ignore-installed: never touch the checkout's editable install seen through the .pth
    _run([str(py), "-m", "pip", "install", "--no-deps", "--no-index", "--ignore-installed", "-q", str(wheel)])

    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
    work = tmp_path / "elsewhere"
    work.mkdir()
    where = _run([str(py), "-c", "import prosthesis_env, prosthesis_env.resources as r; "
                  "print(prosthesis_env.__file__); print(r.default_walk_config_path())"], cwd=work, env=env)
    for line in where.stdout.split():
        assert pathlib.Path(line).resolve().is_relative_to(venv.resolve()), where.stdout

    walk = _run([str(venv / "bin" / "prosthesis"), "walk", "--seconds", "15", "--json"], cwd=work, env=env)
    metrics = json.loads(walk.stdout[walk.stdout.index("{"):])
    assert metrics["fell"] is False and metrics["seconds"] == pytest.approx(15.0)

    code = (
        "import gymnasium as gym, prosthesis_env\n"
        "ids = sorted(i for i, s in gym.registry.items() if str(s.entry_point).startswith('prosthesis_env.'))\n"
        "assert ids, 'no env registered'\n"
        "for i in ids:\n"
        "    env = gym.make(i)\n"
        "    env.reset(seed=0)\n"
        "    env.step(env.action_space.sample())\n"
        "    env.close()\n"
        "print(' '.join(ids))\n"
    )
    made = _run([str(py), "-c", code], cwd=work, env=env)
    ids = {"ProsthesisDrop-v0", "ProsthesisWalk-v0", "ProsthesisWalk-v1", "ProsthesisKnee-v0"}
    assert ids <= set(made.stdout.split())

    # prosthesis quickstart from the wheel, outside the checkout: its whole --help; the packaged run
    # config stands in for configs/envs/quickstart.yaml, trained with the packaged ppo.yaml's entry
    prosthesis = str(venv / "bin" / "prosthesis")
    helped = _run([prosthesis, "quickstart", "--help"], cwd=work, env=env)
    assert "--config" in helped.stdout and "--episodes" in helped.stdout
    code = ("from prosthesis_env.cli import build_parser, _packaged_defaults\n"
            "args = build_parser().parse_args(['quickstart']); _packaged_defaults(args); print(args.config)\n")
    default = pathlib.Path(_run([str(py), "-c", code], cwd=work, env=env).stdout.strip())
    assert default.is_file() and default.resolve().is_relative_to(venv.resolve())
    assert default.read_bytes() == run_config_path("quickstart.yaml").read_bytes()
    pytest.importorskip("stable_baselines3")
    code = ("import sys; from prosthesis_agents.run_config import load_run_config\n"
            "cfg, notes = load_run_config(sys.argv[1]); print(list(cfg.ppo.net_arch)); print(*notes, sep='\\n')\n")
    loaded = _run([str(py), "-c", code, str(default)], cwd=work, env=env).stdout
    assert loaded.startswith("[128, 128]") and str(default.parent / "ppo.yaml") in loaded, loaded

    import yaml

    tiny = yaml.safe_load(default.read_text(encoding="utf-8"))
    tiny.update(n_envs=2, total_timesteps=512, eval_freq=512, eval_episodes=1, checkpoint_freq=512)
    tiny["ppo"].update(n_steps=256, batch_size=256, n_epochs=1)
    (work / "tiny.yaml").write_text(yaml.safe_dump(tiny), encoding="utf-8")
    quick = _run([prosthesis, "quickstart", "--config", "tiny.yaml", "--out", "run", "--episodes", "1"],
                 cwd=work, env=env)
    summary = json.loads((work / "run" / "summary.json").read_text(encoding="utf-8"))
    assert summary["episodes"] == 1 and set(summary["controllers"]) == {"policy", "constant", "fsm"}
    assert "next:" in quick.stdout
