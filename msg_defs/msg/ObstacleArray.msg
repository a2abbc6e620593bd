# The whole current obstacle set on /swarm/obstacles: it replaces the previous one from the next tick.
std_msgs/Header header           # frame_id = world (or empty)
Obstacle[] obstacles
