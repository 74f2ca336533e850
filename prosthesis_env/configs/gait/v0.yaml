# ProsthesisWalk-v0's and ProsthesisKnee-v0's gait, frozen (resources.GAITS; their results were measured on it).
# Gait controller parameters (prosthesis_env/gait/walker.py GaitParams), found by
# scripts/tune_gait.py --scenarios default,small,large --perturbed 1 --seconds 14 (a local search scored on
# speed, cadence, step length, asymmetry, torques and, on the default patient, the gait-cycle figures of
# docs/walking.md), started from a search on the default patient alone.
gait:
  v_target: 1.2
  step_time: 0.61984
  swing_time: 0.44371
  min_swing_fraction: 0.85857
  trunk_target: -0.06726
  kp_trunk: 1124.77124
  kd_trunk: 118.91558
  place_angle: 0.34607
  c_d: 0.0
  c_v: 0.0898
  swing_clearance: 0.18801
  swing_peak: 0.15843
  land_phase: 0.78729
  pushoff_distance: 0.17877
  kp_swing_hip: 945.52859
  kd_swing_hip: 21.02668
  kp_swing_knee: 134.24558
  kd_swing_knee: 6.73155
  swing_ankle: 0.10755
  pushoff_ankle: -0.00613
  kp_swing_ankle: 185.70912
  kd_swing_ankle: 15.29988
  stance_knee: -0.11649
  kp_stance_knee: 150.0
  kd_stance_knee: 145.72536
  stance_ankle: -0.01493
  kp_stance_ankle: 390.17487
  kd_stance_ankle: 34.33915
  pushoff_torque: 80.08489
  pushoff_phase: 0.44838
  speed_gain: 210.68683
  handover_fraction: 0.36072
  max_loading_time: 0.17621
  max_preswing_time: 0.13063
  preswing_thigh: -0.04703
  preswing_knee: -0.63831
  kp_preswing_knee: 500.0
  speed_integral_gain: 0.02132
  speed_integral_limit: 0.2
  hip_torque_limit: 2.0
  knee_torque_limit: 1.5
  ankle_torque_limit: 2.5
  prosthetic_hip_scale: 0.97428
  prosthetic_knee_scale: 1.98935
  prosthetic_ankle_scale: 0.3
  prosthetic_pushoff_scale: 1.13289
  prosthetic_place_offset: -0.00742
  place_com: 1.0
  prosthetic_length_comp: 1.5
  place_reach: 0.98375
