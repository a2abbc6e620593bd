# How many invalid messages a node dropped from one sender for one reason (ros/validation.py).

uint8 KIND_OTHER=0
uint8 KIND_RUN_ID=1        # another run's message (a replayed bag, a foreign swarm)
uint8 KIND_CONFIG=2        # a configuration that is not the run's
uint8 KIND_STAMP=3         # stamped at no tick of this run
uint8 KIND_UAV_ID=4        # a plan on another UAV's topic
uint8 KIND_SHAPE=5         # the wrong number of states or inputs
uint8 KIND_DT=6            # another sampling period
uint8 KIND_NOT_FINITE=7    # NaN or inf
uint8 KIND_STATUS=8        # an unknown plan status
uint8 KIND_LEADER_TICK=9   # a leader estimate from after the plan's tick
uint8 KIND_SLACK=10        # a negative slack
uint8 KIND_TICK=11         # a tick outside the receiver's window
uint8 KIND_DUPLICATE=12    # a second message for the same (topic, tick)
uint8 KIND_TYPE=13         # bytes that are not of the topic's type
uint8 KIND_COMMAND=14      # a command to the swarm that may not be applied (a path outside the height band, ...)

string sender              # the topic it came on
uint8 kind
uint32 count
