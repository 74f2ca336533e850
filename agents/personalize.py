"""Fitting the knee to one patient: the ask/tell tuners, one clinic visit, and ``prosthesis personalize``
(docs/personalize.md).

A tuner proposes settings of the knee (vectors in [-1, 1]^n, ``ProsthesisTune-v0``'s actions:
:class:`prosthesis_env.envs.tune_task.ParamSpace` names them) and is told each one's clinical
objective (lower is better)::

    tuner = make_tuner("cma", dim=7, seed=0, x0=env.default_action())
    for _ in range(20):
        x = tuner.ask()
        tuner.tell(x, objective_of(x))
    x_best, f_best = tuner.best

Methods (:data:`METHODS`): ``random`` (uniform), ``cma`` (CMA-ES, the ``cma`` library), ``bo``
(Bayesian optimisation: optuna's ``GPSampler``, a Gaussian-process surrogate with log expected
improvement: the sample-efficient choice for 20 expensive trials in 7 continuous dimensions, where
TPE needs more trials to model the space) and ``policy`` (a PPO agent trained on
``ProsthesisTune-v0`` over many visits of the training patients: ``scripts/train_tune_policy.py``).
Each starts from the prosthetist's default fit ``x0``: its first trial, as a clinic visit starts.
``cma`` and ``bo`` need the extra ``tune``; they are imported when such a tuner is made.
"""

from __future__ import annotations

import argparse
import math
import pathlib
import textwrap
import warnings
from collections.abc import Mapping, Sequence
from typing import Any, Optional

import numpy as np

from prosthesis_env.errors import UsageError

__all__ = ["METHODS", "Tuner", "make_tuner", "run_visit", "add_cli"]

METHODS = ("random", "cma", "bo", "policy")
#: CMA-ES's initial step size, in the [-1, 1] coordinates: a quarter of the half-range, so the first
#: generation stays near the default fit and the search widens only if it pays
CMA_SIGMA0 = 0.25
#: optuna GPSampler's random trials before its Gaussian process: the default fit plus 4 (its default
#: of 10 would spend half of a 20-trial visit at random)
BO_STARTUP_TRIALS = 5
#: where the benchmark and ``personalize --method policy`` look for the trained tuner by default
DEFAULT_POLICY = pathlib.Path("docs/results/personalize/policy/model.zip")


class Tuner:
    """The ask/tell protocol: :meth:`ask` a setting, walk it, :meth:`tell` its objective; one
    setting at a time, told in the order asked.  ``history``: [(setting, objective)], ``best``:
    the lowest so far."""

    method = "?"

    def __init__(self, dim: int, seed: int = 0, x0: Optional[Sequence[float]] = None):
        if isinstance(dim, bool) or not isinstance(dim, (int, np.integer)) or dim < 1:
            raise ValueError(f"dim: expected an int >= 1, got {dim!r}")
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise ValueError(f"seed: expected an int >= 0, got {seed!r}")
        self.dim, self.seed = int(dim), int(seed)
        self.x0 = np.zeros(self.dim) if x0 is None else self._check(x0, "x0")
        self.history: list[tuple[np.ndarray, float]] = []
        self._pending: Optional[np.ndarray] = None

    def _check(self, x, what: str) -> np.ndarray:
        a = np.asarray(x, dtype=np.float64).reshape(-1)
        if a.shape != (self.dim,) or not np.all(np.isfinite(a)) or np.any(np.abs(a) > 1.0):
            raise ValueError(f"{what}: expected {self.dim} finite values in [-1, 1], got {np.asarray(x).tolist()}")
        return a

    def ask(self) -> np.ndarray:
        """The next setting to walk (a copy; float64 in [-1, 1]^dim)."""
        if self._pending is not None:
            raise RuntimeError(f"{self.method}: tell() the last setting asked before asking another")
        x = np.clip(np.asarray(self._ask(), dtype=np.float64), -1.0, 1.0)
        self._pending = x
        return x.copy()

    def tell(self, x, objective: float, observation=None) -> None:
        """Report the objective (lower is better) of ``x``, the setting last asked; ``observation``:
        ``ProsthesisTune-v0``'s observation of the trial (the ``policy`` tuner reads it)."""
        if self._pending is None:
            raise RuntimeError(f"{self.method}: ask() a setting before telling its objective")
        x = self._check(x, "setting")
        if not np.array_equal(x, self._pending):
            raise ValueError(f"{self.method}: tell the setting last asked ({self._pending.tolist()}), got {x.tolist()}")
        f = float(objective)
        if not math.isfinite(f):
            raise ValueError(f"objective: must be finite, got {objective!r}")
        self._pending = None
        self.history.append((x, f))
        self._tell(x, f, observation)

    @property
    def best(self) -> tuple[np.ndarray, float]:
        """(setting, objective) of the lowest objective told so far."""
        if not self.history:
            raise RuntimeError(f"{self.method}: nothing told yet")
        i = int(np.argmin([f for _, f in self.history]))
        return self.history[i][0].copy(), self.history[i][1]

    def _ask(self) -> np.ndarray:
        raise NotImplementedError

    def _tell(self, x: np.ndarray, f: float, observation) -> None:
        pass


