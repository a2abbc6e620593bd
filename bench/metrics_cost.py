"""What scoring a snapshot costs: the whole swarm in one CasADi call against the array functions (issue 20).

``core.metrics.SwarmEvaluator`` scores the whole swarm's snapshot with one CasADi Function built
with it (``_Kernel``, up to 256 links), and any other set of UAVs (a real-time tick that misses one,
a swarm after a loss, a swarm with more links) with the array functions: the same numbers to the bit.
This bench scores the same snapshots both ways in one process, alternated in blocks, and prints
the time per snapshot, their ratio, the kernel's build time, and whether every value is the same.
The snapshots: those of a simulated run (its ticks' true states), or the configuration's initial
states for a swarm too large to fly here quickly.

    python bench/metrics_cost.py [--config config/paper.yaml ...] [--ticks 150] [--rounds 5]
"""
from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))
from uav_dmpc.core.config import SwarmConfig, load_config  # noqa: E402
from uav_dmpc.core.metrics import SwarmEvaluator  # noqa: E402
from uav_dmpc.core.simulator import Simulator  # noqa: E402

Snapshot = tuple[np.ndarray, dict[int, np.ndarray], int, np.ndarray | None]


def snapshots(cfg: SwarmConfig, ticks: int, fly: bool) -> list[Snapshot]:
    """(x_0, {i: x_i}, k, x_r(0..Np|k)) per tick of a simulated run, or the initial states once."""
    if not fly:
        return [(cfg.leader_initial_state, {i: cfg.uav(i).initial_state for i in cfg.ids}, 0, None)]
    result = Simulator(cfg.with_overrides(ticks=ticks)).run()
    return [(plans[0].state, {i: p.state for i, p in plans.items() if i != 0}, k, plans[0].states)
            for k, plans in result.plans.items()]


def score_all(evaluator: SwarmEvaluator, shots: list[Snapshot], repeat: int) -> tuple[float, list[object]]:
    """Seconds per snapshot over ``repeat`` passes, and the values of the last pass."""
    start = time.perf_counter()
    for _ in range(repeat):
        values = [evaluator.evaluate(*shot) for shot in shots]
    return (time.perf_counter() - start) / (repeat * len(shots)), values


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--config', nargs='+', default=[str(REPO / 'config' / 'paper.yaml'),
                                                     str(REPO / 'config' / 'scenarios' / 'v25.yaml'),
                                                     str(REPO / 'config' / 'scenarios' / 'v100.yaml')])
    ap.add_argument('--ticks', type=int, default=150, help='ticks flown for the snapshots (swarms up to 25 UAVs)')
    ap.add_argument('--rounds', type=int, default=5, help='alternated blocks of each (the figures are medians)')
    ns = ap.parse_args()
    print('| configuration | UAVs | links | snapshots | kernel built in | one call, us | array functions, us '
          '| ratio | same numbers |')
    print('|---|---|---|---|---|---|---|---|---|')
    for path in ns.config:
        cfg = load_config(path)
        shots = snapshots(cfg, ns.ticks, fly=len(cfg.ids) <= 25)
        start = time.perf_counter()
        kernel = SwarmEvaluator(cfg)
        built = time.perf_counter() - start
        arrays = SwarmEvaluator(cfg, kernel=False)
        repeat = max(1, 2000 // len(shots))
        one, many, same = [], [], True
        for _ in range(ns.rounds):
            t_one, v_one = score_all(kernel, shots, repeat)
            t_many, v_many = score_all(arrays, shots, repeat)
            one.append(t_one)
            many.append(t_many)
            same &= v_one == v_many
        a, b = statistics.median(one), statistics.median(many)
        links = 'over 256: none' if kernel._kernels is None else f'{built * 1e3:.0f} ms'
        print(f'| {Path(path).name} | {len(cfg.ids)} | {len(kernel._links.src)} | '
              f'{len(shots)} | {links} | {a * 1e6:.1f} | {b * 1e6:.1f} | {b / a:.2f}x | '
              f'{"yes, to the bit" if same else "NO"} |')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
