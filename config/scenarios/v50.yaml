# The V formation of Table 1 extended to 50 UAVs: two arms, each a chain from the front as in
# config/paper.yaml (generated: core/formation.py), no obstacles, 200 s. The paper's scheme is
# known to chatter on long chains (issue 11): the 10-UAV V converges, 25 do not.
include: ../paper.yaml

run:
  duration: 200.0
formation: {shape: v, count: 50, spacing: 5, initial_height: 1.8, initial_velocity: [2.5, 0, 0]}
topology: {generate: chain}
obstacles: []
