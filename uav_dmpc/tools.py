"""The package's command-line tools and ROS node executables, named once.

setup.py's console_scripts, the layer test and the command-line tests read these tables (setup.py
reads this file without importing the package). A tool NAME is the module uav_dmpc.cli.NAME with
``main()``, so ``python -m uav_dmpc.NAME`` and the console script ``NAME`` are the same program.
"""

# tool -> what it does
TOOLS: dict[str, str] = {
    'sim': 'fly the whole swarm in one process (Algorithm 1)',
    'tune': 'the smallest lambda that keeps E3 = 1 (Section 5.3)',
    'campaign': 'sweeps and Monte-Carlo studies of many simulator runs, on Dask',
    'bringup': 'one process per UAV over ROS 2, supervised',
    'topic': 'echo, list or hz a live run topic (ros2 topic, without ros2cli)',
    'replay': 'play a recorded bag back onto the graph',
    'export': 'trajectories.csv and metrics.csv of a bag',
    'plot': 'the paper\'s figures of a run',
    'reproduce': 'regenerate docs/reproduction.md',
    'evaluate': 'score a swarm this package did not fly, from its bag',
    'stability': 'the spectral radius of Algorithm 1 around the formation',
    'report': 'the interactive HTML report of runs',
    'command': 'command a flying swarm: a path for UAV 0, stop, resume',
}

# node executable -> module:function (ros2 run uav_dmpc NAME under colcon)
NODES: dict[str, str] = {
    'agent': 'uav_dmpc.ros.agent_node:main',
    'leader': 'uav_dmpc.ros.leader_node:main',
    'metrics': 'uav_dmpc.ros.metrics_node:main',
    'recorder': 'uav_dmpc.ros.recorder_node:main',
    'world': 'uav_dmpc.ros.world_node:main',
}


def console_scripts() -> list[str]:
    """setup.py's entry points: every node, then every tool."""
    return [f'{name} = {target}' for name, target in NODES.items()] + \
        [f'{name} = uav_dmpc.cli.{name}:main' for name in TOOLS]
