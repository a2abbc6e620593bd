"""The child processes of a run: each an object with a state, whose exit is an event seen once."""
from __future__ import annotations

import enum
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

from ..ros.environment import STACKS_SIGNAL
from .folder import RunFolder
from .forkserver import ForkServer, ForkServerGone, proc_stat
from .plan import AGENT_MODULE, GROUP_MODULE, NODE_GROUP_MODULE, RunPlan

# the run's nodes other than the agents, in the order they start (the leader last, or with the metrics
# in their group with --compose-nodes: the READY handshake waits on the graph either way), and their modules
NODE_MODULES = {n: f'uav_dmpc.ros.{n}_node' for n in ('recorder', 'foxglove', 'metrics', 'world', 'leader')}
STOP_GRACE = 3.0   # s between SIGTERM and SIGKILL; with the shm clean-up the whole stop stays under 5 s


class ChildState(enum.Enum):
    RUNNING = 'running'
    EXITED = 'exited'      # on its own (code 0 or not)
    KILLED = 'killed'      # by bringup (a hang, a straggler, the stop)


@dataclass(frozen=True)
class ChildExit:
    """A child's process ended: the event the exit policy judges (launch.policy)."""

    child: Child
    code: int

    @property
    def name(self) -> str:
        return self.child.name


@dataclass(frozen=True)
class Group:
    """Several of a run's nodes in one process: their names, the module's own arguments, their params file."""

    nodes: tuple[str, ...]
    args: tuple[str, ...]   # before --ros-args: --uavs 1,2,3 (ros.agent_group), --nodes a,b (ros.node_group)
    params_file: Path       # a section per node (RunFolder.write_group_parameters)


class Process(Protocol):
    """What bringup needs of a child's process: a ``subprocess.Popen``, or a fork server's child."""

    @property
    def pid(self) -> int: ...

    def poll(self) -> int | None: ...

    def wait(self, timeout: float | None = None) -> int: ...


class Starter(Protocol):
    def __call__(self, cmd: list[str], env: dict[str, str], log_path: Path) -> Process: ...


def spawn(cmd: list[str], env: dict[str, str], log_path: Path) -> Process:
    """Start ``cmd`` as a new interpreter in its own session, its output to ``log_path``."""
    with open(log_path, 'wb') as log:
        return subprocess.Popen(cmd, env=env, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                start_new_session=True)


def param_text(value: Any) -> str:
    """A parameter's value as ``-p name:=VALUE`` takes it (YAML): booleans lower-case, lists in brackets."""
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, (list, tuple)):
        return f'[{", ".join(param_text(v) for v in value)}]'
    return str(value)


