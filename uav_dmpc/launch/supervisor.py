"""Watching a started run from bringup's own rclpy node until it ends.

The run's nodes report on /swarm/status: tick 0 waits until every node is READY; a child that
dies is judged by the exit policy (launch.policy: lost, respawned, excused or fatal) and reported
by name, exit code and the tail of its log; a child that finished its run (DONE) but hangs in DDS
shutdown is killed and the run kept; a start-up that does not complete within the timeout names
the nodes not READY and what they wait for.
"""
from __future__ import annotations

import functools
import os
import signal
import sys
import threading
import time
from dataclasses import dataclass, field
from types import FrameType
from typing import Any, NoReturn

from ..cli.common import Progress
from ..core.errors import EXIT_DEGRADED, InputError, RunFailed
from ..core.records import DropRow, NodeCounts
from ..ros.validation import DropKind, drops_summary
from .children import STOP_GRACE, Child, ChildExit, Children
from .folder import RunFolder
from .plan import RunPlan
from .policy import ExitPolicy, Verdict

# s to look for another run in the same domain and namespace before starting: discovery of a live
# run takes ~0.17 s here (fast-discovery profile: a new participant is answered at once); 0.5 s is 3x that,
# and only a start with nothing else there waits it all (the run id still keeps two runs apart)
DISCOVERY_WINDOW = 0.5
STATUS_READER_DEPTH = 1000   # statuses bringup's reader may hold: 14 nodes at 10 Hz for over 7 s of a stall
LEAVE_TIMEOUT = 5.0          # s bringup waits for its own DDS shutdown: less than its watchdog's (ros.swarm_node)
STACK_LINES = 40             # of a straggler's log shown: the end of its threads' stacks
DRAIN_PER_LOOK = 50          # queued callbacks taken between two looks at the children


class RunProgress(Progress):
    """bringup's view of /swarm/metrics through the tools' one renderer: a bar, or every tenth tick when logged."""

    def __init__(self, ticks: int, enabled: bool, run_id: int) -> None:
        super().__init__(enabled=None if enabled else False, logged=enabled)
        self.run_ticks = ticks
        self.run_id = run_id

    def show(self, msg: Any) -> None:
        if msg.run_id == self.run_id:
            self.run_tick(msg.tick, self.run_ticks, msg.velocity_consistency, msg.position_matching,
                          msg.communication_equilibrium, msg.safety)


@dataclass
class Timing:
    """Monotonic times of the run's milestones, and the leader's own report of its tick span."""

    start: float = field(default_factory=time.monotonic)
    tick0: float | None = None
    end: float | None = None
    leader: str = 'leader reported no tick span'

    def startup(self) -> float:
        return (self.tick0 if self.tick0 is not None else self.finished()) - self.start

    def ticking(self) -> float:
        return self.finished() - (self.tick0 if self.tick0 is not None else self.finished())

    def finished(self) -> float:
        return self.end if self.end is not None else time.monotonic()


