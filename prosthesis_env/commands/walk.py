"""``prosthesis walk``: the patient walks under its gait controller; the prosthesis impedance comes
from a classical controller (constant, as the paper's passive device, or finite-state)."""

from __future__ import annotations

import math

from .. import strict_json

# the walk itself lives in envs/walk_run.py (the clinic visit's trials walk it too); importable here
from ..envs.walk_run import GAIT_CONFIG, metrics_start, run_walk, torque_limits, walk_controllers  # noqa: F401
from ..resources import default_walk_config_path  # noqa: F401  (the package's tuned gait; importable here too)

SERIES_HELP = """\
--series FILE.csv: one row per physics step (h, default 1 ms), written atomically; these columns
first, in this order (any others after them):
  t_s                        time (s)
  x, y                       floating base (pelvis) position (m; x forward, y up)
  pelvis                     pelvis pitch (rad, CCW +)
  hip_r, knee_r, ankle_r     prosthetic side joint angles (rad)
  pylon                      prosthesis spring length, stump to prosthesis (m)
  hip_l, knee_l, ankle_l     sound side joint angles (rad)
                             (hip flexion +, knee flexion -, ankle dorsiflexion +)
  grf_x_r, grf_y_r,          each foot's ground reaction force (N): its contact impulse
  grf_x_l, grf_y_l           over the step / h; x forward, y up (vertical)
  stump_accel_axial_g        socket accelerometer along the pylon, 30 Hz low-pass (g,
                             deceleration +): the signal of the stump metrics
  tau_hip_r, tau_knee_r,     actuator / device torque applied at each joint (N m,
  tau_ankle_r, tau_hip_l,    joint stops excluded)
  tau_knee_l, tau_ankle_l
then stump_accel_vertical_g, socket_force_n, com_x, stance_leg (0 prosthetic, 1 sound),
  toe_clearance_r, toe_clearance_l  each foot's lowest point above the ground (m; < 0 while
                             the compliant sole is loaded)
prosthesis_env.gait.series.cycle_from_csv(FILE, body_weight_n) runs the gait-cycle analysis on it.
"""


def add_cli(sub):
    import argparse

    from ..physics.backend import available_backends
    from . import args

    p = sub.add_parser("walk", help="the patient walks; gait metrics and the paper's Figures 7-8",
                       description="Walk the patient under its gait controller with a classical prosthesis\n"
                                   "impedance controller; print per-stride gait metrics and the gait-cycle\n"
                                   "figures (JSON keys carry units; _r = prosthetic, _l = sound side).\n"
                                   "Exit status 1 if the patient falls or the physics fails.",
                       epilog=SERIES_HELP, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--seconds", type=args.seconds(), default=20.0,
                   help=f"simulated time (s), in (0, {args.MAX_SECONDS:g}]; default 20")
    p.add_argument("--controller", choices=("constant", "fsm"), default="constant",
                   help="prosthesis impedance: constant (the paper's) or fsm (finite-state); on a semi-active "
                        "prosthesis, the knee damping's")
    p.add_argument("--prosthesis", choices=("ideal", "powered", "semi_active"), default=None,
                   help="ideal (the paper's: knee and ankle under the gait controller), powered (a powered "
                        "knee-ankle under its own per-phase impedance controller) or semi_active (an MR-damper "
                        "knee driven by --controller, on a passive foot); default: the config's")
    p.add_argument("--backend", choices=available_backends(), default="lcp",
                   help="physics backend: lcp (in-house, default) or pybullet (needs the pybullet extra; "
                        "~1 simulated s per wall s)")
    p.add_argument("--config", default=None,
                   help="walk YAML (default: the package's prosthesis_env/configs/gait/default.yaml)")
    p.add_argument("--controller-config", default=None,
                   help="controller YAML (default: prosthesis_env/configs/controllers/default.yaml)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="dotted override, e.g. patient.mass_kg=95 (= biped.patient.mass_kg) or gait.v_target=1.0 "
                        "(repeatable)")
    p.add_argument("--speed", type=_speed, default=None, metavar="V",
                   help="commanded walking speed, m/s (default: the gait's v_target)")
    p.add_argument("--speed-profile", type=_speed_profile, default=(), metavar="T:V,T:V,...",
                   help="change the commanded speed during the walk: V m/s from T s on, e.g. 5:1.4,10:0.9")
    p.add_argument("--terrain", type=_terrain, default=None, metavar="SPEC",
                   help="the ground: flat (default), ramp:+5 / ramp:-5 (3 m flat, then a 5 %% grade), rough:0.02 "
                        "(height steps of up to ±2 cm), stairs:up / stairs:down (17 x 28 cm steps) or course:SEED "
                        "(= --set biped.terrain=SPEC; the gait does not see the ground yet: docs/terrain.md)")
    p.add_argument("--seed", type=args.seed, default=None,
                   help="perturb the start (±0.05 rad, ±5 %% speed) with this seed (>= 0)")
    p.add_argument("--plot", type=args.figure_file, default=None, metavar="FILE.png",
                   help="write the Figure 7-8 analogues")
    p.add_argument("--series", type=args.output_file, default=None, metavar="FILE.csv",
                   help="write the time series, one row per physics step (columns below)")
    p.add_argument("--json", action="store_true", help="print strict JSON (undefined values are null)")
    p.set_defaults(func=_run)


