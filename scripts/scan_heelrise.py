#!/usr/bin/env python
"""Search the heel rise of terminal stance (docs/walking.md, "Heel rise") on the default patient.

A (1+1) local search with an adaptive step over the heel-rise parameters (``heelrise_moment``, its
window ``heelrise_start`` + ``up`` (peak) + ``down`` (end), ``heelrise_release``, ``heelrise_pushoff``),
with ``--wide`` also a few prosthetic-side levers and ``max_preswing_time``, with ``--full`` also
every parameter ``scripts/tune_gait.py`` searches.  Each candidate walks the default patient 60 s
(constant device) and is scored on the ROADMAP's acceptance criteria of the gait cycle's items 2 and
5 — sound ankle −12…−25° at toe-off and at 60–65 % of the cycle, |step-time SI| and |step-length
SI| ≤ 4 %, sound ankle r ≥ 0.9, sound ankle torque ≤ 1.8 N·m/kg, sound second vGRF peak 1.05–1.3 BW
at 70–80 % of stance, speed and cadence — plus 0.3 × tune_gait's ``cycle_penalty`` and tune_gait's
torque, scuff and stump-window terms.  Every
candidate is appended to ``--log`` (JSON lines: the parameters, the score, the figures); the
search prints each improvement.  One walk at a time.

    python scripts/scan_heelrise.py --budget 900 --log heelrise.jsonl
    python scripts/scan_heelrise.py --budget 1200 --full --start "heelrise_moment=0.93,..." --log s.jsonl
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import tune_gait  # noqa: E402
from tune_gait import band  # noqa: E402  (the tuner's own penalty band)

from prosthesis_env.commands.walk import default_walk_config_path, run_walk  # noqa: E402
from prosthesis_env.config import load_yaml  # noqa: E402
from prosthesis_env.gait.cycle import gait_cycle  # noqa: E402

SPACE = {"heelrise_moment": (0.1, 1.8), "heelrise_start": (0.2, 0.5), "up": (0.03, 0.3), "down": (0.03, 0.3),
         "heelrise_release": (0.0, 1.0), "heelrise_pushoff": (0.0, 1.0)}
WIDE = {"pushoff_ankle": (-0.4, 0.1), "prosthetic_place_offset": (-0.1, 0.1),
        "prosthetic_pushoff_scale": (0.5, 1.5), "prosthetic_heelrise_scale": (0.0, 1.0),
        "max_preswing_time": (0.08, 0.2)}
START = {"heelrise_moment": 0.8, "heelrise_start": 0.35, "up": 0.15, "down": 0.12, "heelrise_release": 0.5,
         "heelrise_pushoff": 0.5}


def gait_settings(c: dict) -> dict:
    """The search's coordinates as GaitParams fields (the window as start, peak, end)."""
    g = {k: v for k, v in c.items() if k not in ("up", "down")}
    g["heelrise_peak"] = c["heelrise_start"] + c["up"]
    g["heelrise_end"] = g["heelrise_peak"] + c["down"]
    return g


