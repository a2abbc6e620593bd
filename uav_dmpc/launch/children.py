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
from typing import IO, Any

from .folder import RunFolder
from .plan import AGENT_MODULE, GROUP_MODULE, RunPlan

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


class Child:
    """One node's process (or an agent group's), its output going to LOG_DIR/<name>.log."""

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

    def kill_now(self) -> None:
        """SIGKILL the child's process group and reap it."""
        if self.proc.poll() is None:
            self.state = ChildState.KILLED
        self.signal(signal.SIGKILL)
        self.proc.wait()

    def tail(self, lines: int = 6) -> str:
        try:
            text = self.log_path.read_text(errors='replace').strip().splitlines()
        except OSError:
            return ''
        return '\n'.join(f'    {line}' for line in text[-lines:])


class Children:
    """The run's processes on this host, started in order; an agent respawned in its place."""

    def __init__(self, plan: RunPlan, folder: RunFolder) -> None:
        self.plan = plan
        self.folder = folder
        self.all: list[Child] = []
        self.params_file: Path | None = None

    def start(self) -> None:
        plan, folder = self.plan, self.folder
        params_file = self.params_file = folder.write_config(plan)
        common = plan.common_parameters()

        def spawn(name: str, module: str, extra: dict[str, Any]) -> None:
            if plan.runs(name):
                self.all.append(Child(name, module, params_file, {**common, **extra}, plan.env, folder.log_dir,
                                      plan.namespace))

        if folder.bag is not None:
            spawn('recorder', 'uav_dmpc.ros.recorder_node', {'bag': str(folder.bag.resolve())})
        spawn('foxglove', 'uav_dmpc.ros.foxglove_node', {'port': plan.ns.foxglove, 'host': plan.ns.foxglove_host})
        spawn('metrics', 'uav_dmpc.ros.metrics_node', {'out_dir': str(folder.out.resolve()),
                                                       'ground_truth': 'true' if 'world' in plan.nodes else 'false'})
        spawn('world', 'uav_dmpc.ros.world_node', {})
        for uavs in plan.agent_groups():
            if len(uavs) == 1:
                spawn(f'uav{uavs[0]}', AGENT_MODULE, plan.agent_parameters(uavs[0]))
            else:
                group = (uavs, folder.write_group_parameters(plan, uavs))
                self.all.append(Child(f'agents{uavs[0]}-{uavs[-1]}', GROUP_MODULE, params_file, {}, plan.env,
                                      folder.log_dir, plan.namespace, group=group))
        expected = [n for n in plan.nodes if n != 'leader' and not n.startswith('uav')]
        spawn('leader', 'uav_dmpc.ros.leader_node', {'expected_nodes': f'[{", ".join(expected)}]'})

    def respawn(self, dead: Child, resume_tick: int, resume_plan: list[float], count: int) -> Child:
        """Start agent ``dead`` again from its last published plan (its injected crash is not repeated)."""
        assert self.params_file is not None
        uav = int(dead.name[3:])
        params = {**self.plan.common_parameters(), **self.plan.agent_parameters(uav), 'resume_tick': resume_tick,
                  'resume_plan': '[' + ', '.join(repr(float(x)) for x in resume_plan) + ']'}
        params.pop('debug_crash_tick', None)
        child = Child(dead.name, AGENT_MODULE, self.params_file, params, self.plan.env, self.folder.log_dir,
                      self.plan.namespace, log_name=f'{dead.name}.respawn{count}.log')
        dead.log.close()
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
        for c in self.all:
            c.log.close()
        return killed