class Supervisor:
    """Watches a run's children from its own rclpy node until the run ends; ``run()`` returns the exit code."""

    def __init__(self, plan: RunPlan, folder: RunFolder, children: Children) -> None:
        self.plan = plan
        self.folder = folder
        self.children = children
        self.policy = ExitPolicy(plan.ns.on_agent_exit, plan.cfg.ticks)
        self.progress = RunProgress(plan.cfg.ticks, not plan.ns.no_progress, plan.run_id)
        self.timing = Timing()
        self.stop_signal: int | None = None
        self.ready: set[str] = set()
        self.waits: dict[str, str] = {}   # node -> what it waits for, from its STARTING status
        self.done: dict[str, float] = {}      # node name -> when it reported DONE
        self.reports: dict[str, Any] = {}     # node name -> its DONE AgentStatus (typed counts, drops, lost)
        self.excused: set[str] = set()        # children that finished their run but did not exit cleanly
        self.lost: dict[str, str] = {}        # agent -> what happened to it (the swarm flew on without it)
        self.respawned: dict[str, list[str]] = {}   # agent -> each death it was respawned after
        self.last_plans: dict[str, Any] = {}  # agent -> its last published plan (what a respawn goes on from)
        self.node: Any = None
        # bringup's one executor (ros.swarm_node.make_executor), its node added once: rclpy.spin_once(node)
        # adds and removes the node on the global executor at every call, and rebuilds its wait set in Python
        self.executor: Any = None
        self.exits: Any = None                # /swarm/exits: which agents' processes ended
        self.taken = 0     # messages taken by this node's callbacks: an empty turn of the executor takes none
        self.others: dict[tuple[int, str], Any] = {}   # (run id, node) -> the latest status of another run's node
        self.claim: Any = None                # bringup's own /swarm/status publisher
        self.started_ns = time.time_ns()

    def on_signal(self, signum: int, _frame: FrameType | None) -> None:
        self.stop_signal = signum

    def refuse_beside_another_run(self) -> None:
        """InputError if a run is live in this domain and namespace: the two would take each other's plans.

        Each bringup says it is starting on /swarm/status (``claim``) before it looks: of two started in
        the same second, the later one (by its stamp, then its run id) sees the other's claim and refuses;
        ``check`` keeps looking until tick 0, for a claim discovered after this window.
        """
        from ..ros import interface
        end = time.monotonic() + DISCOVERY_WINDOW
        while time.monotonic() < end:
            if self.node.count_publishers(interface.CONFIG.name):
                self.refuse()
            self.executor.spin_once(timeout_sec=0.02)
            self.refuse_if_second()

    def refuse_if_second(self) -> None:
        """InputError if another run's node is up, or another bringup started before this one (its claim)."""
        from uav_dmpc_msgs.msg import AgentStatus

        from ..ros.conversions import stamp_ns
        for msg in self.others.values():
            if msg.node_name != 'bringup' or (msg.state != AgentStatus.STATE_ERROR and
                                              (stamp_ns(msg.header.stamp), msg.run_id) < (self.started_ns,
                                                                                           self.plan.run_id)):
                self.refuse()

    def refuse(self) -> NoReturn:
        from uav_dmpc_msgs.msg import AgentStatus
        if self.claim is not None:     # the other bringup need not wait for this one
            self.publish_claim(AgentStatus.STATE_ERROR, 'refused: another run is live here')
        domain = self.plan.env.get('ROS_DOMAIN_ID', '0')
        raise InputError(f'another uav_dmpc run is live on ROS_DOMAIN_ID={domain} in namespace '
                         f'{self.plan.namespace}; start this one with --namespace NAME or --domain-id N')

    def publish_claim(self, state: int, message: str) -> None:
        """This bringup's AgentStatus: its run (the id, stamped with bringup's start) is starting here."""
        from uav_dmpc_msgs.msg import AgentStatus

        from ..ros.conversions import time_of
        msg = AgentStatus(run_id=self.plan.run_id, node_name='bringup', state=state, message=message)
        msg.header.stamp = time_of(self.started_ns)
        self.claim.publish(msg)

    def on_metrics(self, msg: Any) -> None:
        self.taken += 1
        self.progress.show(msg)

    def on_status(self, msg: Any) -> None:
        self.taken += 1
        from uav_dmpc_msgs.msg import AgentStatus
        if msg.run_id != self.plan.run_id:
            # another run's node (a live run, a bringup starting beside this one, a replayed bag's status)
            self.others[(int(msg.run_id), msg.node_name)] = msg
            return
        if msg.state == AgentStatus.STATE_DONE:
            self.done.setdefault(msg.node_name, time.monotonic())
            self.reports[msg.node_name] = msg
        if msg.state in (AgentStatus.STATE_READY, AgentStatus.STATE_RUNNING, AgentStatus.STATE_DONE):
            self.ready.add(msg.node_name)
        elif msg.state == AgentStatus.STATE_STARTING and msg.message:
            self.waits[msg.node_name] = msg.message
        if msg.node_name == 'leader' and msg.state == AgentStatus.STATE_RUNNING and self.timing.tick0 is None:
            self.timing.tick0 = time.monotonic()
        if msg.node_name == 'leader' and msg.state == AgentStatus.STATE_DONE:
            self.timing.leader = msg.message

    def on_plan(self, name: str, msg: Any) -> None:
        self.taken += 1
        if msg.run_id == self.plan.run_id and msg.tick >= getattr(self.last_plans.get(name), 'tick', -1):
            self.last_plans[name] = msg

    def dropped(self) -> list[str]:
        """'node: dropped N invalid messages (...)' of every node that dropped some (AgentStatus.drops)."""
        lines = []
        for name, msg in sorted(self.reports.items()):
            text = drops_summary((d.sender, DropKind(d.kind), int(d.count)) for d in msg.drops)
            if text:
                lines.append(f'{name}: {text}')
        return lines

    def node_counts(self) -> tuple[list[NodeCounts], list[DropRow]]:
        """Every node's DONE counts and drops, as the statuses carried them (nodes.csv, drops.csv)."""
        nodes, drops = [], []
        for name, msg in sorted(self.reports.items()):
            nodes.append(NodeCounts(name, int(msg.fallbacks), int(msg.late_plans), int(msg.stale_ticks),
                                    int(msg.held_ticks), int(msg.coasted_ticks), int(msg.injected_drops),
                                    sum(int(d.count) for d in msg.drops), len(msg.lost)))
            drops += [DropRow(name, d.sender, DropKind(d.kind).label, int(d.count)) for d in msg.drops]
        return nodes, drops

    def finished_at(self, c: Child) -> float | None:
        """When the last node of the child's process reported DONE (None: not all have)."""
        times = [self.done.get(n) for n in c.nodes]
        return None if None in times else max(t for t in times if t is not None)

    def kill_hangs(self, now: float) -> None:
        """A child that finished its run but still runs after the grace hangs in DDS shutdown: killed, run kept."""
        for c in self.children.all:
            if c.name not in self.excused and c.proc.poll() is None and self.policy.hung(self.finished_at(c), now):
                c.dump_stacks()
                c.kill_now()
                self.excused.add(c.name)
                self.say(f'{c.name} finished its run but hung in DDS shutdown (killed); its results are complete; '
                         f'its stacks are in {c.log_path}')

    def stop_stragglers(self, now: float) -> None:
        """Once the leader and the metrics are done, a child that still has not finished is lost: killed."""
        if not self.policy.stragglers_due(self.done.get('leader'), self.done.get('metrics'), now):
            return
        for c in self.children.all:
            if c.proc.poll() is None and self.finished_at(c) is None:
                seen = self.last_seen(c)   # before the kill, which changes its state
                c.dump_stacks()
                c.kill_now()
                self.lost[c.name] = 'did not finish its run (frozen?): killed'
                self.say(f'{c.name} did not finish its run {self.policy.grace:g} s after the others ({seen}): '
                         f'killed; log {c.log_path}, with its stacks:\n{c.tail(STACK_LINES)}')

    def last_seen(self, c: Child) -> str:
        """What bringup last saw of a child: its process's state and CPU time, its nodes' last plans and DONEs."""
        done = [n for n in c.nodes if n in self.done]
        plans = [f'{n} plan of tick {int(self.last_plans[n].tick)}' for n in c.nodes if n in self.last_plans]
        return '; '.join([c.process_state(), *plans, f'DONE from {", ".join(done) if done else "none"} of its nodes'])

    def judge(self, exit: ChildExit) -> Verdict:
        c = exit.child
        last = self.last_plans.get(c.name)
        return self.policy.judge(exit.code, self.finished_at(c) is not None, c.flies_agents, c.single_agent,
                                 len(self.respawned.get(c.name, [])), None if last is None else int(last.tick))

    def on_exits(self, exits: list[ChildExit]) -> bool:
        """Act on the processes that ended since the last look; whether one of them ends the run."""
        died = [e for e in exits if e.code != 0 and self.finished_at(e.child) is None]
        self.announce_exits(died)
        if self.plan.respawns and died:
            self.drain()      # its last plans may still be on their way: the process ended just after sending
        fatal = False
        for e in exits:
            c, verdict = e.child, self.judge(e)
            if verdict is Verdict.EXCUSED:
                self.excused.add(c.name)
                self.say(f'{c.name} finished its run but hung in DDS shutdown (exit code {e.code}); '
                         f'its results are complete')
            elif verdict is Verdict.RESPAWN:
                self.respawn(e)
            elif verdict is Verdict.LOST:
                self.lost[c.name] = f'died with exit code {e.code}'
                self.say(f'{c.name} (pid {c.proc.pid}) died with exit code {e.code}; the swarm flies on without it '
                         f'(--on-agent-exit {self.plan.ns.on_agent_exit}); log {c.log_path}:\n{c.tail()}')
            elif verdict is Verdict.FATAL:
                fatal = True
                self.say(f'{c.name} (pid {c.proc.pid}) died with exit code {e.code}; log {c.log_path}:\n{c.tail()}')
        if fatal:
            self.say('stopping the others')
        return fatal

    def respawn(self, exit: ChildExit) -> None:
        from ..ros.conversions import msg_to_plan
        c = exit.child
        plan = msg_to_plan(self.last_plans[c.name])
        count = len(self.respawned.get(c.name, [])) + 1
        child = self.children.respawn(c, plan.tick, [*plan.states.ravel(), *plan.inputs.ravel()], count)
        self.respawned.setdefault(c.name, []).append(
            f'died with exit code {exit.code}, respawned from its plan of tick {plan.tick}')
        self.say(f'{c.name} (pid {c.proc.pid}) died with exit code {exit.code}; respawned (pid {child.proc.pid}) '
                 f'from its plan of tick {plan.tick}, {count} of {self.policy.max_respawns} (--on-agent-exit '
                 f'respawn); log {c.log_path}:\n{c.tail()}')

    def announce_exits(self, died: list[ChildExit]) -> None:
        """Tell the run which agents' processes ended (/swarm/exits): its nodes lose them at once.

        Without the news a node loses a UAV only once it is silent for the silence limit; at --rate max
        that is run.stall_timeout, as a slow UAV must not be lost (core.liveness).
        """
        from uav_dmpc_msgs.msg import AgentStatus
        for e in died:
            if not e.child.flies_agents or self.exits is None:
                continue
            for name in e.child.nodes:
                self.exits.publish(AgentStatus(run_id=self.plan.run_id, node_name=name, uav_id=int(name[3:]),
                                               state=AgentStatus.STATE_ERROR, message=f'exit code {e.code}'))

    def drain(self, seconds: float = 0.3) -> None:
        """Take the messages already on their way to bringup's node."""
        end = time.monotonic() + seconds
        while time.monotonic() < end and self.node is not None:
            self.executor.spin_once(timeout_sec=0.02)

    def all_exited(self) -> bool:
        return all(c.poll() == 0 or ((c.name in self.excused or c.name in self.lost) and c.poll() is not None)
                   for c in self.children.all)

    def degraded(self) -> list[str]:
        """What made the run degraded: agents lost (by bringup) and UAVs the nodes lost ('lost uav4 from ...')."""
        lines = [f'{name}: {why}' for name, why in sorted(self.lost.items())]
        lines += [f'{name}: {why}' for name, whys in sorted(self.respawned.items()) for why in whys]
        for name in ('leader', 'metrics'):
            msg = self.reports.get(name)
            if msg is not None and len(msg.lost):
                lost = ', '.join(f'uav{i} from tick {k}' for i, k in zip(msg.lost, msg.lost_since, strict=True))
                lines.append(f'{name}: lost {lost}')
        return lines

    def startup_timed_out(self) -> bool:
        return self.timing.tick0 is None and time.monotonic() - self.timing.start > self.plan.ns.startup_timeout

    def say(self, line: str) -> None:
        self.progress.end()
        print(f'uav_dmpc.bringup: {line}', file=sys.stderr)

    def check(self) -> int | None:
        """One look at the run: None while it goes on, else the exit code it ended with."""
        if self.stop_signal is not None:
            self.say(f'{signal.Signals(self.stop_signal).name}: stopping {len(self.children.all)} processes')
            return 128 + self.stop_signal
        if self.plan.only is None and self.timing.tick0 is None:
            self.refuse_if_second()      # a bringup that started first, discovered only now
        lost = self.children.server_lost()
        if lost is not None:
            self.say(lost)
            return RunFailed.exit_code
        now = time.monotonic()
        self.kill_hangs(now)
        self.stop_stragglers(now)
        exits = [e for c in list(self.children.all) if (e := c.take_exit()) is not None]
        if self.on_exits(exits):
            return RunFailed.exit_code
        if self.all_exited():
            return EXIT_DEGRADED if self.degraded() else 0
        if self.startup_timed_out():
            waiting = sorted(n for c in self.children.all for n in c.nodes if n != 'leader' and n not in self.ready)
            why = [f'{n} {self.waits[n]}' for n in [*waiting, 'leader'] if n in self.waits]
            self.say(f'tick 0 did not start within {self.plan.ns.startup_timeout:g} s; not READY '
                     f'(publishers and subscriptions unmatched): {", ".join(waiting) or "none; the leader"}'
                     f'{" (" + "; ".join(why[:3]) + ")" if why else ""}; logs in {self.folder.log_dir}')
            return RunFailed.exit_code
        return None

    def run(self) -> int:
        """Start the children and watch them until the run ends; every child is gone when this returns."""
        self.children.prepare()   # the fork server imports while this process imports and looks for another run
        import rclpy
        from rclpy.signals import SignalHandlerOptions

        from ..ros import interface
        from ..ros.shm import clean_zombies
        from ..ros.swarm_node import make_executor

        os.environ.update(self.plan.env)
        clean_zombies()   # what an earlier run left when it was killed (files in use are kept)
        rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
        node = self.node = rclpy.create_node('bringup', namespace=self.plan.namespace)
        self.executor = make_executor()
        self.executor.add_node(node)
        # every node's status comes here, ~10 a second each while they start: a 20-deep queue lost the leader's
        # RUNNING once in a clean clone (tick 0 unseen); the writers keep 20, the reader may keep more
        node.create_subscription(interface.STATUS.msg_class, interface.STATUS.name, self.on_status,
                                 interface.STATUS.reader_profile(STATUS_READER_DEPTH))
        node.create_subscription(interface.METRICS.msg_class, interface.METRICS.name, self.on_metrics,
                                 interface.METRICS.profile())
        self.exits = node.create_publisher(interface.EXITS.msg_class, interface.EXITS.name, interface.EXITS.profile())
        self.claim = node.create_publisher(interface.STATUS.msg_class, interface.STATUS.name,
                                           interface.STATUS.profile())
        from uav_dmpc_msgs.msg import AgentStatus
        self.publish_claim(AgentStatus.STATE_STARTING, f'starting run {self.plan.run_id:#x}')
        if self.plan.respawns:   # the agents' plans, awaited by name (plan_observers)
            for uav in self.plan.cfg.ids:
                topic = interface.trajectory(uav)
                node.create_subscription(topic.msg_class, topic.name, functools.partial(self.on_plan, f'uav{uav}'),
                                         topic.profile())
        code = None
        try:
            if self.plan.only is None:   # with --only the other hosts' nodes of this run are expected there
                self.refuse_beside_another_run()
            self.children.start()
            while code is None:
                self.executor.spin_once(timeout_sec=0.05)
                for _ in range(DRAIN_PER_LOOK):   # the callbacks already queued, before the next look
                    taken = self.taken
                    self.executor.spin_once(timeout_sec=0.0)
                    if self.taken == taken:   # none was queued: 50 empty turns a look cost a fifth of a core
                        break
                code = self.check()
        finally:
            self.timing.end = time.monotonic()
            killed = self.children.stop_all()
        if killed:
            print(f'uav_dmpc.bringup: killed after {STOP_GRACE:g} s: {", ".join(killed)}', file=sys.stderr)
        self.progress.end()
        return code

    def close(self, code: int) -> None:
        """Leave DDS once the run's results are written; if that hangs, exit with the run's ``code`` all the same.

        Fast DDS now and then deadlocks destroying a participant while its peers leave (the children
        just did). A clean clone's bringup exited 1 after a complete run with nothing said and no
        nodes.csv, which is what the shutdown watchdog does when it fires before they are written.
        The leave runs in a thread, so a hang that lets go of the GIL is outwaited here; one that
        holds it still meets the watchdog (ros.swarm_node), with the results already written.
        Without a node (run() failed early) it shuts rclpy down if it is up.
        """
        from ..ros.shm import clean_after_exit
        from ..ros.swarm_node import shutdown_rclpy
        left = threading.Event()

        def leave() -> None:
            shutdown_rclpy(self.node, self.executor)
            left.set()
        threading.Thread(target=leave, name='leave-dds', daemon=True).start()
        if not left.wait(LEAVE_TIMEOUT):
            self.say(f'its own DDS shutdown hung for {LEAVE_TIMEOUT:g} s after the run; exiting without it')
            sys.stdout.flush()
            sys.stderr.flush()
            os._exit(code)
        self.node = None
        # a killed child, and now and then two participants closing at once, leave Fast DDS files behind
        clean_after_exit()
