"""What every node of a run shares.

Parameters, configuration, the matching handshake before tick 0, life-cycle status, and
the main() wrapper.
"""
from __future__ import annotations

import faulthandler
import gc
import os
import sys
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, TypeVar

import rclpy
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.duration import Duration
from rclpy.exceptions import ParameterUninitializedException
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.publisher import Publisher
from rclpy.serialization import deserialize_message
from rclpy.subscription import Subscription
from rclpy.task import Future

from uav_dmpc_msgs.msg import AgentStatus, DropCount

from ..core.config import load_config
from ..core.errors import ConfigError, InputError, UavDmpcError
from ..core.liveness import Liveness
from ..core.mission import Command
from ..core.odometry import OdometryBuffer
from ..core.parameters import RANGES, SCHEMA, from_parameters
from ..core.scene import scene_problem
from ..storage.share import find_config
from . import interface
from .cdr import CdrError, OdometryFields, TrajectoryFields, read_odometry, read_trajectory
from .conversions import header, odometry_to_state, stamp_ns, swarm_msg_to_command
from .environment import apply_dds_environment, dump_stacks_on_signal, exit_with_supervisor
from .logs import NodeLog
from .validation import TICK_WINDOW, DropKind, Drops, Problem, plan_bytes_problem, plan_problem, run_problem

RATES = ('realtime', 'max')
_Read = TypeVar('_Read')     # what a subscribe_read reader makes of a message's bytes
VEHICLES = ('world', 'external')
_PARAM_TYPES = {'float': Parameter.Type.DOUBLE, 'int': Parameter.Type.INTEGER, 'str': Parameter.Type.STRING,
                'bool': Parameter.Type.BOOL,
                'float[]': Parameter.Type.DOUBLE_ARRAY, 'int[]': Parameter.Type.INTEGER_ARRAY}


@dataclass(frozen=True)
class RunCounts:
    """What a node counted over its run, sent typed in its DONE status (AgentStatus)."""

    fallbacks: int = 0
    late_plans: int = 0
    stale_ticks: int = 0
    held_ticks: int = 0
    coasted_ticks: int = 0
    injected_drops: int = 0
    span_seconds: float = 0.0     # the leader's tick span
    lost: Mapping[int, int] = field(default_factory=dict)   # uav -> the tick it was lost at (still lost)


