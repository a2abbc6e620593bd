# Life-cycle report of one node of a uav_dmpc run, on /swarm/status.

uint8 STATE_STARTING=0     # up, waiting for its peers to be discovered
uint8 STATE_READY=1        # every publisher and subscription it needs has matched
uint8 STATE_RUNNING=2      # ticking
uint8 STATE_DONE=3         # finished its last tick
uint8 STATE_ERROR=4        # stopped on an error (see message)

std_msgs/Header header
uint64 run_id             # the run's identity (bringup draws one per run; 0 = none): receivers drop other runs'
string node_name
uint32 uav_id              # 0 = leader; for the metrics and recorder nodes, 0 as well
uint8 state
uint32 tick                # last tick completed
string message

# What the node counted over its run (final in DONE): bringup, the summary and the benches read these
uint32 fallbacks           # an agent's ticks flown on its shifted previous plan
uint32 late_plans          # an agent's neighbour plans taken after the deadline (extrapolated, eq. 8)
uint32 stale_ticks         # an agent's ticks flown on stale odometry
uint32 held_ticks          # the world's vehicle-ticks flown on a held command
uint32 coasted_ticks       # an agent's ticks flown on its previous plan, unsolved (behind the clock)
uint32 injected_drops      # neighbour plans an agent threw away for --drop-rate (testing)
float64 span_seconds       # the leader's: from tick 0 to its last tick's publication, s
uint32[] lost              # the UAVs this node flies on without (still lost at its end)
uint32[] lost_since        # the tick each of them was lost at
DropCount[] drops          # the invalid messages it dropped, by sender and kind
