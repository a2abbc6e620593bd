"""The paper's swarm at --rate max: ms per tick against the simulator's, measured in turn (issue 20).

Each round flies config/paper.yaml with bringup at --rate max (no bag) and then in the in-process
simulator, the same ticks; with --vs PATH each round also flies bringup from the checkout at PATH
(its own uav_dmpc, the same Python), alternated with this one, for a before/after of a change;
with --vs-args ARGS, this checkout again with bringup's ARGS added (e.g. --compose-nodes);
--bringup-args ARGS adds ARGS to every bringup run.
Prints every run's ms per tick (bringup's span of the ticks, start-up excluded), the medians, and
the ratios: to the simulator of the same rounds, and this checkout's to PATH's pair by pair; and
the CPU of every run's processes (start-up and the writing of the results included), the whole
tree's and bringup's own.

    python bench/rate_max.py [--ticks 300] [--repeat 5] [--agents-per-process 5] [--vs PATH | --vs-args ARGS]
                             [--bringup-args ARGS] [--domain-id 94]
"""
import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from proc_tree import watch  # noqa: E402

from uav_dmpc.core.config import load_config  # noqa: E402
from uav_dmpc.core.simulator import Simulator  # noqa: E402
from uav_dmpc.storage.records import read_timing  # noqa: E402


def bringup_run(repo: Path, ticks: int, per_process: int, domain: int,
                extra: tuple[str, ...] = ()) -> tuple[float, float, float]:
    """One bringup run of ``repo``'s code: seconds per tick, CPU seconds of all its processes and of bringup."""
    out = Path(tempfile.mkdtemp(prefix='bench-rate-max-')) / 'run'
    env = {**os.environ, 'PYTHONPATH': str(repo)}
    code, _, stderr, peaks, _ = watch([sys.executable, '-m', 'uav_dmpc.bringup', str(repo / 'config' / 'paper.yaml'),
                                       '--rate', 'max', '--ticks', str(ticks), '--out', str(out), '--no-progress',
                                       '--no-record', '--no-report', '--domain-id', str(domain),
                                       '--agents-per-process', str(per_process), *extra], repo, env)
    if code:
        raise SystemExit(f'bringup of {repo} failed ({code}): {stderr.strip().splitlines()[-1:]}')
    cpu = peaks.by_name(peaks.cpu)
    return read_timing(out).span_s / ticks, sum(cpu.values()), cpu.get('bringup', float('nan'))


def simulator_per_tick(ticks: int) -> float:
    sim = Simulator(load_config(REPO / 'config' / 'paper.yaml').with_overrides(ticks=ticks))
    start = time.perf_counter()
    sim.run()
    return (time.perf_counter() - start) / (ticks + 1)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--ticks', type=int, default=300)
    ap.add_argument('--repeat', type=int, default=5)
    ap.add_argument('--agents-per-process', type=int, default=5)
    ap.add_argument('--vs', type=Path, help='another checkout, flown in turn with this one')
    ap.add_argument('--vs-args', help="bringup's arguments for the other runs, flown in turn with this checkout's")
    ap.add_argument('--bringup-args', default='', help="bringup's arguments for every run")
    ap.add_argument('--domain-id', type=int, default=94)
    ns = ap.parse_args()
    if ns.vs is not None and ns.vs_args is not None:
        raise SystemExit('--vs and --vs-args: give one')
    if ns.vs is not None and not (ns.vs / 'uav_dmpc' / 'bringup.py').is_file():
        raise SystemExit(f'--vs {ns.vs}: not a uav_dmpc checkout')
    runs: dict[str, list[float]] = {'this checkout': [], 'simulator': []}
    cpu: dict[str, list[tuple[float, float]]] = {'this checkout': []}
    checkouts: dict[str, tuple[Path, tuple[str, ...]]] = {'this checkout': (REPO, ())}
    other = None if ns.vs is None and ns.vs_args is None else str(ns.vs) if ns.vs is not None else ns.vs_args
    if other is not None:
        runs[other], cpu[other] = [], []
        checkouts[other] = (ns.vs.resolve(), ()) if ns.vs is not None else (REPO, tuple(ns.vs_args.split()))
    for _ in range(ns.repeat):
        for name, (repo, extra) in checkouts.items():
            per_tick, total, own = bringup_run(repo, ns.ticks, ns.agents_per_process, ns.domain_id,
                                               (*ns.bringup_args.split(), *extra))
            runs[name].append(per_tick)
            cpu[name].append((total, own))
        runs['simulator'].append(simulator_per_tick(ns.ticks))
    base = statistics.median(runs['simulator'])
    print(f'config/paper.yaml, --rate max, {ns.ticks} ticks, {ns.agents_per_process} agents per process, '
          f'{ns.repeat} rounds{", bringup " + ns.bringup_args if ns.bringup_args else ""}')
    print('| run | ms per tick, each round | median | x the simulator |')
    print('|---|---|---|---|')
    for name, times in runs.items():
        med = statistics.median(times)
        print(f'| {name} | {", ".join(f"{t * 1e3:.1f}" for t in times)} | {med * 1e3:.2f} | {med / base:.2f} |')
    for name, rounds in cpu.items():
        print(f'CPU of {name}\'s runs, s: all processes {", ".join(f"{t:.2f}" for t, _ in rounds)} (median '
              f'{statistics.median(t for t, _ in rounds):.2f}); bringup {", ".join(f"{b:.2f}" for _, b in rounds)} '
              f'(median {statistics.median(b for _, b in rounds):.2f})')
    if other is not None:
        pairs = [a / b for a, b in zip(runs['this checkout'], runs[other], strict=True)]
        print(f'this checkout / {other}, pair by pair: {", ".join(f"{r:.2f}" for r in pairs)} '
              f'(median {statistics.median(pairs):.2f})')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
