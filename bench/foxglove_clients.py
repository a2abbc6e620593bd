"""Does a Foxglove viewer ever delay the run? Tick spacing in real time with viewers attached.

A real-time `bringup --foxglove` of config/paper.yaml (100 ticks, dt 0.2 s), flown: with no
viewer; with a viewer that reads every channel (test/helpers/foxglove_client.js, on the
@foxglove/ws-protocol library, subprotocol foxglove.websocket.v1 through the front); and with a
viewer that subscribes to every channel and then stops reading (a stalled or suspended client).
The spacing of the ticks is read from the recorder's receive times of the leader's plans in the
run's bag. It prints median, p99 and max spacing, the late neighbour plans of the run, and the
messages the viewer got. Needs node and build/node (the test suite's npm install of
@foxglove/ws-protocol 0.8.0 and ws 8).

    python bench/foxglove_clients.py [--ticks 100] [--domain-id 93]
"""
import argparse
import json
import os
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))
from uav_dmpc.storage.bag import read_bag  # noqa: E402
from uav_dmpc.storage.records import read_record  # noqa: E402

CLIENT = REPO / 'test' / 'helpers' / 'foxglove_client.js'
MODULES = REPO / 'build' / 'node' / 'node_modules'


def free_port():
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


def fly(out, domain, ticks, viewer):
    port = free_port()
    run = subprocess.Popen([sys.executable, '-m', 'uav_dmpc.bringup', 'paper.yaml', '--ticks', str(ticks),
                            '--foxglove', str(port), '--domain-id', str(domain), '--out', str(out), '--no-progress',
                            '--no-report', '--record', str(out) + '-bag'], cwd=REPO, stdout=subprocess.PIPE,
                           stderr=subprocess.PIPE, text=True)
    client = None
    if viewer:
        end = time.monotonic() + 60
        while socket.socket().connect_ex(('127.0.0.1', port)) and time.monotonic() < end:
            time.sleep(0.05)
        client = subprocess.Popen(['node', str(CLIENT), f'ws://127.0.0.1:{port}', 'foxglove.websocket.v1', '*',
                                   '1000000', str(ticks), *(['vanish'] if viewer == 'stalled' else [])],
                                  env=dict(os.environ, NODE_PATH=str(MODULES)), stdout=subprocess.PIPE,
                                  stderr=subprocess.DEVNULL, text=True)
    stdout, _ = run.communicate(timeout=600)
    got = '-'
    if viewer == 'stalled':
        client.kill()
        client.communicate(timeout=30)
        got = 'stopped after 3'
    elif client is not None:   # the run's end closes its connection: it prints what it got
        text, _ = client.communicate(timeout=60)
        got = f'{len(json.loads(text.strip().splitlines()[-1])["messages"])} messages'
    stamps = sorted(stamp for _, _, stamp, _ in read_bag(Path(str(out) + '-bag'), {'/uav0/predicted_trajectory'}))
    gaps = np.diff(np.array(stamps, dtype=float)) / 1e9
    rows = read_record(out, 0.2).trajectories
    late = sum('late' in line for line in (out / 'logs' / 'uav1.log').read_text().splitlines())
    return run.returncode, gaps, late, got, len({r.tick for r in rows})


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('--ticks', type=int, default=100)
    ap.add_argument('--domain-id', type=int, default=93)
    ns = ap.parse_args()
    if not MODULES.is_dir():
        raise SystemExit(f'{MODULES} is missing: run the test suite once (test_view installs it), or '
                         f'npm install --prefix build/node @foxglove/ws-protocol@0.8.0 ws@8')
    print(f'config/paper.yaml, {ns.ticks} ticks in real time (dt 0.2 s); tick spacing from the recorder\'s receive '
          f'times of /uav0/predicted_trajectory')
    print(f'{"viewer":22} {"exit":>4} {"ticks":>5} {"median s":>8} {"p99 s":>6} {"max s":>6} {"late logs":>9} '
          f'{"viewer got":>15}')
    with tempfile.TemporaryDirectory() as tmp:
        for viewer in ('', 'reading', 'stalled'):
            code, gaps, late, got, ticks = fly(Path(tmp) / (viewer or 'none'), ns.domain_id, ns.ticks, viewer)
            print(f'{viewer or "none":22} {code:>4} {ticks:>5} {np.median(gaps):>8.4f} {np.percentile(gaps, 99):>6.3f} '
                  f'{gaps.max():>6.3f} {late:>9} {got:>15}', flush=True)


if __name__ == '__main__':
    main()
