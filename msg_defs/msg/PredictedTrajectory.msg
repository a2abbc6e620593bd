# The optimal (or, for the leader, the reference) horizon of one UAV at one tick.
# Element l of positions/velocities is the predicted state x(l|k), l = 0..Np,
# so element 0 is the UAV's current state; accelerations are the Np inputs u(l|k).

uint8 STATUS_OK=0          # the local MPC converged; inputs are its optimum
uint8 STATUS_FALLBACK=1    # the solve failed; the shifted previous plan is flown (eq. 8)
uint8 STATUS_REFERENCE=2   # not an MPC solution: the tracked UAV's own motion

std_msgs/Header header     # stamp = the tick's time, frame_id = world
uint64 run_id             # the run's identity (bringup draws one per run; 0 = none): receivers drop other runs'
uint32 uav_id              # 0 = the tracked (leader) UAV
uint32 tick                # k
float64 dt                 # sampling period, s
geometry_msgs/Point[] positions       # m, Np+1 entries
geometry_msgs/Vector3[] velocities    # m/s, Np+1 entries
geometry_msgs/Vector3[] accelerations # m/s^2, Np entries

uint8 status
string solver_status       # the solver's own return status text
float64 solve_time         # s, wall time of this tick's solve
float64 cost               # J_i(k) of eq. (10) at the returned plan
uint32 iterations          # solver iterations of this tick
uint32 fallback_count      # ticks so far (this one included) flown on a fallback plan
uint32 command_count       # the tracked UAV's: live commands issued on /swarm/commands for ticks up to this one

# mpc.constraints: soft. The largest violation of the planned x(1..Np|k) of each state and safety
# constraint: the slack the local problem used to stay solvable (0 = inside them all).
float64 slack_speed        # m/s, beyond the speed band [V_min, V_max], eq. (14c)
float64 slack_height       # m, beyond the height band [Xi_min, Xi_max], eq. (14d)
float64 slack_inter_uav    # m, closer than d_c,saf to a neighbour's assumed position, eqs. (5), (14f)
float64 slack_obstacle     # m, closer than d_o,saf to an obstacle, eq. (9)

# Neighbour plans of tick k-1 that had not arrived by the deadline and were
# replaced by extrapolating the last plan received (eq. 8 applied again).
uint32[] late_neighbours
uint32 late_count          # such replacements so far, this tick included

# The relay scheme (mpc.scheme: relay, see uav_dmpc/core/scheme.py): the freshest state of the
# tracked UAV this UAV holds, passed on hop by hop to the UAVs that do not hear it (b_i = 0).
int64 leader_tick          # the tick of leader_state; -1 = none (always, under the paper's scheme)
float64[6] leader_state    # x_r(leader_tick) = [p (m), v (m/s)]

# estimation.disturbance (uav_dmpc/core/estimation.py): the unknown acceleration acting on the
# vehicle (wind), as this UAV estimates it; x(1..Np|k) is predicted with it (0 = none).
geometry_msgs/Vector3 disturbance_estimate   # m/s^2