class Child:
    """One node's process (or an agent group's), its output going to LOG_DIR/<name>.log."""

    def __init__(self, name: str, module: str, params_file: Path, params: dict[str, Any], env: dict[str, str],
                 log_dir: Path, namespace: str = '/', log_name: str = '',
                 group: Group | None = None, start: Starter = spawn) -> None:
        """``group``: the nodes of a group's process (ros.agent_group, ros.node_group), in place of ``name``'s.

        ``start`` starts its process: ``spawn``, or a fork server's.
        """
        self.name = name
        self.module = module
        self.nodes = (name,) if group is None else group.nodes   # its ROS nodes
        self.log_path = log_dir / (log_name or f'{name}.log')
        if group is None:
            cmd = [sys.executable, '-m', module, '--ros-args', '-r', f'__node:={name}', '-r', f'__ns:={namespace}',
                   '--params-file', str(params_file)]
        else:
            cmd = [sys.executable, '-m', module, *group.args, '--ros-args',
                   '-r', f'__ns:={namespace}', '--params-file', str(params_file), '--params-file',
                   str(group.params_file)]
        for key, value in params.items():
            cmd += ['-p', f'{key}:={param_text(value)}']
        self.proc = start(cmd, env, self.log_path)
        self.state = ChildState.RUNNING
        self._reported = False

    @property
    def flies_agents(self) -> bool:
        return self.module in (AGENT_MODULE, GROUP_MODULE)

    @property
    def single_agent(self) -> bool:
        return self.module == AGENT_MODULE

    def poll(self) -> int | None:
        code = self.proc.poll()
        if code is not None and self.state is ChildState.RUNNING:
            self.state = ChildState.EXITED
        return code

    def take_exit(self) -> ChildExit | None:
        """The exit of a process that ended on its own, once; None while it runs or once taken."""
        code = self.poll()
        if code is None or self._reported or self.state is ChildState.KILLED:
            return None
        self._reported = True
        return ChildExit(self, code)

    def signal(self, sig: int) -> None:
        try:
            os.killpg(self.proc.pid, sig)
        except ProcessLookupError:
            pass

    def dump_stacks(self, wait: float = 0.5) -> None:
        """Have a node write its threads' stacks to its log (ros.environment.STACKS_SIGNAL), for the kill's reason.

        A stopped process (SIGSTOP) holds the signal pending and writes nothing: its state says so.
        """
        if self.proc.poll() is None:
            try:
                os.kill(self.proc.pid, STACKS_SIGNAL)
            except ProcessLookupError:
                return
            time.sleep(wait)

    def kill_now(self) -> None:
        """SIGKILL the child's process group and reap it."""
        if self.proc.poll() is None:
            self.state = ChildState.KILLED
        self.signal(signal.SIGKILL)
        self.proc.wait()

    def process_state(self) -> str:
        """'state S, 12.3 s of CPU' from /proc: a stopped (T) or a busy process, told apart from a waiting one."""
        fields = proc_stat(self.proc.pid)
        if len(fields) < 13:
            return 'gone'
        return f'state {fields[0]}, {(int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK"):.1f} s of CPU'

    def tail(self, lines: int = 6) -> str:
        try:
            text = self.log_path.read_text(errors='replace').strip().splitlines()
        except OSError:
            return ''
        return '\n'.join(f'    {line}' for line in text[-lines:])


