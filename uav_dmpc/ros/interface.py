"""The ROS interface of a uav_dmpc run, written once: every topic's name, message type and QoS.

The nodes, the recorder (and so the bag's metadata), replay, `topic echo`, bringup and the
tests all take their topics from here; ``conversions`` turns their messages into core
objects and back. Names follow the ROS conventions (lower case, one namespace per UAV) and
are relative: they resolve in the run's namespace (bringup --namespace NS gives /NS/swarm/...;
the default namespace / gives the names below).

| topic                         | type                                  | QoS                          |
| ----------------------------- | ------------------------------------- | ---------------------------- |
| /uav{i}/predicted_trajectory  | uav_dmpc_msgs/msg/PredictedTrajectory | reliable, volatile, depth 100 |
| /swarm/metrics                | uav_dmpc_msgs/msg/SwarmMetrics        | reliable, volatile, depth 100 |
| /swarm/markers                | visualization_msgs/msg/MarkerArray    | reliable, volatile, depth 100 |
| /swarm/status                 | uav_dmpc_msgs/msg/AgentStatus         | reliable, transient local, 20 |
| /swarm/config                 | std_msgs/msg/String                   | reliable, transient local, 1  |
| /swarm/exits                  | uav_dmpc_msgs/msg/AgentStatus         | reliable, volatile, depth 20  |
| /uav{i}/odom                  | nav_msgs/msg/Odometry                 | reliable, volatile, depth 100 |
| /uav{i}/cmd_accel (i >= 1)    | geometry_msgs/msg/AccelStamped        | reliable, volatile, depth 100 |
| /uav{i}/ground_truth          | nav_msgs/msg/Odometry                 | reliable, volatile, depth 100 |
| /swarm/path (command)         | nav_msgs/msg/Path                     | reliable, volatile, depth 10  |
| /swarm/formation (command)    | uav_dmpc_msgs/msg/Formation           | reliable, volatile, depth 10  |
| /swarm/obstacles (command)    | uav_dmpc_msgs/msg/ObstacleArray       | reliable, volatile, depth 10  |
| /swarm/commands               | uav_dmpc_msgs/msg/SwarmCommand        | reliable, transient local, 1000 |
| /swarm/stop, /swarm/resume    | std_srvs/srv/Trigger (services)       |                               |

The vehicle topics follow ROS' vehicle stacks: whatever is the vehicle (the built-in world
node, a simulator, a driver) publishes its odometry; the agent publishes its u*(0|k) as an
acceleration command; the built-in world also publishes each vehicle's true state.
Frames per REP 103/105/147: ENU, header.frame_id ``world``, child_frame_id ``uav{i}/base_link``.
"""
from __future__ import annotations

import functools
import importlib
import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from rosbags.interfaces import Qos as BagQos

from ..core.errors import InputError
from ..storage.bag import offered_qos

if TYPE_CHECKING:   # rclpy is loaded by the nodes that ask for a profile, never by the offline tools
    from rclpy.qos import QoSProfile


@dataclass(frozen=True)
class TopicQos:
    """A reliable QoS: its history depth and whether it is latched (transient local)."""

    depth: int
    latched: bool

    def profile(self) -> QoSProfile:
        """The rclpy profile, for publishers and subscriptions."""
        return _profile(self.depth, self.latched)

    def offered(self) -> BagQos:
        """The same QoS as rosbag2 records it for a connection."""
        return offered_qos(self.depth, self.latched)


@functools.lru_cache(maxsize=None)
def _profile(depth: int, latched: bool) -> QoSProfile:
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)


# Per-tick plans and metrics: nothing may be lost (a --rate max run must equal the simulator's).
TICK_QOS = TopicQos(depth=100, latched=False)
# The recorder's queue per topic, shared by all of a topic's publishers: a flood from a foreign one
# (80 a second in the hostile-publisher test) must not push the run's own plans out while it lags
RECORDER_DEPTH = 2000
# /swarm/status: latched, so a subscriber that matches late (the leader waiting for READY, a
# recorder) still gets each node's latest states instead of missing a one-off transition.
STATUS_QOS = TopicQos(depth=20, latched=True)
# /swarm/config: latched, one message, so a late subscriber still gets what is flown.
CONFIG_QOS = TopicQos(depth=1, latched=True)
# /swarm/exits: a supervisor's news that a node's process ended (STATE_ERROR, the node's name and
# UAV): volatile, news of the moment; a node that missed it waits out the silence limit instead.
EXITS_QOS = TopicQos(depth=20, latched=False)