class SwarmNode(Node):
    """A node of a run: the swarm configuration from its parameters (or a ``config_file``)."""

    FLIES_A_VEHICLE = False   # the agents and the leader: x(k) comes from their vehicle's odometry

    def __init__(self, name: str, uav_id: int = 0) -> None:
        super().__init__(name)   # renamed by -r __node:=..., or named uav{i} in an agent group
        self.log = NodeLog(self.get_logger())   # its log lines, without rclpy's ~0.2-0.4 ms look for the caller
        self._topic_names: dict[str, str] = {}
        self._declare('config_file', '', 'a YAML configuration to read instead of the swarm parameters')
        self._declare('uav_id', uav_id, 'this UAV (0 = the tracked UAV)')
        self._declare('rate', 'realtime',
                      "'realtime' (one tick per dt of wall time) or 'max' (as fast as the slowest agent)")
        self._declare('vehicles', 'world', "'world': the built-in world node flies the vehicles, in lockstep with "
                      "the ticks; 'external': they fly themselves and report odometry at their own rate")
        self._declare('run_id', 0, "the run's identity: messages of any other run id are dropped (bringup draws one)")
        self._declare('observers', '', "the run's nodes, comma-separated, that take every topic (recorder, "
                      'foxglove): READY waits for them by name')
        self._declare('plan_observers', '', "the run's nodes, comma-separated, that take the plans only "
                      '(bringup, to respawn an agent)')
        for name, (kind, description) in SCHEMA.items():
            self.declare_parameter(name, _PARAM_TYPES[kind], ParameterDescriptor(
                description=description, additional_constraints=RANGES.get(name, '')))
        path = self.get_parameter('config_file').value
        if path:
            self.cfg = load_config(find_config(path))
        else:
            values: dict[str, Any] = {}
            for name in SCHEMA:
                try:
                    values[name] = self.get_parameter(name).value
                except ParameterUninitializedException:
                    pass
            self.cfg = from_parameters(values, f'ROS parameters of {self.get_fully_qualified_name()}')
        self.uav_id = int(self.get_parameter('uav_id').value)
        self.rate = self.get_parameter('rate').value
        if self.rate not in RATES:
            raise ConfigError('parameter rate', 'rate', f'must be one of {RATES}, got {self.rate!r}')
        self.vehicles = self.get_parameter('vehicles').value
        if self.vehicles not in VEHICLES:
            raise ConfigError('parameter vehicles', 'vehicles', f'must be one of {VEHICLES}, got {self.vehicles!r}')
        self.run_id = int(self.get_parameter('run_id').value)
        if not 0 <= self.run_id < 2 ** 63:
            raise ConfigError('parameter run_id', 'run_id', f'must be in [0, 2**63), got {self.run_id}')
        world = self.vehicles == 'world'
        self.run_nodes = interface.RunNodes(
            self.cfg.ids, {i: self.cfg.graph.neighbours(i) for i in self.cfg.ids}, world,
            world and self.cfg.plant.model == 'crazyflow', _names(self.get_parameter('observers').value),
            _names(self.get_parameter('plan_observers').value))
        self._status_pub = self.publisher(interface.STATUS)
        self.state = AgentStatus.STATE_STARTING
        self.last_tick = 0
        self._expected: list[tuple[Publisher | Subscription, interface.Topic]] = []   # must match before READY
        self.waiting_for = ''   # what the first unmatched endpoint waits for
        self.finished = False
        self._unflushed: list[Publisher] = []   # what finish() published last, flushed after spinning
        self.exit_code: int | None = None       # set by crash(): the process ends with it, now
        self.ended: Callable[[], None] = lambda: None   # after finish() or crash(): run_nodes looks whether to stop
        self.drops = Drops()
        self.odometry = OdometryBuffer(self.cfg.odometry_max_age)   # its vehicle's reports, if it flies one

    def publisher(self, topic: interface.Topic) -> Publisher:
        """A publisher of ``topic`` with the interface's type and QoS."""
        return self.create_publisher(topic.msg_class, topic.name, topic.profile())

    def subscribe(self, topic: interface.Topic, callback: Callable[[Any], None], raw: bool = False,
                  depth: int | None = None) -> Subscription:
        """A subscription to ``topic`` with the interface's type and QoS (``raw``: the serialized bytes).

        ``depth``: a deeper queue than the topic's (its publishers' QoS is unchanged).
        """
        profile = topic.profile() if depth is None else topic.reader_profile(depth)
        return self.create_subscription(topic.msg_class, topic.name, callback, profile, raw=raw)

    def topic_name(self, name: str) -> str:
        """``name`` resolved in this node's namespace, kept: a callback that names its sender asks for it often."""
        full = self._topic_names.get(name)
        if full is None:
            full = self._topic_names[name] = self.resolve_topic_name(name)
        return full

    def subscribe_plans(self, uav_id: int, callback: Callable[[TrajectoryFields], None]) -> Subscription:
        """UAV ``uav_id``'s plans, read from their bytes (ros.cdr) for ``callback``; each is then checked by plan_ok.

        rclpy's message builds a Python object per point (about 4x the cost). Bytes longer than any plan
        of the run, or that are no plan at all, are dropped and counted before they are read.
        """
        topic = interface.trajectory(uav_id)
        sender = self.resolve_topic_name(topic.name)

        def on_bytes(data: bytes) -> None:
            msg = self.read_plan(sender, data)
            if msg is not None:
                callback(msg)
        return self.subscribe(topic, on_bytes, raw=True)

    def subscribe_odometry(self, topic: interface.Topic, callback: Callable[[OdometryFields], None]) -> Subscription:
        """An Odometry topic read from its bytes (ros.cdr.read_odometry) for ``callback``.

        rclpy's message builds an object per field and both covariances (bench/tick_breakdown.py, odometry in).
        """
        return self.subscribe_read(topic, read_odometry, callback)

    def subscribe_read(self, topic: interface.Topic, read: Callable[[bytes], _Read],
                       callback: Callable[[_Read], None]) -> Subscription:
        """``topic`` read from its bytes by ``read`` (ros.cdr) for ``callback``; bytes it refuses: dropped as type."""
        sender = self.resolve_topic_name(topic.name)

        def on_bytes(data: bytes) -> None:
            msg = self.read_bytes(sender, topic.type_name, read, data)
            if msg is not None:
                callback(msg)
        return self.subscribe(topic, on_bytes, raw=True)

    def read_bytes(self, sender: str, type_name: str, read: Callable[[bytes], _Read], data: bytes) -> _Read | None:
        """What ``read`` (ros.cdr) makes of a raw message from ``sender``, or None: not a ``type_name`` (dropped)."""
        try:
            return read(data)
        except CdrError as exc:
            self.drop(sender, Problem(DropKind.TYPE, f'not a {type_name} ({exc})'))
            return None

    def read_plan(self, sender: str, data: bytes) -> TrajectoryFields | None:
        """The plan in a raw message from ``sender``, or None (dropped, counted): too long for this run, or no plan."""
        problem = plan_bytes_problem(len(data), self.cfg)
        if problem is not None:
            self.drop(sender, problem)
            return None
        return self.read_bytes(sender, 'PredictedTrajectory', lambda b: read_trajectory(b, len(b)), data)

    def ticks_around(self, tick: int) -> tuple[int, int]:
        """The ticks a node expecting ``tick`` takes: TICK_WINDOW either side, within the run."""
        return max(0, tick - TICK_WINDOW), min(self.cfg.ticks, tick + TICK_WINDOW)

    def plan_ok(self, msg: Any, uav_id: int, ticks: tuple[int, int], duplicate: bool = False) -> bool:
        """Whether a plan on UAV ``uav_id``'s topic, with a tick in ``ticks``, may be used.

        Anything else is dropped and counted (ros.validation): a foreign or broken publisher
        can make a node drop messages, never crash it or reach the core.
        """
        problem = plan_problem(msg, self.cfg, uav_id, ticks, self.run_id) or (
            Problem(DropKind.DUPLICATE, 'duplicate of a plan already taken') if duplicate else None)
        if problem is None:
            return True
        self.drop(self.resolve_topic_name(interface.trajectory(uav_id).name), problem)
        return False

    def decode(self, topic: str, cls: Any, data: bytes) -> Any | None:
        """The message a raw subscription received, or None (dropped, counted) if its bytes are not a ``cls``."""
        try:
            return deserialize_message(data, cls)
        except Exception as exc:   # noqa: BLE001 - bytes that are not of the topic's type at all
            self.drop(topic, Problem(DropKind.TYPE, f'not a {cls.__name__} ({exc})'))
            return None

    def first_of_run(self, topic: str, uav_id: int, msg: Any, taken: set[tuple[str, int]]) -> bool:
        """Whether a plan is valid at any tick of the run and the first of its (topic, tick), noted in ``taken``.

        For the nodes that follow no tick (the recorder, the live view): the whole run is their window.
        """
        key = (topic, int(msg.tick))
        if not self.plan_ok(msg, uav_id, (0, self.cfg.ticks), duplicate=key in taken):
            return False
        taken.add(key)
        return True

    def of_this_run(self, msg: Any, sender: str) -> bool:
        """Whether a status or metrics message is this run's; another run's is dropped and counted."""
        problem = run_problem(msg, self.run_id)
        if problem:
            self.drop(sender, problem)
        return problem is None

    def follow_commands(self, then: Callable[[Command, str], None],
                        refused: Callable[[Any], None] | None = None) -> None:
        """The leader's /swarm/commands: each command taken once, in order, counted; ``then(command, detail)``."""
        topic = self.resolve_topic_name(interface.SWARM_COMMANDS.name)
        self.commands_heard_count = 0
        seen: set[int] = set()

        def on_command(msg: Any) -> None:
            if not self.of_this_run(msg, topic):
                return
            if msg.refused:
                if refused is not None:
                    refused(msg)
                return
            if int(msg.sequence) in seen:
                return
            command = swarm_msg_to_command(msg)
            problem = scene_problem(command, self.cfg.ids)
            if problem is not None:     # the leader node checked it: this one is not the leader node's
                self.drop(topic, Problem(DropKind.COMMAND, problem))
                return
            seen.add(int(msg.sequence))
            self.commands_heard_count = len(seen)
            then(command, str(msg.detail))
        self.subscribe(interface.SWARM_COMMANDS, on_command)

    def watch_exits(self, liveness: Liveness, then: Callable[[], None]) -> None:
        """A supervisor's news that a UAV's process ended (/swarm/exits) into ``liveness``; ``then`` looks again."""
        topic = self.resolve_topic_name(interface.EXITS.name)

        def on_exit_news(msg: AgentStatus) -> None:
            if not self.of_this_run(msg, topic) or msg.state != AgentStatus.STATE_ERROR:
                return
            if liveness.died(int(msg.uav_id), msg.message):
                self.log.info(f'{msg.node_name}: {msg.message} (its supervisor)')
                then()

        self.subscribe(interface.EXITS, on_exit_news)

    def drop(self, sender: str, problem: Problem) -> None:
        self.drops.add(sender, problem.kind)
        self.log.warning(f'dropped a message on {sender}: {problem.reason} ({self.drops.total} so far)',
                         every=2.0)

    def _declare(self, name: str, default: Any, description: str, read_only: bool = False) -> None:
        self.declare_parameter(name, default, ParameterDescriptor(description=description, read_only=read_only))

    def declare_facts(self, facts: dict[str, tuple[Any, str]]) -> None:
        """Read-only parameters that show what this node flies (e.g. ros2 param get /uav3 neighbours)."""
        for name, (value, description) in facts.items():
            self._declare(name, value, description, read_only=True)

    def on_exit(self) -> None:
        """Called once before DDS shuts down, however the node ends: write what it owes to disk."""

    def expect(self, entity: Publisher | Subscription, topic: interface.Topic) -> None:
        """``entity``, of ``topic``, must match its peers of this run, by name (interface.RunNodes), before READY."""
        self._expected.append((entity, topic))

    def matched(self) -> bool:
        """Every expected endpoint matched the named nodes of this run it needs (and at least as many peers).

        A publisher waits for the run's subscribers of its topic, a subscription for its publisher
        (any one, for a vehicle of its own). Names come from the graph, the count of matched peers
        from DDS: a name alone may be seen a moment before its endpoint is matched.
        """
        still: list[tuple[Publisher | Subscription, interface.Topic]] = []
        for entity, topic in self._expected:
            if isinstance(entity, Publisher):
                need = self.run_nodes.readers(topic)
                have = entity.get_subscription_count()
                if have < len(need) or not need <= self._peers(self.get_subscriptions_info_by_topic, topic):
                    still.append((entity, topic))
            else:
                writer = self.run_nodes.writer(topic)
                if entity.get_publisher_count() < 1 or (
                        writer is not None and writer not in self._peers(self.get_publishers_info_by_topic, topic)):
                    still.append((entity, topic))
        self._expected = still   # matched stays matched until tick 0: a peer lost later is the liveness' business
        self.waiting_for = self._waiting_text(still[0]) if still else ''
        return not still

    def _waiting_text(self, item: tuple[Publisher | Subscription, interface.Topic]) -> str:
        """What an unmatched endpoint waits for, as STARTING says it (bringup names it when start-up times out)."""
        entity, topic = item
        if isinstance(entity, Publisher):
            missing = sorted(self.run_nodes.readers(topic) - self._peers(self.get_subscriptions_info_by_topic, topic))
            return f'waits for {", ".join(missing) or "a match"} to take {topic.name}'
        return f'waits for {self.run_nodes.writer(topic) or "a publisher"} on {topic.name}'

    def _peers(self, info: Callable[[str], list[Any]], topic: interface.Topic) -> set[str]:
        namespace = self.get_namespace()
        return {e.node_name for e in info(self.resolve_topic_name(topic.name)) if e.node_namespace == namespace}

    def ready(self) -> bool:
        """Whether this node can fly tick 0: everything it needs has matched.

        A node that flies an external vehicle also waits for its first odometry: before that it has no state.
        With use_sim_time it waits for the first /clock: before that its time is 0.
        """
        external = self.FLIES_A_VEHICLE and self.vehicles == 'external'
        return self.matched() and (not external or bool(self.odometry)) and self.now_ns() > 0

    def now_ns(self) -> int:
        """The node's clock (ns): ROS time from /clock with use_sim_time, else the system clock."""
        return int(self.get_clock().now().nanoseconds)

    def take_odometry(self, uav_id: int, msg: Any) -> bool:
        """Add UAV ``uav_id``'s odometry report to ``odometry``; one that is not finite is dropped and counted."""
        try:
            self.odometry.add(stamp_ns(msg.header.stamp), odometry_to_state(msg))
        except ValueError as exc:
            self.drop(self.resolve_topic_name(interface.odometry(uav_id).name), Problem(DropKind.NOT_FINITE, str(exc)))
            return False
        return True

    def publish_status(self, state: int | None = None, message: str = '', counts: RunCounts | None = None) -> None:
        """AgentStatus: the state, a line for people, and (in DONE) the run's counts and drops, typed."""
        if state is not None:
            self.state = state
        msg = AgentStatus(header=header(self.last_tick, self.cfg.dt), run_id=self.run_id, node_name=self.get_name(),
                          uav_id=self.uav_id, state=self.state, tick=self.last_tick, message=message)
        if counts is not None:
            msg.fallbacks, msg.late_plans = counts.fallbacks, counts.late_plans
            msg.stale_ticks, msg.held_ticks = counts.stale_ticks, counts.held_ticks
            msg.coasted_ticks, msg.injected_drops = counts.coasted_ticks, counts.injected_drops
            msg.span_seconds = float(counts.span_seconds)
            lost = sorted(counts.lost.items())
            msg.lost, msg.lost_since = [int(i) for i, _ in lost], [int(k) for _, k in lost]
            msg.drops = [DropCount(sender=sender, kind=int(kind), count=n) for sender, kind, n in self.drops.items()]
        msg.header.stamp = self.get_clock().now().to_msg()
        self._status_pub.publish(msg)

    def running(self) -> None:
        """Say RUNNING once the node flies (its first tick): the heartbeat's STARTING / READY then stops."""
        if self.state != AgentStatus.STATE_RUNNING:
            self.publish_status(AgentStatus.STATE_RUNNING)

    def start_heartbeat(self, period: float = 0.1) -> None:
        """Publish STARTING / READY every ``period`` until the node runs (the leader waits on READY)."""
        def beat() -> None:
            if self.state == AgentStatus.STATE_STARTING and self.ready():
                self.state = AgentStatus.STATE_READY
            if self.state in (AgentStatus.STATE_STARTING, AgentStatus.STATE_READY):
                self.publish_status(message=self.waiting_for if self.state == AgentStatus.STATE_STARTING else '')
        self.create_timer(period, beat)

    def finish(self, message: str, publishers: Sequence[Publisher], counts: RunCounts | None = None) -> None:
        """Report DONE (with the messages dropped) and stop; the last messages are flushed once spinning ends.

        Not here: nodes sharing an executor (an agent group) would each block the others for an
        acknowledgement round-trip (~0.1 s), and 25 of them long enough to be taken for lost.
        """
        report = '; '.join(filter(None, (message, self.drops.summary())))
        self.log.info(f'done: {report}')    # the log holds the summary too, for a reader
        self.publish_status(AgentStatus.STATE_DONE, report, counts or RunCounts())
        self._unflushed = [*publishers, self._status_pub]
        self.finished = True
        self.ended()

    def crash(self, code: int, message: str, published: Sequence[Publisher] = ()) -> None:
        """End this node's process at once with exit code ``code``, publishing nothing more (testing).

        What it had published (``published``) is delivered first: the injected crash is a node that
        dies at this tick, its earlier ticks sent (the metrics lost a crashed agent two ticks early
        when the process ended before its last two plans left). SIGKILL tests the harder crash.
        Not an exception: an executor logs one raised in a callback as a fatal error with its
        traceback, which would bury ``message`` in the log bringup shows.
        """
        self.log.error(message)
        self._unflushed = list(published)
        self.exit_code = code
        self.finished = True
        self.ended()

    def flush_finished(self) -> None:
        """Wait until every subscriber has what ``finish`` published last (called after spinning)."""
        self.flush(self._unflushed)
        self._unflushed = []

    def flush(self, publishers: Iterable[Publisher], timeout: float = 1.0) -> None:
        """Wait until every reliable subscriber acknowledged what was published."""
        for pub in publishers:
            pub.wait_for_all_acked(Duration(seconds=timeout))


