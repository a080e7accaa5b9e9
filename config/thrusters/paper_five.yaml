# paper_six without the stern tunnel thruster: 5 thrusters for 5 DOF, no redundancy. Sway and yaw
# now share one tunnel thruster and the stern pair's differential, so some demands the six-thruster
# layout meets (a large Y with the opposite N) cannot be produced (docs/thrusters.md).
description: two stern, two vertical and one lateral tunnel thruster (exactly actuated)
thrusters:
  - {name: stern_port, position: [-1.0, -0.25, 0.0], direction: [1, 0, 0], min_thrust: -40.0, max_thrust: 51.0, time_constant: 0.15}
  - {name: stern_stbd, position: [-1.0, 0.25, 0.0], direction: [1, 0, 0], min_thrust: -40.0, max_thrust: 51.0, time_constant: 0.15}
  - {name: vert_bow, position: [0.6, 0.0, 0.0], direction: [0, 0, 1], min_thrust: -40.0, max_thrust: 51.0, time_constant: 0.15}
  - {name: vert_stern, position: [-0.6, 0.0, 0.0], direction: [0, 0, 1], min_thrust: -40.0, max_thrust: 51.0, time_constant: 0.15}
  - {name: lat_bow, position: [0.7, 0.0, 0.0], direction: [0, 1, 0], min_thrust: -45.0, max_thrust: 45.0, time_constant: 0.15}
