# A formation change on /swarm/formation, flown from the next tick (uav_dmpc/core/scene.py).
string shape                     # v | line | grid | circle (with spacing), or empty: ids and offsets below
float64 spacing                  # m
uint32[] ids                     # explicit: every tracking UAV once
geometry_msgs/Point[] offsets    # explicit: p_ir of each id, in the formation's frame (formation.frame)
bool reassign                    # give the slots out by a linear assignment that minimises the total travel
