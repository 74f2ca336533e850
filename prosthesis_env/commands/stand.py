"""``prosthesis stand``: the biped stands under PD posture control (the paper's §4 setting)."""

from __future__ import annotations

import time

import numpy as np

from .. import strict_json

#: m: the highest start of the feet (a drop from higher is the drop command's, not a stand)
MAX_CLEARANCE_M = 0.5


def run_stand(seconds: float = 2.0, backend: str = "lcp", overrides=None, config=None,
              clearance: float = 0.0, h: float = 1e-3) -> dict:
    from ..gait.stand import StandingController
    from ..model.biped import IDX, BipedConfig
    from ..physics.backend import PhysicsError, make_backend

    cfg = BipedConfig.load(config, overrides)
    model = cfg.build()
    sim = make_backend(backend, model, h=h)
    ctrl = StandingController(sim)
    q0, v0 = ctrl.initial_state(clearance)
    sim.reset(q0, v0)
    tau, K, B, qref = ctrl.inputs()
    chunk = max(1, int(round(0.01 / h)))
    nchunks = max(1, int(round(seconds / (chunk * h))))
    max_pen = 0.0
    support = []
    fallbacks = regularized = 0
    error = None
    t0 = time.perf_counter()
    timed_from = (t0, sim.time)  # the speed is timed from the end of the first chunk: its call compiles
    for i in range(nchunks):
        try:
            info = sim.step(tau, K, B, qref, nsteps=chunk)
        except PhysicsError as exc:
            error = str(exc)
            break
        if i == 0 and nchunks > 1:
            timed_from = (time.perf_counter(), sim.time)
        fallbacks += info.fallbacks
        regularized += info.regularized
        max_pen = max(max_pen, -float(sim.vertex_positions()[:, 1].min()))
        if i >= nchunks // 2:
            support.append(float(info.normal_force.sum()))
    wall, timed_sim = time.perf_counter() - timed_from[0], sim.time - timed_from[1]
    weight = model.total_mass * model.gravity
    out = {
        "backend": backend,
        "seconds": sim.time,
        "pelvis_height_m": float(sim.q[IDX["base_y"]]),
        "spring_length_m": float(sim.q[IDX["pylon"]]),
        "max_penetration_mm": 1e3 * max(max_pen, 0.0),
        "lcp_fallbacks": fallbacks,
        "lcp_regularized": regularized,
        "support_force_n": float(np.mean(support)) if support else float("nan"),
        "weight_n": weight,
        "support_over_weight": float(np.mean(support)) / weight if support else float("nan"),
        # numba's compile (a cold cache) excluded: the first 10-ms chunk is not timed
        "sim_s_per_wall_s": timed_sim / wall if wall > 0 else float("inf"),
        "physics_error": error,
    }
    return out


def add_cli(sub):
    from ..physics.backend import available_backends
    from . import args

    p = sub.add_parser("stand", help="the biped stands under PD posture control (paper §4)",
                       description="Stand the patient on both feet under a PD posture controller with "
                                   "gravity compensation and a PD loop on the prosthesis spring q2; print "
                                   "final pelvis height, penetration, LCP fallbacks, support force vs weight, "
                                   "and speed. Exit status 1 on a physics failure.")
    p.add_argument("--seconds", type=args.seconds(), default=2.0,
                   help=f"simulated time (s), in (0, {args.MAX_SECONDS:g}]; default 2")
    p.add_argument("--backend", choices=available_backends(), default="lcp",
                   help="physics backend: lcp (default) or pybullet")
    p.add_argument("--config", default=None, help="patient YAML (default: built-in default patient)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="dotted override of the patient config, e.g. patient.mass_kg=95 (repeatable)")
    p.add_argument("--clearance", type=args.length("clearance", MAX_CLEARANCE_M), default=0.0,
                   help=f"start with the feet this high (m), in [0, {MAX_CLEARANCE_M:g}]; default 0")
    p.add_argument("--h", type=args.time_step(), default=1e-3,
                   help=f"time step (s), in (0, {args.MAX_STEP_S:g}]; default 0.001")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.set_defaults(func=_run)


def _run(args) -> int:
    from ..config import parse_assignments
    from ..errors import UsageError

    try:
        out = run_stand(args.seconds, args.backend, parse_assignments(args.overrides), args.config,
                        args.clearance, args.h)
    except ImportError as exc:  # the backend's extra is not installed
        raise UsageError(f"--backend {args.backend}: {exc}") from None
    if args.json:
        print(strict_json.dumps(out, indent=2))
    else:
        for k, v in out.items():
            print(f"{k:>22}: {v:.6g}" if isinstance(v, float) else f"{k:>22}: {v}")
    return 1 if out["physics_error"] else 0