@dataclass(frozen=True)
class Topic:
    name: str
    type_name: str     # 'package/msg/Name'
    qos: TopicQos
    per_tick: bool     # one message per tick 0..K (a finished run holds K+1 of them)

    @property
    def msg_class(self) -> Any:
        return message_class(self.type_name)

    def profile(self) -> QoSProfile:
        return self.qos.profile()

    def reader_profile(self, depth: int) -> QoSProfile:
        """The topic's profile with a deeper reader queue: a reader of every node's status must not lose one."""
        return _profile(max(depth, self.qos.depth), self.qos.latched)


TRAJECTORY_TYPE = 'uav_dmpc_msgs/msg/PredictedTrajectory'
METRICS_TYPE = 'uav_dmpc_msgs/msg/SwarmMetrics'
STATUS_TYPE = 'uav_dmpc_msgs/msg/AgentStatus'
MARKERS_TYPE = 'visualization_msgs/msg/MarkerArray'
CONFIG_TYPE = 'std_msgs/msg/String'
ODOMETRY_TYPE = 'nav_msgs/msg/Odometry'
COMMAND_TYPE = 'geometry_msgs/msg/AccelStamped'

STATUS = Topic('swarm/status', STATUS_TYPE, STATUS_QOS, per_tick=False)
METRICS = Topic('swarm/metrics', METRICS_TYPE, TICK_QOS, per_tick=True)
MARKERS = Topic('swarm/markers', MARKERS_TYPE, TICK_QOS, per_tick=True)
CONFIG = Topic('swarm/config', CONFIG_TYPE, CONFIG_QOS, per_tick=False)
EXITS = Topic('swarm/exits', STATUS_TYPE, EXITS_QOS, per_tick=False)
SWARM_TOPICS = (METRICS, MARKERS, STATUS, CONFIG, EXITS)
# published by whoever is up (each node its status, a supervisor the exits): nothing to wait for before tick 0
UNAWAITED = (STATUS, EXITS)

# Commands to a flying swarm (core.mission), taken by the leader node: a nav_msgs/Path for UAV 0 (a
# reliable publisher, latched or not: the subscription is volatile), and two std_srvs/Trigger
# services. Not recorded and not replayed: a bag's commands must not command a live swarm.
PATH_TYPE = 'nav_msgs/msg/Path'
COMMAND_QOS = TopicQos(depth=10, latched=False)
PATH = Topic('swarm/path', PATH_TYPE, COMMAND_QOS, per_tick=False)
STOP_SERVICE = 'swarm/stop'
RESUME_SERVICE = 'swarm/resume'
# the tracking UAVs' commands (core.scene): a uav_dmpc_msgs/Formation, and the whole obstacle set
FORMATION = Topic('swarm/formation', 'uav_dmpc_msgs/msg/Formation', COMMAND_QOS, per_tick=False)
OBSTACLES = Topic('swarm/obstacles', 'uav_dmpc_msgs/msg/ObstacleArray', COMMAND_QOS, per_tick=False)
# every command the leader node took, with the tick it applies at for all nodes (or refused, with why):
# latched and deep, so a node that starts late (respawned) still gets the run's commands in order
SWARM_COMMANDS = Topic('swarm/commands', 'uav_dmpc_msgs/msg/SwarmCommand', TopicQos(depth=1000, latched=True),
                       per_tick=False)


def trajectory(uav_id: int) -> Topic:
    """uav{i}/predicted_trajectory; uav 0 is the tracked UAV (the leader)."""
    return Topic(f'uav{int(uav_id)}/predicted_trajectory', TRAJECTORY_TYPE, TICK_QOS, per_tick=True)


def odometry(uav_id: int) -> Topic:
    """uav{i}/odom: the vehicle's state as it reports it (the agent's x_i(k))."""
    return Topic(f'uav{int(uav_id)}/odom', ODOMETRY_TYPE, TICK_QOS, per_tick=False)


def command(uav_id: int) -> Topic:
    """uav{i}/cmd_accel: u*(0|k), the acceleration the vehicle is to fly until the next tick."""
    return Topic(f'uav{int(uav_id)}/cmd_accel', COMMAND_TYPE, TICK_QOS, per_tick=False)


def ground_truth(uav_id: int) -> Topic:
    """uav{i}/ground_truth: the vehicle's true state (the built-in world only); the metrics score it."""
    return Topic(f'uav{int(uav_id)}/ground_truth', ODOMETRY_TYPE, TICK_QOS, per_tick=False)


def vehicle_topics(uav_ids: Iterable[int]) -> list[Topic]:
    """The vehicle topics: odometry and truth of UAVs 0 and ``uav_ids``, commands of ``uav_ids``.

    The tracked UAV 0 takes no command from the swarm: the built-in world flies it on the
    leader's reference, an external one flies itself.
    """
    ids = tuple(uav_ids)
    return [*(odometry(i) for i in (0, *ids)), *(command(i) for i in ids), *(ground_truth(i) for i in (0, *ids))]


