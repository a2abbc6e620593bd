# Engaging a fleet in flight (issue 16): scenario 1, but the tracking UAVs hover (v = 0, below the
# speed band [1, 4] m/s) where the swarm takes them at tick 0, UAV 3 2.06 m from the obstacle at
# [25, 11] (inside d_o,saf = 2.5 m) and UAV 5 at 2.9 m (above the height band [1.5, 2.5] m). The
# tracked UAV 0 flies on at 3 m/s. With mpc.constraints: soft (the default) the swarm pushes back
# into every constraint as fast as the input bounds allow; with hard it has no solution at all.
include: ../paper.yaml

uavs:
  - {id: 1,  initial_state: [6, 5, 1.8, 0, 0, 0],     offset: [-8, 5, 0]}
  - {id: 2,  initial_state: [6, -5, 1.8, 0, 0, 0],    offset: [-8, -5, 0]}
  - {id: 3,  initial_state: [23, 10.5, 1.8, 0, 0, 0], offset: [-12, 10, 0]}
  - {id: 4,  initial_state: [2, -10, 1.8, 0, 0, 0],   offset: [-12, -10, 0]}
  - {id: 5,  initial_state: [-2, 15, 2.9, 0, 0, 0],   offset: [-16, 15, 0]}
  - {id: 6,  initial_state: [-2, -15, 1.8, 0, 0, 0],  offset: [-16, -15, 0]}
  - {id: 7,  initial_state: [-6, 20, 1.8, 0, 0, 0],   offset: [-20, 20, 0]}
  - {id: 8,  initial_state: [-6, -20, 1.8, 0, 0, 0],  offset: [-20, -20, 0]}
  - {id: 9,  initial_state: [-10, 25, 1.8, 0, 0, 0],  offset: [-24, 25, 0]}
  - {id: 10, initial_state: [-10, -25, 1.8, 0, 0, 0], offset: [-24, -25, 0]}
