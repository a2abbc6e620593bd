"""Start-up of the paper's swarm with the recorder (issue 20, item 5), beside the cost of one cold import.

bringup of config/paper.yaml at --rate max for 5 ticks, with its bag, --repeat times each with one
process per UAV, with --agents-per-process 5, and with those and --compose-nodes, each with
--start-method fork (the nodes forked from one process that imported once) and spawn (the
default: a new interpreter per process), all alternated, and as often the baseline: one cold
``python -c 'import rclpy, casadi, uav_dmpc.ros.agent_node'`` (the page cache warm, the
interpreter new). Start-up is bringup's own
figure: from its start to the leader's tick 0 (processes + discovery).

    python bench/startup.py [--repeat 5] [--domain-id 93]
"""
import argparse
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
IMPORT = 'import rclpy, casadi, uav_dmpc.ros.agent_node'


def startup(per_process: int, method: str, domain: int, compose: bool) -> float:
    out = Path(tempfile.mkdtemp(prefix='bench-startup-'))
    proc = subprocess.run([sys.executable, '-m', 'uav_dmpc.bringup', str(REPO / 'config' / 'paper.yaml'),
                           '--rate', 'max', '--ticks', '5', '--out', str(out / 'run'), '--no-progress',
                           '--domain-id', str(domain), '--agents-per-process', str(per_process),
                           '--start-method', method, '--no-report', *(['--compose-nodes'] if compose else [])],
                          capture_output=True, text=True, timeout=300, cwd=REPO)
    found = re.search(r'start-up \(processes \+ discovery\) ([0-9.]+) s', proc.stdout)
    if proc.returncode or not found:
        raise SystemExit(f'bringup failed ({proc.returncode}): {proc.stderr.strip().splitlines()[-1:]}')
    return float(found.group(1))


def cold_import() -> float:
    start = time.perf_counter()
    subprocess.run([sys.executable, '-c', IMPORT], check=True, timeout=120, cwd=REPO)
    return time.perf_counter() - start


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--repeat', type=int, default=5)
    ap.add_argument('--domain-id', type=int, default=93)
    ns = ap.parse_args()
    cases = {f'{label}, {method}': (per_process, method, compose) for method in ('fork', 'spawn')
             for label, per_process, compose in (('one process per UAV', 1, False), ('5 agents per process', 5, False),
                                                 ('5 agents per process, --compose-nodes', 5, True))}
    runs: dict[str, list[float]] = {name: [] for name in (*cases, 'cold import')}
    for _ in range(ns.repeat):
        for name, (per_process, method, compose) in cases.items():
            runs[name].append(startup(per_process, method, ns.domain_id, compose))
        runs['cold import'].append(cold_import())
    base = statistics.median(runs['cold import'])
    print(f'config/paper.yaml with the recorder, {ns.repeat} runs each (alternated)')
    print('| start-up of | each run, s | median s | x the cold import | spawn / fork |')
    print('|---|---|---|---|---|')
    for name, times in runs.items():
        med = statistics.median(times)
        twin = name.replace(', fork', ', spawn')
        ratio = f'{statistics.median(runs[twin]) / med:.2f}' if name.endswith(', fork') else ''
        print(f'| {name} | {", ".join(f"{t:.2f}" for t in times)} | {med:.2f} | {med / base:.1f} | {ratio} |')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
