"""Issue 12: the live view over the Foxglove WebSocket protocol, and the interactive report in a real browser."""
import asyncio
import base64
import io
import json
import os
import shutil
import socket
import struct
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from helpers.browser import PROBE, find_chromium, free_port, render
from helpers.procs import reap, start_helper
from helpers.runs import bringup

from uav_dmpc.storage.bag import deserialize
from uav_dmpc.storage.records import read_csv

# the live view speaks foxglove.sdk.v1 (the Foxglove app's, foxglove-sdk's) and foxglove.websocket.v1
# (Lichtblick's, Foxglove Studio's, @foxglove/ws-protocol's, foxglove_bridge's): ros/ws_front.py
SUBPROTOCOL = 'foxglove.sdk.v1'
SUBPROTOCOLS = ('foxglove.sdk.v1', 'foxglove.websocket.v1')


TYPES = {'/swarm/metrics': 'uav_dmpc_msgs/msg/SwarmMetrics', '/uav3/predicted_trajectory':
         'uav_dmpc_msgs/msg/PredictedTrajectory'}


async def watch(port, seconds, topics=('/swarm/metrics',)):
    """A plain WebSocket client of the Foxglove protocol: the channels advertised, and ``topics`` decoded."""
    import websockets
    end = time.monotonic() + seconds
    while True:
        try:
            ws = await websockets.connect(f'ws://127.0.0.1:{port}', subprotocols=[SUBPROTOCOL], max_size=None)
            break
        except OSError:
            if time.monotonic() > end:
                raise
            await asyncio.sleep(0.1)
    channels, got, subscribed = {}, {t: [] for t in topics}, {}
    async with ws:
        while time.monotonic() < end:
            try:
                raw = await asyncio.wait_for(ws.recv(), timeout=max(0.1, end - time.monotonic()))
            except (asyncio.TimeoutError, websockets.ConnectionClosed):
                break
            if isinstance(raw, str):
                msg = json.loads(raw)
                if msg.get('op') == 'advertise':
                    for c in msg['channels']:
                        channels[c['topic']] = c
                elif msg.get('op') == 'status':          # the server's errors, for an assertion to show
                    got.setdefault('status', []).append(msg.get('message'))
                wanted = [t for t in topics if t in channels and t not in subscribed.values()]
                for t in wanted:
                    subscribed[len(subscribed) + 1] = t
                if wanted:
                    await ws.send(json.dumps({'op': 'subscribe', 'subscriptions': [
                        {'id': n, 'channelId': channels[t]['id']} for n, t in subscribed.items() if t in wanted]}))
            elif raw[0] == 1:                           # message data: op, subscription id, log time, payload
                sub_id, _ = struct.unpack_from('<IQ', raw, 1)
                if sub_id in subscribed:
                    topic = subscribed[sub_id]
                    got[topic].append(deserialize(raw[13:], TYPES[topic]))
    return ws.subprotocol, channels, got


