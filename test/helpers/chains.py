"""The V of Table 1 extended to any number of UAVs (config/scenarios/v25.yaml), flown in-process."""
import numpy as np

from uav_dmpc.core.checks import check_rows
from uav_dmpc.core.config import load_config
from uav_dmpc.core.simulator import Simulator


def v_chain(repo, tmp_path, count, graph='chain', scheme='paper', duration=200.0):
    """The V with ``count`` UAVs, one generated graph, one scheme, no obstacles."""
    path = tmp_path / f'v{count}-{graph}-{scheme}.yaml'
    path.write_text(f'include: {repo / "config" / "scenarios" / "v25.yaml"}\n'
                    f'run: {{duration: {duration}}}\n'
                    f'formation: {{shape: v, count: {count}, spacing: 5, initial_height: 1.8, '
                    f'initial_velocity: [2.5, 0, 0]}}\n'
                    f'topology: {{generate: {graph}, k: 2}}\nmpc: {{scheme: {scheme}}}\n')
    return load_config(path)


def fly(cfg):
    """Final metrics, the largest input jump of the last 50 ticks, the tick E1,2 stays >= 0.999 from, the checks.

    The tick is None when E1,2 is below 0.999 at the end. Flown with two processes (sim --jobs 2,
    the same run to 0 m: test_simulator): these long chains are a good part of the suite's time.
    """
    result = Simulator(cfg, jobs=2).run()
    last = max(result.plans)
    jumps = max(float(np.abs(result.plans[k][i].applied_input - result.plans[k - 1][i].applied_input).max())
                for k in range(last - 50, last + 1) for i in result.plans[k] if i)
    below = [k for k, m in result.metrics.items() if m.position_matching < 0.999]
    settled = None if last in below else max(below, default=-1) + 1
    return result.metrics[last], jumps, settled, check_rows(cfg, result.record.trajectories)
