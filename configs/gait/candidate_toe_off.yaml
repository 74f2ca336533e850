# A candidate gait with the sound ankle released in pre-swing (sound_preswing_ankle_gain,
# sound_preswing_pushoff; docs/walking.md): NOT the default.  Found by
#   python scripts/tune_gait.py --seconds 60 --scenarios default,default_20s,small,large,tall_light,fsm_device \
#       --cycle default,default_20s --perturbed 1 [--bar-weight 0.1, then 0.3] --start <default + gain 0.1, push-off 0.45>
# (three runs, ~75 min).  Measured as the package default (`prosthesis walk --seconds 60 --json
# --config configs/gait/candidate_toe_off.yaml`; `scripts/robustness.py` with it as default.yaml):
#   60 s: sound ankle at toe-off -18.9 deg (target <= -6; default gait -1.2), ankle r 0.86,
#         step-time SI +5.1 % (target 5; default +10.4), step-length SI -1.1 %, 1.19 m/s, 92.5 steps/min,
#         double support 22.6 %, stance 59.6 / 63.1 %, stump peak in the loading window 100 %, 1.03 g;
#         misses: 1.09 prosthetic touchdowns per stride, sound loading rate 30.3 BW/s, 1 scuff
#   20 s (the tests' walk): misses step-length SI +5.2 %, prosthetic first vGRF peak 1.45 BW (<= 1.4),
#         sound valley 0.47 BW (>= 0.5)
#   robustness: 29/29 walk 60 s; step-length SI at 1.70 m -8 ... -17 % (default gait -16 ... -40 %),
#         beta_min -15 %, beta_max -11 % (default -12, -22 %)
#   pylon fsm controller, 10 s: 87 steps/min (>= 90: miss); semi-active fsm knee, 20 s: 1.13 m/s, knee r 0.92;
#   50 kg / 1.70 m (the smallest patient the walker holds, outside the robustness table) falls at 15.2 s
gait:
  v_target: 1.2
  step_time: 0.61529
  swing_time: 0.44261
  min_swing_fraction: 0.9
  trunk_target: -0.07036
  kp_trunk: 1288.13659
  kd_trunk: 101.32923
  place_angle: 0.3397
  c_d: 0.03952
  c_v: 0.08725
  swing_clearance: 0.19175
  swing_peak: 0.17355
  land_phase: 0.78974
  pushoff_distance: 0.17877
  kp_swing_hip: 945.68047
  kd_swing_hip: 20.6697
  kp_swing_knee: 139.68098
  kd_swing_knee: 6.73155
  swing_ankle: 0.12263
  pushoff_ankle: -0.00176
  kp_swing_ankle: 169.66421
  kd_swing_ankle: 13.37822
  stance_knee: -0.12766
  kp_stance_knee: 150.0
  kd_stance_knee: 146.12379
  stance_ankle: -0.01944
  kp_stance_ankle: 390.17487
  kd_stance_ankle: 32.28949
  pushoff_torque: 80.08489
  pushoff_phase: 0.41264
  speed_gain: 217.51916
  handover_fraction: 0.28407
  max_loading_time: 0.19114
  max_preswing_time: 0.12964
  preswing_thigh: -0.03431
  preswing_knee: -0.63797
  kp_preswing_knee: 453.1798
  speed_integral_gain: 0.03645
  speed_integral_limit: 0.2
  hip_torque_limit: 2.0
  knee_torque_limit: 1.5
  ankle_torque_limit: 2.5
  prosthetic_hip_scale: 1.05852
  prosthetic_knee_scale: 2.0
  prosthetic_ankle_scale: 0.3
  prosthetic_pushoff_scale: 1.13983
  prosthetic_place_offset: -0.01002
  place_com: 1.0
  prosthetic_length_comp: 0.88735
  place_reach: 0.98377
  heelrise_moment: 0.0
  heelrise_start: 0.4
  heelrise_peak: 0.52
  heelrise_end: 0.65
  heelrise_release: 0.8
  heelrise_pushoff: 1.0
  prosthetic_heelrise_scale: 0.0
  prosthetic_preswing_scale: 1.0
  sound_preswing_ankle_gain: 0.1544
  sound_preswing_pushoff: 0.45