def test_bringup_foxglove_serves_the_run_with_ros2msg_schemas(repo, tmp_path, domain_factory):
    # with a hostile publisher on /uav3 (tests/helpers/hostile.py): the view shows what the nodes take
    pytest.importorskip('foxglove')
    import os
    from pathlib import Path
    port, domain, run_id = free_port(), domain_factory(), 0x5EED0002
    helpers = Path(__file__).resolve().parent / 'helpers'
    hostile = start_helper([sys.executable, str(helpers / 'hostile.py'), '6', hex(run_id)], 'PUBLISHING',
                           dict(os.environ, ROS_DOMAIN_ID=str(domain)))
    try:
        run = bringup(repo, tmp_path / 'run', domain, '--ticks', '40', '--foxglove', str(port),
                      '--run-id', hex(run_id), wait=False)
        protocol, channels, got = asyncio.run(watch(port, 60, ('/swarm/metrics', '/uav3/predicted_trajectory')))
        stdout, stderr = run.communicate(timeout=120)
    finally:
        reap(hostile)
    metrics, plans = got['/swarm/metrics'], got['/uav3/predicted_trajectory']
    assert run.returncode == 0, stderr
    assert protocol == SUBPROTOCOL
    expected = {'/swarm/metrics': 'uav_dmpc_msgs/msg/SwarmMetrics',
                '/swarm/markers': 'visualization_msgs/msg/MarkerArray',
                '/swarm/status': 'uav_dmpc_msgs/msg/AgentStatus', '/uav3/predicted_trajectory':
                'uav_dmpc_msgs/msg/PredictedTrajectory', '/uav3/odom': 'nav_msgs/msg/Odometry',
                '/uav3/cmd_accel': 'geometry_msgs/msg/AccelStamped'}
    for topic, schema in expected.items():
        c = channels[topic]
        assert c['schemaName'] == schema and c['encoding'] == 'cdr' and c['schemaEncoding'] == 'ros2msg', c
    assert 'float64 velocity_consistency' in channels['/swarm/metrics']['schema']
    assert 'MSG: std_msgs/Header' in channels['/uav3/predicted_trajectory']['schema']   # dependencies included
    rows = {r['tick']: r for r in read_csv(tmp_path / 'run' / 'metrics.csv')}
    assert len(metrics) >= 20                          # the run's ticks, as they came
    for m in metrics:
        row = rows[int(m.tick)]
        for field in ('velocity_consistency', 'position_matching', 'communication_equilibrium', 'safety'):
            assert getattr(m, field) == pytest.approx(row[field], abs=1e-12), (m.tick, field)
    assert int(stdout.split('run id ')[1].split(',')[0], 16) == run_id
    assert len(plans) >= 20, (len(plans), got.get('status'))
    assert {p.run_id for p in plans} == {run_id} and {p.uav_id for p in plans} == {3}
    assert len({p.tick for p in plans}) == len(plans) and all(len(p.positions) == 6 for p in plans)
    done = next(line for line in (tmp_path / 'run' / 'logs' / 'foxglove.log').read_text().splitlines()
                if 'done:' in line)
    assert 'served to Foxglove' in done
    for kind in ('shape', 'uav_id', 'not-finite', 'tick', 'dt', 'run_id', 'leader_tick'):   # the hostile kinds
        assert kind in done, done
    # the recorded run, watched the same way: replay --foxglove
    port = free_port()
    replay = subprocess.Popen([sys.executable, '-m', 'uav_dmpc.replay', str(tmp_path / 'run-bag'), '--rate', '2',
                               '--foxglove', str(port), '--wait-for-subscribers', '0'], cwd=repo,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        _, replayed_channels, replayed = asyncio.run(watch(port, 20))
        replayed = replayed['/swarm/metrics']
    finally:
        out, err = replay.communicate(timeout=60)
    assert replay.returncode == 0, err
    assert replayed_channels['/swarm/metrics']['schemaName'] == 'uav_dmpc_msgs/msg/SwarmMetrics'
    assert len(replayed) >= 20 and 'Traceback' not in err
    for m in replayed:
        assert m.position_matching == pytest.approx(rows[int(m.tick)]['position_matching'], abs=1e-12)


CLIENT = Path(__file__).resolve().parent / 'helpers' / 'foxglove_client.js'


@pytest.fixture(scope='session')
def ws_protocol(repo):
    """node, and @foxglove/ws-protocol 0.8.0 with ws 8 installed from npm into build/node once."""
    node, npm = shutil.which('node'), shutil.which('npm')
    if not (node and npm):
        pytest.skip('no node and npm on this machine (Debian: apt-get install nodejs npm; CI has both)')
    prefix = repo / 'build' / 'node'
    if not (prefix / 'node_modules' / '@foxglove' / 'ws-protocol').is_dir():
        out = subprocess.run([npm, 'install', '--no-audit', '--no-fund', '--prefix', str(prefix),
                              '@foxglove/ws-protocol@0.8.0', 'ws@8'], capture_output=True, text=True, timeout=600)
        assert out.returncode == 0, f'npm install failed: {out.stderr[-2000:]}'
    return node, prefix / 'node_modules'


def viewer(ws_protocol, port, subprotocol, count=20, timeout=60, vanish=False):
    """A viewer of /swarm/metrics on the client library (helpers/foxglove_client.js), as a process."""
    node, modules = ws_protocol
    return [node, str(CLIENT), f'ws://127.0.0.1:{port}', subprotocol, '/swarm/metrics', str(count), str(timeout),
            *(['vanish'] if vanish else [])], dict(os.environ, NODE_PATH=str(modules))


def wait_for_port(port, timeout, proc):
    end = time.monotonic() + timeout
    while True:
        with socket.socket() as s:
            if s.connect_ex(('127.0.0.1', port)) == 0:
                return
        assert time.monotonic() < end and proc.poll() is None, f'nothing served port {port}'
        time.sleep(0.1)


def viewed(proc):
    """The JSON line a viewer printed, with its /swarm/metrics payloads decoded."""
    out, err = proc.communicate(timeout=120)
    seen = json.loads(out.strip().splitlines()[-1])
    seen['metrics'] = [deserialize(base64.b64decode(m), TYPES['/swarm/metrics']) for m in seen['messages']]
    return seen


def test_both_subprotocols_serve_the_live_run_and_its_replay_and_a_vanished_viewer_changes_nothing(
        repo, tmp_path, domain_factory, ws_protocol):
    # @foxglove/ws-protocol, the library of Lichtblick and Foxglove Studio, offers foxglove.websocket.v1;
    # the Foxglove app (and the SDK's server) speak foxglove.sdk.v1: one port answers each in its own
    port = free_port()
    run = bringup(repo, tmp_path / 'run', domain_factory(), '--ticks', '60', '--foxglove', str(port), wait=False)
    wait_for_port(port, 60, run)
    clients = {p: subprocess.Popen(viewer(ws_protocol, port, p)[0], env=viewer(ws_protocol, port, p)[1],
                                   stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for p in SUBPROTOCOLS}
    args, env = viewer(ws_protocol, port, 'foxglove.websocket.v1', vanish=True)
    vanishing = start_helper(args, 'GOT3', env, timeout=60, stderr=subprocess.PIPE, text=True)
    reap(vanishing)                                   # SIGKILL mid-stream: no close frame, a reset socket
    seen = {p: viewed(c) for p, c in clients.items()}
    stdout, stderr = run.communicate(timeout=120)
    assert run.returncode == 0, stderr
    rows = {r['tick']: r for r in read_csv(tmp_path / 'run' / 'metrics.csv')}
    assert len(rows) == 61                            # the run flew every tick
    for p, got in seen.items():
        assert got['protocol'] == p
        channels = {c['topic']: c for c in got['channels']}
        c = channels['/swarm/metrics']
        assert (c['schemaName'], c['encoding'], c['schemaEncoding']) == ('uav_dmpc_msgs/msg/SwarmMetrics', 'cdr',
                                                                         'ros2msg'), c
        assert channels['/uav3/predicted_trajectory']['schemaName'] == 'uav_dmpc_msgs/msg/PredictedTrajectory'
        assert len(got['metrics']) >= 20, (p, len(got['metrics']))
        for m in got['metrics']:
            for field in ('velocity_consistency', 'position_matching', 'communication_equilibrium', 'safety'):
                assert getattr(m, field) == pytest.approx(rows[int(m.tick)][field], abs=1e-12), (p, m.tick, field)
    # the recorded run, the same two ways
    port = free_port()
    replay = subprocess.Popen([sys.executable, '-m', 'uav_dmpc.replay', str(tmp_path / 'run-bag'), '--rate', '2',
                               '--foxglove', str(port), '--wait-for-subscribers', '0'], cwd=repo,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        wait_for_port(port, 60, replay)
        clients = {p: subprocess.Popen(viewer(ws_protocol, port, p, timeout=30)[0], env=viewer(ws_protocol, port, p)[1],
                                       stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
                   for p in SUBPROTOCOLS}
        seen = {p: viewed(c) for p, c in clients.items()}
    finally:
        _, err = replay.communicate(timeout=60)
    assert replay.returncode == 0, err
    for p, got in seen.items():
        assert got['protocol'] == p and len(got['metrics']) >= 20, (p, len(got['metrics']))
        assert all(m.position_matching == pytest.approx(rows[int(m.tick)]['position_matching'], abs=1e-12)
                   for m in got['metrics'])


def test_a_rate_max_run_with_viewers_attached_equals_the_simulator(repo, tmp_path, domain_factory, ws_protocol):
    # a viewer on each subprotocol for the whole run (UAV 3's 50 ms a solve stretches 60 ticks to >= 3 s):
    # what the run computes is what it computes without them
    from helpers.runs import assert_same_run, simulate
    simulate(repo, tmp_path / 'sim', 60)
    port = free_port()
    run = bringup(repo, tmp_path / 'run', domain_factory(), '--rate', 'max', '--ticks', '60', '--inject-delay',
                  '3:0.05', '--foxglove', str(port), wait=False)
    wait_for_port(port, 60, run)
    clients = [subprocess.Popen(viewer(ws_protocol, port, p, count=10 ** 6)[0], env=viewer(ws_protocol, port, p)[1],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for p in SUBPROTOCOLS]
    stdout, stderr = run.communicate(timeout=300)
    assert run.returncode == 0, stderr
    seen = [viewed(c) for c in clients]           # the run's end closes their connections
    assert all(got['metrics'] for got in seen), [len(got['metrics']) for got in seen]
    assert_same_run(tmp_path / 'sim', tmp_path / 'run')


def test_a_client_offering_no_foxglove_subprotocol_is_refused_as_the_sdk_does():
    pytest.importorskip('foxglove')
    import websockets

    from uav_dmpc.ros.foxglove import FoxgloveRelay
    relay = FoxgloveRelay('127.0.0.1', 0, 'test')
    try:
        async def offer(protocols):
            try:
                async with websockets.connect(f'ws://127.0.0.1:{relay.port}', subprotocols=protocols) as ws:
                    return ws.subprotocol
            except websockets.InvalidStatus as exc:
                return exc.response.status_code
        # each client answered in the first name it offered that the live view speaks
        assert asyncio.run(offer(['foxglove.websocket.v1', 'foxglove.sdk.v1'])) == 'foxglove.websocket.v1'
        assert asyncio.run(offer(['x', 'foxglove.sdk.v1'])) == 'foxglove.sdk.v1'
        assert asyncio.run(offer(['foxglove.websocket.v2'])) == 400 and asyncio.run(offer(None)) == 400
    finally:
        relay.close()


def test_the_shipped_foxglove_layout_is_the_generated_one(repo):
    pytest.importorskip('foxglove')
    from uav_dmpc.ros.foxglove import layout
    shipped = json.loads((repo / 'config' / 'foxglove_layout.json').read_text())
    assert shipped == layout()
    text = json.dumps(shipped)
    for needed in ('/swarm/markers', '/swarm/metrics.velocity_consistency', '/swarm/metrics.safety',
                   '/swarm/status'):
        assert needed in text


def test_report_renders_in_headless_chromium(repo, tmp_path, domain_factory):
    # how fast it opens is measured by bench/report_load.py (speed lives in the benches, not in tests)
    pytest.importorskip('plotly')
    chromium = find_chromium()
    if chromium is None:
        pytest.skip('no chromium on this machine (Debian: apt-get install chromium; .ci/run installs it)')
    code, stdout, stderr = bringup(repo, tmp_path / 'run', domain_factory(), '--rate', 'max', report=True)
    assert code == 0, stderr
    page = tmp_path / 'run' / 'report.html'
    assert f'  report: {page}' in stdout
    assert page.stat().st_size < 10e6
    _, errors, plots, png = render(chromium, page.as_uri(), PROBE, timeout=120)
    (tmp_path / 'report.png').write_bytes(png)
    assert not errors, errors
    assert plots is not None, 'the page did not finish drawing its figures'
    by_id = {p['id']: p for p in plots}
    assert sorted(by_id) == ['margins', 'metrics', 'slack', 'trajectories-0', 'trajectories-3d-0'], sorted(by_id)
    # the paper run: the leader and 10 UAVs, 2 obstacles with two circles each, the UAVs and their horizons
    # slider: ticks 0, 2, ..., 200 (at most reporting.MAX_FRAMES = 200 positions, the last tick included)
    for name in ('trajectories-0', 'trajectories-3d-0'):
        assert by_id[name]['traces'] == 11 + 2 * 2 + 2 and by_id[name]['frames'] == 101, by_id[name]
    assert by_id['trajectories-0']['paths'] >= 11
    assert by_id['trajectories-3d-0']['canvases'] >= 1
    assert by_id['metrics']['traces'] == 6 + 2 + 2 and by_id['metrics']['paths'] >= 8    # + distances, events
    assert by_id['margins']['traces'] == 4 and by_id['margins']['paths'] >= 4
    assert by_id['slack']['traces'] == 4 and by_id['slack']['paths'] >= 4
    from matplotlib.image import imread
    image = imread(io.BytesIO(png))
    for name in ('trajectories-0', 'trajectories-3d-0'):     # drawn, not blank: many colours in its box
        x, y, w, h = (int(v) for v in by_id[name]['box'])
        region = image[y:y + h, x:x + w, :3]
        assert region.size and len(np.unique(region.reshape(-1, 3).round(2), axis=0)) > 20, name


def test_report_of_two_sources_overlays_them_and_bad_input_is_one_line(repo, tmp_path):
    pytest.importorskip('plotly')
    for name, weight in (('l43', '43'), ('l100', '100')):
        subprocess.run([sys.executable, '-m', 'uav_dmpc.sim', 'paper.yaml', '--ticks', '60', '--lambda', weight,
                        '--out', str(tmp_path / name), '--quiet'], cwd=repo, check=True, capture_output=True)
    out = subprocess.run([sys.executable, '-m', 'uav_dmpc.report', str(tmp_path / 'l43'), str(tmp_path / 'l100'),
                          '--labels', 'lambda 43', 'lambda 100', '--out', str(tmp_path / 'both.html')], cwd=repo,
                         capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    text = (tmp_path / 'both.html').read_text()
    assert text.count('"lambda 43"') >= 6 and text.count('"lambda 100"') >= 6   # each metric overlaid
    assert 'no predicted horizons' in text                                    # sim folders have no plans
    for args, words in ((['nowhere', '--out', str(tmp_path / 'x.html')], 'no such bag or folder'),
                        ([str(tmp_path / 'l43'), '--out', str(tmp_path)], 'is a folder'),
                        ([str(tmp_path / 'l43'), '--out', str(tmp_path / 'l43'), '--labels', 'a', 'b'],
                         'one --labels entry per source')):
        bad = subprocess.run([sys.executable, '-m', 'uav_dmpc.report', *args], cwd=repo, capture_output=True,
                             text=True)
        assert bad.returncode == 2 and words in bad.stderr and len(bad.stderr.strip().splitlines()) == 1, bad.stderr


def test_foxglove_on_a_port_in_use_is_refused_in_one_line_before_anything_starts(repo, tmp_path, domain_factory):
    with socket.socket() as taken:
        taken.bind(('127.0.0.1', 0))
        taken.listen()
        port = taken.getsockname()[1]
        for value, words in ((str(port), 'cannot serve there (Address already in use)'),
                             ('70000', 'a TCP port in 0..65535')):
            code, _, stderr = bringup(repo, tmp_path / 'run', domain_factory(), '--foxglove', value)
            assert code == 2 and words in stderr and len(stderr.strip().splitlines()) == 1, stderr
            assert not (tmp_path / 'run').exists()      # refused before the run folder or any process
