"""The processes of a distributed run, started and supervised until the run ends.

The leader, one agent per tracking UAV, the metrics node and the recorder are each their
own rclpy process.

Supervision: tick 0 waits until every node reported READY on /swarm/status; a child that
dies is reported by name, exit code and the tail of its log, and the others are stopped; a
child that finished its run (DONE) but hangs in DDS shutdown is killed and the run kept; a
start-up that does not complete within the timeout names the nodes not READY.
"""
from __future__ import annotations

import argparse
import functools
import os
import secrets
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from types import FrameType
from typing import IO, Any, NoReturn

import yaml

from ..cli.common import Progress, initial_states
from ..core.config import load_config
from ..core.errors import EXIT_DEGRADED, BagError, InputError, RunFailed
from ..core.parameters import to_parameters
from ..core.records import DropRow, NodeCounts
from ..ros.environment import SUPERVISOR_PID, dds_environment
from ..ros.interface import check_namespace
from ..ros.validation import DropKind, drops_summary
from ..storage.runs import ensure_output_dir, new_run_dir, write_config
from ..storage.share import find_config
from .selection import parse_selection, run_node_names

EXIT_GRACE = 10.0  # s a child that reported DONE gets to exit before it is killed (DDS shutdown hang)
# s to look for another run in the same domain and namespace before starting: discovery of a live
# run takes ~0.17 s here (fast-discovery profile: a new participant is answered at once); 0.5 s is 3x that,
# and only a start with nothing else there waits it all (the run id still keeps two runs apart)
DISCOVERY_WINDOW = 0.5
AGENT_MODULE = 'uav_dmpc.ros.agent_node'
GROUP_MODULE = 'uav_dmpc.ros.agent_group'
MAX_RESPAWNS = 3   # per agent: one that keeps dying is lost, not restarted forever
STOP_GRACE = 3.0   # s between SIGTERM and SIGKILL; with the shm clean-up the whole stop stays under 5 s
MAX_DOMAIN_ID = 232   # the largest ROS_DOMAIN_ID Fast DDS maps to valid UDP ports on Linux


class Child:
    """One node's process, its output going to LOG_DIR/<name>.log."""

    def __init__(self, name: str, module: str, params_file: Path, params: dict[str, Any], env: dict[str, str],
                 log_dir: Path, namespace: str = '/', log_name: str = '',
                 group: tuple[tuple[int, ...], Path] | None = None) -> None:
        """``group``: an agent group's UAVs and its params file of per-node sections (ros.agent_group)."""
        self.name = name
        self.module = module
        self.nodes = (name,) if group is None else tuple(f'uav{i}' for i in group[0])   # its ROS nodes
        self.log_path = log_dir / (log_name or f'{name}.log')
        if group is None:
            cmd = [sys.executable, '-m', module, '--ros-args', '-r', f'__node:={name}', '-r', f'__ns:={namespace}',
                   '--params-file', str(params_file)]
        else:
            cmd = [sys.executable, '-m', module, '--uavs', ','.join(map(str, group[0])), '--ros-args',
                   '-r', f'__ns:={namespace}', '--params-file', str(params_file), '--params-file', str(group[1])]
        for key, value in params.items():
            cmd += ['-p', f'{key}:={value}']
        self.log: IO[bytes] = open(self.log_path, 'wb')
        self.proc = subprocess.Popen(cmd, env=env, stdout=self.log, stderr=subprocess.STDOUT,
                                     stdin=subprocess.DEVNULL, start_new_session=True)

    @property
    def flies_agents(self) -> bool:
        return self.module in (AGENT_MODULE, GROUP_MODULE)

    def poll(self) -> int | None:
        return self.proc.poll()

    def kill(self, sig: int) -> None:
        try:
            os.killpg(self.proc.pid, sig)
        except ProcessLookupError:
            pass

    def kill_now(self) -> None:
        """SIGKILL the child's process group and reap it."""
        self.kill(signal.SIGKILL)
        self.proc.wait()

    def tail(self, lines: int = 6) -> str:
        try:
            text = self.log_path.read_text(errors='replace').strip().splitlines()
        except OSError:
            return ''
        return '\n'.join(f'    {line}' for line in text[-lines:])


