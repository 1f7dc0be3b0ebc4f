# Statistics of a speaker's arm motion with speech (gesture_synth.corpus.speaker_stats).
# Summary numbers only: no motion, no audio, nothing that reconstructs either.
# Takes: 067_Speech_2_x_1_0
# Made with: gesture-synth measure-speaker --audio ../shared/data/zeggs/067_Speech_2_x_1_0.wav --bvh ../shared/data/zeggs/067_Speech_2_x_1_0_30fps.bvh -o gesture_synth/data/speaker_stats_zeggs.yaml
format: 1
joints:
- LeftArm
- LeftForeArm
- RightArm
- RightForeArm
duration_s: 68.83
n_takes: 1
speech:
  speech_fraction: 0.6576
  pauses_per_minute: 18.31
  pause_s:
    q10: 0.3667
    q25: 0.5
    q50: 0.9
    q75: 1.233
    q90: 2.5
  speech_run_s:
    q10: 0.43
    q25: 0.625
    q50: 1.0
    q75: 2.925
    q90: 5.18
speed:
  mean_deg_s: 79.8
  mean_speaking_deg_s: 101.3
  mean_per_joint_deg_s:
  - 88.04
  - 67.35
  - 139.8
  - 110.2
  speaking_deg_s:
    q10: 7.445
    q25: 18.28
    q50: 51.41
    q75: 118.2
    q90: 250.9
  pause_deg_s:
    q10: 2.252
    q25: 5.488
    q50: 15.11
    q75: 51.98
    q90: 99.22
  acceleration_deg_s2:
    q10: 77.8
    q25: 180.8
    q50: 504.8
    q75: 1285.0
    q90: 3459.0
  still_fraction_speaking: 0.01473
  still_fraction_all: 0.06973
  still_threshold_deg_s: 10.0
energy:
  pause_to_speech_ke: 0.1944
  r_intensity_log_ke: 0.4928
ranges:
  window_s: 4.0
  hop_s: 2.0
  median_deg:
  - 70.92
  - 61.63
  - 72.89
  - 80.39
  q25_deg:
  - 57.48
  - 41.31
  - 54.9
  - 38.05
  q75_deg:
  - 77.44
  - 74.61
  - 98.7
  - 91.53
strokes:
  per_second_speaking: 1.193
  prosodic_peaks_per_second: 2.143
  interval_s:
    q10: 0.3733
    q25: 0.6
    q50: 1.033
    q75: 1.4
    q90: 2.227
  envelope_peak_deg_s:
    q10: 288.4
    q25: 383.5
    q50: 736.3
    q75: 1184.0
    q90: 1603.0
  offset_to_prosodic_peak_median_s: -0.06667
  within_tolerance_fraction: 0.8704
  within_tolerance_chance: 0.732
  tolerance_s: 0.2
  hands:
    left: 0.1296
    right: 0.2222
    both: 0.6481
phrases:
  boundary_rule: envelope dips below 0.35 x its speech median
  duration_s:
    q10: 1.087
    q25: 1.433
    q50: 1.867
    q75: 3.167
    q90: 3.887
  strokes_per_phrase_median: 1.0
  classes:
    rest:
      share: 0.06897
      duration_s:
        q10: 0.1733
        q25: 0.2333
        q50: 0.3333
        q75: 0.4333
        q90: 0.4933
    left:
      share: 0.2069
      duration_s:
        q10: 1.067
        q25: 1.133
        q50: 1.283
        q75: 1.408
        q90: 1.65
    right:
      share: 0.1034
      duration_s:
        q10: 1.84
        q25: 2.0
        q50: 2.267
        q75: 5.4
        q90: 7.28
    both:
      share: 0.6207
      duration_s:
        q10: 1.503
        q25: 1.717
        q50: 2.167
        q75: 3.283
        q90: 3.963
rest:
  distance_unit: arm lengths from hanging straight down
  rest_distance: 0.3
  long_pause_s: 0.5
  n_long_pauses: 17
  retract_fraction: 0.2353
  pause_min_distance_median: 0.9771
  speaking_distance_median:
  - 0.925
  - 0.9716
  speaking_at_rest_fraction:
  - 0.1171
  - 0.08763
pose:
  median_deg:
  - - -42.2
    - -3.8
    - -1.1
  - - -6.1
    - -83.0
    - -30.7
  - - 36.9
    - 3.4
    - -9.4
  - - 4.8
    - 82.8
    - -34.6
