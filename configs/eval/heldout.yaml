# Evaluation envs ("eval sets") of the headline sweep, for prosthesis sweep --eval-envs (docs/sweeps.md):
#
#   prosthesis sweep --config configs/envs/walk_headline.yaml --seeds 5 --out runs/headline \
#       --eval-envs configs/eval/heldout.yaml --num-cpus 2 --cpus-per-trial 2
#
# configs/envs/walk_headline.yaml trains on patients of 55-100 kg, 1.70-1.90 m on ground of mu 0.6-1.0
# (and the device's beta range x0.8-1.25, lag 10-20 ms).  Each set's mapping is deep-merged over a
# trial's env_kwargs: the reward weights stay the trial's.
#
# default: the default patient (prosthesis_env/configs/patient/default.yaml: 75 kg, 1.75 m, mu 0.8)
#   and the nominal device: randomize: null turns all domain randomisation off.
# heldout: patients heavier and taller than any in training (100-130 kg, 1.90-2.05 m; mu as in
#   training), inside the ranges the walker holds (50-200 kg, 1.70-2.20 m, mu 0.6-1.2: docs/walking.md,
#   "Patient ranges").  The mapping merges into the trial's randomize, so the device's beta scale and
#   lag stay randomised as in training.  The classical controllers walk on it: 0 falls in 100 episodes
#   each for constant and fsm (seeds 0-99), and 0 falls at its corners (130 kg x 2.05 m, 130 kg x
#   1.90 m, 100 kg x 2.05 m, all on mu 0.6; 100 episodes each).
default: {randomize: null}
heldout: {randomize: {mass_kg: [100.0, 130.0], height_m: [1.90, 2.05], friction: [0.6, 1.0]}}
