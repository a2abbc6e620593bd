# bench/robustness.py's study (docs/robustness.md): scenario 1 under one plant imperfection at a time,
# and from the bad starts of issue 16, with hard and with soft constraints. Gusts and noise are random:
# flown with every plant seed; a lag or a start alone is deterministic: one seed.
#   python -m uav_dmpc.campaign config/campaigns/robustness.yaml --out runs/robustness
base: ../paper.yaml
ticks: 200
measures: [min_obstacle_distance, min_inter_uav_distance, min_safety, final_position_matching, fallbacks,
           speed_excursion, height_excursion, ticks_outside_speed, ticks_outside_height, ticks_outside_inter_uav,
           ticks_outside_obstacle, slack_speed, slack_height, slack_inter_uav, slack_obstacle,
           solve_median, solve_p99, solve_max]
vary:
  - cases:
      - {name: gusts 0.1 m/s^2, plant.disturbance.std: 0.1}
      - {name: gusts 0.3 m/s^2, plant.disturbance.std: 0.3}
      - {name: gusts 0.5 m/s^2, plant.disturbance.std: 0.5}
      - {name: noise 0.05 m, plant.noise.position_std: 0.05, plant.noise.velocity_std: 0.05}
      - {name: noise 0.1 m, plant.noise.position_std: 0.1, plant.noise.velocity_std: 0.1}
    plant.seed: [0, 1, 2]
    mpc.constraints: [hard, soft]
  - cases:
      - {name: ideal (baseline)}
      - {name: lag 0.1 s, plant.model: lag, plant.actuator_lag: 0.1}
      - {name: lag 0.3 s, plant.model: lag, plant.actuator_lag: 0.3}
      - name: 'start: all hovering'
        uavs.1.initial_state: [6, 5, 1.8, 0, 0, 0]
        uavs.2.initial_state: [6, -5, 1.8, 0, 0, 0]
        uavs.3.initial_state: [2, 10, 1.8, 0, 0, 0]
        uavs.4.initial_state: [2, -10, 1.8, 0, 0, 0]
        uavs.5.initial_state: [-2, 15, 1.8, 0, 0, 0]
        uavs.6.initial_state: [-2, -15, 1.8, 0, 0, 0]
        uavs.7.initial_state: [-6, 20, 1.8, 0, 0, 0]
        uavs.8.initial_state: [-6, -20, 1.8, 0, 0, 0]
        uavs.9.initial_state: [-10, 25, 1.8, 0, 0, 0]
        uavs.10.initial_state: [-10, -25, 1.8, 0, 0, 0]
      - {name: 'start: in d_o,saf', uavs.3.initial_state: [23.0, 10.5, 1.8, 0.0, 0.0, 0.0]}
      - {name: 'start: 0.4 m high', uavs.5.initial_state: [-2.0, 15.0, 2.9, 2.5, 0.0, 0.0]}
      - {name: 'start: 0.5 m low', uavs.6.initial_state: [-2.0, -15.0, 1.0, 2.5, 0.0, 0.0]}
      - {name: 'start: 5 m/s', uavs.7.initial_state: [-6.0, 20.0, 1.8, 5.0, 0.0, 0.0]}
      - name: 'start: 0.8 m apart'
        uavs.1.initial_state: [6.0, 5.0, 1.8, 2.5, 0.0, 0.0]
        uavs.3.initial_state: [6.0, 5.8, 1.8, 2.5, 0.0, 0.0]
    plant.seed: [0]
    mpc.constraints: [hard, soft]
