# The harsh scenario (config/scenarios/harsh.yaml: 0.5 m/s current, sea state 4, a 0.3 s thruster lag,
# the mismatch scenario's models, the acoustic link) with navigation in the loop instead of noisy
# odometry: each vehicle's sensors (the navigation scenario's datasheet levels) through its EKF;
# the link carries AUV-M's estimate (docs/navigation.md).
seed: 4
current:
  speed: 0.5
  direction: 0.7853981634
  vertical: 0.02
  variation: 0.1
  time_constant: 60.0
  max_speed: 1.0
waves:
  slave:
    amplitude: [80.0, 40.0, 100.0, 20.0, 10.0]
    period: [8.8, 8.8, 8.8, 8.8, 8.8]
    phase: [0.0, 0.0, 1.5707963268, 0.0, 0.0]
    random_std: [40.0, 20.0, 50.0, 10.0, 5.0]
    random_period: 8.8
    random_damping: 0.1
  # AUV-M's moments: a hull of L = 1.6 m, much shorter than the wave (lambda ~ 120 m at 8.8 s), feels
  # about F L (k L / 2) ~ 16 N x 1.6 m x 0.04 ~ 1.3 N m in pitch; the forces' mass scaling gave 3 N m,
  # half of AUV-M's largest restoring moment BG W = 5.9 N m, which pitched it to +-40 deg and AUV-S,
  # following it, to the model's 85 deg limit under every controller but ADP (docs/scenarios.md).
  master:
    amplitude: [12.0, 6.0, 16.0, 1.3, 0.65]
    period: [8.8, 8.8, 8.8, 8.8, 8.8]
    phase: [0.0, 0.0, 1.5707963268, 0.0, 0.0]
    random_std: [6.0, 3.0, 8.0, 0.65, 0.33]
    random_period: 8.8
    random_damping: 0.1
thruster_lag:
  time_constant: [0.3, 0.3, 0.3, 0.3, 0.3]
mismatch:
  slave:
    inertia: [1.1, 1.2, 1.2, 1.15, 1.15]
    damping: [0.7, 0.8, 0.8, 0.7, 0.7]
    bg: 1.2
  master:
    inertia: 0.9
    damping: 1.3
    bg: 0.8
# The acoustic link of config/scenarios/acoustic.yaml (docs/master-knowledge.md): 2 Hz USBL-class
# updates, 0.3 s from measurement to delivery, 10 % of the packets lost, and AUV-M known only from
# what arrives (its acceleration estimated: no model, no input of AUV-M).
master_knowledge: measured
link:
  enabled: true
  rate: 2.0
  latency: 0.3
  loss: 0.1
  seed: 0
  stream: 0
  between: predict
master_estimator:
  tau: 0.2
sensors:
  master:
    imu: {enabled: true}
    dvl: {enabled: true}
    depth: {enabled: true}
    usbl: {enabled: true, head: [0.0, 0.0, 2.0]}
  slave:
    imu: {enabled: true}
    dvl: {enabled: true}
    depth: {enabled: true}
    usbl: {enabled: true, head: [0.0, 0.0, 2.0]}
navigation:
  mode: estimator
  # Kinematic prediction (constant body velocity): the vehicles' own models do not know the current,
  # the waves or AUV-S's 0.3 s thruster lag, and model-aided prediction under them was far worse
  # (RMS position 0.49 / 0.63 m over 60 s against 0.05 / 0.21 m; docs/navigation.md). AUV-S, shaken
  # by its chattering command, needs a large velocity process noise to stay consistent.
  # The filters' state is published as it is (no output lag): a kinematic filter learns every
  # acceleration from its corrections, and lagging them lags AUV-S's answer to the waves (measured:
  # a 0.25 s lag loses AUV-S at t = 183.6 s, 0.5 s at 129.4 s; docs/navigation.md).
  master:
    output_time_constant: 0.0
    model_aided: false
    process_noise_covariance: [1.0e-6, 1.0e-6, 1.0e-6, 1.0e-6, 1.0e-6, 0.05, 0.05, 0.05, 0.01, 0.01, 4.0e-10, 4.0e-10, 2.45e-6, 6.125e-5]
    pose1_rejection_threshold: 4.0
  slave:
    output_time_constant: 0.0
    model_aided: false
    process_noise_covariance: [1.0e-4, 1.0e-4, 1.0e-4, 1.0e-4, 1.0e-4, 5.0, 5.0, 5.0, 1.0, 1.0, 4.0e-10, 4.0e-10, 2.45e-6, 6.125e-5]
    pose1_rejection_threshold: 4.0
