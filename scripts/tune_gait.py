#!/usr/bin/env python
"""Re-tune the gait controller by a random local search over several patients at once.

Each candidate (a GaitParams) is scored on a set of scenarios (patients, friction, damping, start
perturbations) by walking each for ``--seconds`` and penalising: a fall (by how early), the speed
error from the target, cadence outside 90–125 steps/min, step length outside 0.6–0.75 m (scaled by
height), peak joint torques near their bounds (hip 2.0, knee 1.5, ankle 2.5 N·m/kg), step-length and
step-time asymmetry and scuffs; and, on the ``--cycle`` scenarios, the gait-cycle figures of a gait
lab (:mod:`prosthesis_env.gait.cycle`) outside the human ranges of docs/walking.md: double support,
flight, stance shares, vGRF peaks, valley, loading rate and raw peak, touchdowns per stride, the
sound side's joint curves against the normative ones, its loading-response knee flexion and toe-off
plantarflexion, and the stump's stride peak falling in the prosthetic loading window.  The search is
a (1+λ) local search with an adaptive step size; the best parameters are written (atomically) as
YAML, ready for ``prosthesis_env/configs/gait/default.yaml``.

``--heelrise`` adds the heel rise (``heelrise_*``) and ``prosthetic_preswing_scale`` to the space.
Besides the patients, ``--scenarios`` may name ``tall_light`` (55 kg, 1.90 m), ``short_heavy``
(100 kg, 1.70 m), ``stiff_damper`` /
``soft_damper`` (the pylon's β near its ends), ``fsm_device`` (the pylon under the finite-state
impedance controller; ``fsm_10s`` the same over the tests' 10-s walk), ``semi_active`` (the MR knee under
its fsm controller, scored on its knee curve too), ``start_slow`` / ``start_fast`` (the default patient
started at 0.9 / 1.1 m/s) and ``default_20s`` (the
default patient over the tests' 20-s walk, whatever ``--seconds``).  ``--perturbed N`` adds N perturbed
starts (seeds 1000…; ±0.05 rad, ±5 % speed, as the robustness table's); with
``--perturbed-falls-only`` they cost only a fall (a re-tuned gait fell in 6 of 200 such 8-s starts where
the default gait fell in none: a rare fall needs many short starts, e.g. ``--perturbed 60
--perturbed-seconds 8 --perturbed-weight 0.5``).

    python scripts/tune_gait.py --budget 600 --workers 2 --out configs/gait/tuned.yaml
    python scripts/tune_gait.py --prosthesis semi_active --out configs/gait/semi_active.yaml
    python scripts/tune_gait.py --heelrise --seconds 20 --perturbed 1 \
        --scenarios default,small,large,tall_light,stiff_damper,fsm_device \
        --start configs/gait/candidate_step_timing.yaml --out configs/gait/tuned.yaml
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np
import yaml

from prosthesis_env.commands.walk import metrics_start, walk_controllers
from prosthesis_env.config import apply_mapping, load_yaml
from prosthesis_env.gait.cycle import gait_cycle
from prosthesis_env.gait.metrics import gait_metrics
from prosthesis_env.gait.walker import GaitParams, WalkConfig, Walker

# name: (low, high) search range
SPACE = {
    "step_time": (0.42, 0.65), "swing_time": (0.3, 0.55), "min_swing_fraction": (0.4, 0.9),
    "trunk_target": (-0.25, 0.05), "kp_trunk": (400.0, 2500.0), "kd_trunk": (40.0, 300.0),
    "place_angle": (0.15, 0.5), "c_d": (0.0, 1.2), "c_v": (0.0, 0.5),
    "swing_clearance": (0.03, 0.2), "swing_peak": (0.15, 0.7), "land_phase": (0.45, 0.95),
    "pushoff_distance": (-0.1, 0.3),
    "kp_swing_hip": (200.0, 1500.0), "kd_swing_hip": (10.0, 120.0),
    "kp_swing_knee": (80.0, 800.0), "kd_swing_knee": (3.0, 50.0),
    "swing_ankle": (-0.15, 0.2), "pushoff_ankle": (-0.6, 0.0),
    "kp_swing_ankle": (30.0, 300.0), "kd_swing_ankle": (1.0, 20.0),
    "stance_knee": (-0.4, 0.0), "kp_stance_knee": (150.0, 2500.0), "kd_stance_knee": (5.0, 150.0),
    "stance_ankle": (-0.2, 0.25), "kp_stance_ankle": (30.0, 800.0), "kd_stance_ankle": (2.0, 60.0),
    "pushoff_torque": (0.0, 170.0), "pushoff_phase": (0.05, 0.9), "speed_gain": (0.0, 250.0),
    "handover_fraction": (0.2, 0.9), "max_loading_time": (0.03, 0.3), "max_preswing_time": (0.03, 0.3),
    "preswing_thigh": (-0.4, 0.4), "preswing_knee": (-1.2, -0.1), "kp_preswing_knee": (10.0, 500.0),
    "speed_integral_gain": (0.0, 0.1),
    "prosthetic_hip_scale": (0.4, 1.5), "prosthetic_knee_scale": (0.3, 2.0), "prosthetic_ankle_scale": (0.3, 2.0),
    "prosthetic_pushoff_scale": (0.2, 1.5), "prosthetic_place_offset": (-0.15, 0.15),
    "place_reach": (0.95, 0.999), "prosthetic_length_comp": (0.0, 1.5),
    "sound_preswing_ankle_gain": (0.02, 1.0), "sound_preswing_pushoff": (0.0, 1.0),
}
# --heelrise: also the heel rise of terminal stance (off at 0 moment) and the prosthetic pre-swing
HEELRISE_SPACE = {
    "heelrise_moment": (0.0, 1.5), "heelrise_start": (0.2, 0.5), "heelrise_peak": (0.3, 0.75),
    "heelrise_end": (0.45, 0.95), "heelrise_release": (0.0, 1.0), "heelrise_pushoff": (0.0, 1.0),
    "prosthetic_preswing_scale": (0.5, 1.6),
}
BOUNDS = {"hip": 2.0, "knee": 1.5, "ankle": 2.5}

SCENARIOS = {
    "default": {},
    # the smallest patient and the lowest μ of the ranges the v1 gait was tuned over (50 kg, 1.70 m,
    # μ 0.6: the ranges that held then; kept so that its search reproduces)
    "small": {"biped.patient.mass_kg": 50.0, "biped.patient.height_m": 1.70},
    "large": {"biped.patient.mass_kg": 100.0, "biped.patient.height_m": 1.90},
    # tall and light: a search on small and large alone lost it (cadence 57, step-length SI -18 %)
    "tall_light": {"biped.patient.mass_kg": 50.0, "biped.patient.height_m": 1.90},
    # short and heavy: the robustness table's 1.70-m rows were the re-tuned gaits' worst (step-length SI
    # -19...-62 % on candidate_bars.yaml) and no scenario held one
    "short_heavy": {"biped.patient.mass_kg": 100.0, "biped.patient.height_m": 1.70},
    "slippery": {"biped.contact.mu": 0.6},
    # the pylon under the finite-state impedance controller (the others: its constant design values;
    # on a semi-active prosthesis the knee's fsm controller runs and the pylon stays constant)
    "fsm_device": {"_device": "fsm"},
    # the semi-active knee under its fsm controller (the gait is the patient's, whatever the knee)
    # its step-length SI (+30 %: the MR knee's longer prosthetic step, docs/ROADMAP.md) is not a target of
    # its tests: weighed at x0.3, not x3, so that it does not rule the search
    "semi_active": {"biped.prosthesis.kind": "semi_active", "_si_weight": 0.3},
    # the 20-s walk of the tests (a gait scored on 60-s walks alone was still settling at 20 s)
    "default_20s": {"_seconds": 20.0},
    # the pylon's fsm controller over the tests' 10-s walk (its cadence there is a test bar)
    "fsm_10s": {"_device": "fsm", "_seconds": 10.0},
    # the default patient from a slower / faster start (WalkConfig.start_speed 1.0 m/s): a gait whose
    # figures jump with its start (candidate_bars.yaml as of 295c08b: 12 scuffs at 1.02 m/s) is marginal
    "start_slow": {"start_speed": 0.9},
    "start_fast": {"start_speed": 1.1},
    "soft_damper": {"biped.prosthesis.damping_n_s_m": 300.0},
    "stiff_damper": {"biped.prosthesis.damping_n_s_m": 2500.0},
}


def band(x, lo, hi, scale):
    """Squared distance of x outside [lo, hi] in units of scale (an undefined figure costs 25)."""
    if x is None or not math.isfinite(x):
        return 25.0
    return (max(0.0, lo - x, x - hi) / scale) ** 2


def cycle_penalty(c: dict, toe_off_weight: float = 3.0) -> float:
    """The gait-cycle figures (gait.cycle) against the human ranges, a little inside the targets."""
    pen = band(c["double_support_pct"], 16, 24, 2) + band(c["flight_pct"], 0, 0.2, 0.2)
    for sd in ("r", "l"):
        pen += band(c[f"stance_pct_{sd}"], 57, 64, 1.5)
        pen += band(c[f"grf_first_peak_bw_{sd}"], 1.0, 1.3, 0.05)
        pen += band(c[f"grf_valley_bw_{sd}"], 0.55, 0.9, 0.05)
        pen += band(c[f"raw_grf_peak_bw_{sd}"], 0, 2.2, 0.1)
        pen += band(c[f"loading_rate_bw_s_{sd}"], 0, 25, 2)
        pen += band(c[f"grf_time_to_first_peak_ms_{sd}"], 60, 220, 20)
        pen += 3 * band(c[f"touchdowns_per_stride_{sd}"], 1, 1, 0.1)
    pen += band(c["corr_hip_l"], 0.9, 1, 0.03) + band(c["corr_knee_l"], 0.88, 1, 0.03)
    pen += 3 * band(c["corr_ankle_l"], 0.7, 1, 0.05)  # x3: a search without it traded it (0.73 -> 0.59) for the SI
    pen += band(c["knee_stance_flexion_deg_l"], 10, 25, 2) + toe_off_weight * band(c["ankle_toe_off_deg_l"], -30, -8, 2)
    return pen


def bars_penalty(m: dict) -> float:
    """The default walk's test bars that its searches missed (tests/test_walking.py, the issue's
    targets; a hand copy of their numbers), a little inside them and steep: 0 when these hold.  The
    others (hip and knee r, stance knee flexion, flight, step length) are the cycle penalty's and the
    walk score's, wider and gentler.  Its toe-off band is not
    ``--toe-off-weight``'s.  A scuff costs 10 (the 20-s walk must have none; the walk score's 3 per
    scuff let a search keep one for a lower first peak)."""
    pen = 10.0 * m["scuffs"] + band(m["cadence_steps_min"], 91, 124, 0.5)
    pen += band(abs(m["step_length_si"]), 0, 0.045, 0.003)
    pen += band(abs(m["step_time_si"]), 0, 0.045, 0.003) + band(m["speed_m_s"], 1.12, 1.28, 0.01)
    pen += band(m["double_support_pct"], 15, 25, 0.5) + band(m["ankle_toe_off_deg_l"], -40, -7, 0.5)
    pen += band(m["corr_ankle_l"], 0.62, 1, 0.01) + band(m.get("stump_peak_in_window_fraction"), 0.92, 1, 0.01)
    for sd in ("r", "l"):
        pen += band(m[f"stance_pct_{sd}"], 56, 65, 0.5) + band(m[f"grf_first_peak_bw_{sd}"], 0.98, 1.37, 0.01)
        pen += band(m[f"grf_valley_bw_{sd}"], 0.53, 0.92, 0.01) + band(m[f"loading_rate_bw_s_{sd}"], 0, 28.5, 0.3)
        pen += band(m[f"grf_time_to_first_peak_ms_{sd}"], 60, 240, 5) + band(m[f"raw_grf_peak_bw_{sd}"], 0, 2.4, 0.02)
        pen += band(m[f"touchdowns_per_stride_{sd}"], 1, 1, 0.01)  # the test wants exactly one
    return pen


def semi_active_penalty(c: dict) -> float:
    """The MR knee's swing as tests/test_semi_active.py holds it (knee r >= 0.85, ROM 50-80 deg), a
    little inside: a search that did not score it broke the knee's curve (r 0.28)."""
    return 3 * band(c["corr_knee_r"], 0.88, 1, 0.02) + band(c["rom_knee_deg_r"], 53, 77, 2)


