"""Topic names of a uav_dmpc run (ROS naming conventions: lower case, namespaced by UAV)."""

STATUS = '/swarm/status'
METRICS = '/swarm/metrics'
MARKERS = '/swarm/markers'
CONFIG = '/swarm/config'


def trajectory(uav_id):
    """/uav{i}/predicted_trajectory; uav 0 is the tracked UAV (the leader)."""
    return f'/uav{int(uav_id)}/predicted_trajectory'
