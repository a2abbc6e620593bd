# A command the leader node took (or refused) from the command topics, on /swarm/commands: the tick it
# applies at for every node, so all of them change their formation and obstacles at the same tick.
std_msgs/Header header           # stamp = the time it was taken
uint64 run_id
uint32 sequence                  # 1, 2, ... over the run's accepted commands (0: a refused one)
uint32 tick                      # applied from this tick
string kind                      # path | stop | resume | formation | obstacles
string detail                    # what it commands, or why it was refused
bool refused
Formation formation              # kind formation
Obstacle[] obstacles             # kind obstacles
