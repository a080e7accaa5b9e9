# AUV-S (paper Table 1, 185 kg) with six T200-class thrusters: over-actuated (6 thrusters, 5 DOF).
# Sized on the nominal mission's wrench history (docs/thrusters.md, "Sizing"): after t = 2.1 s the
# paper's nominal demand is attainable within these limits.
# Body frame FRD (x forward, y starboard, z down), metres from the body origin; thrust in N.
description: two stern, two vertical and two lateral tunnel thrusters (one spare DOF of redundancy)
thrusters:
  - {name: stern_port, position: [-1.0, -0.25, 0.0], direction: [1, 0, 0], min_thrust: -40.0, max_thrust: 51.0, time_constant: 0.15}
  - {name: stern_stbd, position: [-1.0, 0.25, 0.0], direction: [1, 0, 0], min_thrust: -40.0, max_thrust: 51.0, time_constant: 0.15}
  - {name: vert_bow, position: [0.6, 0.0, 0.0], direction: [0, 0, 1], min_thrust: -40.0, max_thrust: 51.0, time_constant: 0.15}
  - {name: vert_stern, position: [-0.6, 0.0, 0.0], direction: [0, 0, 1], min_thrust: -40.0, max_thrust: 51.0, time_constant: 0.15}
  - {name: lat_bow, position: [0.7, 0.0, 0.0], direction: [0, 1, 0], min_thrust: -45.0, max_thrust: 45.0, time_constant: 0.15}
  - {name: lat_stern, position: [-0.7, 0.0, 0.0], direction: [0, 1, 0], min_thrust: -45.0, max_thrust: 45.0, time_constant: 0.15}