class RandomTuner(Tuner):
    """The default fit, then settings uniform in [-1, 1]^dim."""

    method = "random"

    def __init__(self, dim, seed=0, x0=None):
        super().__init__(dim, seed, x0)
        self._rng = np.random.default_rng(self.seed)

    def _ask(self):
        return self.x0 if not self.history else self._rng.uniform(-1.0, 1.0, self.dim)


class CMATuner(Tuner):
    """CMA-ES (``cma.CMAEvolutionStrategy``) from the default fit with step :data:`CMA_SIGMA0`, bounded
    to [-1, 1]; the default fit is injected into its first generation.  A generation is asked one
    setting at a time and told to CMA-ES once all of it is walked."""

    method = "cma"

    def __init__(self, dim, seed=0, x0=None, sigma0: float = CMA_SIGMA0, popsize: Optional[int] = None):
        super().__init__(dim, seed, x0)
        import cma

        opts = {"bounds": [-1.0, 1.0], "seed": self.seed + 1, "verbose": -9}  # cma's seed 0 means "random"
        if popsize is not None:
            opts["popsize"] = int(popsize)
        if self.dim == 1:  # cma refuses a 1-D search; a second, unused coordinate makes it one of 2
            self._pad = True
            x_start = np.concatenate([self.x0, [0.0]])
        else:
            self._pad = False
            x_start = self.x0
        self._es = cma.CMAEvolutionStrategy(x_start, sigma0, opts)
        self._es.inject([x_start], force=True)
        self._generation: list[np.ndarray] = []
        self._told: list[float] = []
        self._next = 0

    def _ask(self):
        if self._next == len(self._generation):
            self._generation = [np.asarray(s, dtype=np.float64) for s in self._es.ask()]
            self._told, self._next = [], 0
        x = self._generation[self._next]
        self._next += 1
        return x[: self.dim]

    def _tell(self, x, f, observation):
        self._told.append(f)
        if len(self._told) == len(self._generation):
            self._es.tell(self._generation, self._told)


class BOTuner(Tuner):
    """Bayesian optimisation: optuna's ``GPSampler`` (seeded, ``deterministic_objective``: a setting
    walks the same trial twice), the default fit enqueued first, :data:`BO_STARTUP_TRIALS` before the
    Gaussian process takes over."""

    method = "bo"

    def __init__(self, dim, seed=0, x0=None, names: Optional[Sequence[str]] = None):
        super().__init__(dim, seed, x0)
        import optuna

        optuna.logging.set_verbosity(optuna.logging.WARNING)
        self._names = tuple(names) if names is not None else tuple(f"x{i}" for i in range(self.dim))
        if len(self._names) != self.dim:
            raise ValueError(f"names: expected {self.dim}, got {list(self._names)}")
        with warnings.catch_warnings():  # deterministic_objective is "experimental" in optuna 5
            warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
            sampler = optuna.samplers.GPSampler(seed=self.seed, n_startup_trials=BO_STARTUP_TRIALS,
                                                deterministic_objective=True)
        self._study = optuna.create_study(direction="minimize", sampler=sampler)
        self._study.enqueue_trial(dict(zip(self._names, self.x0.tolist())))
        self._dist = {n: optuna.distributions.FloatDistribution(-1.0, 1.0) for n in self._names}
        self._trial = None

    def _ask(self):
        self._trial = self._study.ask(self._dist)
        return np.array([self._trial.params[n] for n in self._names])

    def _tell(self, x, f, observation):
        self._study.tell(self._trial, f)


