"""The tracked UAV 0, and the tick clock of the run.

It flies at constant velocity and publishes its predicted horizon on /uav0/predicted_trajectory.

Tick 0 starts once every node of the run reported READY (all its publishers and
subscriptions matched), so no tick is lost to discovery. Real time: tick k at
t0 + k dt. --rate max: tick k+1 as soon as every agent's tick-k plan has arrived.
"""
from __future__ import annotations

import functools
import time
from dataclasses import replace
from typing import Any

import numpy as np

from uav_dmpc_msgs.msg import AgentStatus

from ..core.barrier import TickBarrier
from ..core.liveness import Liveness, silence_limit
from ..core.mission import Command, command_problem
from ..core.scene import scene_problem
from ..core.ticks import TickClock
from . import interface
from .conversions import command_to_swarm_msg, config_to_msg, msg_to_formation, msg_to_obstacles, plan_to_cdr
from .swarm_node import RunCounts, SwarmNode, run_node
from .validation import DropKind, Problem


class LeaderNode(SwarmNode):
    FLIES_A_VEHICLE = True

    def __init__(self) -> None:
        super().__init__('leader', 0)
        self._declare('expected_nodes', ['metrics'], 'nodes besides the agents that must be READY before tick 0')
        cfg = self.cfg
        external = self.vehicles == 'external'
        if external and cfg.commands:
            self.log.warning('the tracked UAV 0 flies itself (--vehicles external): the scripted commands '
                             'are ignored')
        self.leader = cfg.leader(external)
        self.subscribe(interface.PATH, self.on_path)
        self.subscribe(interface.FORMATION, self.on_formation)
        self.subscribe(interface.OBSTACLES, self.on_obstacles)
        # every command taken goes out with its tick; the plan of each tick says how many, so each node
        # waits for the commands of a tick before it flies it: all change their formation at one tick
        self.commands_pub = self.publisher(interface.SWARM_COMMANDS)
        self.sequence = 0
        from std_srvs.srv import Trigger
        self.create_service(Trigger, interface.STOP_SERVICE, functools.partial(self.on_trigger, 'stop'))
        self.create_service(Trigger, interface.RESUME_SERVICE, functools.partial(self.on_trigger, 'resume'))
        self.pub = self.publisher(interface.trajectory(0))
        self.expect(self.pub, interface.trajectory(0))
        self.stale_count = 0
        if self.vehicles == 'external':      # the tracked UAV flies itself: its horizon is predicted from odometry
            self.expect(self.subscribe_odometry(interface.odometry(0), self.on_odometry), interface.odometry(0))
        self.agents = Liveness(cfg.ids, silence_limit(cfg, self.rate))   # the tick barrier stops waiting for lost ones
        self.barrier: TickBarrier[None] = TickBarrier(self.agents)       # which agents' plan of each tick arrived
        for u in cfg.uavs:
            topic = interface.trajectory(u.id)
            self.expect(self.subscribe_plans(u.id, functools.partial(self.on_plan, u.id)), topic)
        self.expected_nodes = {f'uav{u.id}' for u in cfg.uavs} | set(self.get_parameter('expected_nodes').value)
        self.ready_nodes: set[str] = set()
        self.subscribe(interface.STATUS, self.on_status)
        self.watch_exits(self.agents, self.watch_agents)
        self.next_tick = 0
        self.clock: TickClock | None = None   # tick 0 at the node's clock's time when all were ready
        self.last_publish = 0                 # ns on that clock
        # the configuration of the run, latched, so a bag holds what was flown
        self.config_pub = self.publisher(interface.CONFIG)
        self.config_pub.publish(config_to_msg(cfg))
        self.timer = self.create_timer(0.002 if self.rate == 'realtime' else 0.05, self.on_timer)
        self.started_at = time.monotonic()

    def on_path(self, msg: Any) -> None:
        """A path for UAV 0 (nav_msgs/Path in the world frame): flown from the next tick, or refused and counted."""
        sender = self.topic_name(interface.PATH.name)
        waypoints = [(p.pose.position.x, p.pose.position.y, p.pose.position.z) for p in msg.poses]
        frames = {msg.header.frame_id, *(p.header.frame_id for p in msg.poses)} - {'', 'world'}
        problem = (f'a path in frame {sorted(frames)[0]!r}, not world' if frames else
                   command_problem('path', waypoints, self.cfg.limits.height))
        if problem is None and self.leader.guidance is None:
            problem = 'the tracked UAV 0 flies itself (--vehicles external): it takes no path'
        if problem is not None:
            self.refuse(sender, 'path', problem)
            return
        self.take(Command(self.next_tick, 'path', tuple(waypoints)))

    def on_formation(self, msg: Any) -> None:
        """A formation (uav_dmpc_msgs/Formation): every UAV flies its new offset from the next tick."""
        self.take_scene(interface.FORMATION, Command(self.next_tick, 'formation', formation=msg_to_formation(msg)))

    def on_obstacles(self, msg: Any) -> None:
        """The whole obstacle set (uav_dmpc_msgs/ObstacleArray), replacing the one before from the next tick."""
        frame = msg.header.frame_id
        self.take_scene(interface.OBSTACLES, Command(self.next_tick, 'obstacles',
                                                     obstacles=msg_to_obstacles(msg.obstacles)),
                        f'obstacles in frame {frame!r}, not world' if frame not in ('', 'world') else None)

    def take_scene(self, topic: interface.Topic, command: Command, problem: str | None = None) -> None:
        """A formation or obstacles command from ``topic``: taken, or refused with the first problem it has."""
        problem = problem or scene_problem(command, self.cfg.ids)
        if problem is not None:
            self.refuse(self.topic_name(topic.name), command.kind, problem)
            return
        self.take(command)

    def take(self, command: Command) -> None:
        """Apply a live command from the next tick, here and (through /swarm/commands) at every node."""
        self.leader.command(command)          # a formation: the leader's turn limit follows it
        self.sequence += 1
        self.commands_pub.publish(command_to_swarm_msg(command, self.sequence, self.run_id,
                                                       self.get_clock().now().to_msg()))
        self.log.info(f'{command.describe()}: from tick {command.tick}')

    def refuse(self, sender: str, kind: str, why: str) -> None:
        """A command that may not be applied: dropped and counted, and recorded with why (events.csv)."""
        self.drop(sender, Problem(DropKind.COMMAND, why))
        self.commands_pub.publish(command_to_swarm_msg(Command(self.next_tick, kind), 0, self.run_id,
                                                       self.get_clock().now().to_msg(), refused=why))

    def on_trigger(self, kind: str, _request: Any, response: Any) -> Any:
        """/swarm/stop and /swarm/resume (std_srvs/Trigger): applied from the next tick."""
        if self.leader.guidance is None:
            response.success, response.message = False, 'the tracked UAV 0 flies itself (--vehicles external)'
            service = interface.STOP_SERVICE if kind == 'stop' else interface.RESUME_SERVICE
            self.refuse(self.resolve_service_name(service), kind, response.message)
            return response
        self.take(Command(self.next_tick, kind))
        response.success, response.message = True, f'{kind} from tick {self.next_tick}'
        return response

    def on_odometry(self, msg: Any) -> None:
        self.take_odometry(0, msg)

    def track(self, k: int) -> None:
        """External target: x_r(k) from its odometry at the tick's time; the horizon is then eq. (1) at u = 0."""
        assert self.clock is not None
        guess = self.odometry.estimate(self.clock.stamp_ns(k), np.zeros(3))
        if guess is not None:
            self.leader.state = guess[0]
            return
        self.stale_count += 1
        self.log.warning(f'tick {k}: no odometry of uav0 within {self.cfg.odometry_max_age:g} s: '
                         f'predicting it at constant velocity ({self.stale_count} stale so far)',
                         every=2.0)

    def on_status(self, msg: Any) -> None:
        if not self.of_this_run(msg, self.topic_name(interface.STATUS.name)):
            return
        if msg.state in (AgentStatus.STATE_READY, AgentStatus.STATE_RUNNING):
            self.ready_nodes.add(msg.node_name)

    def on_plan(self, uav_id: int, msg: Any) -> None:
        taken = self.barrier.has(int(msg.tick), uav_id)
        if not self.plan_ok(msg, uav_id, self.ticks_around(self.next_tick - 1), duplicate=taken):
            return
        self.barrier.add(int(msg.tick), uav_id, None)
        # back only with a plan of the current tick: the old ticks a respawned agent coasts through
        # and publishes first must not make the barrier wait for ticks it will never solve
        if msg.tick >= self.next_tick - 1 and self.agents.rejoin(uav_id, int(msg.tick)):
            self.log.warning(f'uav{uav_id} is back (tick {msg.tick})')
        if self.rate == 'max' and self.clock is not None:
            self.maybe_publish()
        self.maybe_finish()

    def all_in(self, tick: int) -> bool:
        """Every live agent's tick plan arrived."""
        return self.barrier.complete(tick)

    def watch_agents(self) -> None:
        newest = self.barrier.newest
        if newest < 0:
            return
        for i in self.barrier.lose_behind(time.monotonic(), newest):   # who has not sent the newest tick's plan
            self.log.warning(f'tick {self.next_tick - 1}: uav{i} {self.agents.why(i)}: lost, '
                             f'the ticks go on without it')

    def on_timer(self) -> None:
        if self.clock is None:
            if self.ready() and self.expected_nodes <= self.ready_nodes:
                self.clock = TickClock(self.cfg.dt, self.now_ns())   # the node's clock: ROS time with use_sim_time
                self.publish_status(AgentStatus.STATE_RUNNING, 'tick 0')
                self.log.info(f'all {len(self.expected_nodes)} nodes ready after '
                              f'{time.monotonic() - self.started_at:.2f} s: tick 0')
                self.maybe_publish()
            return
        self.watch_agents()
        self.maybe_publish()
        self.maybe_finish()

    def maybe_publish(self) -> None:
        k = self.next_tick
        if k > self.cfg.ticks or self.clock is None:
            return
        if self.rate == 'realtime':
            if self.now_ns() < self.clock.stamp_ns(k):
                return
        elif k > 0 and not self.all_in(k - 1):
            return
        if self.vehicles == 'external':
            self.track(k)
        plan = replace(self.leader.plan(k), command_count=self.sequence)
        self.pub.publish(plan_to_cdr(plan, self.cfg.dt, self.clock.epoch_ns, self.run_id))   # ros.cdr's bytes
        self.last_publish = self.now_ns()
        if k == self.cfg.ticks:
            self.log.info(f'tick {k} published {self.span():.3f} s after tick 0')
        self.last_tick = k
        self.leader.advance()
        self.next_tick = k + 1

    def span(self) -> float:
        """Seconds from tick 0 to the last tick published, on the node's clock."""
        assert self.clock is not None
        return (self.last_publish - self.clock.epoch_ns) / 1e9

    def maybe_finish(self) -> None:
        k = self.cfg.ticks
        if self.next_tick <= k or self.finished or self.clock is None:
            return
        if self.all_in(k) or (self.rate == 'realtime' and self.now_ns() > self.clock.stamp_ns(k + 2)):
            span = self.span()
            applied = ', '.join(f'{c.kind} at tick {c.tick}' for c in self.leader.applied)
            self.finish('; '.join(filter(None, (f'ticks 0..{k} published over {span:.3f} s',
                                                f'commands applied: {applied}' if applied else '',
                                                self.agents.summary()))), [self.pub],
                        RunCounts(lost=dict(self.agents.lost), span_seconds=span))


def main(args: list[str] | None = None) -> int:
    return run_node(LeaderNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
