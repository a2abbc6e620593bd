"""What a bringup will start, from its arguments: every check, before anything is made.

``plan_run`` reads the configuration and the options and refuses bad input in one line
(InputError, BagError); it creates no folder, file or process, so a typo leaves nothing behind.
"""
from __future__ import annotations

import argparse
import os
import secrets
import socket
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..cli.common import initial_states, uav_values
from ..core.config import SwarmConfig, load_config
from ..core.errors import BagError, InputError
from ..ros.environment import SUPERVISOR_PID, dds_environment
from ..ros.interface import check_namespace
from ..storage.share import find_config
from .selection import parse_selection, run_node_names

MAX_DOMAIN_ID = 232   # the largest ROS_DOMAIN_ID Fast DDS maps to valid UDP ports on Linux
AGENT_MODULE = 'uav_dmpc.ros.agent_node'
GROUP_MODULE = 'uav_dmpc.ros.agent_group'
NODE_GROUP_MODULE = 'uav_dmpc.ros.node_group'
NODE_GROUP = ('metrics', 'world', 'leader')   # what --compose-nodes runs in one process (ros.node_group.NODES)


@dataclass(frozen=True)
class RunPlan:
    """A checked bringup: the configuration, the run's identity and environment, its nodes and this host's part."""

    ns: argparse.Namespace
    cfg: SwarmConfig
    run_id: int                        # every message of the run carries it; the nodes drop any other
    namespace: str
    env: dict[str, str]
    nodes: tuple[str, ...]             # the whole run's node names (selection.run_node_names)
    only: frozenset[str] | None        # --only: this host's part (None: the whole run here)
    delays: dict[int, float]           # --inject-delay
    crashes: dict[int, int]            # --inject-crash

    def runs(self, node: str) -> bool:
        """Whether this host starts ``node``: a node of the run, in --only's selection if there is one."""
        return node in self.nodes and (self.only is None or node in self.only)

    def agent_groups(self) -> list[tuple[int, ...]]:
        """The UAVs of each agent process: --agents-per-process consecutive ids each."""
        ids, n = [i for i in self.cfg.ids if self.runs(f'uav{i}')], self.ns.agents_per_process
        return [tuple(ids[i:i + n]) for i in range(0, len(ids), n)]

    def node_group(self) -> tuple[str, ...]:
        """What --compose-nodes runs in one process: the nodes of NODE_GROUP this host starts, if two or more."""
        names = tuple(n for n in NODE_GROUP if self.runs(n)) if self.ns.compose_nodes else ()
        return names if len(names) > 1 else ()

    @property
    def process_count(self) -> int:
        grouped = self.node_group()
        others = [n for n in self.nodes if not n.startswith('uav') and self.runs(n) and n not in grouped]
        return len(self.agent_groups()) + len(others) + (1 if grouped else 0)

    @property
    def respawns(self) -> bool:
        return bool(self.ns.on_agent_exit == 'respawn')

    def common_parameters(self) -> dict[str, Any]:
        """The parameters every node of the run gets besides the configuration's."""
        common: dict[str, Any] = {'rate': self.ns.rate, 'run_id': self.run_id, 'vehicles': self.ns.vehicles}
        # READY waits for these by name: the recorder and the live view take every topic, bringup the plans
        # (to respawn an agent from its last one); a name list is never empty here ('-p name:=' is no string)
        observers = ','.join(n for n in ('recorder', 'foxglove') if n in self.nodes)
        if observers:
            common['observers'] = observers
        if self.respawns:
            common['plan_observers'] = 'bringup'
        if self.ns.use_sim_time:
            common['use_sim_time'] = True
        return common

    def agent_parameters(self, uav: int) -> dict[str, Any]:
        """Agent ``uav``'s own parameters: its id and the testing options aimed at it."""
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


def plan_run(ns: argparse.Namespace) -> RunPlan:
    """Check bringup's arguments; InputError / BagError (one line) on the first problem, nothing made."""
    cfg = load_config(find_config(ns.config)).with_overrides(
        obstacle_weight=ns.weight, ticks=ns.ticks, scheme=ns.scheme, constraints=ns.constraints,
        initial_states=initial_states(ns.initial_state))
    if ns.domain_id is not None and not 0 <= ns.domain_id <= MAX_DOMAIN_ID:
        raise InputError(f'--domain-id must be in 0..{MAX_DOMAIN_ID}, got {ns.domain_id}')
    delays = uav_values(ns.inject_delay, '--inject-delay', float)
    crashes = uav_values(ns.inject_crash, '--inject-crash', int)
    for uav in (*delays, *crashes, *ns.inject_exit_hang):
        if uav not in cfg.ids:
            raise InputError(f'no tracking UAV {uav} in {cfg.source}')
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
    if ns.record and not ns.no_record and Path(ns.record).exists():
        raise BagError(f'the bag folder {ns.record} exists already')
    if ns.out and not ns.no_record and not ns.record and (Path(ns.out) / 'bag').exists():
        raise BagError(f'the bag folder {Path(ns.out) / "bag"} exists already (give --record or another --out)')
    nodes = tuple(run_node_names(cfg.ids, ns.vehicles == 'world', not ns.no_record, ns.foxglove is not None))
    return RunPlan(
        ns=ns, cfg=cfg, run_id=(secrets.randbits(63) or 1) if ns.run_id is None else parse_run_id(ns.run_id),
        namespace=check_namespace(ns.namespace),
        env={**dds_environment(domain_id=ns.domain_id), SUPERVISOR_PID: str(os.getpid())},
        nodes=nodes, only=None if ns.only is None else parse_selection(ns.only, nodes),
        delays=delays, crashes=crashes)


def check_port(host: str, port: int) -> None:
    """--foxglove: InputError now, before any process starts, if ``host:port`` cannot be served."""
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
