# The paper's vehicles, limits and MPC (config/paper.yaml) commanded in flight (core.mission, core.scene;
# docs/mission.md): six UAVs in a V (spacing 4 m) behind UAV 0. UAV 0 flies a path that turns 90 degrees
# (east, then south: the 45-degree leg keeps the turn within the formation's turn limit), an obstacle
# appears 6 m ahead of UAV 1 at tick 40, another crosses the formation at 1 m/s from tick 100, the
# formation changes to a line abreast at tick 250 and to a circle at tick 360, both with reassign.
# The simulator and bringup (--rate max and real time) fly the same script.
include: ../paper.yaml
run:
  duration: 95.0
leader:
  initial_state: [0, 0, 2, 2.5, 0, 0]
  cruise_speed: 2.5
  waypoint_radius: 2.0
formation: {shape: v, count: 6, spacing: 4.0, frame: heading}
topology: {generate: chain}
obstacles: []
commands:
  - {tick: 5, command: path, path: [[25, 0, 2], [55, -30, 2], [55, -192, 2]]}
  - {tick: 40, command: obstacles, obstacles: [{id: 1, position: [19.6, 4.0], radius: 0.5}]}
  - {tick: 100, command: obstacles, obstacles: [{id: 1, position: [19.6, 4.0], radius: 0.5}, {id: 2, position: [35.8, -45], velocity: [1.0, 0.0], radius: 0.5}]}
  - {tick: 250, command: formation, formation: {shape: line, spacing: 4.0, reassign: true}}
  - {tick: 360, command: formation, formation: {shape: circle, spacing: 4.0, reassign: true}}