class PolicyTuner(Tuner):
    """A PPO agent trained on ``ProsthesisTune-v0`` (``scripts/train_tune_policy.py``): each setting
    is its deterministic action on the last trial's observation (``observation`` at construction:
    the visit's reset observation; then each :meth:`tell`'s)."""

    method = "policy"

    def __init__(self, dim, seed=0, x0=None, model=None, observation=None):
        super().__init__(dim, seed, x0)
        if observation is None:
            raise ValueError("policy: give the visit's reset observation (ProsthesisTune-v0's)")
        self._model = load_policy(model)
        shape = self._model.observation_space.shape
        if self._model.action_space.shape != (self.dim,) or np.shape(observation) != shape:
            raise UsageError(f"policy: the model acts on {self._model.action_space.shape} settings from {shape} "
                             f"observations, the visit has {self.dim} settings, {np.shape(observation)} observations")
        self._obs = np.asarray(observation, dtype=np.float32)

    def _ask(self):
        a, _ = self._model.predict(self._obs, deterministic=True)
        return np.asarray(a, dtype=np.float64).reshape(-1)

    def _tell(self, x, f, observation):
        if observation is None:
            raise ValueError("policy: tell() needs the trial's observation")
        self._obs = np.asarray(observation, dtype=np.float32)


def load_policy(model):
    """The trained tuner's policy: ``model`` itself if it is one already, else the weights file beside
    the ``.zip`` at ``model`` (default :data:`DEFAULT_POLICY`), ``model.pt``, loaded as data
    (:mod:`prosthesis_agents.safe_format`: a saved tuner never runs code it carries; SB3's
    ``model.zip`` is pickled and is not read)."""
    if model is not None and hasattr(model, "predict"):
        return model
    from .safe_format import weights_file

    path = weights_file(pathlib.Path(model) if model is not None else DEFAULT_POLICY)
    if not path.is_file():
        raise UsageError(f"policy: no trained tuner at {path}: train one with scripts/train_tune_policy.py "
                         "(docs/personalize.md, \"The RL tuner\") and pass --model")
    from .safe_format import build_policy, load_weights

    return build_policy(load_weights(path))


_TUNERS = {"random": RandomTuner, "cma": CMATuner, "bo": BOTuner, "policy": PolicyTuner}


def make_tuner(method: str, dim: int, seed: int = 0, x0=None, **kwargs) -> Tuner:
    """A tuner of ``method`` (:data:`METHODS`) over [-1, 1]^``dim`` from ``x0``; ``kwargs``: ``names``
    (bo), ``sigma0``/``popsize`` (cma), ``model``/``observation`` (policy)."""
    if method not in _TUNERS:
        raise UsageError(f"method: choose one of {', '.join(METHODS)}, got {method!r}")
    accepted = {"bo": ("names",), "cma": ("sigma0", "popsize"), "policy": ("model", "observation")}.get(method, ())
    return _TUNERS[method](dim, seed, x0, **{k: v for k, v in kwargs.items() if k in accepted})


# ---- one clinic visit ------------------------------------------------------------------------------


def check_trials(trials) -> int:
    if isinstance(trials, bool) or not isinstance(trials, (int, np.integer)) or trials < 1:
        raise UsageError(f"trials: expected an int >= 1, got {trials!r}")
    return int(trials)