def _speed(text: str) -> float:
    import argparse

    from ..gait.walker import check_speed

    try:
        return check_speed(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _speed_profile(text: str) -> tuple:
    """``T:V,T:V,...`` as ((T, V), ...): V m/s commanded from T s on."""
    import argparse

    out = []
    for item in text.split(","):
        t, sep, v = item.partition(":")
        try:
            t_s = float(t)
        except ValueError:
            t_s = math.nan
        if not sep or not (math.isfinite(t_s) and t_s >= 0.0):
            raise argparse.ArgumentTypeError(f"{item!r}: expected T:V, a time T >= 0 s and a speed V in m/s")
        out.append((t_s, _speed(v)))
    return tuple(out)


def _terrain(text: str) -> str:
    import argparse

    from ..config import ConfigError
    from ..model.terrain import parse

    try:
        parse(text)
    except ConfigError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return text


def _run(args) -> int:
    from ..config import parse_assignments
    from ..errors import UsageError

    noise = (0.05, 0.05) if args.seed is not None else (0.0, 0.0)
    try:
        overrides = parse_assignments(args.overrides)
        if args.terrain is not None:
            overrides["biped.terrain"] = args.terrain
        out, w, ctrl, frames = run_walk(args.seconds, args.controller, overrides,
                                        args.config, args.controller_config, record_frames=bool(args.plot),
                                        seed=args.seed, angle_noise=noise[0], speed_noise=noise[1],
                                        backend=args.backend, prosthesis=args.prosthesis, speed=args.speed,
                                        speed_profile=args.speed_profile)
    except ImportError as exc:  # the pybullet extra is not installed
        if args.backend == "lcp":
            raise
        raise UsageError(f"--backend {args.backend}: {exc}") from None
    if args.plot:
        from ..plots import plot_walk

        plot_walk(w, frames, args.plot, t_start=metrics_start(args.seconds))
        out["plot"] = args.plot
    if args.series:
        from ..gait.series import write_series_csv

        out["series_rows"] = write_series_csv(w.signals(), args.series)
        out["series"] = args.series
    if args.json:
        print(strict_json.dumps(out, indent=2))
    else:
        for k, v in out.items():
            if isinstance(v, dict):
                v = ", ".join(f"{a}={b:.2f}" for a, b in v.items())
            print(f"{k:>36}: {v:.4g}" if isinstance(v, float) else f"{k:>36}: {v}")
    return 1 if (out["fell"] or out["physics_error"]) else 0
