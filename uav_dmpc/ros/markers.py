"""visualization_msgs/MarkerArray of the swarm for RViz / Foxglove: UAVs, horizons, obstacles."""
from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from geometry_msgs.msg import Point
from std_msgs.msg import ColorRGBA, Header
from visualization_msgs.msg import Marker, MarkerArray

from ..core.config import Safety
from ..core.plan import Plan

LEADER = ColorRGBA(r=0.9, g=0.2, b=0.1, a=1.0)
TRACKER = ColorRGBA(r=0.1, g=0.4, b=0.9, a=1.0)
HORIZON = ColorRGBA(r=0.1, g=0.7, b=0.3, a=0.8)
SAFE = ColorRGBA(r=0.8, g=0.1, b=0.1, a=0.5)
DETECT = ColorRGBA(r=0.9, g=0.7, b=0.1, a=0.2)


def swarm_markers(header: Header, plans: Mapping[int, Plan], obstacles: np.ndarray, safety: Safety,
                  height: float = 2.0, radii: np.ndarray | None = None, gone: int = 0) -> MarkerArray:
    """One marker array for a tick: ``plans`` maps uav_id -> core Plan (0 = leader).

    The obstacles' centres at the tick with their ``radii``; ``gone``: obstacle markers shown before, beyond
    these, are deleted.
    """
    out = MarkerArray()
    for uav, plan in sorted(plans.items()):
        x = plan.state
        body = Marker(header=header, ns='uavs', id=uav, type=Marker.SPHERE, action=Marker.ADD)
        body.pose.position = Point(x=float(x[0]), y=float(x[1]), z=float(x[2]))
        body.pose.orientation.w = 1.0
        body.scale.x = body.scale.y = body.scale.z = 0.8
        body.color = LEADER if uav == 0 else TRACKER
        out.markers.append(body)
        line = Marker(header=header, ns='horizons', id=uav, type=Marker.LINE_STRIP, action=Marker.ADD)
        line.pose.orientation.w = 1.0
        line.scale.x = 0.1
        line.color = HORIZON
        line.points = [Point(x=float(s[0]), y=float(s[1]), z=float(s[2])) for s in plan.states]
        out.markers.append(line)
    for h, (ox, oy) in enumerate(obstacles):
        r = 0.0 if radii is None else float(radii[h])
        for ns, radius, colour in (('obstacle_safety', safety.obstacle_distance + r, SAFE),
                                   ('obstacle_detection', safety.detection_range + r, DETECT)):
            m = Marker(header=header, ns=ns, id=h, type=Marker.CYLINDER, action=Marker.ADD)
            m.pose.position = Point(x=float(ox), y=float(oy), z=height)
            m.pose.orientation.w = 1.0
            m.scale.x = m.scale.y = 2.0 * radius
            m.scale.z = 2 * height
            m.color = colour
            out.markers.append(m)
    for h in range(len(obstacles), gone):      # a smaller obstacle set: the markers of those gone
        for ns in ('obstacle_safety', 'obstacle_detection'):
            out.markers.append(Marker(header=header, ns=ns, id=h, action=Marker.DELETE))
    return out
