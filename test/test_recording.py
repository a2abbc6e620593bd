"""Runs recorded to rosbag2.

Complete, readable without uav_dmpc, replayable to the byte, exportable to the simulator's
CSVs, and plotted.
"""
import hashlib
import json
import os
import subprocess
import sys
import textwrap

import pytest
from helpers.domains import allocate_domain_id
from helpers.procs import reap, start_helper
from helpers.runs import STATE_COLUMNS, bringup, simulate

from uav_dmpc.storage.records import read_csv

TICKS = 40
HELPERS = os.path.join(os.path.dirname(__file__), 'helpers')


@pytest.fixture(scope='module')
def recorded(repo, tmp_path_factory):
    base = tmp_path_factory.mktemp('recorded')
    code, stdout, stderr = bringup(repo, base / 'run', allocate_domain_id(), '--rate', 'max', '--ticks', str(TICKS),
                                   record=base / 'bag')
    assert code == 0, stderr
    return base


def test_bag_holds_k_plus_1_messages_per_tick_topic_and_reads_without_uav_dmpc(recorded):
    # a fresh interpreter, outside the repo, with rosbags alone: the definitions come from the bag
    code = textwrap.dedent(f'''
        import json, sys
        from pathlib import Path
        project = lambda: [m for m in sys.modules if m.split('.')[0] in ('uav_dmpc', 'uav_dmpc_msgs')]
        assert not project()
        from rosbags.highlevel import AnyReader
        counts, states = {{}}, {{}}
        with AnyReader([Path({str(recorded / 'bag')!r})]) as r:
            for conn, t, raw in r.messages():
                counts[conn.topic] = counts.get(conn.topic, 0) + 1
                if conn.msgtype.endswith('PredictedTrajectory'):
                    m = r.deserialize(raw, conn.msgtype)
                    p, v = m.positions[0], m.velocities[0]
                    states[f'{{m.tick}},{{m.uav_id}}'] = [p.x, p.y, p.z, v.x, v.y, v.z]
        print(json.dumps({{'counts': counts, 'states': states}}))
        assert not project(), project()
    ''')
    proc = subprocess.run([sys.executable, '-c', code], cwd='/', capture_output=True, text=True, timeout=120,
                          env={'HOME': os.environ.get('HOME', '/root'), 'PATH': '/usr/bin:/bin'})
    assert proc.returncode == 0, proc.stderr
    data = json.loads(proc.stdout)
    per_tick = [f'/uav{i}/predicted_trajectory' for i in range(11)] + ['/swarm/metrics', '/swarm/markers']
    for topic in per_tick:
        assert data['counts'][topic] == TICKS + 1, topic
    assert data['counts']['/swarm/config'] == 1
    rows = read_csv(recorded / 'run' / 'trajectories.csv')
    assert len(rows) == len(data['states'])
    for r in rows:
        assert data['states'][f"{r['tick']},{r['uav']}"] == [r[c] for c in STATE_COLUMNS[:6]]
    assert (recorded / 'bag' / 'metadata.yaml').read_text().count('storage_identifier: mcap') == 1


def test_export_equals_the_simulator(repo, recorded, tmp_path):
    out = tmp_path / 'export'
    proc = subprocess.run([sys.executable, '-m', 'uav_dmpc.export', str(recorded / 'bag'), '--out', str(out)],
                          cwd=repo, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr + proc.stdout
    assert f'agree with the recorded /swarm/metrics at all {TICKS + 1} ticks' in proc.stdout
    simulate(repo, tmp_path / 'sim', TICKS)
    assert (out / 'metrics.csv').read_bytes() == (tmp_path / 'sim' / 'metrics.csv').read_bytes()
    strip = lambda p: [line.rsplit(',', 1)[0] for line in p.read_text().splitlines()]   # noqa: E731 (solve_time)
    assert strip(out / 'trajectories.csv') == strip(tmp_path / 'sim' / 'trajectories.csv')


def test_replay_republishes_the_recorded_bytes(repo, recorded, domain_factory):
    from uav_dmpc.storage.bag import read_bag
    topics = {'/swarm/metrics': 'uav_dmpc_msgs/msg/SwarmMetrics',
              '/uav3/predicted_trajectory': 'uav_dmpc_msgs/msg/PredictedTrajectory',
              '/swarm/markers': 'visualization_msgs/msg/MarkerArray', '/swarm/config': 'std_msgs/msg/String'}
    expected = {t: [] for t in topics}
    for topic, _, _, raw in read_bag(recorded / 'bag', set(topics)):
        expected[topic].append(hashlib.sha256(bytes(raw)).hexdigest())
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_factory()),
               PYTHONPATH=HELPERS + os.pathsep + os.environ.get('PYTHONPATH', ''))
    sink = start_helper([sys.executable, os.path.join(HELPERS, 'raw_sink.py'),
                         str(sum(map(len, expected.values())))] + [f'{t}={m}' for t, m in topics.items()],
                        'READY', env, text=True)
    try:
        replay = subprocess.run([sys.executable, '-m', 'uav_dmpc.replay', str(recorded / 'bag'), '--rate', '20',
                                 '--topics', *topics, '--wait-for-subscribers', '20'],
                                cwd=repo, env=env, capture_output=True, text=True, timeout=120)
        assert replay.returncode == 0, replay.stderr
        out, _ = sink.communicate(timeout=120)
    finally:
        reap(sink)
    assert json.loads(out.strip().splitlines()[-1]) == expected


