# The V formation of Table 1 extended to 1000 UAVs, for the simulator (issue 20): each UAV linked
# to its 2 nearest by offset (k_nearest), the relay scheme (the paper's chatters on long chains:
# docs/scale.md), no obstacles, 60 s. python -m uav_dmpc.sim config/scenarios/v1000.yaml --jobs 2
include: ../paper.yaml

run:
  duration: 60.0
formation: {shape: v, count: 1000, spacing: 5, initial_height: 1.8, initial_velocity: [2.5, 0, 0]}
topology: {generate: k_nearest, k: 2}
mpc: {scheme: relay}
obstacles: []
