# Gait controller parameters (prosthesis_env/gait/walker.py GaitParams), found by
# scripts/tune_gait.py (random local search over several patients; see docs/walking.md).
# written by scripts/tune_gait.py: score 0.799 on ['default', 'large', 'perturbed0', 'perturbed1', 'slippery', 'small', 'soft_damper', 'stiff_damper']
# {'default': 0.42, 'small': 1.8, 'large': 1.8, 'slippery': 0.42, 'soft_damper': 0.6, 'stiff_damper': 0.53, 'perturbed0': 0.42, 'perturbed1': 0.4}
gait:
  v_target: 1.2
  step_time: 0.56087
  min_swing_fraction: 0.83601
  trunk_target: -0.09458
  kp_trunk: 1667.9128
  kd_trunk: 239.92637
  place_angle: 0.30429
  c_d: 0.0
  c_v: 0.0
  swing_clearance: 0.03244
  land_phase: 0.71032
  pushoff_distance: 0.11595
  kp_swing_hip: 602.58261
  kd_swing_hip: 52.75695
  kp_swing_knee: 409.69566
  kd_swing_knee: 14.60729
  swing_foot_angle: -0.1
  land_foot_angle: 0.02686
  kp_swing_ankle: 100.0
  kd_swing_ankle: 5.0
  stance_knee: -0.01137
  kp_stance_knee: 407.91905
  kd_stance_knee: 92.68672
  stance_ankle: 0.05146
  kp_stance_ankle: 261.27936
  kd_stance_ankle: 6.41618
  pushoff_torque: 100.6371
  pushoff_phase: 0.47651
  speed_gain: 140.07294
  speed_integral_gain: 0.0
  speed_integral_limit: 0.2
  hip_torque_limit: 2.0
  knee_torque_limit: 1.5
  ankle_torque_limit: 2.5
  prosthetic_knee_scale: 1.0
  prosthetic_ankle_scale: 1.0
