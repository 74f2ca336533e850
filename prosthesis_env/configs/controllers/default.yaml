# Classical prosthesis impedance controllers (prosthesis_env/controllers/impedance.py).
# Values are factors of the paper's design k and beta for the patient (section 3.4).
constant:
  k_factor: 1.0
  beta_factor: 1.0
fsm:
  early_stance_k: 1.0      # loading response: absorb the heel strike
  early_stance_beta: 1.6
  late_stance_k: 1.0       # return to equilibrium gently
  late_stance_beta: 0.6
  swing_k: 1.5             # rigid in swing
  swing_beta: 2.4
  early_stance_s: 0.15     # early stance lasts at most this long after the prosthetic heel strike
