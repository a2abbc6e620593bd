"""What a node's log line costs: rclpy's logger against ros.logs.NodeLog, written and throttled (issue 20).

In a child interpreter run from a file (as a node's module is: rclpy's logger reads its caller's
source), its stderr to /dev/null (the lines are written, as a node's go to its log): --lines
warnings through each, alternated in --repeat rounds, then as many throttled ones (one written
a minute, the rest held back). Prints µs per line, each round and the medians, and rclpy's over
NodeLog's.

    python bench/log_cost.py [--lines 500] [--repeat 5]
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent

CHILD = '''
import json, sys, time
import rclpy
from uav_dmpc.ros.logs import NodeLog
lines, repeat = int(sys.argv[1]), int(sys.argv[2])
rclpy.init()
node = rclpy.create_node('bench_log')
rclpy_log, node_log = node.get_logger(), NodeLog(node.get_logger())
cases = {
    'rclpy, written': lambda i: rclpy_log.warning(f'tick {i}: written'),
    'NodeLog, written': lambda i: node_log.warning(f'tick {i}: written'),
    'rclpy, throttled': lambda i: rclpy_log.warning(f'tick {i}: throttled', throttle_duration_sec=60.0),
    'NodeLog, throttled': lambda i: node_log.warning(f'tick {i}: throttled', every=60.0),
}
out = {name: [] for name in cases}
for _ in range(repeat):
    for name, call in cases.items():
        start = time.perf_counter()
        for i in range(lines):
            call(i)
        out[name].append((time.perf_counter() - start) / lines)
rclpy.shutdown()
print(json.dumps(out))
'''


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--lines', type=int, default=500)
    ap.add_argument('--repeat', type=int, default=5)
    ns = ap.parse_args()
    env = {**os.environ, 'PYTHONPATH': str(REPO), 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'}
    script = Path(tempfile.mkdtemp(prefix='bench-log-')) / 'child.py'
    script.write_text(CHILD)
    proc = subprocess.run([sys.executable, str(script), str(ns.lines), str(ns.repeat)], env=env, cwd=REPO,
                          stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True, timeout=600)
    if proc.returncode:
        raise SystemExit(f'the child failed ({proc.returncode})')
    runs = json.loads(proc.stdout)
    print(f'{ns.lines} warnings a round, {ns.repeat} rounds, stderr to /dev/null')
    print('| line | µs a line, each round | median |')
    print('|---|---|---|')
    med = {name: statistics.median(times) for name, times in runs.items()}
    for name, times in runs.items():
        print(f'| {name} | {", ".join(f"{t * 1e6:.1f}" for t in times)} | {med[name] * 1e6:.1f} |')
    for kind in ('written', 'throttled'):
        print(f'{kind}: rclpy / NodeLog {med[f"rclpy, {kind}"] / med[f"NodeLog, {kind}"]:.0f}x')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
