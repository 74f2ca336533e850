# Evaluation sets of configs/envs/walk_population.yaml (prosthesis sweep --eval-envs, docs/sweeps.md).
#
# default: the default patient (75 kg, 1.75 m, mu 0.8) and the nominal device.
# population: patients drawn from the training population itself, at the evaluation's episode seeds
#   (seed + 1 000 000 + i): seeded, and disjoint from every training draw (those come from the
#   training envs' own seeds), so never seen in training.
# out_of_range: taller and heavier than any patient in training (2.00-2.20 m, BMI 30-35: 120-169 kg),
#   inside the ranges the walker holds (40-200 kg, 1.50-2.20 m).
default: {randomize: null}
population: {}
out_of_range: {randomize: {height_m: [2.00, 2.20], bmi: [30.0, 35.0]}}