def evaluate(c: dict, seconds: float = 60.0):
    """(score, figures) of one 60-s walk of the default patient with the settings c."""
    ov = {f"gait.{k}": float(v) for k, v in gait_settings(c).items()}
    try:
        out, w, *_ = run_walk(seconds, "constant", ov)
    except Exception as exc:  # noqa: BLE001  (a refused setting or a physics failure)
        return 2000.0, {"error": str(exc)}
    if out["fell"] or out["physics_error"]:
        return 1000.0 + 10 * (seconds - out["seconds"]), {"fell_at": out["seconds"]}
    ca = gait_cycle(w.signals(), w.model.total_mass * 9.81, w.h, t_start=3.0)
    m = {k: out.get(k) for k in ("speed_m_s", "cadence_steps_min", "step_length_si", "step_time_si",
                                 "ankle_toe_off_deg_l", "ankle_toe_off_deg_r", "corr_ankle_l", "corr_hip_l",
                                 "corr_knee_l", "corr_ankle_r", "grf_first_peak_bw_l", "grf_second_peak_bw_l",
                                 "grf_second_peak_bw_r", "loading_rate_bw_s_l", "loading_rate_bw_s_r",
                                 "double_support_pct", "stance_pct_r", "stance_pct_l")}
    m["ankle_6065_l"] = float(ca.curves["ankle_l"][0][60:66].min())
    m["t2pk_l"] = float(50 + np.argmax(ca.grf["l"][0][50:]))  # % of stance
    m["tauA_l"] = out["peak_torque_n_m_kg"]["ankle_l"]
    m["tauA_r"] = out["peak_torque_n_m_kg"]["ankle_r"]
    pen = (3 * band(m["ankle_toe_off_deg_l"], -25, -12, 2) + 3 * band(m["ankle_6065_l"], -25, -12, 2)
           + 2 * band(abs(m["step_time_si"]), 0, 0.04, 0.01) + 2 * band(abs(m["step_length_si"]), 0, 0.04, 0.01)
           + band(m["corr_ankle_l"], 0.9, 1, 0.02) + band(m["tauA_l"], 0, 1.8, 0.05)
           + band(m["grf_second_peak_bw_l"], 1.05, 1.3, 0.03) + band(m["t2pk_l"], 70, 80, 3)
           + band(m["speed_m_s"], 1.12, 1.28, 0.02) + band(m["cadence_steps_min"], 90, 125, 3)
           + 0.3 * tune_gait.cycle_penalty(ca.figures))
    # what the default walk already holds (tune_gait's terms): torques clear of their caps, no scuff,
    # the stump's stride peak in the prosthetic loading window
    for j, peak in out["peak_torque_n_m_kg"].items():
        pen += (max(0.0, peak / tune_gait.BOUNDS[j.split("_")[0]] - 0.85) / 0.1) ** 2
    m["scuffs"] = out["scuffs"]
    m["stump_in_window"] = out.get("stump_peak_in_window_fraction")
    m["touchdowns_l"] = ca.figures["touchdowns_per_stride_l"]
    pen += 3.0 * m["scuffs"] + 3 * band(m["stump_in_window"], 0.9, 1.0, 0.1)
    return pen, m


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--budget", type=float, default=900.0, help="wall seconds to search")
    ap.add_argument("--log", required=True, help="JSON-lines file every candidate is appended to")
    ap.add_argument("--start", default="", help="k=v,... starting point (the search's coordinates)")
    ap.add_argument("--wide", action="store_true", help="also the prosthetic-side levers, max_preswing_time")
    ap.add_argument("--full", action="store_true", help="also every parameter tune_gait.py searches")
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args(argv)
    space = dict(SPACE, **(WIDE if a.wide or a.full else {}))
    dflt = load_yaml(default_walk_config_path())["gait"]
    if a.full:
        for k, r in tune_gait.SPACE.items():
            space.setdefault(k, r)
    best = dict(START)
    for k in space:
        best.setdefault(k, float(dflt[k]) if k in dflt else 0.0)
    for kv in filter(None, a.start.split(",")):
        k, v = kv.split("=")
        best[k] = float(v)
    rng = np.random.default_rng(a.seed)
    t0 = time.time()
    bs, bm = evaluate(best)
    with open(a.log, "a") as log:
        log.write(json.dumps({"c": best, "score": bs, "m": bm, "best": True}) + "\n")
        print(f"start {bs:.2f} {bm}", flush=True)
        sigma = 0.12
        while time.time() - t0 < a.budget:
            c = dict(best)
            for k in rng.choice(list(space), size=rng.integers(1, 4), replace=False):
                lo, hi = space[k]
                c[k] = float(np.clip(c[k] + rng.normal(0, sigma * (hi - lo)), lo, hi))
            s, m = evaluate(c)
            better = s < bs
            log.write(json.dumps({"c": c, "score": s, "m": m, "best": better}) + "\n")
            log.flush()
            if better:
                best, bs, bm = c, s, m
                sigma = min(0.3, sigma * 1.3)
                print(f"[{time.time() - t0:5.0f}s] {bs:.2f} {json.dumps({k: round(v, 4) for k, v in best.items()})}",
                      flush=True)
            else:
                sigma = max(0.02, sigma * 0.95)
    print(f"done: best {bs:.2f} {json.dumps(gait_settings(best))}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