SHUTDOWN_WATCHDOG = 8.0   # s; Fast DDS can deadlock destroying a participant while peers leave


def shutdown_rclpy(node: Node | Sequence[Node] | None, executor: Executor | None = None) -> None:
    """Destroy ``node`` (or nodes) and shut rclpy down; if DDS hangs in there, exit the process (code 1).

    faulthandler's watchdog runs in C, so it fires even while the hung call holds the GIL.
    Everything the node owes (published data, bag, CSVs) is flushed before this is called.
    """
    with open(os.devnull, 'w') as null:
        faulthandler.dump_traceback_later(SHUTDOWN_WATCHDOG, exit=True, file=null)
        try:
            if executor is not None:
                executor.shutdown(timeout_sec=1.0)
            for each in ([] if node is None else [node] if isinstance(node, Node) else node):
                each.destroy_node()
            if rclpy.ok():
                rclpy.try_shutdown()
        finally:
            faulthandler.cancel_dump_traceback_later()


def preload() -> None:
    """Load the type support of every message and service a node uses: what a node forked after this need not repeat.

    For the fork server (launch.forkserver): rclpy loads a type's C support on its first publisher,
    subscription or service, about 1-2 ms a type, in every process.
    """
    from rcl_interfaces import srv as parameter_services
    from std_srvs.srv import Trigger
    from type_description_interfaces.srv import GetTypeDescription
    topics = (*interface.run_topics([1]), interface.PATH, interface.FORMATION, interface.OBSTACLES,
              interface.SWARM_COMMANDS)
    services = (Trigger, GetTypeDescription, parameter_services.DescribeParameters,
                parameter_services.GetParameters, parameter_services.GetParameterTypes,
                parameter_services.ListParameters, parameter_services.SetParameters,
                parameter_services.SetParametersAtomically)   # the ones every rclpy node serves
    for kind in (*(t.msg_class for t in topics), *services):
        kind.__class__.__import_type_support__()


