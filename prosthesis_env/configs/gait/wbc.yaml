# The whole-body controller (gait/wbc.py; a prototype of issue 26, docs/walking.md, "A whole-body controller"):
# inverse dynamics with the contacts, every parameter dimensionless under dynamic similarity.  The fields the
# whole-body controller and the gait's phase logic read; the planned-swing, PD and push-off fields of the v1 gait
# (default.yaml) play no part.  The timing, trunk target and phase thresholds are the v1 gait's (default.yaml), the
# swing time 0.5 s; the wbc_* settings are the ones measured there (helper-designed: an effort cost and a bound on
# the swing's catch-up, a halved vertical excursion).  Round 4 (docs/walking.md): a swing that lifts the foot at
# once, the stride's mean speed in the placement, a toe-off timed alike on both sides (wbc_ds_end) and a heel
# strike accepted from half the swing on (min_swing_fraction 0.5: the swing clears the ground, so a touch after
# that is the landing).  Round 5: the swing path in the centre of mass's frame and the leg landing within its reach
# at wbc_land_knee (wbc_land_reach 1).
# Round 7 (the device kinds, still falling within ~2-4 s): on the MR knee the swing thigh passes the placement's line
# by wbc_thigh_over at wbc_thigh_at of the way and is braked back to it, throwing the shank through; a device leg's
# touch is its heel strike only within wbc_land_ext of extension.
# Round 8, the powered kind: its stance knee is held by the device's own stance stiffness, not by the residual hip
# against the device's 5-8 deg set-points (wbc_device_knee 0, the trunk's usual weight, wbc_device_trunk 30), and its
# thigh-driven swing keeps the toe wbc_toe_clear over the ground (the adult's least toe clearance, ~1.3 cm).
# Round 8, the MR knee: the sound swing ankle, ahead of its path but short of the placement, coasts on
# (wbc_swing_coast) instead of being braked back by a hip whose reaction the passive stance leg cannot hold.
# Round 9, the powered kind: a stance knee the device drives that buckles past wbc_device_knee_max (0.2 rad, 11.5 deg:
# past the device's 5-8 deg stance set-points, short of the 15-20 deg loading-response peak, Perry & Burnfield 2010)
# in single support or while it leads is held back to it by the residual hip (a one-sided task, as wbc_ankle_max's).
# Round 9, the MR knee: its thigh swing keeps the toe wbc_toe_clear over the ground too (the target raised, the
# path's rate and acceleration kept): the thrown shank no longer scuffs the toe ~0.1 s after every lift.
# Round 10, the MR knee: its sound swing's path reaches the placement by wbc_sound_land (0.55) of the swing time, not
# wbc_land's 0.85: the sound foot set down sooner, the single support over the straight prosthetic leg shorter.
# Round 10, the powered kind: the powered leg lands at wbc_device_lead 0.6 of v_bar*T_step ahead of the centre of
# mass, not wbc_place_lead's 0.5 (a longer prosthetic step, as transfemoral users take; a design choice, measured:
# 20 patients median/mean 8.26/11.07 -> 11.65/13.14 s; 0.525: 7.78/9.54, 0.65: 4.42/5.45, sensitive).
#   prosthesis walk --config prosthesis_env/configs/gait/wbc.yaml --prosthesis ideal
# Round 11, the MR knee: the sound swing's path starts wbc_lift_rest (0.5) of v_bar behind the centre of mass, not at
# rest in its frame (the toe-off's foot is at rest on the ground; a path moving with the body threw it at the lift);
# a design choice from a scan (20 patients, median / mean: 0 11.91 / 12.14, 0.4 14.98 / 14.05, 0.5 15.93 / 14.56,
# 0.6 12.58 / 13.38; 10 patients: 0.25 12.67 / 12.27, 0.75 8.51 / 10.30, 1 5.45 / 8.12).
#   python scripts/population.py --gait wbc --patients 30 --seconds 20
gait:
  similarity: 1
  v_target: 1.2
  step_time: 0.6047588546098369
  swing_time: 0.5
  min_swing_fraction: 0.5
  trunk_target: -0.07443384362899402
  swing_ankle: 0.12445241748708753
  handover_fraction: 0.2529041652606364
  max_loading_time: 0.11611026341552291
  max_preswing_time: 0.12964
  preswing_knee: -0.6193729908113819
  speed_integral_gain: 0.048566240338437344
  speed_integral_limit: 0.2
  hip_torque_limit: 2.0
  knee_torque_limit: 1.5
  ankle_torque_limit: 2.5
  wbc: 1
  wbc_trail_knee: 10
  wbc_effort_reg: 0.03
  wbc_swing_acc: 4
  wbc_share_weight: 1
  wbc_amplitude: 0.013
  wbc_land_reach: 1
  wbc_thigh_at: 0.5
  wbc_thigh_over: 0.25
  wbc_land_ext: 0.2
  wbc_device_knee: 0
  wbc_device_trunk: 30
  wbc_toe_clear: 0.015
  wbc_swing_coast: 0.1
  wbc_device_knee_max: 0.2
  wbc_sound_land: 0.55
  wbc_device_lead: 0.6
  wbc_lift_rest: 0.5
