"""`evaluate` scores a swarm it did not fly, from a bag of Odometry written by rosbags alone."""
import csv
import subprocess
import sys

import numpy as np
import pytest
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from uav_dmpc.core.config import load_config
from uav_dmpc.core.metrics import MetricsValue, SwarmEvaluator
from uav_dmpc.core.simulator import Simulator

T0 = 1_700_000_000_000_000_000   # ns: an arbitrary epoch, as a real flight's clock gives


def write_odometry_bag(path, states, dt, topic='/uav{i}/odom', extra_topic=None):
    """A bag of nav_msgs/Odometry: ``states`` maps tick -> {uav: x}; one message per UAV and tick."""
    store = get_typestore(Stores.ROS2_JAZZY)
    Odometry = store.types['nav_msgs/msg/Odometry']
    Header, Time = store.types['std_msgs/msg/Header'], store.types['builtin_interfaces/msg/Time']
    PoseWC, Pose = store.types['geometry_msgs/msg/PoseWithCovariance'], store.types['geometry_msgs/msg/Pose']
    TwistWC, Twist = store.types['geometry_msgs/msg/TwistWithCovariance'], store.types['geometry_msgs/msg/Twist']
    Point, Quat = store.types['geometry_msgs/msg/Point'], store.types['geometry_msgs/msg/Quaternion']
    Vec = store.types['geometry_msgs/msg/Vector3']
    with Writer(path, version=8, storage_plugin=StoragePlugin.MCAP) as writer:
        uavs = sorted(states[0])
        conns = {i: writer.add_connection(topic.replace('{i}', str(i)), 'nav_msgs/msg/Odometry', typestore=store)
                 for i in uavs}
        if extra_topic:
            writer.add_connection(extra_topic, 'nav_msgs/msg/Odometry', typestore=store)
        for k in sorted(states):
            t = T0 + round(k * dt * 1e9)
            for i, x in states[k].items():
                msg = Odometry(
                    header=Header(stamp=Time(sec=t // 10**9, nanosec=t % 10**9), frame_id='world'),
                    child_frame_id=f'uav{i}/base_link',
                    pose=PoseWC(pose=Pose(position=Point(x=x[0], y=x[1], z=x[2]), orientation=Quat(x=0, y=0, z=0, w=1)),
                                covariance=np.zeros(36)),
                    twist=TwistWC(twist=Twist(linear=Vec(x=x[3], y=x[4], z=x[5]), angular=Vec(x=0, y=0, z=0)),
                                  covariance=np.zeros(36)))
                writer.write(conns[i], t, store.serialize_cdr(msg, 'nav_msgs/msg/Odometry'))


@pytest.fixture(scope='module')
def flown(repo):
    cfg = load_config(repo / 'config' / 'paper.yaml').with_overrides(ticks=40)
    result = Simulator(cfg).run()
    states = {k: {i: p.state for i, p in plans.items()} for k, plans in result.plans.items()}
    return cfg, states


def run_evaluate(repo, *args):
    return subprocess.run([sys.executable, '-m', 'uav_dmpc.evaluate', *map(str, args)], cwd=repo,
                          capture_output=True, text=True, timeout=120)


def test_evaluate_gives_the_cores_metrics_of_the_states_in_the_bag(repo, tmp_path, flown):
    cfg, states = flown
    # another stack's naming, to show the topic pattern
    write_odometry_bag(tmp_path / 'bag', states, cfg.dt, topic='/drone{i}/local_position/odom')
    out = tmp_path / 'eval'
    proc = run_evaluate(repo, tmp_path / 'bag', '--config', 'paper.yaml', '--odom-topic',
                        '/drone{i}/local_position/odom', '--out', out)
    assert proc.returncode == 0, proc.stderr
    assert '41 samples every 0.2 s' in proc.stdout
    rows = list(csv.DictReader(open(out / 'metrics.csv')))
    evaluator = SwarmEvaluator(cfg)
    assert len(rows) == 41
    for k, row in enumerate(rows):
        want = evaluator.evaluate(states[k][0], {i: x for i, x in states[k].items() if i})
        for name in MetricsValue.FIELDS:
            assert float(row[name]) == pytest.approx(getattr(want, name), abs=1e-9), (k, name)
    traj = list(csv.DictReader(open(out / 'trajectories.csv')))
    assert len(traj) == 41 * 11 and {r['status'] for r in traj} == {'observed'}
    assert (out / 'metrics.png').exists() and (out / 'config.yaml').exists()


def test_evaluate_between_samples_and_with_a_uav_missing(repo, tmp_path, flown):
    cfg, states = flown
    # reports at twice the rate, UAV 7 silent for ticks 10..20: it is absent there, scored elsewhere
    dense = {}
    for k in range(40):
        for h in (0, 1):
            a, b = states[k], states[k + 1]
            silent = range(20, 41)        # half-ticks 20..40 = ticks 10..20
            dense[2 * k + h] = {i: (a[i] + b[i]) / 2 if h else a[i] for i in a if not (i == 7 and 2 * k + h in silent)}
    dense[80] = states[40]
    write_odometry_bag(tmp_path / 'bag', dense, cfg.dt / 2)
    proc = run_evaluate(repo, tmp_path / 'bag', '--config', 'paper.yaml', '--max-gap', 0.3, '--out', tmp_path / 'e',
                        '--no-figures')
    assert proc.returncode == 0, proc.stderr
    traj = list(csv.DictReader(open(tmp_path / 'e' / 'trajectories.csv')))
    seven = sorted(int(r['tick']) for r in traj if r['uav'] == '7')
    assert 11 not in seven and 20 not in seven and 0 in seven and 40 in seven
    row = next(r for r in traj if r['uav'] == '3' and r['tick'] == '12')
    assert float(row['px']) == pytest.approx(states[12][3][0], abs=1e-9)


def test_evaluate_names_what_is_missing(repo, tmp_path, flown):
    cfg, states = flown
    write_odometry_bag(tmp_path / 'bag', {k: {i: x for i, x in s.items() if i != 4} for k, s in states.items()}, cfg.dt)
    proc = run_evaluate(repo, tmp_path / 'bag', '--config', 'paper.yaml', '--out', tmp_path / 'e')
    assert proc.returncode == 2 and 'no odometry of uav4 (looked on /uav4/odom)' in proc.stderr, proc.stderr
    assert 'Traceback' not in proc.stderr
    proc = run_evaluate(repo, tmp_path / 'bag', '--config', 'paper.yaml', '--odom-topic', '/uav/odom')
    assert proc.returncode == 2 and 'must contain {i}' in proc.stderr