EXECUTORS = ('events', 'single')
EXECUTOR_VARIABLE = 'UAV_DMPC_EXECUTOR'


def make_executor() -> Executor:
    """The executor of a uav_dmpc process: rclpy's EventsExecutor unless UAV_DMPC_EXECUTOR=single.

    The SingleThreadedExecutor rebuilds its wait set in Python on every spin: with a node's
    subscriptions, timers and parameter services that is most of a tick's CPU, and an agent
    group's 25 nodes starve the machine (bench/distributed_run.py measures both). The
    EventsExecutor (C++, in rclpy.experimental since Jazzy) dispatches on DDS events instead.
    """
    kind = os.environ.get(EXECUTOR_VARIABLE, 'events')
    if kind not in EXECUTORS:
        raise ConfigError(f'environment {EXECUTOR_VARIABLE}', EXECUTOR_VARIABLE,
                          f'must be one of {", ".join(EXECUTORS)}, got {kind!r}')
    return EventsExecutor() if kind == 'events' else SingleThreadedExecutor()


def run_node(factory: Callable[[], SwarmNode], args: list[str] | None = None) -> int:
    """Rclpy's main() pattern: init, spin until the node finishes, shut down; errors as one line.

    Exit codes as the tools' (core.errors): 2 for bad parameters or configuration; a stop
    requested with Ctrl-C or SIGTERM is a normal end (0), as for any ROS node under a launcher.
    """
    return run_nodes([factory], args, getattr(factory, '__name__', 'node'))


