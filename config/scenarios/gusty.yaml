# Scenario 1 flown by vehicles that are not the controllers' model: actuators that lag, a
# steady wind with gusts, noisy odometry (core/plant.py). Seeded: every run of it is the same.
include: ../paper.yaml

plant:
  model: lag
  actuator_lag: 0.1          # s: a small multirotor's attitude loop
  disturbance:
    mean: [0.0, 0.1, 0.0]    # m/s^2, a steady cross wind
    std: 0.2                 # m/s^2, gusts
    correlation_time: 2.0    # s
  noise:
    position_std: 0.05       # m, a good motion-capture / RTK fix
    velocity_std: 0.05       # m/s
  seed: 7
