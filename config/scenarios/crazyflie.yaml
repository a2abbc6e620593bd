# Scenario 1 (config/paper.yaml) flown by Crazyflie 2.1 quadrotors: crazyflow's identified
# first-principles dynamics (cf2x_L250) under the firmware's Mellinger controller (issue 17).
# Each tick the vehicle tracks the flight from its plan's x*(0|k) under u*(0|k) (core/quadrotor.py).
include: ../paper.yaml

plant:
  model: crazyflow
  drone: cf2x_L250

estimation:
  # At 2.5-3 m/s a 33 g Crazyflie meets ~1.4 m/s^2 of rotor drag and loses height to it: the agents
  # plan offset-free with that estimated. A slow estimate (0.001 m/s^2 per tick, not 0.1) because
  # the vehicle's own position loop answers within a tick: a fast one takes that loop's transients
  # for wind (0.1: E1,2 0.92 x ideal; 0.01: 0.96; 0.001: 0.99; bench/vehicle_models.py).
  disturbance: true
  disturbance_walk: 0.001
