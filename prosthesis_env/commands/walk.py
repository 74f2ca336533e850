"""``prosthesis walk``: the patient walks under its gait controller; the prosthesis impedance comes
from a classical controller (constant, as the paper's passive device, or finite-state)."""

from __future__ import annotations

import math
import time

import numpy as np

from .. import strict_json
from ..resources import default_walk_config_path  # noqa: F401  (the package's tuned gait; importable here too)

GAIT_CONFIG = default_walk_config_path()


def metrics_start(seconds: float) -> float:
    """When a walk's measurement starts (s): after the start's first steps, 3 s (a quarter of a short
    walk); the walk's figures, plot and the tuner's scores (scripts/tune_gait.py) all use it."""
    return min(3.0, 0.25 * seconds)


def torque_limits(cfg) -> dict:
    """{"hip", "knee", "ankle": N·m/kg}: the gait controller's torque limits of walk config ``cfg``
    (they bound every actuated joint, :func:`prosthesis_env.gait.walk_kernel.torque_limits`), for
    the cycle analysis' time at the limits."""
    return {j: float(getattr(cfg.gait, f"{j}_torque_limit")) for j in ("hip", "knee", "ankle")}


def walk_controllers(w, controller="constant", controller_config=None):
    """(pylon, knee) controllers of walker ``w``'s walk: on a semi-active prosthesis ``controller`` is
    the knee's (:mod:`prosthesis_env.controllers.knee`, fitted to the patient, reset) and the pylon
    keeps the paper's constant impedance; on the others it is the pylon's and the knee is None."""
    from ..controllers.impedance import make_controller

    cfg = w.config
    if not w.semi_active:
        return make_controller(controller, w.k_design, w.beta_design, controller_config), None
    from ..controllers.knee import make_knee_controller

    P = cfg.biped.patient
    knee = make_knee_controller(controller, w.model.total_mass * cfg.biped.gravity, controller_config,
                                patient=(P.mass_kg, P.height_m))
    knee.reset()
    return make_controller("constant", w.k_design, w.beta_design), knee


def run_walk(seconds=20.0, controller="constant", overrides=None, config=None, controller_config=None,
             record_frames=False, seed=None, angle_noise=0.0, speed_noise=0.0, backend="lcp", prosthesis=None,
             speed=None, speed_profile=()):
    """Walk and return (metrics dict, walker, controller, frames).

    ``backend``: "lcp" (the in-house compiled loop) or "pybullet" (the same gait controller on
    Bullet, :mod:`prosthesis_env.gait.walker_pybullet`; many times slower).  ``prosthesis``:
    "ideal", "powered" or "semi_active" (``prosthesis.kind``; default: the config's).  On a semi-active
    prosthesis ``controller`` is the knee's (:mod:`prosthesis_env.controllers.knee`) and the pylon
    keeps the paper's constant impedance.  ``speed``: the commanded walking speed (m/s; default the
    gait's ``v_target``); ``speed_profile``: (time s, speed m/s) pairs, each commanded from its time on."""
    from ..devices.mr_damper import MRDamperParams
    from ..gait.cycle import gait_cycle
    from ..gait.metrics import gait_metrics
    from ..gait.walker import WalkConfig, check_speed
    from ..gait.walker_pybullet import make_walker

    overrides = dict(overrides or {})
    if prosthesis is not None:
        overrides["prosthesis.kind"] = prosthesis
    cfg = WalkConfig.load(config if config is not None else default_walk_config_path(), overrides)
    n = int(round(seconds / cfg.control_dt))
    if n < 1:
        from ..errors import UsageError

        raise UsageError(f"seconds: {seconds:g} s is less than one control period ({cfg.control_dt:g} s)")
    w = make_walker(cfg, backend, max_seconds=seconds + 1.0)
    ctrl, knee = walk_controllers(w, controller, controller_config)
    dp = MRDamperParams()
    rng = np.random.default_rng(seed) if seed is not None else None
    w.reset(rng=rng, angle_noise=angle_noise, speed_noise=speed_noise)
    if speed is not None:
        w.set_speed(speed)
    profile = sorted((float(t), check_speed(v)) for t, v in speed_profile)  # checked before the walk starts
    ctrl.reset()
    frames = []

    def each_period(walker):
        while profile and walker.time >= profile[0][0] - 1e-9:
            walker.set_speed(profile.pop(0)[1])
        if record_frames:
            frames.append((walker.time, walker.sim.q.copy()))
    keep = each_period if (record_frames or profile) else None
    error = None
    from ..physics.backend import PhysicsError
    from ..physics.stepper import C_FALLBACKS, C_REGULARIZED

    t0, sim0 = time.perf_counter(), 0.0
    try:
        # the first period compiles the kernels on a cold cache: the speed is timed after it
        if w.run(cfg.control_dt, prosthesis=ctrl, knee=knee, damper_tau=dp.tau_s, each_period=keep):
            t0, sim0 = time.perf_counter(), w.time
            w.run(seconds - cfg.control_dt, prosthesis=ctrl, knee=knee, damper_tau=dp.tau_s, each_period=keep)
    except PhysicsError as exc:
        error = str(exc)
    wall = time.perf_counter() - t0
    mass = cfg.biped.patient.mass_kg
    t_start = metrics_start(seconds)
    sig = w.signals()
    m = gait_metrics(sig, w.events(), mass, t_start=t_start)
    cycle = gait_cycle(sig, w.model.total_mass * cfg.biped.gravity, h=cfg.h, t_start=t_start, mass_kg=mass,
                       torque_limits=torque_limits(cfg))
    out = {
        "seconds": w.time,
        "fell": w.fell,
        "physics_error": error,
        "controller": controller,
        "prosthesis": cfg.biped.prosthesis.kind,
        "backend": backend,
        "patient_mass_kg": mass,
        "patient_height_m": cfg.biped.patient.height_m,
        **m,
        "sim_s_per_wall_s": (w.time - sim0) / wall if wall > 0 else float("inf"),  # after the first period
        "lcp_fallbacks": int(w.counts[C_FALLBACKS]),
        "lcp_regularized": int(w.counts[C_REGULARIZED]),
        **cycle.figures,
    }
    return out, w, ctrl, frames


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


def _run(args) -> int:
    from ..config import parse_assignments
    from ..errors import UsageError

    noise = (0.05, 0.05) if args.seed is not None else (0.0, 0.0)
    try:
        out, w, ctrl, frames = run_walk(args.seconds, args.controller, parse_assignments(args.overrides),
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
