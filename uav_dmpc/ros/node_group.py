"""The run's own nodes in one process: python -m uav_dmpc.ros.node_group --nodes metrics,world,leader --ros-args ...

The composition of ROS 2 for the nodes that are not agents, as ros.agent_group is for the
agents: each node is the same class as in its own process, with its own name and its
params file's section, on the same topics, so a run's result does not depend on how they are
grouped. What it saves is crossing processes: every agent's plan goes to the leader and the
metrics, its command to the world, and the leader's plan to the world and the metrics, each
~150 µs of CPU between two processes against ~9 µs within one (bench/plan_delivery.py). The
price is one fate: one of them that crashes ends them all, which ends the run as any of them
would alone.
"""
from __future__ import annotations

from collections.abc import Callable

from ..core.errors import InputError
from .leader_node import LeaderNode
from .metrics_node import MetricsNode
from .swarm_node import SwarmNode, group_argument, run_group
from .world_node import WorldNode

NODES: dict[str, Callable[[], SwarmNode]] = {'metrics': MetricsNode, 'world': WorldNode, 'leader': LeaderNode}


def group_names(argv: list[str]) -> list[str]:
    """The node names of ``--nodes metrics,world,leader`` (before --ros-args); InputError if absent or malformed."""
    text = group_argument(argv, '--nodes', 'node_group', 'NAME,...')
    names = [n.strip() for n in text.split(',')]
    if len(set(names)) != len(names) or any(n not in NODES for n in names):
        raise InputError(f'--nodes takes distinct names among {", ".join(NODES)}, got {text!r}')
    return names


def nodes(argv: list[str]) -> tuple[list[Callable[[], SwarmNode]], str]:
    names = group_names(argv)
    return [NODES[n] for n in names], ','.join(names)


def main(args: list[str] | None = None) -> int:
    return run_group('node_group', nodes, args)


if __name__ == '__main__':
    raise SystemExit(main())