def run_nodes(factories: Sequence[Callable[[], SwarmNode]], args: list[str] | None = None,
              label: str = 'node') -> int:
    """run_node for several nodes on one executor in this process (the composition of ROS 2).

    They spin until every one has finished; one that raises ends them all (they share a process).
    """
    apply_dds_environment()
    exit_with_supervisor()
    dump_stacks_on_signal()
    rclpy.init(args=args)
    nodes: list[SwarmNode] = []
    executor: Executor | None = None
    code = 0
    try:
        executor = make_executor()
        for factory in factories:
            nodes.append(factory())
            executor.add_node(nodes[-1])
        # what start-up made (modules, solvers, nodes) out of the collector's reach: its first full
        # collection scanned all of it, 17-70 ms in each process of a 100-UAV run, most of them at
        # about the same tick in real time; what the ticks make is still collected
        gc.freeze()
        ending = _Ending(nodes)
        while rclpy.ok() and not ending.over():
            ending.spin(executor)
        code = next((n.exit_code for n in nodes if n.exit_code is not None), 0)
    except UavDmpcError as exc:
        print(f'uav_dmpc {label}: error: {exc}', file=sys.stderr)
        code = exc.exit_code
    except (KeyboardInterrupt, ExternalShutdownException):
        code = 0
    except SystemExit as exc:
        code = exc.code if isinstance(exc.code, int) else 1
    except Exception:
        if rclpy.ok():
            raise
        # a stop (SIGINT/SIGTERM) shut the context down while a callback still ran: its publish
        # or take failed on the closed context, which is part of the stop, not a crash
        code = 0
    finally:
        for node in nodes:
            if rclpy.ok():
                node.flush_finished()
            node.on_exit()
        shutdown_rclpy(nodes, executor)
    return code


