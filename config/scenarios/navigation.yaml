# Navigation in the loop (docs/navigation.md): calm sea, exact models, and each vehicle fed its own
# EKF of realistic sensors instead of the plants' odometry. Sensor levels are the datasheet defaults
# of sensors.* (Xsens MTi-630-class AHRS at 100 Hz, its 0.2 / 1 deg error varying over 10 s; Nortek
# DVL1000 / Teledyne Pathfinder-class DVL at 5 Hz with 2 % dropouts, Bar30-class depth at 10 Hz, Micro-Ranger 2 / S2C-class USBL at 1 Hz, 1 % of
# slant range, 0.5 s latency, 2 % outliers, on AUV-M; its transceiver hangs 2 m under a surface
# vessel); AUV-S has a relative fix to AUV-M instead of its own USBL. Each filter's corrections reach
# the controller through the estimators' default 0.25-s output lag (navigation.*.output_time_constant).
seed: 5
# The sea is calm, but not free of the forcing no model has (turbulence, unmodelled hydrodynamics): a
# white body wrench whose density S per DOF is the one the filters' default process noise assumes,
# S = m_ii sqrt(Q), Q = 1e-7 (m/s)^2/s and (rad/s)^2/s on u v w q r, m_ii the vehicle's inertia with
# added mass (AUV-M 31.43 66 66 8.33 8.33; AUV-S 215 265 265 80 80). A truth without it makes every
# Q > 0 conservative and the NEES test meaningless (docs/navigation.md, "Consistency").
waves:
  master:
    white_density: [0.009939, 0.020871, 0.020871, 0.002634, 0.002634]
  slave:
    white_density: [0.067989, 0.0838, 0.0838, 0.025298, 0.025298]
sensors:
  master:
    imu: {enabled: true}
    dvl: {enabled: true}
    depth: {enabled: true}
    usbl: {enabled: true, head: [0.0, 0.0, 2.0]}
  # AUV-S fixes itself against AUV-M, as a recovery does: an inverted USBL on AUV-S ranging AUV-M's
  # transponder at docking range (1 cm + 0.5 % of the range, 1 Hz, 0.1 s, 2 % outliers). Its filter
  # fuses the fix in AUV-M's frame (its estimate of the fix's instant added) and keeps its position
  # and heading in that frame, so the difference the controller regulates carries the relative fix's error, not
  # the two absolute USBL errors (docs/navigation.md, "Relative navigation").
  slave:
    imu: {enabled: true}
    dvl: {enabled: true}
    depth: {enabled: true}
    relative: {enabled: true}
navigation:
  mode: estimator
  master:
    pose1_rejection_threshold: 4.0   # USBL outliers: sqrt(chi2_3(0.999)) = 4.0
  slave:
    pose2_rejection_threshold: 4.0   # relative-fix outliers: sqrt(chi2_3(0.999)) = 4.0 (x y fused: chi2_2
                                     # at 4.0^2 = 16 is 0.9997)