class Children:
    """The run's processes on this host, started in order; an agent respawned in its place.

    With ``--start-method spawn`` (the default) each is a new interpreter; with ``fork`` they are
    forked from one fork server (launch.forkserver), which ``prepare`` starts so that its imports
    overlap bringup's look for another run.
    """

    def __init__(self, plan: RunPlan, folder: RunFolder) -> None:
        self.plan = plan
        self.folder = folder
        self.all: list[Child] = []
        self.params_file: Path | None = None
        self.server: ForkServer | None = None

    def modules(self) -> list[str]:
        """The modules this host's children run (what the fork server imports)."""
        plan = self.plan
        names = [n for n in NODE_MODULES if plan.runs(n) and (n != 'recorder' or self.folder.bag is not None)]
        groups = plan.agent_groups()
        grouped = self.plan.node_group()
        return ([NODE_MODULES[n] for n in names if n not in grouped] + ([NODE_GROUP_MODULE] if grouped else [])
                + ([AGENT_MODULE] if any(len(g) == 1 for g in groups) or plan.respawns else [])
                + ([GROUP_MODULE] if any(len(g) > 1 for g in groups) else []))

    def prepare(self) -> None:
        """Start the fork server (``--start-method fork``): it imports while bringup looks for another run."""
        if self.plan.ns.start_method == 'fork' and self.server is None:
            self.server = ForkServer(self.modules(), self.plan.env, self.folder.log_dir / 'forkserver.log')

    def _start(self, cmd: list[str], env: dict[str, str], log_path: Path) -> Process:
        if self.server is not None:
            try:
                return self.server.start(cmd, log_path)
            except ForkServerGone as exc:
                print(f'uav_dmpc.bringup: warning: {exc}; starting the nodes as new processes'
                      f'{self.server.said()}', file=sys.stderr)
                self.server.close()
                self.server = None
        return spawn(cmd, env, log_path)

    def server_lost(self) -> str | None:
        """What to say when the fork server ended while the run flies (its children stop with it), else None."""
        server = self.server
        code = None if server is None else server.ended()
        if server is None or code is None:
            return None
        return (f'the fork server (pid {server.proc.pid}) ended with exit code {code} while the run flew: '
                f'its nodes stop with it{server.said()}')

    def start(self) -> None:
        plan, folder = self.plan, self.folder
        params_file = self.params_file = folder.write_config(plan)
        common = plan.common_parameters()
        self.prepare()

        def add(name: str, module: str, extra: dict[str, Any]) -> None:
            if plan.runs(name):
                self.all.append(Child(name, module, params_file, {**common, **extra}, plan.env, folder.log_dir,
                                      plan.namespace, start=self._start))

        def add_group(label: str, module: str, args: tuple[str, ...], nodes: dict[str, dict[str, Any]]) -> None:
            group = Group(tuple(nodes), args, folder.write_group_parameters(plan, label, nodes))
            self.all.append(Child(label, module, params_file, {}, plan.env, folder.log_dir, plan.namespace,
                                  group=group, start=self._start))

        if folder.bag is not None:
            add('recorder', NODE_MODULES['recorder'], {'bag': str(folder.bag.resolve())})
        add('foxglove', NODE_MODULES['foxglove'], {'port': plan.ns.foxglove, 'host': plan.ns.foxglove_host})
        expected = [n for n in plan.nodes if n != 'leader' and not n.startswith('uav')]
        own: dict[str, dict[str, Any]] = {
            'metrics': {'out_dir': str(folder.out.resolve()), 'ground_truth': 'world' in plan.nodes},
            'world': {}, 'leader': {'expected_nodes': expected}}
        grouped = self.plan.node_group()
        if grouped:
            add_group('-'.join(grouped), NODE_GROUP_MODULE, ('--nodes', ','.join(grouped)),
                      {n: {**common, **own[n]} for n in grouped})
        for name in ('metrics', 'world'):
            if name not in grouped:
                add(name, NODE_MODULES[name], own[name])
        for uavs in plan.agent_groups():
            if len(uavs) == 1:
                add(f'uav{uavs[0]}', AGENT_MODULE, plan.agent_parameters(uavs[0]))
            else:
                add_group(f'agents{uavs[0]}-{uavs[-1]}', GROUP_MODULE, ('--uavs', ','.join(map(str, uavs))),
                          {f'uav{u}': {**common, **plan.agent_parameters(u)} for u in uavs})
        if 'leader' not in grouped:
            add('leader', NODE_MODULES['leader'], own['leader'])

    def respawn(self, dead: Child, resume_tick: int, resume_plan: list[float], count: int) -> Child:
        """Start agent ``dead`` again from its last published plan (its injected crash is not repeated)."""
        assert self.params_file is not None
        uav = int(dead.name[3:])
        params = {**self.plan.common_parameters(), **self.plan.agent_parameters(uav), 'resume_tick': resume_tick,
                  'resume_plan': [float(x) for x in resume_plan]}   # written by param_text
        params.pop('debug_crash_tick', None)
        child = Child(dead.name, AGENT_MODULE, self.params_file, params, self.plan.env, self.folder.log_dir,
                      self.plan.namespace, log_name=f'{dead.name}.respawn{count}.log', start=self._start)
        self.all[self.all.index(dead)] = child
        return child

    def stop_all(self) -> list[str]:
        """SIGTERM every live child, SIGKILL what is left after STOP_GRACE; returns the names killed.

        SIGTERM, not SIGINT: a node still starting up (in Python's own start-up, or importing) ends
        at once and silently under SIGTERM's default, where SIGINT would print a traceback into its
        log; once rclpy runs, both are the same clean stop.
        """
        for c in self.all:
            if c.poll() is None:
                c.signal(signal.SIGTERM)
        end = time.monotonic() + STOP_GRACE
        while time.monotonic() < end and any(c.poll() is None for c in self.all):
            time.sleep(0.05)
        killed = []
        for c in self.all:
            if c.poll() is None:
                c.kill_now()
                killed.append(c.name)
        if self.server is not None:
            self.server.close()
            self.server = None
        return killed
