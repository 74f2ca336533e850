"""``prosthesis bench``: how fast the physics runs, measured, printed, never asserted in a test.

Scenarios (each: best of ``repeats`` timed runs after a warm-up, on one core):

* ``lcp_stand_4contacts``: the biped standing on heel and toe of both feet (4 active contacts) at
  h = 1 ms under the standing controller (PD posture + gravity compensation + PD on q2), stepped
  in the compiled loop: physics steps per second.
* ``lcp_flight``: the same biped in the air (no contact rows): the dynamics alone.
* ``lcp_stand_python_10ms``: the standing biped driven from Python at a 10 ms control period
  (10 sub-steps a call), the way an environment drives it: simulated seconds per wall second.

Peers, measured in the same run when their packages are installed (``pip install -e .[bench]``,
``.[pybullet]``), are added by the modules that own them (see ``PEERS``).
"""

from __future__ import annotations

import json
import os
import platform
import time

import numpy as np


def _best(fn, repeats):
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def _standing(h=1e-3, clearance=0.0):
    from .gait.stand import StandingController
    from .model.biped import BipedConfig
    from .physics.lcp_backend import LcpBackend

    sim = LcpBackend(BipedConfig().build(), h=h)
    ctrl = StandingController(sim)
    q, v = ctrl.initial_state(clearance)
    sim.reset(q, v)
    return sim, ctrl


def bench_lcp_stand(steps=20000, repeats=3):
    sim, ctrl = _standing()
    args = ctrl.inputs()
    sim.step(*args, nsteps=500)  # settle + compile
    state = sim.get_state()
    pivots = []

    def run():
        sim.reset(*state)
        info = sim.step(*args, nsteps=steps)
        pivots.append(info.pivots / steps)
        assert info.ok

    dt = _best(run, repeats)
    pn, _ = sim.last_impulses
    return {"steps_per_s": steps / dt, "us_per_step": 1e6 * dt / steps, "active_contacts": int((pn > 0).sum()),
            "pivots_per_step": float(np.mean(pivots)), "sim_s_per_wall_s": steps * sim.h / dt}


def bench_lcp_flight(steps=4000, repeats=5):
    sim, ctrl = _standing(clearance=100.0)  # 100 m up: 4 s of free fall touch nothing
    state = sim.get_state()
    args = ctrl.inputs()
    sim.step(*args, nsteps=10)

    def run():
        sim.reset(*state)
        sim.step(*args, nsteps=steps)

    dt = _best(run, repeats)
    return {"steps_per_s": steps / dt, "us_per_step": 1e6 * dt / steps}


def bench_lcp_stand_python(seconds=5.0, repeats=3, control_dt=0.01):
    sim, ctrl = _standing()
    args = ctrl.inputs()
    sub = int(round(control_dt / sim.h))
    sim.step(*args, nsteps=500)
    state = sim.get_state()
    n = int(round(seconds / control_dt))

    def run():
        sim.reset(*state)
        for _ in range(n):
            sim.step(*args, nsteps=sub)

    dt = _best(run, repeats)
    return {"sim_s_per_wall_s": seconds / dt, "calls_per_s": n / dt}


SCENARIOS = {
    "lcp_stand_4contacts": bench_lcp_stand,
    "lcp_flight": bench_lcp_flight,
    "lcp_stand_python_10ms": bench_lcp_stand_python,
    # ProsthesisWalk-v0 stepped through gymnasium.make with a constant action; it also measures
    # Walker2d-v5 in the same call when mujoco is installed and reports "ratio" = walk / Walker2d
    "walk_env_constant": lambda **kw: __import__(
        "prosthesis_env.envs.walk_env", fromlist=["bench_walk_env"]).bench_walk_env(**kw),
}
# name -> "module:function" of peer measurements; each returns a dict or raises ImportError
PEERS: dict[str, str] = {
    "pybullet_stand_4contacts": "prosthesis_env.physics.pybullet_backend:bench_pybullet_stand",
    "mujoco_walker2d_v5": "prosthesis_env.envs.walk_env:bench_mujoco_walker2d",
}


def run_bench(quick: bool = False) -> dict:
    import importlib

    out = {
        "machine": {"python": platform.python_version(), "cpu_count": os.cpu_count(), "processor": platform.processor()},
        "scenarios": {},
        "peers": {},
    }
    kw = {"repeats": 1} if quick else {}
    for name, fn in SCENARIOS.items():
        out["scenarios"][name] = fn(**kw)
    for name, target in PEERS.items():
        mod, _, func = target.partition(":")
        try:
            out["peers"][name] = getattr(importlib.import_module(mod), func)(**kw)
        except ImportError as exc:
            out["peers"][name] = {"skipped": str(exc)}
    return out


def format_bench(res: dict) -> str:
    lines = [f"prosthesis bench  (python {res['machine']['python']}, {res['machine']['cpu_count']} cpus; one core used)"]
    for name, r in {**res["scenarios"], **res["peers"]}.items():
        if "skipped" in r:
            lines.append(f"  {name:<28} skipped: {r['skipped']}")
            continue
        parts = []
        if "steps_per_s" in r:
            parts.append(f"{r['steps_per_s']:>10,.0f} steps/s ({r['us_per_step']:.2f} us/step)")
        if "sim_s_per_wall_s" in r:
            parts.append(f"{r['sim_s_per_wall_s']:,.1f} sim s / wall s")
        for k in ("active_contacts", "pivots_per_step", "ratio"):
            if k in r:
                parts.append(f"{k}={r[k]:.3g}" if isinstance(r[k], float) else f"{k}={r[k]}")
        lines.append(f"  {name:<28} " + ", ".join(parts))
    return "\n".join(lines)


def add_cli(sub):
    p = sub.add_parser("bench", help="measure physics speed (steps/s) and peers in the same run",
                       description=__doc__.split("\n\n")[0] + " Scenarios: " + ", ".join(SCENARIOS) + ".")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.add_argument("--quick", action="store_true", help="one repeat per scenario (smoke run)")
    p.set_defaults(func=_run)


def _run(args) -> int:
    res = run_bench(quick=args.quick)
    print(json.dumps(res, indent=2) if args.json else format_bench(res))
    return 0
