"""Several tracking UAVs' agents in one process: python -m uav_dmpc.ros.agent_group --uavs 1,2,3 --ros-args ...

The composition of ROS 2 (several nodes on one executor) for the agents: each is the same
AgentNode, named uav{i} with its own parameters (the params files' per-node sections), on
the same topics, so a run's result does not depend on how its agents are grouped. A group
saves the ~90 MiB and the start-up of a Python process per UAV; the price is that its agents
share one core and one fate (one that crashes ends the group: bringup then loses them all).
"""
from __future__ import annotations

import functools
from collections.abc import Callable

from ..core.errors import InputError
from .agent_node import AgentNode
from .swarm_node import SwarmNode, group_argument, run_group


def group_ids(argv: list[str]) -> list[int]:
    """The UAV ids of ``--uavs 1,2,3`` (before --ros-args); InputError if absent or malformed."""
    text = group_argument(argv, '--uavs', 'agent_group', 'I,J,...')
    try:
        ids = [int(x) for x in text.split(',')]
    except ValueError:
        raise InputError(f'--uavs takes UAV ids separated by commas, got {text!r}') from None
    if not ids or len(set(ids)) != len(ids) or min(ids) < 1:
        raise InputError(f'--uavs takes distinct tracking UAV ids >= 1, got {text!r}')
    return ids


def agents(argv: list[str]) -> tuple[list[Callable[[], SwarmNode]], str]:
    ids = group_ids(argv)
    return [functools.partial(AgentNode, f'uav{i}') for i in ids], ','.join(map(str, ids))


def main(args: list[str] | None = None) -> int:
    return run_group('agent_group', agents, args)


if __name__ == '__main__':
    raise SystemExit(main())
