"""The README keeps its promises: its library example runs, its tables match the registry and the
command line, its results match the kept runs' files, its links lead somewhere, and
CITATION.cff is a Citation File Format 1.2.0 file citing the project and the paper."""

from __future__ import annotations

import argparse
import json
import pathlib
import re
import subprocess
import sys

import gymnasium as gym
import pytest
import yaml

import prosthesis_env

ROOT = pathlib.Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text(encoding="utf-8")
RESULTS = ROOT / "docs" / "results"


def _python_blocks(text: str) -> list[str]:
    return re.findall(r"^```python\n(.*?)^```", text, flags=re.S | re.M)


def _table(heading: str) -> list[list[str]]:
    """The rows (cells stripped) of the first Markdown table after ``## heading``."""
    section = README.split(f"\n## {heading}\n", 1)[1].split("\n## ", 1)[0]
    rows = [ln for ln in section.splitlines() if ln.startswith("|")]
    return [[c.strip() for c in ln.strip("|").split("|")] for ln in rows[2:]]


def test_readme_is_short():
    assert len(README.splitlines()) <= 250


def test_the_library_example_runs():
    (example,) = [b for b in _python_blocks(README) if "gym.make(\"ProsthesisWalk-v1\")" in b and "torchrl" not in b]
    assert len(example.strip().splitlines()) <= 15
    out = subprocess.run([sys.executable, "-c", example], capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    assert re.fullmatch(r"return -?\d+\.\d, fell: False, speed \d\.\d\d m/s\n", out.stdout), out.stdout


def test_the_env_table_is_the_registry():
    rows = {r[0].strip("`"): r for r in _table("Environments")}
    assert set(rows) == set(prosthesis_env.ENV_IDS)
    for env_id, (_, action, obs, episode) in rows.items():
        env = gym.make(env_id)
        assert action.startswith(f"{env.action_space.shape[0]}:") or env_id.endswith("Walk-v0"), (env_id, action)
        assert obs.split(":")[0] == str(env.observation_space.shape[0]), (env_id, obs)
        assert episode.startswith(f"{gym.spec(env_id).max_episode_steps} steps"), (env_id, episode)
        env.close()


def test_the_command_table_lists_every_command():
    from prosthesis_env.cli import build_parser

    (sub,) = [a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction)]
    listed = [re.match(r"`prosthesis (\w+)", r[0]).group(1) for r in _table("Commands")]
    assert sorted(listed) == sorted(sub.choices)


def _pct(x: float, digits: int = 1) -> str:
    return f"{100 * x:.{digits}f}"


def test_the_results_table_matches_the_kept_runs():
    """Each "test" row's numbers, read back from the kept run's files (which tests/test_quickstart.py
    and tests/test_sweep.py re-run); the other rows name the commit that measured them."""
    rows = _table("Results")
    text = " ".join(" ".join(r) for r in rows)
    q = json.loads((RESULTS / "quickstart" / "summary.json").read_text(encoding="utf-8"))
    p, c = q["controllers"]["policy"], q["controllers"]["constant"]
    assert f"{p['peak_stump_decel_g_mean']:.3f} g (−{_pct(q['reduction_vs_constant'], 0)} %)" in text
    assert f"{c['peak_stump_decel_g_mean']:.3f} g" in text and q["policy_falls"] == q["constant_falls"] == 0
    si = lambda v: f"{'+' if v >= 0 else '−'}{_pct(abs(v))} %"  # noqa: E731
    assert f"{si(p['step_length_si'])} / {si(p['step_time_si'])}" in text
    assert f"{si(c['step_length_si'])} / {si(c['step_time_si'])}" in text
    assert f"took {round(q['train_call_s'])} s" in README
    for kept in ("headline_v1", "headline"):
        s = json.loads((RESULTS / kept / "sweep_summary.json").read_text(encoding="utf-8"))
        red = s["configurations"][0]["reduction_vs_constant"]
        cells = [f"{_pct(r['iqm'])} % [{_pct(r['ci_low'])}, {_pct(r['ci_high'])}]"
                 for r in (red["default"]["peak_stump_decel_g"], red["heldout"]["peak_stump_decel_g"])]
        (row,) = [r for r in rows if f"(docs/results/{kept}/)" in r[0]]
        assert row[1].replace("**", "") == " / ".join(cells), (kept, row[1], cells)
    for row in rows:
        source = row[-1]
        assert source == "test" or re.fullmatch(r"`[0-9a-f]{7}`", source), row
        if source != "test":  # the commit exists and the history page lists its command
            commit = source.strip("`")
            assert subprocess.run(["git", "cat-file", "-e", commit], cwd=ROOT).returncode == 0, commit
            assert f"`{commit}`" in (RESULTS / "history.md").read_text(encoding="utf-8")


def test_the_retrained_quick_start_range_matches_its_summaries():
    """The README's range over training seeds: the kept run (seed 0) and the retrained seeds 1, 2."""
    files = [RESULTS / "quickstart" / "summary.json",
             *sorted((RESULTS / "quickstart_seeds").glob("seed*_summary.json"))]
    runs = [json.loads(f.read_text(encoding="utf-8")) for f in files]
    assert len(runs) == 3 and all(r["policy_falls"] == 0 and r["episodes"] == 20 for r in runs)
    para = README.split("**A retrained quick start varies.**", 1)[1].split("\n\n", 1)[0]
    para = " ".join(para.split())
    red = [100 * r["reduction_vs_constant"] for r in runs]
    assert f"was {min(red):.0f}–{max(red):.0f} % ({red[0]:.1f}, {red[1]:.1f} and {red[2]:.1f} %)" in para, para
    for key, name in (("step_length_si", "step-length"), ("step_time_si", "step-time")):
        v = [100 * r["controllers"]["policy"][key] for r in runs]
        lo, hi = min(v), max(v)
        fmt = lambda x: f"{'+' if x >= 0 else '−'}{abs(x):.1f} %"  # noqa: E731
        assert f"{name} SI ranged from {fmt(lo)} to {fmt(hi)}" in para or \
            f"{name} SI from {fmt(lo)} to {fmt(hi)}" in para, (name, para)


def test_every_link_leads_somewhere():
    for target in re.findall(r"\]\(([^)#]+)\)", README):
        if not target.startswith("http"):
            assert (ROOT / target).exists(), target
    for name in re.findall(r"`((?:docs|configs|tests)/[\w./-]+)`", README):
        assert (ROOT / name.replace("<name>", "")).exists(), name


def test_citation_file():
    cff = yaml.safe_load((ROOT / "CITATION.cff").read_text(encoding="utf-8"))
    assert cff["cff-version"] == "1.2.0"
    assert {"cff-version", "message", "title", "authors"} <= set(cff)  # the schema's required keys
    assert cff["version"] == prosthesis_env.__version__ and cff["license"] == "MIT"
    (paper,) = cff["references"]
    assert paper["type"] == "article" and paper["year"] == 2014
    assert [a["family-names"] for a in paper["authors"]] == ["Bravo", "Rengifo"]
    assert "Prótesis de Pierna" in paper["title"]


@pytest.mark.parametrize("page", ["docs/usage.md", "docs/results/README.md", "docs/results/history.md",
                                  "docs/ecosystem.md"])
def test_the_moved_pages_links_lead_somewhere(page):
    path = ROOT / page
    for target in re.findall(r"\]\(([^)#]+)\)", path.read_text(encoding="utf-8")):
        if not target.startswith("http"):
            assert (path.parent / target).exists(), (page, target)
