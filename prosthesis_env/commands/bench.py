"""``prosthesis bench``: how fast the physics runs, measured, printed, never asserted in a test.

Scenarios (each: best of ``repeats`` timed runs after a warm-up, on one core):

* ``lcp_stand_4contacts``: the biped standing on heel and toe of both feet (4 active contacts) at
  h = 1 ms under the standing controller (PD posture + gravity compensation + PD on q2), stepped
  in the compiled loop: physics steps per second.
* ``lcp_flight``: the same biped in the air (no contact rows): the dynamics alone.
* ``lcp_stand_python_10ms``: the standing biped driven from Python at a 10 ms control period
  (10 sub-steps a call), the way an environment drives it: simulated seconds per wall second.

* ``walk_env_constant``: ``ProsthesisWalk-v1`` stepped through ``gymnasium.make`` (its wrappers
  included) under the design damping: simulated seconds per wall second, and ``ratio`` to MuJoCo's
  ``Walker2d-v5`` measured in the same call.

* ``knee_env_fsm``: ``ProsthesisKnee-v0`` with the finite-state knee choosing each action (its
  Python controller included), and its ``ratio`` to ``Walker2d-v5`` measured in the same call.

* ``walk_vector_env``: ``ProsthesisWalk-v1`` for N patients (N = 16 and 64 by default), random
  actions, episodes reset as they end: env steps per second of the batched vector env
  (``gymnasium.make_vec(..., vectorization_mode="vector_entry_point")``, its rows serial and on
  numba's threads, and through the SB3 adapter ``prosthesis_agents.vec.BatchedVecEnv``, at its default) beside
  SB3's ``SubprocVecEnv`` and ``DummyVecEnv`` of the same N ``gymnasium.make`` envs on the same
  cores; ``vector_vs_subproc_ratio`` = the SB3 adapter's steps/s / SubprocVecEnv's (what
  ``prosthesis train`` sees; docs/vector.md).  Not one core: all the machine's.
* ``knee_vector_env``: the same for ``ProsthesisKnee-v0`` (its batched env, random knee damping:
  the patient falls within ~1 s, so resets take a larger share of the time).
* ``drop_vector_env``: the same for ``ProsthesisDrop-v0`` (its batched env, random damping:
  episodes of at most 100 steps, some over-compressed sooner, each reset builds a new drop model).

Peers, measured in the same run when their packages are installed (``pip install -e .[bench]``,
``.[pybullet]``; see ``PEERS``): PyBullet standing the same biped, ``ProsthesisWalk-v1`` on
PyBullet (``pybullet_walk_env``, its ``ratio`` to the lcp env), Gymnasium's ``Walker2d-v5``.

Every benchmark of the project lives in this module (the one room for them).
"""

from __future__ import annotations

import functools
import math
import os
import platform
import time
from typing import Optional

import numpy as np

from .. import strict_json

__all__ = [
    "SCENARIOS",
    "PEERS",
    "run_bench",
    "format_bench",
    "add_cli",
    "bench_lcp_stand",
    "bench_lcp_flight",
    "bench_lcp_stand_python",
    "bench_walk_env",
    "bench_vector_env",
    "bench_mujoco_walker2d",
    "bench_pybullet_stand",
]


def _best(fn, repeats: int) -> float:
    """The shortest wall time of ``repeats`` (at least one) calls of ``fn``."""
    best = math.inf
    for _ in range(max(int(repeats), 1)):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def _standing(h=1e-3, clearance=0.0):
    from ..gait.stand import StandingController
    from ..model.biped import BipedConfig
    from ..physics.lcp_backend import LcpBackend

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


def _bench_env(env, action, seconds: float, dt: float, repeats: int, policy=None) -> dict:
    """Steps of ``env`` under a constant ``action``, or ``policy`` (``predict(obs)``, ``reset()``)
    choosing each one, resetting on episode end."""
    n = max(int(round(seconds / dt)), 1)
    choose = (lambda obs: action) if policy is None else (lambda obs: policy.predict(obs)[0])
    obs, _ = env.reset(seed=0)
    env.step(choose(obs))  # warm-up (compiles the walking loop on a cold numba cache)
    resets = []

    def start():
        if policy is not None:
            policy.reset()

    def run():
        obs, _ = env.reset(seed=0)
        start()
        r = 0
        for _ in range(n):
            obs, _, term, trunc, _ = env.step(choose(obs))
            if term or trunc:
                obs, _ = env.reset()
                start()
                r += 1
        resets.append(r)

    wall = _best(run, repeats)
    return {"sim_s_per_wall_s": n * dt / wall, "steps_per_s": n / wall, "us_per_step": 1e6 * wall / n,
            "resets": int(min(resets))}