def check_port(host: str, port: int) -> None:
    """--foxglove: InputError now, before any process starts, if ``host:port`` cannot be served."""
    import socket
    if not 0 <= port <= 65535:
        raise InputError(f'--foxglove takes a TCP port in 0..65535, got {port}')
    try:
        with socket.socket(socket.AF_INET6 if ':' in host else socket.AF_INET) as s:
            s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            s.bind((host, port))
    except OSError as exc:
        raise InputError(f'--foxglove {port} --foxglove-host {host}: cannot serve there ({exc.strerror or exc})') \
            from None


def parse_run_id(text: str) -> int:
    """--run-id: an integer in 1..2**63-1, decimal or 0x hex."""
    try:
        value = int(text, 0)
    except ValueError:
        raise InputError(f'--run-id takes an integer (decimal or 0x hex), got {text!r}') from None
    if not 0 < value < 2 ** 63:
        raise InputError(f'--run-id must be in 1..2**63-1, got {text}')
    return value


def uav_values(items: list[str], option: str, cast: type) -> dict[int, Any]:
    """``['3:0.06', ...]`` of a testing option as {uav: value}."""
    out = {}
    for item in items:
        try:
            uav, value = item.split(':')
            out[int(uav)] = cast(value)
        except ValueError:
            raise InputError(f'{option} takes UAV:VALUE, got {item!r}') from None
    return out


