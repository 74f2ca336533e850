# The default gait (prosthesis walk, ProsthesisWalk-v1; the frozen earlier gait of ProsthesisWalk-v0 and
# ProsthesisKnee-v0 is v0.yaml).  GaitParams of prosthesis_env/gait/walker.py, found by scripts/tune_gait.py from v0.yaml
# in steps (docs/walking.md, "How the default gait was found"): the sound ankle released in pre-swing
# (sound_preswing_*) and the whole gait re-tuned on the default patient's 20-s and 60-s walks, the gait-cycle
# figures and the tests' bars, other patients, start speeds, the pylon's fsm controller, the semi-active knee
# and perturbed starts; last
#   python scripts/tune_gait.py --seconds 60 --scenarios default,default_20s,start_slow,start_fast,small,large,tall_light,short_heavy,fsm_10s,semi_active \
#       --cycle default,default_20s,start_slow,start_fast --perturbed 60 --perturbed-seconds 8 --perturbed-weight 0.5 \
#       --perturbed-falls-only --bar-weight 0.3 --aggregate log --weights default_20s=4,default=2 --sigma 0.03
# from configs/gait/candidate_bars.yaml with c_d 0.01; then place_commit 1.3 (a swing that outlasts its plan keeps
# its target: 0 falls in 1000 perturbed starts, `python scripts/robustness.py --starts 1000`; without it 2 in 200).
# Parameters are unrounded (rounded to 5 digits, a gait made a patient fall that its search had walked).
gait:
  v_target: 1.2
  step_time: 0.6047588546098369
  swing_time: 0.43562520229890006
  min_swing_fraction: 0.8965946177374133
  trunk_target: -0.07443384362899402
  kp_trunk: 1327.0331602522535
  kd_trunk: 107.56308621484136
  place_angle: 0.3397
  c_d: 0.02481869930946878
  c_v: 0.1254819241650684
  swing_clearance: 0.19562867344900997
  swing_peak: 0.15
  land_phase: 0.7790605494219388
  pushoff_distance: 0.18023075907542896
  kp_swing_hip: 958.5815379653403
  kd_swing_hip: 21.05034468205785
  kp_swing_knee: 153.4102046430602
  kd_swing_knee: 6.879352499720149
  swing_ankle: 0.12445241748708753
  pushoff_ankle: -0.011388611893425868
  kp_swing_ankle: 178.87814622857917
  kd_swing_ankle: 13.466565954150436
  stance_knee: -0.1243202520190582
  kp_stance_knee: 150.0
  kd_stance_knee: 145.66229181198239
  stance_ankle: -0.01691413894262332
  kp_stance_ankle: 394.11319634098464
  kd_stance_ankle: 32.28949
  pushoff_torque: 80.08489
  pushoff_phase: 0.4839513867128397
  speed_gain: 204.96171743621446
  handover_fraction: 0.2529041652606364
  max_loading_time: 0.11611026341552291
  max_preswing_time: 0.12964
  preswing_thigh: -0.030424039016936147
  preswing_knee: -0.6193729908113819
  kp_preswing_knee: 480.7384887085168
  speed_integral_gain: 0.048566240338437344
  speed_integral_limit: 0.2
  hip_torque_limit: 2.0
  knee_torque_limit: 1.5
  ankle_torque_limit: 2.5
  prosthetic_hip_scale: 1.020494190108311
  prosthetic_knee_scale: 2.0
  prosthetic_ankle_scale: 0.3
  prosthetic_pushoff_scale: 1.1315817525140361
  prosthetic_place_offset: -0.009556716025978598
  place_com: 1.0
  prosthetic_length_comp: 0.8885666673055956
  place_reach: 0.9841545524666399
  sound_preswing_ankle_gain: 0.17557173726809533
  sound_preswing_pushoff: 0.44303847175953237
  place_commit: 1.3
