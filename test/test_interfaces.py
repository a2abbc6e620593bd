"""The interface package: it imports with no environment set by hand, and its messages cross processes intact."""
import json
import os
import subprocess
import sys

from helpers.echo_types import sample_messages
from helpers.procs import reap, start_helper

from uav_dmpc.ros.introspection import message_to_dict as message_to_ordereddict

HELPER = os.path.join(os.path.dirname(__file__), 'helpers', 'echo_types.py')


def test_interface_module_imports_in_a_clean_interpreter(repo):
    env = {'HOME': os.environ.get('HOME', '/root'), 'PATH': '/usr/bin:/bin'}
    code = ('from uav_dmpc_msgs.msg import PredictedTrajectory, SwarmMetrics, AgentStatus;'
            'm = PredictedTrajectory(); assert m.STATUS_FALLBACK == 1; print(SwarmMetrics().__class__.__name__)')
    out = subprocess.run([sys.executable, '-c', code], env=env, capture_output=True, text=True, timeout=60, cwd='/')
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == 'SwarmMetrics'


def test_messages_arrive_field_for_field_in_another_process():
    env = dict(os.environ, PYTHONPATH=os.path.dirname(__file__) + os.pathsep + os.environ.get('PYTHONPATH', ''))
    sub = start_helper([sys.executable, HELPER, 'sub'], 'READY', env, text=True)
    try:
        pub = subprocess.run([sys.executable, HELPER, 'pub'], env=env, timeout=60, capture_output=True, text=True)
        assert pub.returncode == 0, pub.stderr
        out, _ = sub.communicate(timeout=60)
    finally:
        reap(sub)
    got = json.loads(out.strip().splitlines()[-1])
    traj, metrics = sample_messages()
    expected_traj = json.loads(json.dumps(message_to_ordereddict(traj), default=str))
    expected_metrics = json.loads(json.dumps(message_to_ordereddict(metrics), default=str))
    assert got['trajectory'] == expected_traj
    assert got['metrics'] == expected_metrics
    assert got['trajectory']['late_neighbours'] == [5, 9]
    assert got['metrics']['min_obstacle_distance'] == float('inf')


def test_a_plan_decodes_the_same_from_a_live_message_and_from_its_recorded_bytes():
    # the bag path used to drop late_neighbours / late_count: now one decoder serves both
    from rclpy.serialization import serialize_message

    from uav_dmpc.ros.conversions import msg_to_metrics, msg_to_plan
    from uav_dmpc.ros.interface import METRICS_TYPE, TRAJECTORY_TYPE
    from uav_dmpc.storage.bag import deserialize
    traj, metrics = sample_messages()
    live, recorded = msg_to_plan(traj), msg_to_plan(deserialize(serialize_message(traj), TRAJECTORY_TYPE))
    assert recorded == live and recorded.late_neighbours == (5, 9) and recorded.late_count == 4
    assert (recorded.states == live.states).all() and (recorded.inputs == live.inputs).all()
    assert msg_to_metrics(deserialize(serialize_message(metrics), METRICS_TYPE)) == msg_to_metrics(metrics)


def test_a_malformed_plan_is_a_message_error_not_a_crash():
    import pytest

    from uav_dmpc.core.errors import MessageError
    from uav_dmpc.ros.conversions import msg_to_plan
    traj, _ = sample_messages()
    traj.accelerations = traj.accelerations[:2]
    with pytest.raises(MessageError, match='6 positions, 6 velocities, 2 accelerations'):
        msg_to_plan(traj)