class Bringup:
    """A run's configuration, folders and processes, from bringup's arguments (checked before any start)."""

    def __init__(self, ns: argparse.Namespace) -> None:
        self.ns = ns
        self.cfg = load_config(find_config(ns.config)).with_overrides(
            obstacle_weight=ns.weight, ticks=ns.ticks, scheme=ns.scheme, constraints=ns.constraints,
            initial_states=initial_states(ns.initial_state))
        if ns.domain_id is not None and not 0 <= ns.domain_id <= MAX_DOMAIN_ID:
            raise InputError(f'--domain-id must be in 0..{MAX_DOMAIN_ID}, got {ns.domain_id}')
        self.delays = uav_values(ns.inject_delay, '--inject-delay', float)
        self.crashes = uav_values(ns.inject_crash, '--inject-crash', int)
        for uav in (*self.delays, *self.crashes, *ns.inject_exit_hang):
            if uav not in self.cfg.ids:
                raise InputError(f'no tracking UAV {uav} in {self.cfg.source}')
        if not 0.0 <= ns.drop_rate < 1.0:
            raise InputError(f'--drop-rate must be in [0, 1), got {ns.drop_rate:g}')
        if ns.vehicles == 'external' and ns.rate == 'max':
            raise InputError('--vehicles external needs --rate realtime (--rate max steps the built-in world '
                             'in lockstep with the ticks)')
        if ns.drop_rate and ns.rate == 'max':
            # at --rate max a tick waits for every neighbour plan: a lost one is waited for, not extrapolated
            raise InputError('--drop-rate needs --rate realtime (at --rate max a lost plan stalls the tick)')
        if ns.foxglove is not None:
            check_port(ns.foxglove_host, ns.foxglove)
        if ns.only is not None and ns.run_id is None:
            raise InputError('--only starts a part of a run: give every host the same --run-id (e.g. --run-id '
                             f'{secrets.randbits(63) or 1:#x}) so their nodes take each other\'s messages')
        if ns.only is not None and ns.on_agent_exit == 'respawn':
            raise InputError('--on-agent-exit respawn needs the whole run on this host (it counts on seeing every '
                             'agent\'s plans); it does not go with --only')
        if ns.agents_per_process < 1:
            raise InputError(f'--agents-per-process must be >= 1, got {ns.agents_per_process}')
        if ns.agents_per_process > 1 and ns.on_agent_exit == 'respawn':
            raise InputError('--on-agent-exit respawn restarts one agent per process: it needs --agents-per-process 1')
        self.namespace = check_namespace(ns.namespace)
        # every message of this run carries it; the nodes drop any other (a replayed bag, an earlier run)
        self.run_id = (secrets.randbits(63) or 1) if ns.run_id is None else parse_run_id(ns.run_id)
        self.env = {**dds_environment(domain_id=ns.domain_id), SUPERVISOR_PID: str(os.getpid())}
        self.nodes = run_node_names(self.cfg.ids, ns.vehicles == 'world', not ns.no_record, ns.foxglove is not None)
        # --only: this host's part of a run spread over several (None: the whole run here); checked before
        # anything is made, so a typo leaves no empty run folder behind
        self.only = None if ns.only is None else parse_selection(ns.only, self.nodes)
        self.bag = None if ns.no_record else Path(ns.record) if ns.record else None
        if self.bag is not None and self.bag.exists():
            raise BagError(f'the bag folder {self.bag} exists already')
        # the CSVs, config, logs and (by default) the bag of a run share one folder
        self.out = ensure_output_dir(ns.out) if ns.out else new_run_dir('bringup')
        if not ns.no_record and self.bag is None:
            self.bag = self.out / 'bag'
            if self.bag.exists():
                raise BagError(f'the bag folder {self.bag} exists already (give --record or another --out)')
        if self.bag is not None:
            ensure_output_dir(self.bag.parent)
        self.log_dir = ensure_output_dir(Path(ns.log_dir) if ns.log_dir else self.out / 'logs')
        self.children: list[Child] = []
        self.excused: set[str] = set()    # children that finished their run but did not exit cleanly
        self.stop_signal: int | None = None

    @property
    def process_count(self) -> int:
        others = [n for n in self.nodes if not n.startswith('uav') and self.runs(n)]
        return len(self.agent_groups()) + len(others)

    def runs(self, node: str) -> bool:
        """Whether this host starts ``node``: a node of the run, in --only's selection if there is one."""
        return node in self.nodes and (self.only is None or node in self.only)

    def agent_groups(self) -> list[tuple[int, ...]]:
        """The UAVs of each agent process: --agents-per-process consecutive ids each."""
        ids, n = [i for i in self.cfg.ids if self.runs(f'uav{i}')], self.ns.agents_per_process
        return [tuple(ids[i:i + n]) for i in range(0, len(ids), n)]

    def write_group_parameters(self, uavs: tuple[int, ...], common: dict[str, Any]) -> Path:
        """An agent group's params file: one section per node (its uav_id and options), as ROS params files go."""
        path = self.out / f'params-agents{uavs[0]}-{uavs[-1]}.yaml'
        prefix = '' if self.namespace == '/' else self.namespace
        def typed(value: Any) -> Any:   # the -p form writes booleans as text
            return {'true': True, 'false': False}.get(value, value) if isinstance(value, str) else value
        sections = {f'{prefix}/uav{u}': {'ros__parameters': {k: typed(v) for k, v in
                                                             {**common, **self.agent_parameters(u)}.items()}}
                    for u in uavs}
        text = yaml.safe_dump(sections, sort_keys=False, default_flow_style=None, width=10 ** 6)
        path.write_text(f'# ROS 2 parameters of the agents of UAVs {", ".join(map(str, uavs))} (one process)\n{text}')
        return path

    def write_parameters(self) -> Path:
        """The run's ROS params file: the validated configuration as every node's parameters."""
        path = self.out / 'params.yaml'
        text = yaml.safe_dump({'/**': {'ros__parameters': to_parameters(self.cfg)}}, sort_keys=False,
                              default_flow_style=None, width=10 ** 6)
        path.write_text(f'# ROS 2 parameters of the run of {self.cfg.source}\n{text}')
        return path

    def agent_parameters(self, uav: int) -> dict[str, Any]:
        extra: dict[str, Any] = {'uav_id': uav}
        if uav in self.delays:
            extra['debug_solve_delay'] = self.delays[uav]
        if uav in self.crashes:
            extra['debug_crash_tick'] = self.crashes[uav]
        if uav in self.ns.inject_exit_hang:
            extra['debug_hang_on_exit'] = 'true'
        if self.ns.drop_rate:
            extra['debug_drop_rate'] = self.ns.drop_rate
            extra['debug_drop_seed'] = self.ns.drop_seed
        return extra

    def start(self) -> None:
        # READY waits for these by name: the recorder and the live view take every topic, bringup the plans
        # (to respawn an agent from its last one)
        observers = ','.join(n for n in ('recorder', 'foxglove') if n in self.nodes)
        common: dict[str, Any] = {'rate': self.ns.rate, 'run_id': self.run_id, 'vehicles': self.ns.vehicles}
        if observers:   # a name list, never empty here: '-p name:=' would not be a string
            common['observers'] = observers
        if self.ns.on_agent_exit == 'respawn':
            common['plan_observers'] = 'bringup'
        if self.ns.use_sim_time:
            common['use_sim_time'] = True
        params_file = self.write_parameters()
        write_config(self.cfg, self.out)

        def spawn(name: str, module: str, extra: dict[str, Any]) -> None:
            if not self.runs(name):
                return
            self.children.append(Child(name, module, params_file, {**common, **extra}, self.env, self.log_dir,
                                       self.namespace))
        self._spawn_agent = functools.partial(Child, module=AGENT_MODULE, params_file=params_file,
                                              env=self.env, log_dir=self.log_dir, namespace=self.namespace)
        self._common = common

        if self.bag is not None:
            spawn('recorder', 'uav_dmpc.ros.recorder_node', {'bag': str(self.bag.resolve())})
        spawn('foxglove', 'uav_dmpc.ros.foxglove_node', {'port': self.ns.foxglove, 'host': self.ns.foxglove_host})
        spawn('metrics', 'uav_dmpc.ros.metrics_node', {'out_dir': str(self.out.resolve()),
                                                       'ground_truth': 'true' if 'world' in self.nodes else 'false'})
        spawn('world', 'uav_dmpc.ros.world_node', {})
        for uavs in self.agent_groups():
            if len(uavs) == 1:
                spawn(f'uav{uavs[0]}', AGENT_MODULE, self.agent_parameters(uavs[0]))
            else:
                group = (uavs, self.write_group_parameters(uavs, common))
                self.children.append(Child(f'agents{uavs[0]}-{uavs[-1]}', GROUP_MODULE, params_file, {}, self.env,
                                           self.log_dir, self.namespace, group=group))
        expected = [n for n in self.nodes if n != 'leader' and not n.startswith('uav')]
        spawn('leader', 'uav_dmpc.ros.leader_node', {'expected_nodes': f'[{", ".join(expected)}]'})

    def respawn(self, dead: Child, resume_tick: int, resume_plan: list[float], count: int) -> Child:
        """Start agent ``dead`` again from its last published plan (its injected crash is not repeated)."""
        uav = int(dead.name[3:])
        params = {**self._common, **self.agent_parameters(uav), 'resume_tick': resume_tick,
                  'resume_plan': '[' + ', '.join(repr(float(x)) for x in resume_plan) + ']'}
        params.pop('debug_crash_tick', None)
        child = self._spawn_agent(dead.name, params=params, log_name=f'{dead.name}.respawn{count}.log')
        dead.log.close()
        self.children[self.children.index(dead)] = child
        return child

    def on_signal(self, signum: int, _frame: FrameType | None) -> None:
        self.stop_signal = signum

    def stop_all(self) -> list[str]:
        """SIGTERM every live child, SIGKILL what is left after STOP_GRACE; returns the names killed.

        SIGTERM, not SIGINT: a node still starting up (in Python's own start-up, or importing) ends
        at once and silently under SIGTERM's default, where SIGINT would print a traceback into its
        log; once rclpy runs, both are the same clean stop.
        """
        for c in self.children:
            if c.poll() is None:
                c.kill(signal.SIGTERM)
        end = time.monotonic() + STOP_GRACE
        while time.monotonic() < end and any(c.poll() is None for c in self.children):
            time.sleep(0.05)
        killed = []
        for c in self.children:
            if c.poll() is None:
                c.kill_now()
                killed.append(c.name)
        for c in self.children:
            c.log.close()
        return killed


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
    """Watches a started Bringup from its own rclpy node until the run ends; ``run()`` returns the exit code."""

    def __init__(self, bringup: Bringup) -> None:
        self.b = bringup
        self.progress = RunProgress(bringup.cfg.ticks, not bringup.ns.no_progress, bringup.run_id)
        self.timing = Timing()
        self.ready: set[str] = set()
        self.waits: dict[str, str] = {}   # node -> what it waits for, from its STARTING status
        self.done: dict[str, float] = {}      # node name -> when it reported DONE
        self.reports: dict[str, Any] = {}     # node name -> its DONE AgentStatus (typed counts, drops, lost)
        self.lost: dict[str, str] = {}        # agent -> what happened to it (the swarm flew on without it)
        self.respawned: dict[str, list[str]] = {}   # agent -> each death it was respawned after
        self.last_plans: dict[str, Any] = {}  # agent -> its last published plan (what a respawn goes on from)
        self.node: Any = None
        self.exits: Any = None                # /swarm/exits: which agents' processes ended
        self.announced: set[int] = set()      # pids of the dead children already announced
        self.others: dict[tuple[int, str], Any] = {}   # (run id, node) -> the latest status of another run's node
        self.claim: Any = None                # bringup's own /swarm/status publisher
        self.started_ns = time.time_ns()

    def refuse_beside_another_run(self, node: Any) -> None:
        """InputError if a run is live in this domain and namespace: the two would take each other's plans.

        Each bringup says it is starting on /swarm/status (``claim``) before it looks: of two started in
        the same second, the later one (by its stamp, then its run id) sees the other's claim and refuses;
        ``check`` keeps looking until tick 0, for a claim discovered after this window.
        """
        import rclpy

        from ..ros import interface
        end = time.monotonic() + DISCOVERY_WINDOW
        while time.monotonic() < end:
            if node.count_publishers(interface.CONFIG.name):
                self.refuse()
            rclpy.spin_once(node, timeout_sec=0.02)
            self.refuse_if_second()

    def refuse_if_second(self) -> None:
        """InputError if another run's node is up, or another bringup started before this one (its claim)."""
        from uav_dmpc_msgs.msg import AgentStatus

        from ..ros.conversions import stamp_ns
        for msg in self.others.values():
            if msg.node_name != 'bringup' or (msg.state != AgentStatus.STATE_ERROR and
                                              (stamp_ns(msg.header.stamp), msg.run_id) < (self.started_ns,
                                                                                           self.b.run_id)):
                self.refuse()

    def refuse(self) -> NoReturn:
        from uav_dmpc_msgs.msg import AgentStatus
        if self.claim is not None:     # the other bringup need not wait for this one
            self.publish_claim(AgentStatus.STATE_ERROR, 'refused: another run is live here')
        domain = self.b.env.get('ROS_DOMAIN_ID', '0')
        raise InputError(f'another uav_dmpc run is live on ROS_DOMAIN_ID={domain} in namespace '
                         f'{self.b.namespace}; start this one with --namespace NAME or --domain-id N')

    def publish_claim(self, state: int, message: str) -> None:
        """This bringup's AgentStatus: its run (the id, stamped with bringup's start) is starting here."""
        from uav_dmpc_msgs.msg import AgentStatus

        from ..ros.conversions import time_of
        msg = AgentStatus(run_id=self.b.run_id, node_name='bringup', state=state, message=message)
        msg.header.stamp = time_of(self.started_ns)
        self.claim.publish(msg)

    def on_status(self, msg: Any) -> None:
        from uav_dmpc_msgs.msg import AgentStatus
        if msg.run_id != self.b.run_id:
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

    def excuse_exit_hangs(self) -> None:
        """A child that finished its run, then hung or watchdog-exited in DDS shutdown, keeps the run."""
        for c in self.b.children:
            if not self.is_done(c) or c.name in self.b.excused:
                continue
            hung = c.poll() is None and time.monotonic() - max(self.done[n] for n in c.nodes) > EXIT_GRACE
            if hung:
                c.kill_now()
            if hung or c.poll() not in (None, 0):
                self.b.excused.add(c.name)
                print(f'uav_dmpc.bringup: {c.name} finished its run but hung in DDS shutdown '
                      f'({"killed" if hung else f"exit code {c.poll()}"}); its results are complete', file=sys.stderr)

    def is_done(self, c: Child) -> bool:
        """Every node of the child's process has reported DONE."""
        return all(n in self.done for n in c.nodes)

    def dead_children(self) -> list[Child]:
        return [c for c in self.b.children
                if c.poll() not in (None, 0) and c.name not in self.b.excused and c.name not in self.lost]

    def all_exited(self) -> bool:
        return all(c.poll() == 0 or ((c.name in self.b.excused or c.name in self.lost) and c.poll() is not None)
                   for c in self.b.children)

    def on_plan(self, name: str, msg: Any) -> None:
        if msg.run_id == self.b.run_id and msg.tick >= getattr(self.last_plans.get(name), 'tick', -1):
            self.last_plans[name] = msg

    def respawn_dead(self, dead: list[Child]) -> list[Child]:
        """With --on-agent-exit respawn, a dead agent is started again from its last plan; the rest as continue."""
        if self.b.ns.on_agent_exit != 'respawn' or not dead:
            return dead
        from ..ros.conversions import msg_to_plan
        self.drain()          # its last plans may still be on their way: the process ended just after sending
        left = []
        for c in dead:
            last = self.last_plans.get(c.name)
            count = len(self.respawned.get(c.name, [])) + 1
            if c.module != AGENT_MODULE or last is None or count > MAX_RESPAWNS or last.tick >= self.b.cfg.ticks:
                left.append(c)
                continue
            plan = msg_to_plan(last)
            code = c.poll()
            child = self.b.respawn(c, plan.tick, [*plan.states.ravel(), *plan.inputs.ravel()], count)
            self.respawned.setdefault(c.name, []).append(
                f'died with exit code {code}, respawned from its plan of tick {plan.tick}')
            self.progress.end()
            print(f'uav_dmpc.bringup: {c.name} (pid {c.proc.pid}) died with exit code {code}; respawned (pid '
                  f'{child.proc.pid}) from its plan of tick {plan.tick}, {count} of {MAX_RESPAWNS} '
                  f'(--on-agent-exit respawn); log {c.log_path}:\n{c.tail()}', file=sys.stderr)
        return left

    def announce_exits(self, dead: list[Child]) -> None:
        """Tell the run which agents' processes ended (/swarm/exits): its nodes lose them at once.

        Without the news a node loses a UAV only once it is silent for the silence limit; at --rate max
        that is run.stall_timeout, as a slow UAV must not be lost (core.liveness).
        """
        from uav_dmpc_msgs.msg import AgentStatus
        for c in dead:
            if not c.flies_agents or c.proc.pid in self.announced or self.exits is None:
                continue
            self.announced.add(c.proc.pid)
            for name in c.nodes:
                self.exits.publish(AgentStatus(run_id=self.b.run_id, node_name=name, uav_id=int(name[3:]),
                                               state=AgentStatus.STATE_ERROR, message=f'exit code {c.poll()}'))

    def drain(self, seconds: float = 0.3) -> None:
        """Take the messages already on their way to bringup's node."""
        import rclpy
        end = time.monotonic() + seconds
        while time.monotonic() < end and self.node is not None:
            rclpy.spin_once(self.node, timeout_sec=0.02)

    def fly_on_without(self, dead: list[Child]) -> list[Child]:
        """With --on-agent-exit continue (or respawn), a dead agent is lost and the run goes on; the rest are fatal."""
        if self.b.ns.on_agent_exit == 'stop':
            return dead
        for c in [c for c in dead if c.flies_agents]:
            self.lost[c.name] = f'died with exit code {c.poll()}'
            self.progress.end()
            print(f'uav_dmpc.bringup: {c.name} (pid {c.proc.pid}) died with exit code {c.poll()}; the swarm flies '
                  f'on without it (--on-agent-exit {self.b.ns.on_agent_exit}); log {c.log_path}:\n{c.tail()}',
                  file=sys.stderr)
        return [c for c in dead if c.name not in self.lost]

    def stop_stragglers(self) -> None:
        """Once the leader and the metrics are done, a child that still has not finished is lost: killed."""
        ends = [self.done.get(name) for name in ('leader', 'metrics')]
        if None in ends or time.monotonic() - max(e for e in ends if e is not None) < EXIT_GRACE:
            return
        for c in self.b.children:
            if c.poll() is None and not self.is_done(c):
                c.kill_now()
                self.lost[c.name] = 'did not finish its run (frozen?): killed'
                print(f'uav_dmpc.bringup: {c.name} did not finish its run {EXIT_GRACE:g} s after the others: killed',
                      file=sys.stderr)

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
        return self.timing.tick0 is None and time.monotonic() - self.timing.start > self.b.ns.startup_timeout

    def check(self) -> int | None:
        """One look at the run: None while it goes on, else the exit code it ended with."""
        if self.b.stop_signal is not None:
            self.progress.end()
            print(f'uav_dmpc.bringup: {signal.Signals(self.b.stop_signal).name}: stopping {len(self.b.children)} '
                  f'processes', file=sys.stderr)
            return 128 + self.b.stop_signal
        if self.b.only is None and self.timing.tick0 is None:
            self.refuse_if_second()      # a bringup that started first, discovered only now
        self.excuse_exit_hangs()
        self.stop_stragglers()
        died = self.dead_children()
        self.announce_exits(died)
        dead = self.fly_on_without(self.respawn_dead(died))
        if dead:
            self.progress.end()
            for c in dead:
                print(f'uav_dmpc.bringup: {c.name} (pid {c.proc.pid}) died with exit code {c.poll()}; '
                      f'log {c.log_path}:\n{c.tail()}', file=sys.stderr)
            print('uav_dmpc.bringup: stopping the others', file=sys.stderr)
            return RunFailed.exit_code
        if self.all_exited():
            return EXIT_DEGRADED if self.degraded() else 0
        if self.startup_timed_out():
            self.progress.end()
            waiting = sorted(n for c in self.b.children for n in c.nodes if n != 'leader' and n not in self.ready)
            why = [f'{n} {self.waits[n]}' for n in waiting if n in self.waits]
            print(f'uav_dmpc.bringup: tick 0 did not start within {self.b.ns.startup_timeout:g} s; not READY '
                  f'(publishers and subscriptions unmatched): {", ".join(waiting) or "none; the leader"}'
                  f'{" (" + "; ".join(why[:3]) + ")" if why else ""}; logs in {self.b.log_dir}', file=sys.stderr)
            return RunFailed.exit_code
        return None

    def run(self) -> int:
        """Start the children and watch them until the run ends; every child is gone when this returns."""
        import rclpy
        from rclpy.signals import SignalHandlerOptions

        from ..ros import interface
        from ..ros.shm import clean_after_exit, clean_zombies
        from ..ros.swarm_node import shutdown_rclpy

        os.environ.update(self.b.env)
        clean_zombies()   # what an earlier run left when it was killed (files in use are kept)
        rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
        node = self.node = rclpy.create_node('bringup', namespace=self.b.namespace)
        node.create_subscription(interface.STATUS.msg_class, interface.STATUS.name, self.on_status,
                                 interface.STATUS.profile())
        node.create_subscription(interface.METRICS.msg_class, interface.METRICS.name, self.progress.show,
                                 interface.METRICS.profile())
        self.exits = node.create_publisher(interface.EXITS.msg_class, interface.EXITS.name, interface.EXITS.profile())
        self.claim = node.create_publisher(interface.STATUS.msg_class, interface.STATUS.name,
                                           interface.STATUS.profile())
        from uav_dmpc_msgs.msg import AgentStatus
        self.publish_claim(AgentStatus.STATE_STARTING, f'starting run {self.b.run_id:#x}')
        if self.b.ns.on_agent_exit == 'respawn':   # the agents' plans, awaited by name (plan_observers)
            for uav in self.b.cfg.ids:
                topic = interface.trajectory(uav)
                node.create_subscription(topic.msg_class, topic.name, functools.partial(self.on_plan, f'uav{uav}'),
                                         topic.profile())
        code = None
        try:
            if self.b.only is None:   # with --only the other hosts' nodes of this run are expected there
                self.refuse_beside_another_run(node)
            self.b.start()
            while code is None:
                rclpy.spin_once(node, timeout_sec=0.05)
                code = self.check()
        finally:
            self.timing.end = time.monotonic()
            killed = self.b.stop_all()
            shutdown_rclpy(node)
            # a killed child, and now and then two participants closing at once, leave Fast DDS files behind
            clean_after_exit()
        if killed:
            print(f'uav_dmpc.bringup: killed after {STOP_GRACE:g} s: {", ".join(killed)}', file=sys.stderr)
        self.progress.end()
        return code