def run_visit(method: str, patient_seed: int, trials: int = 20, seed: int = 0,
              env_kwargs: Optional[Mapping[str, Any]] = None, model=None, heldout: bool = True) -> dict:
    """One visit of patient ``patient_seed`` on ``ProsthesisTune-v0`` (``env_kwargs``): ``trials`` trials
    of ``method`` (seeded ``seed``), then the best setting and the default fit re-measured on the
    patient's held-out walk (``heldout``).  A dict: the patient, each trial (setting, params,
    objective, figures), ``best_so_far`` (the objective's running minimum), the best, the default
    fit's objective on the trial walk, and both on the held-out walk."""
    from prosthesis_env.envs.tune_env import ProsthesisTuneEnv

    trials = check_trials(trials)
    env = ProsthesisTuneEnv(**{**dict(env_kwargs or {}), "visit_trials": trials})
    try:
        obs, info = env.reset(options={"patient_seed": patient_seed})
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    x0 = env.default_action()
    tuner = make_tuner(method, env.space.dim, seed=seed, x0=x0, names=env.space.names, model=model,
                       observation=obs)
    rows = []
    for _ in range(trials):
        x = tuner.ask()
        obs, _, _, _, step = env.step(x)
        tuner.tell(x, step["objective"], observation=obs)
        rows.append({"setting": x.tolist(), "params": step["params"], "objective": step["objective"],
                     "figures": step["figures"]})
    x_best, f_best = tuner.best
    from prosthesis_env.envs import tune_task

    default_obj = tune_task.objective(env.walk(x0))
    out = {
        "method": method, "seed": seed, "patient": info["patient"], "trials": rows,
        "best_so_far": np.minimum.accumulate([r["objective"] for r in rows]).tolist(),
        "best": {"setting": x_best.tolist(), "params": env.space.named(x_best), "objective": f_best},
        "default": {"params": env.space.named(x0), "objective": default_obj},
        "env_kwargs": {"params": list(env.space.names), "trial_seconds": env.trial_seconds, "gait": env.gait},
    }
    if heldout:
        out["heldout"] = {"best_objective": env.heldout_trial(x_best)[0], "default_objective": env.heldout_trial(x0)[0]}
    return out


def regret_curve(best_so_far: Sequence[float], f_star: float) -> list[float]:
    """best-so-far − f* per trial (f* lowered to the curve's minimum if the curve goes below it)."""
    f_star = min(float(f_star), float(np.min(best_so_far)))
    return [float(f - f_star) for f in best_so_far]


# ---- the command ------------------------------------------------------------------------------------


