# The paper's swarm (config/paper.yaml) commanded in flight (core.mission): at tick 10 a path that
# turns 90 degrees right at (35, 0) and heads south, away from both obstacles; a stop at tick 45
# (UAV 0 brakes to V_min = 1 m/s, holding heading and height) and a resume at tick 52. The formation
# keeps the paper's offsets in the world frame. The simulator and bringup fly the same script.
include: ../paper.yaml

leader:
  cruise_speed: 3.0       # m/s, the paper's leader speed
  waypoint_radius: 2.0    # m

commands:
  - {tick: 10, command: path, path: [[35, 0, 2], [35, -60, 2]]}
  - {tick: 45, command: stop}
  - {tick: 52, command: resume}