def aggregate(penalties, how: str = "mean", weights=None) -> float:
    """The candidate's score over its scenarios.  ``mean``: their mean, which the worst one rules (a
    scenario at ~600 drowned the default walk's bars).  ``log``: the mean of log(1 + penalty), so a
    bad walk weighs its factor, not its size (each walk's term < 7); a fall (score_walk: 1000 + 100
    per second lost) costs 30 + its seconds lost, so that better walks elsewhere hardly pay for it.
    ``weights``: one per penalty (a weighted mean; None: equal)."""
    p = np.asarray(list(penalties), dtype=float)
    if how == "log":
        fell = p >= 1000.0
        p = np.where(fell, 30.0 + (p - 1000.0) / 100.0, np.log1p(np.minimum(p, 999.0)))
    return float(np.average(p, weights=None if weights is None else list(weights)))


def score_walk(gait: dict, overrides: dict, seconds: float, seed: int | None = None, cycle: bool = False,
               toe_off_weight: float = 3.0, bar_weight: float = 0.0):
    """(penalty, metrics) of one walk; lower is better."""
    from prosthesis_env.config import apply_overrides

    overrides = dict(overrides)
    device = overrides.pop("_device", None)
    seconds = overrides.pop("_seconds", seconds)
    si_weight = overrides.pop("_si_weight", 3.0)
    falls_only = overrides.pop("_falls_only", False)
    cfg = WalkConfig()
    cfg = apply_mapping(cfg, {"gait": gait})
    cfg = apply_overrides(cfg, overrides)
    w = Walker(cfg, max_seconds=seconds + 1)
    rng = np.random.default_rng(seed) if seed is not None else None
    w.reset(rng=rng, angle_noise=0.05 if rng is not None else 0.0, speed_noise=0.05 if rng is not None else 0.0)
    # the MR knee under its classical controller (gains fixed), or the pylon under ``_device``
    pylon, knee = walk_controllers(w, "fsm" if w.semi_active else device or "constant")
    pylon.reset()
    try:
        w.run(seconds, prosthesis=pylon, knee=knee)
    except Exception:  # a physics failure scores as a fall at that time
        pass
    if w.fell or w.time < seconds - 0.5 * cfg.control_dt:
        return 1000.0 + 100.0 * (seconds - w.time), {"fell_at": w.time}
    if falls_only:  # a robustness check: whether it walks, not how
        return 0.0, {}
    mass = cfg.biped.patient.mass_kg
    t0 = metrics_start(seconds)  # the window `prosthesis walk` and the tests measure
    m = gait_metrics(w.signals(), w.events(), mass, t_start=t0)
    H = cfg.biped.patient.height_m
    v_t = cfg.gait.v_target
    pen = 0.0
    v = m.get("speed_m_s", 0.0)
    pen += ((v - v_t) / 0.05) ** 2
    cad = m["cadence_steps_min"]
    if not math.isfinite(cad):
        return 500.0, m
    pen += band(cad, 90, 125, 5) + 0.3 * ((cad - 105) / 20.0) ** 2
    pen += band(m["step_length_m"] * 1.75 / H, 0.6, 0.75, 0.03)
    for j, peak in m["peak_torque_n_m_kg"].items():
        b = BOUNDS[j.split("_")[0]]
        pen += (max(0.0, peak / b - 0.85) / 0.1) ** 2
    # x3: the SIs are the walk's targets (|SI| <= 5 %) and the reward's; at x1 the searches traded them
    pen += si_weight * (band(abs(m["step_length_si"]), 0, 0.03, 0.02) + band(abs(m["step_time_si"]), 0, 0.03, 0.02))
    pen += 3.0 * m["scuffs"]
    if cycle or w.semi_active:
        c = gait_cycle(w.signals(), w.model.total_mass * cfg.biped.gravity, w.h, t_start=t0).figures
        m.update(c)
    if w.semi_active:
        pen += semi_active_penalty(c)
    if cycle:
        pen += cycle_penalty(c, toe_off_weight) + 3 * band(m.get("stump_peak_in_window_fraction"), 0.9, 1.0, 0.1)
        if bar_weight:
            pen += bar_weight * bars_penalty(m)
    return pen, m


