# Section 5.3's lambda cases (Table 4), flown as a campaign by the reproduction (python -m
# uav_dmpc.reproduce adds the weight tune finds); each run's folder keeps its trajectories.
#   python -m uav_dmpc.campaign config/campaigns/lambda.yaml --out runs/lambda
base: ../paper.yaml
vary:
  mpc.obstacle_weight: [42, 43, 100]
measures: [min_safety, min_velocity_consistency, mean_velocity_consistency, min_position_matching,
           mean_position_matching, min_communication_equilibrium, mean_communication_equilibrium,
           min_obstacle_distance]
keep: [trajectories]
