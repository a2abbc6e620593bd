# The paper's swarm: Section 5.1 of Drones 2025, 9, 366 (Tables 1 and 2), with obstacles
# (= Table 3 scenario 1). Scenario files in config/scenarios/ include this file and override keys.

run:
  duration: 40.0          # s = 200 ticks: the formation settles again after the second obstacle
  deadline: 0.5           # real time only: a neighbour plan later than 0.5 dt into a tick is extrapolated (eq. 8)
  neighbour_timeout: 1.0  # s = 5 ticks: a UAV silent that long is lost (killed, frozen, cut off); its neighbours
                          # re-plan without it. Long enough for a slow solve, short enough to keep flying on time.
  stall_timeout: 30.0     # s: --rate max waits this long for a UAV that is slow, not dead (a loaded machine): losing a
                          # live one would make a run other than the simulator's; bringup reports a dead one at once
  catch_up: 2             # ticks: in real time an agent this far behind the clock (frozen, too slow) flies the ticks
                          # it missed on its previous plan and solves the current one: solving old ticks helps no one
  odometry_max_age: 0.3   # s: odometry older than 1.5 dt is stale; the agent flies its own prediction and says so

dynamics:
  dt: 0.2                 # Delta T (s), Table 2

plant:                    # the vehicles' true motion (core/plant.py); the controllers plan with eq. (1) regardless
  model: ideal            # ideal: eq. (1) exactly, the paper's vehicles | lag: first-order actuator lag
  actuator_lag: 0.0       # s
  disturbance: {mean: [0.0, 0.0, 0.0], std: 0.0, correlation_time: 2.0}   # m/s^2 wind, gusts (OU), s
  noise: {position_std: 0.0, velocity_std: 0.0}                          # on the odometry the agents see
  seed: 0

mpc:
  horizon: 5              # N_p, Table 2
  obstacle_weight: 100    # lambda_{i,1}, Table 2
  terminal_weight: 1.0    # P_i = 1.0 * I6: the paper gives no P_i; identity weighs the terminal error like a stage error
  solver:
    backend: sqp          # ipopt | sqp: SQP + qpOASES is ~9x faster than IPOPT at the same optimum (bench/solver_backends.py)
    qpsol: qpoases        # the QP solver of sqp: qpoases | qrqp | osqp | daqp | hpipm | proxqp
    rescue: ipopt         # solved again with IPOPT when SQP fails, before the shifted-plan fallback
    budget_rescue: sqp_lbfgs  # real time only: tried before IPOPT, its convex Hessian recovers SQP's failures in ~1/5 of the time
    tolerance: 1.0e-8
    max_iterations: 200

limits:
  speed: [1.0, 4.0]       # [V_min, V_max] (m/s), eq. (2)
  height: [1.5, 2.5]      # [Xi_min, Xi_max] (m), eq. (3)
  input: [-1.5, 1.5]      # [U_min, U_max] (m/s^2), eq. (4)

safety:
  inter_uav_distance: 1.2 # d_c,saf (m), eq. (5)
  obstacle_distance: 2.5  # d_o,saf (m), eqs. (9), (22)
  detection_range: 4.0    # d_i,det (m), eqs. (9), (22)

communication:
  transmit_power_dbm: 10  # P
  noise_power_dbm: -80    # sigma_ij^2
  channel_gain_db: -20    # rho at 1 m
  bandwidth_hz: 1.0e6     # B_ij = 1 MHz

leader:
  initial_state: [14, 0, 2, 3, 0, 0]   # the tracked UAV 0; it flies at constant velocity [3, 0, 0]

# Table 1: initial states x_i(0) = [p, v] and desired relative positions p_ir (x_ir = [p_ir, 0, 0, 0]).
uavs:
  - {id: 1,  initial_state: [6, 5, 1.8, 2.5, 0, 0],    offset: [-8, 5, 0]}
  - {id: 2,  initial_state: [6, -5, 1.8, 2.5, 0, 0],   offset: [-8, -5, 0]}
  - {id: 3,  initial_state: [2, 10, 1.8, 2.5, 0, 0],   offset: [-12, 10, 0]}
  - {id: 4,  initial_state: [2, -10, 1.8, 2.5, 0, 0],  offset: [-12, -10, 0]}
  - {id: 5,  initial_state: [-2, 15, 1.8, 2.5, 0, 0],  offset: [-16, 15, 0]}
  - {id: 6,  initial_state: [-2, -15, 1.8, 2.5, 0, 0], offset: [-16, -15, 0]}
  - {id: 7,  initial_state: [-6, 20, 1.8, 2.5, 0, 0],  offset: [-20, 20, 0]}
  - {id: 8,  initial_state: [-6, -20, 1.8, 2.5, 0, 0], offset: [-20, -20, 0]}
  - {id: 9,  initial_state: [-10, 25, 1.8, 2.5, 0, 0], offset: [-24, 25, 0]}
  - {id: 10, initial_state: [-10, -25, 1.8, 2.5, 0, 0], offset: [-24, -25, 0]}

# Figure 1 (the topology) is missing from the paper's text. Chosen: UAVs 1 and 2 hear the
# leader and each wing of the V is a chain (1-3-5-7-9, 2-4-6-8-10) joined by 1-2, the
# sparsest connected graph that matches the V formation of Table 1.
topology:
  leader_links: [1, 2]    # b_1 = b_2 = 1
  edges: [[1, 2], [1, 3], [3, 5], [5, 7], [7, 9], [2, 4], [4, 6], [6, 8], [8, 10]]

# Obstacles [x, y] (m), infinite vertical cylinders (eq. 9 uses the horizontal distance): Table 3, scenario 1.
obstacles:
  - [25, 11]
  - [55, -6]
