# config/scenarios/gusty.yaml's vehicles (0.1 s actuator lag, 0.1 m/s^2 cross wind, 0.2 m/s^2
# gusts, 5 cm odometry noise) flown by agents that plan with them (issue 17): the lag in the
# prediction, the wind estimated and predicted with, the state filtered (core/estimation.py).
include: gusty.yaml

mpc:
  model: lag                 # predict behind the actuators' lag
  actuator_lag: 0.1          # s: the vehicles' (identified, here known)

estimation:
  filter: kalman             # plan from the filtered state, not the raw odometry
  disturbance: true          # estimate the wind and predict with it (offset-free)
  # position_std / velocity_std: plant.noise's 5 cm, 5 cm/s by default
