# A candidate gait (sound ankle released in pre-swing, re-tuned): NOT the default.  It meets every bar of
# tests/test_walking.py over the tests' 20-s walk but one, and breaks one robustness scenario.  Found from
# configs/gait/candidate_toe_off.yaml by two runs of (~65 min; the 2nd from the 1st's best, unrounded)
#   python scripts/tune_gait.py --seconds 60 --scenarios default,default_20s,small,large,tall_light,fsm_device,fsm_10s,semi_active \
#       --cycle default,default_20s --perturbed 3 --bar-weight 0.3 --aggregate log --weights default_20s=4,default=2 --sigma 0.05
# Measured with it as the package default (`prosthesis walk --seconds 20|60 --json --config configs/gait/candidate_bars.yaml`;
# `scripts/robustness.py --seconds 60` with it as default.yaml):
#   20 s (the tests' walk): sound ankle at toe-off -18.6 deg (target <= -6; default gait -1.2), ankle r 0.86,
#         step-time SI +3.8 % (<= 5; default +10.2), step-length SI +1.3 %, 1.19 m/s, 92.8 steps/min, double
#         support 22.5 %, stance 59.9 / 62.7 %, first vGRF peaks 1.398 / 1.345 BW, valleys 0.70 / 0.63, loading
#         rates 18.4 / 19.5 BW/s, one touchdown per stride, hip / knee r 0.97 / 0.95, stump peak in the loading
#         window 100 %; miss: 1 scuff (the prosthetic foot touches for 22 ms at 0.32 s, in the first step
#         from the initial posture; the test wants none)
#   60 s: step-time SI +3.9 %, step-length SI -3.3 %, toe-off -18.2 deg; misses 1.16 prosthetic touchdowns
#         per stride (a bounce at landing in ~1 stride of 6), 1 scuff (the same)
#   h = 1 -> 0.5 ms (20 s): raw vGRF peaks 1.389 / 1.418 -> 1.395 / 1.418 BW, stump 1.076 -> 1.075 g
#   robustness: 28/29 -- the perturbed start of seed 6 falls at 3.9 s (a start-up failure: the walk's
#         first steps from the initial posture); step-length SI at 1.70 m -15 ... -29 % (default -16 ... -40)
#   pylon fsm controller, 10 s: 91.6 steps/min; semi-active fsm knee, 20 s: 1.18 m/s, knee r 0.854, ROM 71 deg
gait:
  v_target: 1.2
  step_time: 0.6084542881417672
  swing_time: 0.4372937163779389
  min_swing_fraction: 0.8898621050641903
  trunk_target: -0.07036
  kp_trunk: 1319.4752685229291
  kd_trunk: 105.2515739748245
  place_angle: 0.3397
  c_d: 0.03556485941407422
  c_v: 0.1276886095506367
  swing_clearance: 0.19130918374043418
  swing_peak: 0.16780420855729836
  land_phase: 0.78974
  pushoff_distance: 0.18023075907542896
  kp_swing_hip: 955.9012637750234
  kd_swing_hip: 20.64851191145442
  kp_swing_knee: 139.68098
  kd_swing_knee: 6.787562320514517
  swing_ankle: 0.13009851795325264
  pushoff_ankle: -0.006983758028908726
  kp_swing_ankle: 157.59112430200406
  kd_swing_ankle: 13.315189913563506
  stance_knee: -0.12463553963227605
  kp_stance_knee: 163.69418008463072
  kd_stance_knee: 146.12379
  stance_ankle: -0.01691413894262332
  kp_stance_ankle: 394.11319634098464
  kd_stance_ankle: 32.28949
  pushoff_torque: 80.08489
  pushoff_phase: 0.47502952771998963
  speed_gain: 212.16733388555815
  handover_fraction: 0.24809695289079858
  max_loading_time: 0.1748205376533491
  max_preswing_time: 0.12964
  preswing_thigh: -0.030424039016936147
  preswing_knee: -0.6193729908113819
  kp_preswing_knee: 473.8639254715862
  speed_integral_gain: 0.044093809500977126
  speed_integral_limit: 0.2
  hip_torque_limit: 2.0
  knee_torque_limit: 1.5
  ankle_torque_limit: 2.5
  prosthetic_hip_scale: 1.0715809371309468
  prosthetic_knee_scale: 2.0
  prosthetic_ankle_scale: 0.3
  prosthetic_pushoff_scale: 1.1315817525140361
  prosthetic_place_offset: -0.01002
  place_com: 1.0
  prosthetic_length_comp: 0.8632733155348535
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