def test_plot_writes_the_papers_figures_from_a_bag_and_from_folders(repo, recorded, tmp_path):
    out = tmp_path / 'figs'
    proc = subprocess.run([sys.executable, '-m', 'uav_dmpc.plot', str(recorded / 'bag'), str(recorded / 'run'),
                           '--labels', 'bag', 'csv', '--out', str(out)],
                          cwd=repo, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    names = {p.name for p in out.glob('*.png')}
    for label in ('bag', 'csv'):
        assert {f'{label}_trajectories_2d.png', f'{label}_trajectories_3d.png', f'{label}_speeds.png'} <= names
    assert {'metrics.png', 'comparison.png'} <= names
    for p in out.glob('*.png'):
        assert p.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n' and p.stat().st_size > 20_000
    bad = subprocess.run([sys.executable, '-m', 'uav_dmpc.plot', str(tmp_path / 'nothing'), '--out', str(out)],
                         cwd=repo, capture_output=True, text=True, timeout=60)
    assert bad.returncode == 2 and 'no such bag or folder' in bad.stderr


def test_the_bag_records_each_topic_with_the_qos_its_publishers_use(recorded):
    from rosbags.rosbag2 import Reader

    from uav_dmpc.ros import interface
    with Reader(recorded / 'bag') as reader:
        offered = {c.topic: c.ext.offered_qos_profiles[0] for c in reader.connections}
    for topic in interface.run_topics(range(1, 11)):
        qos = offered[interface.absolute(topic.name)]
        assert qos.depth == topic.qos.depth, topic.name
        assert (qos.durability.name == 'TRANSIENT_LOCAL') == topic.qos.latched, topic.name
        assert qos.reliability.name == 'RELIABLE'
    assert offered['/swarm/status'].depth == 20 and offered['/swarm/config'].depth == 1


def test_export_answers_an_out_that_is_a_file_with_one_line(repo, recorded, tmp_path):
    target = tmp_path / 'a_file'
    target.write_text('x')
    proc = subprocess.run([sys.executable, '-m', 'uav_dmpc.export', str(recorded / 'bag'), '--out', str(target)],
                          cwd=repo, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and proc.stderr.count('\n') == 1 and 'is not a directory' in proc.stderr


@pytest.mark.parametrize('tool', ['export', 'plot', 'report', 'evaluate'])
def test_the_offline_tools_run_without_loading_rclpy(repo, recorded, tmp_path, tool):
    # issue 18, item 6: reading bags and folders needs no ROS runtime (importlib and lazy imports count:
    # what is checked is sys.modules when the tool has finished)
    out = tmp_path / 'out'
    args = {'export': [str(recorded / 'bag'), '--out', str(out)],
            'plot': [str(recorded / 'run'), str(recorded / 'bag'), '--out', str(out)],
            'report': [str(recorded / 'run'), str(recorded / 'bag'), '--out', str(tmp_path / 'r.html')],
            'evaluate': [str(recorded / 'bag'), '--config', 'paper.yaml', '--out', str(out)]}[tool]
    code = textwrap.dedent(f'''
        import runpy, sys
        sys.argv = ['uav_dmpc.{tool}', *{args!r}]
        try:
            runpy.run_module('uav_dmpc.{tool}', run_name='__main__')
        except SystemExit as exc:
            assert not exc.code, exc.code
        loaded = sorted(m for m in sys.modules if m == 'rclpy' or m.startswith('rclpy.'))
        print('rclpy modules:', loaded)
    ''')
    done = subprocess.run([sys.executable, '-c', code], cwd=repo, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip().splitlines()[-1] == 'rclpy modules: []', done.stdout


def test_the_offline_tools_run_on_a_real_bag_with_rclpy_unimportable(recorded, tmp_path):
    # issue 18 item 6: sys.modules['rclpy'] = None makes any import of rclpy, however spelt, an ImportError;
    # the four tools run one after the other in one interpreter
    bag, run = recorded / 'bag', recorded / 'run'
    calls = {'export': [bag, '--out', tmp_path / 'export'], 'plot': [bag, '--out', tmp_path / 'plot'],
             'report': [bag, '--out', tmp_path / 'report' / 'report.html'],
             'evaluate': [bag, '--config', run / 'config.yaml', '--out', tmp_path / 'evaluate']}
    (tmp_path / 'report').mkdir()
    code = textwrap.dedent(f"""
        import runpy, sys
        sys.modules['rclpy'] = None
        for tool, args in {({t: [str(a) for a in args] for t, args in calls.items()})!r}.items():
            sys.argv = ['uav_dmpc.' + tool, *args]
            try:
                runpy.run_module('uav_dmpc.' + tool, run_name='__main__')
            except SystemExit as stop:
                assert not stop.code, (tool, stop.code)
        assert sys.modules['rclpy'] is None
    """)
    proc = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    for tool in calls:
        assert any((tmp_path / tool).iterdir()), (tool, proc.stdout)