def run_topics(uav_ids: Iterable[int]) -> list[Topic]:
    """Every topic of a run of the tracking UAVs ``uav_ids`` (the leader's trajectory first)."""
    ids = tuple(uav_ids)
    return [trajectory(0), *(trajectory(i) for i in ids), *SWARM_TOPICS, *vehicle_topics(ids)]


_UAV_TOPIC = re.compile(r'^uav(\d+)/(predicted_trajectory|odom|cmd_accel|ground_truth)$')


@dataclass(frozen=True)
class RunNodes:
    """Who takes and who gives each topic of a run, by node name: what READY waits for.

    A node is READY once every endpoint it needs has matched the named nodes of its run (and as
    many of them), not a number of subscribers: a stray or hostile node on the topic counts for
    nothing. bringup says which observers it started; the rest follows from the configuration.
    """

    uav_ids: tuple[int, ...]
    neighbours: Mapping[int, tuple[int, ...]]   # N_i: whose plans agent i takes (the graph is undirected)
    world: bool                 # the built-in world flies the vehicles (else they fly themselves)
    world_reads_plans: bool     # the world flies x*(0|k) too (plant.model crazyflow)
    observers: tuple[str, ...] = ()        # nodes that take every awaited topic (the recorder, the live view)
    plan_observers: tuple[str, ...] = ()   # nodes that take the agents' plans only (bringup, to respawn one)

    def readers(self, topic: Topic) -> frozenset[str]:
        """The nodes of the run that subscribe to ``topic`` (the subscriptions a publisher waits for)."""
        match = _UAV_TOPIC.match(topic.name)
        if match is None:   # the swarm topics: /swarm/metrics and /swarm/markers, taken by the observers
            return frozenset(self.observers) if topic in (METRICS, MARKERS) else frozenset()
        uav, kind = int(match[1]), match[2]
        names = set(self.observers)
        if kind == 'predicted_trajectory':
            names.add('metrics')
            if uav == 0:
                names |= {f'uav{i}' for i in self.uav_ids} | ({'world'} if self.world else set())
            else:
                names |= {'leader', *self.plan_observers, *(f'uav{j}' for j in self.neighbours.get(uav, ()))}
                names |= {'world'} if self.world and self.world_reads_plans else set()
        elif kind == 'cmd_accel':
            names |= {'world'} if self.world else set()
        elif kind == 'odom':
            names |= {f'uav{uav}' if uav else 'leader'} if uav or not self.world else set()
        elif kind == 'ground_truth':
            names |= {'metrics'} if self.world else set()
        return frozenset(names)

    def writer(self, topic: Topic) -> str | None:
        """The node of the run that publishes ``topic`` (None: a vehicle of its own, whose name is not known)."""
        match = _UAV_TOPIC.match(topic.name)
        if match is None:
            return {METRICS.name: 'metrics', MARKERS.name: 'metrics', CONFIG.name: 'leader'}.get(topic.name)
        uav, kind = int(match[1]), match[2]
        if kind == 'predicted_trajectory':
            return f'uav{uav}' if uav else 'leader'
        if kind == 'cmd_accel':
            return f'uav{uav}'
        return 'world' if self.world else None


def is_topic(name: str, topic: Topic) -> bool:
    """Whether a full name (/NS/swarm/config, from a bag or the graph) is ``topic`` of some run."""
    return name == topic.name or name.endswith('/' + topic.name)


def qos_of(topic_name: str) -> TopicQos:
    """The QoS of a topic of a run by its full name (a per-tick QoS for topics that are not the run's)."""
    for t in SWARM_TOPICS:
        if is_topic(topic_name, t):
            return t.qos
    return TICK_QOS


def absolute(name: str, namespace: str = '/') -> str:
    """The full name of a relative interface name in ``namespace`` ('swarm/status' in /b: /b/swarm/status)."""
    return f'{namespace.rstrip("/")}/{name}'


NAMESPACE = re.compile(r'^(/[A-Za-z][A-Za-z0-9_]*)+$|^/$')


def check_namespace(namespace: str) -> str:
    """A ROS namespace (/ or /name[/name...]); InputError naming the rule otherwise."""
    ns = namespace if namespace.startswith('/') else '/' + namespace
    if not NAMESPACE.match(ns):
        raise InputError(f'--namespace {namespace!r} is not a ROS namespace (names of letters, digits and _, '
                         'each starting with a letter, separated by /)')
    return ns


def message_class(type_name: str) -> Any:
    """'uav_dmpc_msgs/msg/SwarmMetrics' -> the rclpy message class; InputError if there is none."""
    try:
        package, kind, name = type_name.split('/')
        return getattr(importlib.import_module(f'{package}.{kind}'), name)
    except (ValueError, ImportError, AttributeError):
        raise InputError(f'no message type {type_name!r} is installed') from None
