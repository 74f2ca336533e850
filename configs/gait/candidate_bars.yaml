# A candidate gait (sound ankle released in pre-swing, re-tuned): NOT the default.  On the default patient
# it meets every target of the gait-cycle issue over the tests' 20-s walk and over 60 s; it breaks one
# robustness scenario and walks the 1.70-m patients less symmetrically than the default gait.  Found from
# configs/gait/candidate_toe_off.yaml by three runs (~90 min), the 3rd from the 2nd's best, stopped at 1331 s:
#   python scripts/tune_gait.py --seconds 60 --scenarios default,default_20s,small,large,tall_light,fsm_device,fsm_10s,semi_active \
#       --cycle default,default_20s --perturbed 3 --bar-weight 0.3 --aggregate log --weights default_20s=4,default=2 --sigma 0.05
#   python scripts/tune_gait.py --seconds 60 --scenarios default,default_20s,start_slow,start_fast,small,large,tall_light,fsm_10s,semi_active \
#       --cycle default,default_20s,start_slow,start_fast --perturbed 12 --perturbed-seconds 12 --bar-weight 0.3 \
#       --aggregate log --weights default_20s=4,default=2 --sigma 0.03 --seed 3
# Measured with it as the package default (`prosthesis walk --seconds 20|60 --json --config configs/gait/candidate_bars.yaml`;
# `scripts/robustness.py --seconds 60` with it as default.yaml):
#   20 s (the tests' walk): every bar of tests/test_walking.py -- sound ankle at toe-off -18.2 deg (target <= -6;
#         default gait -1.2), ankle r 0.86, step-time SI +3.4 % (<= 5; default +10.2), step-length SI +0.1 %,
#         1.20 m/s, 92.9 steps/min, double support 22.4 %, stance 60.0 / 62.4 %, first vGRF peaks 1.397 / 1.376 BW,
#         valleys 0.69 / 0.60, loading rates 18.1 / 22.6 BW/s, one touchdown per stride, no scuff, hip / knee r
#         0.97 / 0.95, stump peak in the loading window 100 %
#   60 s: step-time SI +3.5 %, step-length SI -1.8 %, toe-off -18.1 deg, one touchdown per stride, loading rates
#         18.1 / 28.9 BW/s, first peaks 1.381 / 1.390 BW, no scuff
#   h = 1 -> 0.5 ms (20 s): raw vGRF peaks 1.388 / 1.413 -> 1.399 / 1.413 BW, stump 1.077 -> 1.085 g (a scuff in the start at 0.5 ms)
#   from other start speeds (`--set start_speed=V`, V = 0.8 ... 1.3 m/s, default 1.0): 60 s one touchdown per stride and
#         step-length SI -4.8 ... +0.6 % at every one; over 20 s 0-3 scuffs and SI -10.6 ... +8.0 % (transients)
#   robustness: 28/29 -- the perturbed start of seed 6 falls at 4.2 s (`prosthesis walk --seconds 10 --seed 6`; every re-tuned candidate so far falls
#         there); step-length SI at 1.70 m -19 ... -62 % (default gait -16 ... -40 %), prosthetic stance 43-51 %
#   its figure (--plot): the sound vGRF dips to ~0.1 BW at ~17 % of stance (as the default gait's), swing knee ~80 deg
#   pylon fsm controller, 10 s: 92.5 steps/min; semi-active fsm knee, 20 s: 1.20 m/s, knee r 0.854, ROM 68 deg
gait:
  v_target: 1.2
  step_time: 0.6088046593166094
  swing_time: 0.43562520229890006
  min_swing_fraction: 0.8965946177374133
  trunk_target: -0.07443384362899402
  kp_trunk: 1322.4330746427838
  kd_trunk: 102.91033884087102
  place_angle: 0.3397
  c_d: 0.027803361542842644
  c_v: 0.1254819241650684
  swing_clearance: 0.19562867344900997
  swing_peak: 0.1522422919912424
  land_phase: 0.7790605494219388
  pushoff_distance: 0.18023075907542896
  kp_swing_hip: 958.5815379653403
  kd_swing_hip: 20.91425959085699
  kp_swing_knee: 155.81557720311392
  kd_swing_knee: 6.789530392287703
  swing_ankle: 0.12445241748708753
  pushoff_ankle: -0.011388611893425868
  kp_swing_ankle: 178.87814622857917
  kd_swing_ankle: 13.315189913563506
  stance_knee: -0.1243202520190582
  kp_stance_knee: 163.69418008463072
  kd_stance_knee: 145.9546004475105
  stance_ankle: -0.01691413894262332
  kp_stance_ankle: 394.11319634098464
  kd_stance_ankle: 32.28949
  pushoff_torque: 80.08489
  pushoff_phase: 0.4839513867128397
  speed_gain: 212.16733388555815
  handover_fraction: 0.2529041652606364
  max_loading_time: 0.13558694518225128
  max_preswing_time: 0.12964
  preswing_thigh: -0.030424039016936147
  preswing_knee: -0.6193729908113819
  kp_preswing_knee: 473.8639254715862
  speed_integral_gain: 0.04709202804122072
  speed_integral_limit: 0.2
  hip_torque_limit: 2.0
  knee_torque_limit: 1.5
  ankle_torque_limit: 2.5
  prosthetic_hip_scale: 0.9503775040275959
  prosthetic_knee_scale: 1.9493465759891035
  prosthetic_ankle_scale: 0.3
  prosthetic_pushoff_scale: 1.1315817525140361
  prosthetic_place_offset: -0.009556716025978598
  place_com: 1.0
  prosthetic_length_comp: 0.8885666673055956
  place_reach: 0.9841545524666399
  heelrise_moment: 0.0
  heelrise_start: 0.4
  heelrise_peak: 0.52
  heelrise_end: 0.65
  heelrise_release: 0.8
  heelrise_pushoff: 1.0
  prosthetic_heelrise_scale: 0.0
  prosthetic_preswing_scale: 1.0
  sound_preswing_ankle_gain: 0.13980392097319924
  sound_preswing_pushoff: 0.44303847175953237