def _walker2d_ratio(out: dict, seconds: float, repeats: int) -> dict:
    """``ratio`` = ``out``'s sim s per wall s / Walker2d-v5's, measured now (mujoco installed)."""
    try:
        peer = bench_mujoco_walker2d(seconds, repeats)
    except ImportError as exc:
        out["ratio_skipped"] = str(exc)
    else:
        out["mujoco_walker2d_v5_sim_s_per_wall_s"] = peer["sim_s_per_wall_s"]
        out["ratio"] = out["sim_s_per_wall_s"] / peer["sim_s_per_wall_s"]
    return out


def bench_knee_env(seconds: float = 10.0, repeats: int = 3, compare: bool = True) -> dict:
    """Simulated seconds per wall second of ``ProsthesisKnee-v0`` (through ``gymnasium.make``) with
    the finite-state knee choosing every action (a constant damping would fall and reset); with
    ``compare``, ``ratio`` to Walker2d-v5 measured in the same call."""
    import gymnasium as gym

    import prosthesis_env  # noqa: F401  (registers the ids)

    env = gym.make("prosthesis_env:ProsthesisKnee-v0")
    try:
        out = _bench_env(env, None, seconds, env.unwrapped.control_period_s, repeats,
                         policy=env.unwrapped.classical_policy("fsm"))
    finally:
        env.close()
    return _walker2d_ratio(out, seconds, repeats) if compare else out


def bench_walk_env(seconds: float = 10.0, repeats: int = 3, compare: bool = True, backend: str = "lcp") -> dict:
    """Simulated seconds per wall second of ``ProsthesisWalk-v1`` (through ``gymnasium.make``, its
    wrappers included) under a constant action (the design damping), resetting on episode end.

    With ``compare`` (and mujoco installed) Gymnasium's ``Walker2d-v5`` is measured in the same
    call and ``ratio`` = this env's sim s per wall s / Walker2d-v5's.
    """
    import gymnasium as gym

    import prosthesis_env  # noqa: F401  (registers the ids)

    env = gym.make("prosthesis_env:ProsthesisWalk-v1", backend=backend)
    try:
        dt = env.unwrapped.control_period_s
        env.reset(seed=0)
        action = env.unwrapped._action_of_commands().astype(np.float32)
        out = _bench_env(env, action, seconds, dt, repeats)
    finally:
        env.close()
    return _walker2d_ratio(out, seconds, repeats) if compare else out


def bench_pybullet_walk_env(seconds: float = 2.0, repeats: int = 1) -> dict:
    """``walk_env_constant`` on ``backend="pybullet"``, and ``ratio`` = its sim s per wall s / the
    lcp env's, measured in the same call.  ImportError without pybullet."""
    import pybullet  # noqa: F401  (ImportError: the peer is skipped)

    out = bench_walk_env(seconds, repeats, compare=False, backend="pybullet")
    out["ratio"] = out["sim_s_per_wall_s"] / bench_walk_env(seconds, repeats, compare=False)["sim_s_per_wall_s"]
    return out


def _env_steps_per_s(venv, acts: np.ndarray, repeats: int) -> float:
    """env steps per second of ``venv.step(acts[t])`` over every t (one batch step each), best of
    ``repeats``, after a warm-up step (numba compiles on a cold cache)."""
    venv.step(acts[0])

    def run():
        for a in acts:
            venv.step(a)
    return acts.shape[0] * acts.shape[1] / _best(run, repeats)


