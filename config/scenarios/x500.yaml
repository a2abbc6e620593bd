# Scenario 1 (config/paper.yaml) flown by Holybro X500 quadrotors: crazyflow's identified attitude
# model with rotor lag and drag (hb_x500) under the Mellinger controller (issue 17). Each tick the
# vehicle tracks the flight from its plan's x*(0|k) under u*(0|k) (core/quadrotor.py).
include: ../paper.yaml

plant:
  model: crazyflow
  drone: hb_x500

estimation:
  # the drag the X500 meets at the paper's speeds, estimated and planned with; slower than the
  # Crazyflie's (0.0005 m/s^2 per tick): its attitude loop is slower and a faster estimate takes
  # it for wind (0.001: E1,2 0.94 x ideal; 0.0005: 0.98; bench/vehicle_models.py)
  disturbance: true
  disturbance_walk: 0.0005
