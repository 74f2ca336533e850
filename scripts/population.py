#!/usr/bin/env python
"""Walk the population of transfemoral users and count the gait targets each walk meets.

Patients are drawn with a fixed seed: height uniform in 1.50–2.00 m, BMI uniform in 18–35 (mass
clamped to 40–140 kg), friction μ uniform in 0.5–1.2; then the issue's corners (1.50 m / 41 kg,
1.50 m / 79 kg, 2.00 m / 72 kg, 2.00 m / 140 kg) and the default patient.  Each walks ``--seconds``
at the gait's speed (``--speed``) on ``--prosthesis``; its figures (from 3 s on) are held to
:data:`prosthesis_env.gait.targets.TARGETS`.  Prints, for each target, how many walks meet it,
and each corner's misses.  The patient ranges the package validates are lifted for the walk (the
population is wider than what it accepts today: docs/walking.md, "Patient ranges").

    python scripts/population.py --seconds 60 --patients 100 --markdown
    python scripts/population.py --prosthesis semi_active --set gait.similarity=1
"""

from __future__ import annotations

import argparse
import statistics
import sys

import numpy as np

CORNERS = ((41.0, 1.50), (79.0, 1.50), (72.0, 2.00), (140.0, 2.00), (75.0, 1.75))


def draw(n: int, seed: int = 2026) -> list[tuple[float, float, float]]:
    """``n`` patients (mass kg, height m, μ) of the population."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        h = rng.uniform(1.50, 2.00)
        m = float(np.clip(rng.uniform(18.0, 35.0) * h * h, 40.0, 140.0))
        out.append((m, float(h), float(rng.uniform(0.5, 1.2))))
    return out


def walk(mass, height, mu, seconds, kind, speed, overrides, gait="default"):
    from prosthesis_env.commands.walk import run_walk
    from prosthesis_env.resources import gait_config_path

    ov = {"biped.patient.mass_kg": mass, "biped.patient.height_m": height, **overrides}
    if mu is not None:
        ov["biped.contact.mu"] = mu
    controller = "fsm" if kind == "semi_active" else "constant"
    m, *_ = run_walk(seconds, controller=controller, overrides=ov, prosthesis=kind, speed=speed,
                     config=gait_config_path(gait))
    return m


def main(argv=None) -> int:
    from prosthesis_env.config import parse_assignments
    from prosthesis_env.model import biped
    from prosthesis_env.resources import GAITS

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--patients", type=int, default=100)
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--prosthesis", choices=("ideal", "powered", "semi_active"), default="ideal")
    ap.add_argument("--speed", type=float, default=None, help="commanded speed, m/s (default: the gait's)")
    ap.add_argument("--gait", default="default", choices=GAITS,
                    help="the package gait (prosthesis_env/configs/gait/NAME.yaml) the overrides apply to")
    ap.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--markdown", action="store_true")
    a = ap.parse_args(argv)
    overrides = parse_assignments(a.overrides)
    with biped.ranges_lifted():  # the population is wider than the validated ranges
        return _report(a, overrides)


def _report(a, overrides) -> int:
    from prosthesis_env.gait.targets import check

    met_count: dict[str, int] = {}
    names: list[str] = []
    falls = 0
    walked = []  # seconds each patient walked (its fall's time, or the whole walk)
    for mass, height, mu in draw(a.patients):
        m = walk(mass, height, mu, a.seconds, a.prosthesis, a.speed, overrides, a.gait)
        walked.append(m["seconds"] if m["fell"] else a.seconds)
        res = check(m, a.prosthesis)
        for t, _, ok in res:
            if t.name not in met_count:
                names.append(t.name)
                met_count[t.name] = 0
            met_count[t.name] += ok
        falls += not res[0][2]
    bar = "|" if a.markdown else ""
    print(f"{a.patients} patients, {a.seconds:g} s on {a.prosthesis}, gait {a.gait}"
          f"{' ' + str(overrides) if overrides else ''}: "
          f"{falls} fell")
    print(f"seconds walked: median {statistics.median(walked):.2f}, mean {statistics.fmean(walked):.2f} ("
          + " ".join(f"{x:.1f}" for x in walked) + ")")
    if a.markdown:
        print("| target | walks that meet it |\n|---|---|")
    for name in names:
        print(f"{bar} {name} {bar} {met_count[name]}/{a.patients} {bar}".strip())
    print("\ncorners (mass kg, height m): what each misses")
    for mass, height in CORNERS:
        res = check(walk(mass, height, None, a.seconds, a.prosthesis, a.speed, overrides, a.gait), a.prosthesis)
        miss = [f"{t.name} ({v if v is None else round(v, 2)})" for t, v, ok in res if not ok]
        print(f"- {mass:g} kg / {height:.2f} m: {len(res) - len(miss)}/{len(res)} met; misses: "
              + ("; ".join(miss) or "none"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