def bench_vector_env(n_envs=(16, 64), env_steps: int = 16000, repeats: int = 2, sb3: bool = True,
                     env: str = "ProsthesisWalk-v1") -> dict:
    """The batched env of ``env`` (the walk's, the knee's or the drop's) beside SB3's vec envs of the same N on
    the same cores (module docstring, ``walk_vector_env``); ``env_steps`` per measurement, random
    actions (one fixed sequence for every contender)."""
    import gymnasium as gym

    import prosthesis_env  # noqa: F401  (registers the ids)

    env_id = f"prosthesis_env:{env}"
    probe = gym.make(env_id)
    n_act = probe.action_space.shape[0]  # the registered action mode's
    probe.close()
    out: dict = {"cpu_count": os.cpu_count()}
    for n in map(int, n_envs):
        acts = np.random.default_rng(0).uniform(-1.0, 1.0, size=(max(env_steps // n, 10), n, n_act)).astype(np.float32)
        row: dict = {}
        out[f"n{n}"] = row
        for parallel in (False, True):
            venv = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", parallel=parallel)
            venv.reset(seed=0)
            row["parallel" if parallel else "serial"] = _env_steps_per_s(venv, acts, repeats)
            venv.close()
        if not sb3:
            continue
        try:
            from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

            from prosthesis_agents.vec import make_batched_vec_env
        except ImportError as exc:
            row["sb3_skipped"] = f"stable-baselines3 is not installed ({exc}): pip install 'prosthesis_env[train]'"
            continue
        make = [functools.partial(gym.make, env_id) for _ in range(n)]
        for name, build in (("sb3_batched", functools.partial(make_batched_vec_env, env, {}, n)),
                            ("sb3_subproc", functools.partial(SubprocVecEnv, make, start_method="forkserver")),
                            ("sb3_dummy", functools.partial(DummyVecEnv, make))):
            venv = build()
            try:
                venv.seed(0)
                venv.reset()
                row[name] = _env_steps_per_s(venv, acts, repeats)
            finally:
                venv.close()
        row["vector_vs_subproc_ratio"] = row["sb3_batched"] / row["sb3_subproc"]
        row["vector_vs_dummy_ratio"] = row["sb3_batched"] / row["sb3_dummy"]
    return out


def bench_mujoco_walker2d(seconds: float = 10.0, repeats: int = 3) -> dict:
    """The same measurement on Gymnasium's MuJoCo ``Walker2d-v5`` (zero action, reset on episode
    end; simulated time = steps × ``env.unwrapped.dt``).  ImportError without mujoco."""
    try:
        import mujoco  # noqa: F401
    except ImportError as exc:
        raise ImportError("mujoco is not installed: pip install 'prosthesis_env[bench]'") from exc
    import gymnasium as gym

    try:
        env = gym.make("Walker2d-v5")
    except gym.error.DependencyNotInstalled as exc:
        raise ImportError(str(exc)) from exc
    try:
        dt = float(env.unwrapped.dt)
        action = np.zeros(env.action_space.shape, dtype=env.action_space.dtype)
        out = _bench_env(env, action, seconds, dt, repeats)
    finally:
        env.close()
    out["dt_s"] = dt
    return out


def bench_pybullet_stand(steps: int = 20000, repeats: int = 3, impedance: str = "implicit") -> dict:
    """The ``lcp_stand_4contacts`` scenario on PyBullet: the default patient standing on heel and
    toe of both feet at h = 1 ms under the standing controller's inputs (held, as in the in-house
    scenario), stepped by the Python loop of ``stepSimulation`` calls that Bullet needs (the
    implicit impedance and the contact read-back included); best of ``repeats`` timed runs after
    0.5 s of settling.  Returns steps_per_s, us_per_step, sim_s_per_wall_s, active_contacts.
    ImportError without pybullet."""
    from ..gait.stand import StandingController
    from ..model.biped import BipedConfig
    from ..physics.pybullet_backend import PyBulletBackend

    sim = PyBulletBackend(BipedConfig().build(), h=1e-3, impedance=impedance)
    try:
        ctrl = StandingController(sim)
        sim.reset(*ctrl.initial_state(0.0))
        args = ctrl.inputs()
        sim.step(*args, nsteps=500)  # settle
        state = sim.get_state()
        best = np.inf
        for _ in range(repeats):
            sim.reset(*state)
            t0 = time.perf_counter()
            sim.step(*args, nsteps=steps)  # a Python loop of stepSimulation calls inside
            best = min(best, time.perf_counter() - t0)
        pn, _ = sim.last_impulses
        return {"steps_per_s": steps / best, "us_per_step": 1e6 * best / steps,
                "active_contacts": int((pn > 0).sum()), "sim_s_per_wall_s": steps * sim.h / best}
    finally:
        sim.close()


SCENARIOS = {
    "lcp_stand_4contacts": bench_lcp_stand,
    "lcp_flight": bench_lcp_flight,
    "lcp_stand_python_10ms": bench_lcp_stand_python,
    # ProsthesisWalk-v1 stepped through gymnasium.make with a constant action; it also measures
    # Walker2d-v5 in the same call when mujoco is installed and reports "ratio" = walk / Walker2d
    "walk_env_constant": bench_walk_env,
    # ProsthesisKnee-v0 under the finite-state knee, and its "ratio" to Walker2d-v5
    "knee_env_fsm": bench_knee_env,
    # N patients: the batched vector env beside SB3's SubprocVecEnv / DummyVecEnv ("vector_vs_subproc_ratio")
    "walk_vector_env": bench_vector_env,
    "knee_vector_env": functools.partial(bench_vector_env, env="ProsthesisKnee-v0"),
    "drop_vector_env": functools.partial(bench_vector_env, env="ProsthesisDrop-v0"),
}
_VECTOR_SCENARIOS = ("walk_vector_env", "knee_vector_env", "drop_vector_env")
# name -> peer measurement; each returns a dict or raises ImportError (its package not installed)
PEERS = {
    "pybullet_stand_4contacts": bench_pybullet_stand,
    "pybullet_walk_env": bench_pybullet_walk_env,  # ratio: to the lcp walk env in the same call
    "mujoco_walker2d_v5": bench_mujoco_walker2d,
}


def run_bench(quick: bool = False, only: Optional[str] = None, n_envs=None) -> dict:
    """Every scenario and peer (or only the scenario ``only``); ``n_envs``: the Ns of ``walk_vector_env``,
    ``knee_vector_env`` and ``drop_vector_env``."""
    out = {
        "machine": {"python": platform.python_version(), "cpu_count": os.cpu_count(),
                    "processor": platform.processor()},
        "scenarios": {},
        "peers": {},
    }
    kw = {"repeats": 1} if quick else {}
    for name, fn in SCENARIOS.items():
        if only is not None and name != only:
            continue
        extra = {}
        if name in _VECTOR_SCENARIOS:
            extra = {"env_steps": 4000} if quick else {}
            if n_envs:
                extra["n_envs"] = tuple(n_envs)
        out["scenarios"][name] = fn(**kw, **extra)
    for name, fn in PEERS.items():
        if only is not None:
            break
        try:
            out["peers"][name] = fn(**kw)
        except ImportError as exc:
            out["peers"][name] = {"skipped": str(exc)}
    return out


def format_bench(res: dict) -> str:
    m = res["machine"]
    lines = [f"prosthesis bench  (python {m['python']}, {m['cpu_count']} cpus; one core used)"]
    for name, r in {**res["scenarios"], **res["peers"]}.items():
        if name in _VECTOR_SCENARIOS:
            lines.extend(_format_vector(name, r))
            continue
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


def _format_vector(name: str, r: dict) -> list[str]:
    lines = [f"  {name}  (env steps/s, {r['cpu_count']} cpus)"]
    for key, row in r.items():
        if not key.startswith("n"):
            continue
        parts = [f"{k} {v:,.0f}" for k, v in row.items() if not k.endswith(("ratio", "skipped"))]
        parts += [f"{k}={v:.2f}" for k, v in row.items() if k.endswith("ratio")]
        parts += [v for k, v in row.items() if k.endswith("skipped")]
        lines.append(f"    N={key[1:]:<4} " + ", ".join(parts))
    return lines


def add_cli(sub):
    p = sub.add_parser("bench", help="measure physics speed (steps/s) and peers in the same run",
                       description=__doc__.split("\n\n")[0] + " Scenarios: " + ", ".join(SCENARIOS) + ".")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.add_argument("--quick", action="store_true", help="one repeat per scenario (smoke run)")
    p.add_argument("--only", choices=sorted(SCENARIOS), help="run this scenario alone (no peers)")
    p.add_argument("--n-envs", type=lambda s: [int(x) for x in s.split(",")], default=None, metavar="N,N",
                   help="walk_vector_env, knee_vector_env, drop_vector_env: the numbers of envs (default 16,64)")
    p.set_defaults(func=_run)


def _run(args) -> int:
    res = run_bench(quick=args.quick, only=args.only, n_envs=args.n_envs)
    print(strict_json.dumps(res, indent=2) if args.json else format_bench(res))
    return 0