def _int_at_least(low: int, what: str):
    def convert(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{what}: expected an int, got {text!r}") from None
        if v < low:
            raise argparse.ArgumentTypeError(f"{what}: must be >= {low}, got {v}")
        return v

    convert.__name__ = what
    return convert


def _positive_float(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not (math.isfinite(v) and v > 0.0):
        raise argparse.ArgumentTypeError(f"must be a finite number > 0, got {text!r}")
    return v


def add_cli(subparsers) -> None:
    p = subparsers.add_parser(
        "personalize",
        help="fit the semi-active knee to one patient in a clinic visit of N trials (random, CMA-ES, BO, RL)",
        description=textwrap.fill(
            "One clinic visit on ProsthesisTune-v0: a tuner (random, cma, bo or a trained policy) sets the "
            "fsm knee's parameters over --trials walks of one patient, all on the patient's trial walk seed; "
            "prints the best setting, its clinical objective against the default fit's, and the regret curve, "
            "and re-measures both on the patient's held-out walk.  With --benchmark: held-out patients x "
            "methods x seeds against each patient's reference (a long CMA-ES search, cached), IQM regret "
            "curves with bootstrap intervals (docs/personalize.md)."),
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="examples:\n  prosthesis personalize --patient-seed 3 --method bo --trials 20 --plot regret.png\n"
               "  prosthesis personalize --benchmark --patients 5 --seeds 3 --out docs/results/personalize",
    )
    p.add_argument("--patient-seed", type=_int_at_least(0, "patient seed"), default=None, metavar="S",
                   help="the patient (an int >= 0; the benchmark's held-out patients are 0, 1, ...)")
    p.add_argument("--method", choices=METHODS, default="bo", help="the tuner (default bo)")
    p.add_argument("--trials", type=_int_at_least(1, "trials"), default=20, help="trials of the visit (default 20)")
    p.add_argument("--seed", type=_int_at_least(0, "seed"), default=0, help="the tuner's seed (default 0)")
    p.add_argument("--trial-seconds", type=_positive_float, default=20.0, metavar="S",
                   help="the walk of one trial, s (default 20)")
    p.add_argument("--params", default=None, metavar="NAME,NAME",
                   help="the knee parameters to tune (default all seven: stance_damping, swing_flexion_damping, "
                        "swing_extension_damping, terminal_damping, load_on, load_off, terminal_angle); the others "
                        "stay at the default fit")
    p.add_argument("--model", default=None, metavar="MODEL.zip",
                   help=f"the policy tuner's PPO model (default {DEFAULT_POLICY})")
    p.add_argument("--reference", default=None, metavar="FILE.json",
                   help="a benchmark's reference cache: regret against the patient's best setting found there "
                        "(default: against the best of this visit)")
    p.add_argument("--json", default=None, metavar="FILE.json", help="write the visit (or the benchmark) as JSON")
    p.add_argument("--plot", default=None, metavar="FILE.png", help="write the regret curve")
    b = p.add_argument_group("benchmark")
    b.add_argument("--benchmark", action="store_true", help="run the benchmark instead of one visit")
    b.add_argument("--patients", type=_int_at_least(1, "patients"), default=20,
                   help="held-out patients 0..P-1 (default 20)")
    b.add_argument("--seeds", type=_int_at_least(1, "seeds"), default=5, help="tuner seeds per patient (default 5)")
    b.add_argument("--methods", default="random,cma,bo", metavar="M,M",
                   help="comma-separated methods (default random,cma,bo; policy needs --model)")
    b.add_argument("--reference-trials", type=_int_at_least(1, "reference trials"), default=500,
                   help="the reference search's CMA-ES trials per patient (default 500)")
    b.add_argument("--out", default=None, metavar="DIR",
                   help="the benchmark's folder (results.json, summary.md, regret.png, reference.json)")
    p.set_defaults(func=_run)


def _run(args) -> int:
    env_kwargs = {"trial_seconds": args.trial_seconds}
    if args.params:
        from prosthesis_env.envs.tune_task import ParamSpace

        try:
            env_kwargs["params"] = ParamSpace([n.strip() for n in args.params.split(",") if n.strip()]).names
        except ValueError as exc:
            raise UsageError(f"--params: {exc}") from None
    if args.benchmark:
        from .personalize_bench import benchmark, print_summary
        from .run_files import atomic_write_json

        if args.out is None:
            raise UsageError("--benchmark: give --out DIR")
        methods = tuple(m for m in args.methods.split(",") if m)
        res = benchmark(args.out, patients=args.patients, seeds=args.seeds, trials=args.trials, methods=methods,
                        reference_trials=args.reference_trials, env_kwargs=env_kwargs, model=args.model,
                        reference_cache=args.reference)
        print_summary(res)
        if args.json:
            atomic_write_json(args.json, res)
        return 0
    if args.patient_seed is None:
        raise UsageError("--patient-seed: give the patient (an int >= 0), or --benchmark")
    visit = run_visit(args.method, args.patient_seed, args.trials, args.seed, env_kwargs, model=args.model)
    f_star, source = visit["best"]["objective"], "the best of this visit"
    if args.reference:
        from .personalize_bench import load_reference

        ref = load_reference(args.reference, args.patient_seed, visit["env_kwargs"])
        if ref is not None:
            f_star, source = min(f_star, ref["objective"]), f"the reference ({args.reference})"
    visit["regret"] = regret_curve(visit["best_so_far"], f_star)
    visit["regret_reference"] = source
    _print_visit(visit)
    if args.json:
        from .run_files import atomic_write_json

        atomic_write_json(args.json, visit)
    if args.plot:
        from .personalize_bench import plot_curves

        plot_curves({args.method: {"iqm": visit["regret"]}}, args.plot, ylabel=f"regret (against {source})",
                    title=f"patient {args.patient_seed}: {args.method}, seed {args.seed}")
    return 0


def _print_visit(v: dict) -> None:
    p, d, b = v["patient"], v["default"], v["best"]
    gain = 1.0 - b["objective"] / d["objective"] if d["objective"] > 0 else 0.0
    print(f"patient {p['seed']}: {p['mass_kg']:.1f} kg, {p['height_m']:.2f} m; {v['method']} (seed {v['seed']}), "
          f"{len(v['trials'])} trials of {v['env_kwargs']['trial_seconds']:g} s")
    print(f"{'parameter':>24}  {'default fit':>11}  {'best':>9}")
    for name, val in b["params"].items():
        print(f"{name:>24}  {d['params'][name]:11.4g}  {val:9.4g}")
    print(f"objective on the trial walk: best {b['objective']:.4f}, default fit {d['objective']:.4f} "
          f"({100 * gain:+.1f} % better)")
    if "heldout" in v:
        h = v["heldout"]
        g = 1.0 - h["best_objective"] / h["default_objective"] if h["default_objective"] > 0 else 0.0
        print(f"on the held-out walk: best {h['best_objective']:.4f}, default fit {h['default_objective']:.4f} "
              f"({100 * g:+.1f} % better)")
    print(f"regret (against {v['regret_reference']}) after trial 1..{len(v['regret'])}: "
          + " ".join(f"{r:.3f}" for r in v["regret"]))
