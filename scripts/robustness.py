#!/usr/bin/env python
"""Robustness of the walking patient: walk 60 s in each scenario and print the success table.

Scenarios (docs/model.md / issue 4): body mass 55–100 kg and height 1.70–1.90 m (through the model's
overrides; inside the ranges that hold, docs/walking.md), constant damping β over the MR damper's
whole range, friction μ 0.6–1.0, and random
perturbations of the initial state (±0.05 rad on every angle, ±5 % speed; 10 seeds).  Each row:
whether it walked the whole time, speed, cadence, step length and its SI, and the gait cycle's
double support, stance shares and raw 1-kHz vGRF peaks (gait.cycle).

    python scripts/robustness.py [--seconds 60] [--workers 2] [--markdown]
    python scripts/robustness.py --prosthesis semi_active --controller fsm   # the MR-damper knee
    python scripts/robustness.py --set gait.heelrise_moment=1.0 --set gait.heelrise_release=0.5   # any gait setting
    python scripts/robustness.py --starts 200 [--start-seconds 8] [--config F.yaml]   # falls over many starts

``--starts N`` walks N perturbed starts instead (seeds 0…N−1, the table's perturbation, ``--start-seconds``
each) and counts the falls: a gait can fall in a few starts of a hundred and still walk the table's ten
(configs/gait/candidate_bars.yaml fell in 6 of 200 8-s starts, one of them the table's seed 6; the default
gait in none), and a fall comes early.  ``--config``: a walk config other than the package default.
"""

from __future__ import annotations

import argparse
import sys
from concurrent.futures import ProcessPoolExecutor


def scenarios():
    from prosthesis_env.devices.mr_damper import MRDamperParams

    rows = [("default", {}, None)]
    for m in (55.0, 70.0, 85.0, 100.0):
        for hgt in (1.70, 1.75, 1.90):
            rows.append((f"mass {m:.0f} kg, height {hgt:.2f} m",
                         {"biped.patient.mass_kg": m, "biped.patient.height_m": hgt}, None))
    dp = MRDamperParams()
    for name, beta in (("beta_min", dp.beta_min), ("beta design", None), ("beta_max", dp.beta_max)):
        ov = {} if beta is None else {"biped.prosthesis.damping_n_s_m": float(beta)}
        rows.append((f"constant {name} ({beta or 0:.0f} N·s/m)" if beta else "constant beta design", ov, None))
    for mu in (0.6, 0.8, 1.0):
        rows.append((f"friction mu {mu}", {"biped.contact.mu": mu}, None))
    for seed in range(10):
        rows.append((f"perturbed start, seed {seed}", {}, seed))
    return rows


def run_one(args):
    name, ov, seed, seconds, controller, prosthesis, extra, config = args
    from prosthesis_env.commands.walk import run_walk

    ov = {**extra, **ov}  # the scenario's own settings win over --set

    noise = 0.05 if seed is not None else 0.0
    out, *_ = run_walk(seconds, controller, ov, config=config, seed=seed, angle_noise=noise, speed_noise=noise,
                       prosthesis=prosthesis)
    return name, out


def walked(out, seconds) -> bool:
    """Whether the walk went the whole time (no fall, no physics error)."""
    return not out["fell"] and not out["physics_error"] and out["seconds"] >= seconds - 1e-3


def count_falls(n, seconds, pool=None, controller="constant", prosthesis=None, extra=None, config=None):
    """The seeds (0…n−1) of the perturbed starts that did not walk ``seconds``, with the time each fell
    (``pool``: an executor to map them on; None: here, one by one)."""
    jobs = [(s, {}, s, seconds, controller, prosthesis, extra or {}, config) for s in range(n)]
    done = map(run_one, jobs) if pool is None else pool.map(run_one, jobs, chunksize=8)
    return [(s, round(out["seconds"], 2)) for s, out in done if not walked(out, seconds)]


def _num(out, key, scale=1.0):
    """A figure of the walk for the table (NaN where it is undefined)."""
    v = out.get(key)
    return float("nan") if v is None or v != v else scale * v


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--markdown", action="store_true", help="print a Markdown table (for docs/walking.md)")
    ap.add_argument("--controller", choices=("constant", "fsm"), default="constant",
                    help="the prosthesis controller (on a semi-active prosthesis: the knee's), gains fixed")
    ap.add_argument("--prosthesis", choices=("ideal", "powered", "semi_active"), default=None)
    ap.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                    help="dotted override applied to every scenario, as `prosthesis walk --set` takes it "
                         "(e.g. gait.heelrise_moment=1.0; repeatable)")
    ap.add_argument("--config", default=None, help="walk config YAML (default: the package's default gait)")
    ap.add_argument("--starts", type=int, default=0, help="count the falls over this many perturbed starts instead")
    ap.add_argument("--start-seconds", type=float, default=8.0, help="each start's walk (--starts)")
    a = ap.parse_args(argv)
    from prosthesis_env.config import parse_assignments

    extra = parse_assignments(a.overrides)
    if a.starts < 0:
        ap.error(f"--starts must be >= 0, got {a.starts}")
    if a.starts:
        with ProcessPoolExecutor(a.workers) as pool:
            fell = count_falls(a.starts, a.start_seconds, pool, a.controller, a.prosthesis, extra, a.config)
        print(f"{len(fell)}/{a.starts} perturbed starts fell within {a.start_seconds:g} s"
              + (": " + ", ".join(f"seed {s} at {t:.2f} s" for s, t in fell) if fell else ""))
        return 0 if not fell else 1
    jobs = [(n, ov, s, a.seconds, a.controller, a.prosthesis, extra, a.config) for n, ov, s in scenarios()]
    with ProcessPoolExecutor(a.workers) as pool:
        results = list(pool.map(run_one, jobs))
    ok = 0
    if a.markdown:
        print(f"| scenario ({a.seconds:.0f} s walks) | walked | speed m/s | cadence steps/min | step length m "
              "| step-length SI % | double support % | stance % r / l | raw vGRF peak BW r / l |")
        print("|---|---|---|---|---|---|---|---|---|")
    for name, out in results:
        went = walked(out, a.seconds)
        ok += went
        cells = (name, "yes" if went else f"NO (t={out['seconds']:.1f} s)", _num(out, "speed_m_s"),
                 _num(out, "cadence_steps_min"), _num(out, "step_length_m"), _num(out, "step_length_si", 100.0),
                 _num(out, "double_support_pct"), _num(out, "stance_pct_r"), _num(out, "stance_pct_l"),
                 _num(out, "raw_grf_peak_bw_r"), _num(out, "raw_grf_peak_bw_l"))
        if a.markdown:
            print("| {} | {} | {:.2f} | {:.0f} | {:.2f} | {:+.1f} | {:.1f} | {:.0f} / {:.0f} | {:.2f} / {:.2f} |"
                  .format(*cells))
        else:
            print("{:<34} {:<14} v={:.2f} cad={:.0f} L={:.2f} SI={:+.1f}% DS={:.1f}% stance={:.0f}/{:.0f}% "
                  "raw vGRF={:.2f}/{:.2f} BW".format(*cells))
    print(f"\n{ok}/{len(results)} scenarios walked {a.seconds:.0f} s")
    return 0 if ok == len(results) else 1


if __name__ == "__main__":
    sys.exit(main())