def evaluate(args):
    gait, seconds, scen, model_ov, toe_off_weight, bar_weight, how, weights = args
    details = {}
    for name, (ov, seed, cycle) in scen.items():
        p, m = score_walk(gait, {**model_ov, **ov}, seconds, seed, cycle, toe_off_weight, bar_weight)
        details[name] = round(p, 2)
    return aggregate(details.values(), how, [weights.get(n, 1.0) for n in details]), details


def parse_weights(text: str, names) -> dict:
    """``NAME=W,...`` -> {NAME: W}; an unknown scenario or a weight that is not > 0 is refused."""
    out = {}
    for item in filter(None, (text or "").split(",")):
        name, _, w = item.partition("=")
        if name not in names:
            raise SystemExit(f"--weights: unknown scenario {name!r} (scored: {', '.join(names)})")
        try:
            out[name] = float(w)
        except ValueError:
            raise SystemExit(f"--weights: {item!r} is not NAME=W") from None
        if not out[name] > 0:
            raise SystemExit(f"--weights: {name}'s weight must be > 0, got {w}")
    return out


def ordered_heelrise(c: dict) -> dict:
    """The heel rise's window kept valid (start < peak < end, GaitParams' rule): sorted, 0.02 apart."""
    a, b, e = sorted((c["heelrise_start"], c["heelrise_peak"], c["heelrise_end"]))
    b = max(b, a + 0.02)
    c["heelrise_start"], c["heelrise_peak"], c["heelrise_end"] = a, b, max(e, b + 0.02)
    return c


