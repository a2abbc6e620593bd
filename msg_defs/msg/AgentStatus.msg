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
