# The issue's example campaign: lambda x plant seed as a grid, gusts drawn per run.
#   python -m uav_dmpc.campaign config/campaigns/example.yaml --out runs/example
base: ../paper.yaml                    # relative to this file, or a path, or an installed name
ticks: 100                             # the run length of every run
seed: 0                                # the draws' seed
vary:
  mpc.obstacle_weight: [43, 60, 100]   # a list: a grid axis
  plant.seed: {range: [0, 3]}          # integers 0, 1, 2: a grid axis
  plant.disturbance.std: {uniform: [0.0, 0.3]}   # a random draw per run
draws: 2                               # runs per grid point (for the random keys)
measures: [min_obstacle_distance, min_inter_uav_distance, min_safety, final_position_matching, fallbacks]
