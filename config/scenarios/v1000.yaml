# The V formation of Table 1 extended to 1000 UAVs, for the simulator (issue 20): each UAV linked
# to its 2 nearest by offset (k_nearest: each arm a chain of 500), the relay scheme (the paper's
# chatters on long chains: docs/scale.md), v25's start (2.5 m/s, 0.2 m low), no obstacles, 60 s.
#   python -m uav_dmpc.sim config/scenarios/v1000.yaml --jobs 2
# The relay carries the leader's state one hop per tick, so with the front pair alone hearing the
# leader the arm tips would learn it after 500 ticks (100 s): the leader is also heard at the middle
# and the tip of each arm (ranks 250 and 500), which leaves at most 125 hops (25 s) to any UAV.
include: ../paper.yaml

run:
  duration: 60.0
formation: {shape: v, count: 1000, spacing: 5, initial_height: 1.8, initial_velocity: [2.5, 0, 0]}
topology: {generate: k_nearest, k: 2, leader_links: [1, 2, 499, 500, 999, 1000]}
mpc: {scheme: relay}
obstacles: []
