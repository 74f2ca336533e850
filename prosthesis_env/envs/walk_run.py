"""One walk of the patient under its gait controller, the prosthesis impedance from a classical
controller: :func:`run_walk`, the walk of ``prosthesis walk`` (:mod:`prosthesis_env.commands.walk`
re-exports it), of the clinic visit's trials (:mod:`~prosthesis_env.envs.tune_task`) and of the
scripts.  It lives on the envs' floor because it composes the gait and the controllers."""

from __future__ import annotations

import time

import numpy as np

from ..resources import default_walk_config_path

__all__ = ["GAIT_CONFIG", "metrics_start", "torque_limits", "walk_controllers", "run_walk"]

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
