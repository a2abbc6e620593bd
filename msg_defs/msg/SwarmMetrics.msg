# The swarm's cooperative capability at one tick (Section 4 of Drones 2025, 9, 366).

std_msgs/Header header     # stamp = the tick's time, frame_id = world
uint64 run_id             # the run's identity (bringup draws one per run; 0 = none): receivers drop other runs'
uint32 tick

float64 velocity_consistency       # E1,1, eq. (15)
float64 position_matching          # E1,2, eq. (17)
float64 communication_equilibrium  # E2, eq. (19)
float64 safety                     # E3, eq. (21)
float64 velocity_alignment_baseline  # eq. (23)
float64 position_matching_baseline   # eq. (24)
float64 min_inter_uav_distance     # m, over every pair of UAVs, the leader included
float64 min_obstacle_distance      # m, horizontal, tracking UAVs to obstacles (inf without obstacles)

uint32 num_uavs            # tracking UAVs whose tick-k state this value covers
uint32 num_uavs_expected   # tracking UAVs in the swarm (M)
