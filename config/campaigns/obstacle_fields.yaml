# lambda over random obstacle fields: 20 fields of 2-4 obstacles (radius up to 0.5 m) across the
# paper's corridor, each at least d_o,saf + its radius + 1 m clear of every start.
#   python -m uav_dmpc.tune --campaign config/campaigns/obstacle_fields.yaml --out runs/fields
#   (the smallest lambda with E3 = 1 in every field)
base: ../paper.yaml
ticks: 150
seed: 0
draws: 20
vary:
  obstacles: {obstacle_field: {count: [2, 4], region: [[15, -25], [70, 25]], radius: [0.0, 0.5], clearance: 3.5}}
measures: [min_safety, min_obstacle_distance, min_inter_uav_distance, final_position_matching, fallbacks]
