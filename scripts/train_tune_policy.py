#!/usr/bin/env python
"""Train the RL tuner of ``prosthesis personalize --method policy``: SB3 PPO on ``ProsthesisTune-v0`` over
many clinic visits of the training patients (``patient_split="train"``: seeds 10 000 and up, disjoint
from the benchmark's held-out patients 0, 1, ...; docs/personalize.md, "The RL tuner").

Each PPO step is one trial (a walk), so a visit of 20 trials of 20 s costs ~4 s on one core: 100 000
steps (5 000 visits) is ~6 h.  The model is written to ``OUT/model.zip`` with ``OUT/train.json`` (the
arguments); ``prosthesis personalize --method policy --model OUT/model.zip`` uses it.

    python scripts/train_tune_policy.py --out docs/results/personalize/policy --timesteps 100000
    python scripts/train_tune_policy.py --out /tmp/p --timesteps 8 --n-steps 4 --visit-trials 2 --trial-seconds 1
"""

from __future__ import annotations

import argparse
import json
import pathlib
import sys


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", required=True, help="folder for model.zip, its weights as data (model.pt) and train.json")
    ap.add_argument("--timesteps", type=int, default=100_000, help="PPO steps (trials) in all")
    ap.add_argument("--n-envs", type=int, default=2, help="visits walked side by side (DummyVecEnv)")
    ap.add_argument("--n-steps", type=int, default=200, help="PPO's rollout length per env (trials)")
    ap.add_argument("--visit-trials", type=int, default=20)
    ap.add_argument("--trial-seconds", type=float, default=20.0)
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args(argv)
    if a.timesteps < 1 or a.n_envs < 1 or a.n_steps < 2:
        ap.error("--timesteps and --n-envs must be >= 1, --n-steps >= 2")

    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv

    from prosthesis_agents.safe_format import save_weights, weights_file
    from prosthesis_env.atomic import atomic_path
    from prosthesis_env.envs.tune_env import ProsthesisTuneEnv

    def make(i):
        return lambda: ProsthesisTuneEnv(trial_seconds=a.trial_seconds, visit_trials=a.visit_trials,
                                         patient_split="train")

    venv = DummyVecEnv([make(i) for i in range(a.n_envs)])
    venv.seed(a.seed)
    # gamma 0.95: a trial's reward matters for the next few trials of the visit, not the next visit
    rollout = a.n_steps * a.n_envs
    batch = max(b for b in range(1, min(64, rollout) + 1) if rollout % b == 0)  # a factor of the rollout, <= 64
    model = PPO("MlpPolicy", venv, n_steps=a.n_steps, batch_size=batch, gamma=0.95, learning_rate=3e-4,
                seed=a.seed, device="cpu", verbose=0)
    model.learn(total_timesteps=a.timesteps)
    out = pathlib.Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    with atomic_path(out / "model.zip") as tmp:
        model.save(tmp)  # SB3's own format, for its tools; the tuner loads only the weights beside it
    save_weights(model, weights_file(out / "model.zip"))
    (out / "train.json").write_text(json.dumps(vars(a), indent=2) + "\n", encoding="utf-8")
    print(f"wrote {out / 'model.zip'} ({model.num_timesteps} trials)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