def write_yaml_atomic(path: str, data: dict, header: str = ""):
    from prosthesis_env.atomic import atomic_write

    with atomic_write(path, "w") as fh:
        fh.write(header)
        yaml.safe_dump(data, fh, sort_keys=False)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--budget", type=float, default=600.0, help="wall seconds to search")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--seconds", type=float, default=12.0, help="simulated seconds per scenario walk")
    ap.add_argument("--start", default=None, help="YAML of gait params to start from (default: built-in)")
    ap.add_argument("--out", default="configs/gait/tuned.yaml")
    ap.add_argument("--scenarios", default="default,small,large,slippery,soft_damper,stiff_damper")
    ap.add_argument("--cycle", default="default", help="scenarios also scored on the gait-cycle figures")
    ap.add_argument("--perturbed", type=int, default=1, help="extra perturbed-start scenarios (seeds)")
    ap.add_argument("--perturbed-seconds", type=float, default=None,
                    help="walk the perturbed starts this long (default --seconds): a start that fails, fails early")
    ap.add_argument("--perturbed-weight", type=float, default=1.0,
                    help="each perturbed start's weight in the score (many short starts: e.g. 0.1)")
    ap.add_argument("--perturbed-falls-only", action="store_true",
                    help="score the perturbed starts on their falls alone (0 when they walk)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--prosthesis", choices=("ideal", "powered", "semi_active"), default="ideal",
                    help="semi_active: tune the gait on the MR-damper knee under its fsm controller")
    ap.add_argument("--sigma", type=float, default=0.08, help="initial step, fraction of each range")
    ap.add_argument("--toe-off-weight", type=float, default=3.0,
                    help="weight of the sound ankle's toe-off angle (<= -8 deg); lower it to search the rest")
    ap.add_argument("--bar-weight", type=float, default=0.0,
                    help="weight of the default walk's test bars (bars_penalty, its own toe-off band too) on the "
                         "--cycle scenarios (0: off)")
    ap.add_argument("--aggregate", choices=("mean", "log"), default="mean",
                    help="how the scenarios' penalties make the score (aggregate(): log keeps one bad "
                         "scenario from drowning the rest)")
    ap.add_argument("--weights", default="",
                    help="NAME=W,... the scenarios' weights in the score (others 1), e.g. default_20s=4")
    ap.add_argument("--heelrise", action="store_true",
                    help="also search the heel rise (heelrise_*) and prosthetic_preswing_scale")
    a = ap.parse_args(argv)
    space = dict(SPACE, **(HEELRISE_SPACE if a.heelrise else {}))
    rng = np.random.default_rng(a.seed)
    cyc = set(a.cycle.split(",")) if a.cycle else set()
    scen = {n: (SCENARIOS[n], None, n in cyc) for n in a.scenarios.split(",")}
    model_ov = {"biped.prosthesis.kind": a.prosthesis}
    pert = {} if a.perturbed_seconds is None else {"_seconds": a.perturbed_seconds}
    if a.perturbed_falls_only:
        pert["_falls_only"] = True
    for k in range(a.perturbed):
        scen[f"perturbed{k}"] = (pert, 1000 + k, False)
    if not a.perturbed_weight > 0:
        raise SystemExit(f"--perturbed-weight must be > 0, got {a.perturbed_weight}")
    weights = {**{f"perturbed{k}": a.perturbed_weight for k in range(a.perturbed)},
               **parse_weights(a.weights, list(scen))}
    base = dataclasses.asdict(GaitParams())
    if a.start:
        start = load_yaml(a.start)
        base.update(start.get("gait", start))
    best = {k: base[k] for k in base}
    t0 = time.time()
    with ProcessPoolExecutor(a.workers) as pool:
        job = (a.seconds, scen, model_ov, a.toe_off_weight, a.bar_weight, a.aggregate, weights)
        best_score, det = pool.submit(evaluate, (best, *job)).result()
        print(f"start score {best_score:.2f} {det}", flush=True)
        sigma = a.sigma
        it = 0
        while time.time() - t0 < a.budget:
            cands = []
            for _ in range(a.workers * 2):
                c = dict(best)
                keys = rng.choice(list(space), size=rng.integers(1, 5), replace=False)
                for k in keys:
                    lo, hi = space[k]
                    c[k] = float(np.clip(c[k] + rng.normal(0, sigma * (hi - lo)), lo, hi))
                cands.append(ordered_heelrise(c))
            results = list(pool.map(evaluate, [(c, *job) for c in cands]))
            it += 1
            i = int(np.argmin([r[0] for r in results]))
            if results[i][0] < best_score:
                best, best_score = cands[i], results[i][0]
                sigma = min(0.3, sigma * 1.3)
                print(f"[{time.time() - t0:6.0f}s it {it}] best {best_score:.2f} {results[i][1]}", flush=True)
                # unrounded (YAML writes a float's repr, which reads back exact): rounded to 5 digits, a
                # candidate made a patient fall that its search had walked
                write_yaml_atomic(
                    a.out, {"gait": dict(best)},
                    header=f"# written by scripts/tune_gait.py: score {best_score:.3f} on {sorted(scen)}\n"
                           f"# {results[i][1]}\n")
            else:
                sigma = max(0.01, sigma * 0.93)
    print(f"done: best {best_score:.2f}, written to {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
