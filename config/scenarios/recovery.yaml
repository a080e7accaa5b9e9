# A recovery (docs/operations.md): AUV-S starts 36 m from AUV-M, approaches a standoff 5 m behind
# and 1 m below it, holds, then closes to the docking pose 1.8 m behind and 0.6 m below at
# standoff.dock_max_rate; docked = within docking.position_tolerance and heading_tolerance for
# docking.dwell. Calm sea, exact models (combine with --set for the sea's keys).
duration: 260.0             # s
master:
  # AUV-M cruises at ~0.5 m/s in a gentle turn (r ~ 0.03 rad/s). On the paper's helix (r = 0.117
  # rad/s) a goal tens of metres out in AUV-M's heading frame sweeps round at r x distance ~ 4 m/s,
  # beyond what AUV-S can follow (docs/operations.md).
  input: [1.0, 0.0, 0.0, 0.0, 0.2]      # N, N, N, N m, N m
slave:
  eta0: [-30.0, -18.0, 6.0, 0.0, 0.0]   # m, m, m, rad, rad: tens of metres from AUV-M (2, 2, 2)
offset: [-5.0, 0.0, 1.0, 0.0]           # m, m, m, rad: the standoff in AUV-M's heading frame
standoff:
  dock_offset: [-1.8, 0.0, 0.6, 0.0]    # m, m, m, rad: the docking pose
  dock_time: 150.0                      # s: hold until then, then close in
  bandwidth: 0.2                        # rad/s
  max_rate: [0.5, 0.5, 0.5, 0.1]        # m/s, rad/s: the approach
  dock_max_rate: [0.1, 0.1, 0.1, 0.05]  # m/s, rad/s: the closing
  max_accel: [0.1, 0.1, 0.1, 0.02]      # m/s^2, rad/s^2
  min_distance: 1.5                     # m: AUV-M's hull
docking:
  position_tolerance: 0.1               # m
  heading_tolerance: 0.05               # rad
  dwell: 5.0                            # s