def group_argument(argv: Sequence[str], option: str, program: str, form: str) -> str:
    """A group process's own argument: the text after ``option``, before --ros-args; InputError if absent."""
    args = argv[:argv.index('--ros-args')] if '--ros-args' in argv else argv
    if option not in args or args.index(option) + 1 >= len(args):
        raise InputError(f'{program} needs {option} {form} before --ros-args')
    return args[args.index(option) + 1]


def run_group(program: str, read: Callable[[list[str]], tuple[Sequence[Callable[[], SwarmNode]], str]],
              args: list[str] | None = None) -> int:
    """main() of a group process (ros.agent_group, ros.node_group): run_nodes on what ``read`` makes of the arguments.

    ``read`` gives the nodes' factories and what they are (for the process's messages), or raises
    InputError, said in one line as the tools say it.
    """
    argv = list(sys.argv[1:] if args is None else args)
    try:
        factories, what = read(argv)
    except InputError as exc:
        print(f'uav_dmpc {program}: error: {exc}', file=sys.stderr)
        return exc.exit_code
    return run_nodes(factories, argv, f'{program} {what}')


class _Ending:
    """run_nodes' spin: the executor dispatches (in C++ for the EventsExecutor) until its nodes are done.

    One spin_once per callback came back to Python for every message, about a sixth of a busy
    process's CPU. Each turn waits on a future of its own, which a node's finish() or crash()
    completes once they are all done or one crashed: the executor adds a done callback to the
    future of every turn, and one future for the whole run would pile them up.
    """

    TURN = 0.05   # s: rclpy.ok() looked at as often as before (a stop also wakes the executor itself)

    def __init__(self, nodes: Sequence[SwarmNode]) -> None:
        self.nodes = nodes
        self.turn: Future = Future()
        for node in nodes:
            node.ended = self

    def over(self) -> bool:
        return all(n.finished for n in self.nodes) or any(n.exit_code is not None for n in self.nodes)

    def __call__(self) -> None:
        if self.over() and not self.turn.done():
            self.turn.set_result(None)

    def spin(self, executor: Executor) -> None:
        self.turn = Future()
        executor.spin_until_future_complete(self.turn, timeout_sec=self.TURN)


def _names(text: str) -> tuple[str, ...]:
    """Node names of a comma-separated parameter."""
    return tuple(n.strip() for n in str(text).split(',') if n.strip())
