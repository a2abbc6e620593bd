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


def test_every_reason_to_drop_a_plan_has_its_own_typed_kind(repo):
    # the counts bringup, nodes.csv / drops.csv and the benches read are typed (DropKind), not read back
    # out of the reason's words: 'a slack that is not finite' once counted as whichever word came first
    import copy
    import math

    from uav_dmpc.core.config import load_config
    from uav_dmpc.ros.validation import DropKind, drops_summary, plan_problem
    cfg = load_config(repo / 'config' / 'paper.yaml')
    traj, _ = sample_messages()
    traj.leader_tick = -1
    window = (40, 44)
    assert plan_problem(traj, cfg, 7, window) is None

    def kind(change, uav=7, ticks=window, run_id=0):
        msg = copy.deepcopy(traj)
        change(msg)
        problem = plan_problem(msg, cfg, uav, ticks, run_id)
        return problem.kind if problem else None

    def set_(field, value):
        return lambda m: setattr(m, field, value)

    def nan_x(m):
        m.positions[2].x = math.nan

    assert kind(lambda m: None, uav=3) == DropKind.UAV_ID
    assert kind(lambda m: None, run_id=5) == DropKind.RUN_ID
    assert kind(lambda m: None, ticks=(0, 10)) == DropKind.TICK
    assert kind(lambda m: setattr(m, 'accelerations', m.accelerations[:2])) == DropKind.SHAPE
    assert kind(set_('dt', 0.1)) == DropKind.DT
    assert kind(nan_x) == DropKind.NOT_FINITE
    assert kind(set_('status', 77)) == DropKind.STATUS
    assert kind(set_('slack_speed', math.nan)) == DropKind.NOT_FINITE
    assert kind(set_('slack_speed', -1.0)) == DropKind.SLACK
    assert kind(set_('leader_tick', 43)) == DropKind.LEADER_TICK
    from uav_dmpc_msgs.msg import DropCount
    assert all(getattr(DropCount, f'KIND_{kind.name}') == kind for kind in DropKind)   # the enum is the message's
    text = drops_summary([('/uav3/predicted_trajectory', DropKind.TICK, 2), ('/uav3/predicted_trajectory',
                                                                            DropKind.NOT_FINITE, 1)])
    assert text == 'dropped 3 invalid messages (/uav3/predicted_trajectory: 1 not-finite, 2 tick)'


def test_a_tilted_vehicles_odometry_carries_its_twist_in_the_body_frame():
    import numpy as np
    from builtin_interfaces.msg import Time

    from uav_dmpc.core.plant import Attitude
    from uav_dmpc.ros.conversions import odometry_to_state, state_to_odometry
    yawed = Attitude((0.0, 0.0, np.sin(np.pi / 4), np.cos(np.pi / 4)), (0.0, 0.0, 0.5))   # 90 deg about z
    x = np.array([1.0, 2.0, 3.0, 2.5, 0.0, 0.1])
    msg = state_to_odometry(3, x, Time(), yawed)
    body = msg.twist.twist.linear
    np.testing.assert_allclose([body.x, body.y, body.z], [0.0, -2.5, 0.1], atol=1e-12)   # world x is body -y
    assert msg.twist.twist.angular.z == 0.5
    np.testing.assert_allclose(odometry_to_state(msg), x, atol=1e-12)
    level = state_to_odometry(3, x, Time())
    assert level.pose.pose.orientation.w == 1.0 and odometry_to_state(level).tolist() == x.tolist()


def test_odometry_written_and_read_as_bytes_is_what_rclpy_serializes_and_decodes():
    """The world's odometry bytes (ros.cdr.odometry_cdr) and every node's reading of them (read_odometry).

    UAV ids of 1 to 4 digits move the alignment after child_frame_id; level and tilted vehicles,
    stamps of every size. CDR's padding is left unset by rclpy, so bytes are compared through the
    message they decode to. A foreign publisher's odometry (covariances set) reads as rclpy's does.
    """
    import numpy as np
    import pytest
    from builtin_interfaces.msg import Time
    from nav_msgs.msg import Odometry
    from rclpy.serialization import deserialize_message, serialize_message

    from uav_dmpc.core.plant import Attitude
    from uav_dmpc.ros.cdr import CdrError, read_odometry
    from uav_dmpc.ros.conversions import (
        odometry_to_state,
        report_to_odometry,
        report_to_odometry_cdr,
        state_to_odometry,
        state_to_odometry_cdr,
    )
    rng = np.random.default_rng(11)
    cases = 0
    for uav in (0, 7, 12, 345, 1000):
        q = rng.normal(size=4)
        for attitude in (None, Attitude(tuple(q / np.linalg.norm(q)), tuple(rng.normal(size=3)))):
            stamp = Time(sec=int(rng.integers(0, 2**31)), nanosec=int(rng.integers(0, 10**9)))
            x = rng.normal(size=6) * 40
            pairs = ((state_to_odometry(uav, x, stamp, attitude), state_to_odometry_cdr(uav, x, stamp, attitude)),
                     (report_to_odometry(uav, x, stamp, attitude), report_to_odometry_cdr(uav, x, stamp, attitude)))
            for typed, mine in pairs:
                wire = serialize_message(typed)
                assert len(mine) == len(wire)
                assert deserialize_message(mine, Odometry) == typed
                read = read_odometry(wire)
                assert read.child_frame_id == typed.child_frame_id and read.header.frame_id == 'world'
                assert (read.header.stamp.sec, read.header.stamp.nanosec) == (stamp.sec, stamp.nanosec)
                assert odometry_to_state(read).tolist() == odometry_to_state(typed).tolist()
                cases += 1
    assert cases == 20
    foreign = Odometry(child_frame_id='px4/base_link')
    foreign.pose.covariance = list(rng.normal(size=36))
    foreign.twist.covariance = list(rng.normal(size=36))
    foreign.pose.pose.position.x, foreign.twist.twist.linear.y, foreign.pose.pose.orientation.w = 1.5, -2.0, 1.0
    assert odometry_to_state(read_odometry(serialize_message(foreign))).tolist() == [1.5, 0, 0, 0, -2.0, 0]
    whole = serialize_message(foreign)
    for broken in (whole[:-8], whole + bytes(8), b'\x00\x00' + whole[2:], whole[:3]):
        with pytest.raises(CdrError):
            read_odometry(broken)


def test_a_command_written_and_read_as_bytes_is_what_rclpy_serializes_and_decodes():
    """The agents' commands (command_to_cdr) and the world's reading of them (read_accel_stamped), against rclpy."""
    import numpy as np
    import pytest
    from geometry_msgs.msg import AccelStamped
    from rclpy.serialization import deserialize_message, serialize_message

    from uav_dmpc.ros.cdr import CdrError, read_accel_stamped
    from uav_dmpc.ros.conversions import command_to_cdr, command_to_msg, msg_to_command, time_of
    rng = np.random.default_rng(5)
    for _ in range(10):
        u, stamp = rng.normal(size=3) * 5, time_of(int(rng.integers(0, 2**31 * 10**9)))
        typed, mine = command_to_msg(u, stamp), command_to_cdr(u, stamp)
        wire = serialize_message(typed)
        assert len(mine) == len(wire) and deserialize_message(mine, AccelStamped) == typed
        read = read_accel_stamped(wire)
        assert msg_to_command(read).tolist() == msg_to_command(typed).tolist() == u.tolist()
        assert read.header.stamp == (stamp.sec, stamp.nanosec) and read.header.frame_id == 'world'
    foreign = AccelStamped()
    foreign.header.frame_id = 'a_much_longer_frame_id'
    foreign.accel.angular.z = 2.0
    foreign.accel.linear.x = -1.0
    assert msg_to_command(read_accel_stamped(serialize_message(foreign))).tolist() == [-1.0, 0.0, 0.0]
    whole = serialize_message(foreign)
    for broken in (whole[:-8], whole + bytes(8), whole[:3]):
        with pytest.raises(CdrError):
            read_accel_stamped(broken)


def test_a_plan_longer_than_any_of_the_run_is_dropped_by_its_byte_count(repo):
    # the recorder drops them undecoded: a flood of 500-point plans once made it lose the run's own
    import copy

    from geometry_msgs.msg import Point
    from rclpy.serialization import serialize_message

    from uav_dmpc.core.config import load_config
    from uav_dmpc.ros.validation import DropKind, plan_bytes_problem
    cfg = load_config(repo / 'config' / 'paper.yaml')
    traj, _ = sample_messages()
    traj.late_neighbours = list(range(len(cfg.uavs)))
    traj.solver_status = 'time budget: stopped after 12.3 ms; ' * 40      # a long status (1.4 kB) still fits
    assert plan_bytes_problem(len(serialize_message(traj)), cfg) is None
    big = copy.deepcopy(traj)
    big.positions = [Point() for _ in range(500)]
    problem = plan_bytes_problem(len(serialize_message(big)), cfg)
    assert problem is not None and problem.kind == DropKind.SHAPE and 'more than a plan of this run' in problem.reason


def test_the_markers_written_directly_are_the_bytes_rclpy_serializes_and_their_stamps_read_back(repo):
    """ros.markers.swarm_markers_cdr, which the metrics node publishes, against rclpy's serializer.

    Lengths, ids, namespaces and frame ids of every length (each string moves the alignment of what
    follows), horizons and none, obstacles shown, gone and deleted. CDR's padding bytes are left
    unset by rclpy, so the bytes are compared through the message they decode to.
    """
    import numpy as np
    import pytest
    from builtin_interfaces.msg import Time
    from geometry_msgs.msg import Point
    from rclpy.serialization import deserialize_message, serialize_message
    from std_msgs.msg import ColorRGBA, Header
    from visualization_msgs.msg import Marker, MarkerArray, UVCoordinate

    from uav_dmpc.core.config import load_config
    from uav_dmpc.core.plan import Plan
    from uav_dmpc.ros.cdr import CdrError
    from uav_dmpc.ros.markers import read_marker_stamps, swarm_markers, swarm_markers_cdr
    cfg = load_config(repo / 'config' / 'paper.yaml')
    rng = np.random.default_rng(7)
    cases = 0
    for count in (0, 1, 4, 11):
        for horizon in (0, 1, 20):
            plans = {i: Plan(i, 3, rng.normal(size=(horizon + 1, 6)) * 30, np.zeros((horizon, 3)))
                     for i in range(count)}
            for frame in ('', 'w', 'world', 'map_0'):
                obstacles = rng.uniform(-50, 50, size=(int(rng.integers(0, 4)), 2))
                radii = rng.uniform(0, 2, size=len(obstacles))
                header = Header(stamp=Time(sec=int(rng.integers(0, 2**31)), nanosec=int(rng.integers(0, 10**9))),
                                frame_id=frame)
                gone = int(rng.integers(0, 6))
                typed = serialize_message(swarm_markers(header, plans, obstacles, cfg.safety, radii=radii, gone=gone))
                mine = swarm_markers_cdr(header, plans, obstacles, cfg.safety, radii=radii, gone=gone)
                assert len(mine) == len(typed), (count, horizon, frame)
                decoded = deserialize_message(typed, MarkerArray)
                assert deserialize_message(mine, MarkerArray) == decoded
                # what the recorder reads of them: every marker's stamp, the whole array walked
                assert read_marker_stamps(typed) == read_marker_stamps(mine) == tuple(
                    (m.header.stamp.sec, m.header.stamp.nanosec) for m in decoded.markers)
                cases += 1
    assert cases == 48
    # a foreign publisher's markers, with every field the writer leaves empty set
    full = Marker(ns='n', id=3, text='label', mesh_resource='package://m.dae', texture_resource='t.png')
    full.header.stamp = Time(sec=5, nanosec=7)
    full.points = [Point(x=1.0), Point(y=2.0)]
    full.colors = [ColorRGBA(r=1.0)]
    full.texture.format, full.texture.data = 'png', bytes(range(13))
    full.uv_coordinates = [UVCoordinate(u=0.5, v=0.25)] * 3
    full.mesh_file.filename, full.mesh_file.data = 'm.dae', bytes(9)
    other = Marker()
    other.header.stamp = Time(sec=6)
    array = serialize_message(MarkerArray(markers=[full, other, full]))
    assert read_marker_stamps(array) == ((5, 7), (6, 0), (5, 7))
    for cut in range(4, len(array) - 3, 11):
        with pytest.raises(CdrError):
            read_marker_stamps(array[:cut])
    with pytest.raises(CdrError):
        read_marker_stamps(array + bytes(8))


def test_a_plan_written_and_read_as_bytes_is_what_rclpy_serializes_and_decodes_and_broken_bytes_are_an_error():
    """Plans as bytes, both ways, against rclpy.

    ros.cdr.read_trajectory, which every node's plan subscription uses, against rclpy's deserializer;
    ros.conversions.plan_to_cdr, which the agents and the leader publish, against its serializer (through
    the message the bytes decode to: CDR's padding is left unset by rclpy).
    """
    import numpy as np
    import pytest
    from rclpy.serialization import deserialize_message, serialize_message

    from uav_dmpc.core.plan import Plan
    from uav_dmpc.core.scheme import LeaderEstimate
    from uav_dmpc.ros.cdr import CdrError, read_trajectory
    from uav_dmpc.ros.conversions import msg_to_plan, plan_to_cdr, plan_to_msg, time_of
    from uav_dmpc_msgs.msg import PredictedTrajectory
    rng = np.random.default_rng(3)
    written = 0
    fields = ('uav_id', 'tick', 'status', 'solver_status', 'solve_time', 'cost', 'iterations', 'fallback_count',
              'late_neighbours', 'late_count', 'slack', 'disturbance', 'command_count')
    for horizon in (0, 1, 20):
        for late in ((), (3,), (1, 2, 7)):
            for text in ('', 'Solve_Succeeded', 'x' * 13):
                estimate = LeaderEstimate(int(rng.integers(0, 99)), rng.normal(size=6)) if late else LeaderEstimate()
                plan = Plan(4, 17, rng.normal(size=(horizon + 1, 6)), rng.normal(size=(horizon, 3)), 'fallback', text,
                            0.00123, 45.6, 9, 2, late, 2 * len(late), estimate, (0.1, 0.0, 3.0, 0.4),
                            (0.5, -0.25, 1.0), 3)
                raw = serialize_message(plan_to_msg(plan, 0.2, 123456789, run_id=0xABCDEF0123))
                theirs, mine = deserialize_message(raw, PredictedTrajectory), read_trajectory(raw, 64)
                ours = plan_to_cdr(plan, 0.2, 123456789, run_id=0xABCDEF0123)
                assert len(ours) == len(raw) and deserialize_message(ours, PredictedTrajectory) == theirs
                stamped = plan_to_msg(plan, 0.2)
                stamped.header.stamp = time_of(7 * 10**9 + 5)
                assert deserialize_message(plan_to_cdr(plan, 0.2, stamp=time_of(7 * 10**9 + 5)),
                                           PredictedTrajectory) == stamped
                written += 1
                a, b = msg_to_plan(theirs), msg_to_plan(mine)
                assert all(getattr(a, f) == getattr(b, f) for f in fields)
                assert np.array_equal(a.states, b.states) and np.array_equal(a.inputs, b.inputs)
                assert a.leader_estimate.tick == b.leader_estimate.tick
                assert np.array_equal(a.leader_estimate.state, b.leader_estimate.state)
                assert (mine.run_id, mine.dt, mine.header.stamp.sec, mine.header.stamp.nanosec, mine.header.frame_id) \
                    == (theirs.run_id, theirs.dt, theirs.header.stamp.sec, theirs.header.stamp.nanosec,
                        theirs.header.frame_id)
    assert written == 27
    for cut in range(4, len(raw), 7):
        with pytest.raises(CdrError):
            read_trajectory(raw[:cut], 64)
    with pytest.raises(CdrError, match='at most 5'):
        read_trajectory(raw, 5)


def test_a_node_writes_its_lines_as_rclpy_does_and_throttles_them_per_call_site(tmp_path):
    """ros.logs: the same line through the same rcutils call, the caller read from its frame; ``every`` per line."""
    import os
    import subprocess
    import sys
    import textwrap
    script = textwrap.dedent('''
        import rclpy
        from uav_dmpc.ros.logs import NodeLog
        rclpy.init()
        node = rclpy.create_node('probe')
        log = NodeLog(node.get_logger())
        node.get_logger().warning('by rclpy')
        log.warning('by NodeLog')
        for i in range(5):
            log.warning(f'throttled {i}', every=60.0)   # one line a minute from this line: the first
        for i in range(2):
            log.info(f'twice {i}')
        log.error('an error')
        rclpy.shutdown()
    ''')
    env = {**os.environ, 'RCUTILS_CONSOLE_OUTPUT_FORMAT': '[{severity}] [{name}] [{function_name}:{line_number}]: '
           '{message}', 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'}
    out = subprocess.run([sys.executable, '-c', script], capture_output=True, text=True, timeout=60, env=env)
    assert out.returncode == 0, out.stderr
    lines = out.stderr.strip().splitlines()
    assert lines == ['[WARN] [probe] [<module>:7]: by rclpy', '[WARN] [probe] [<module>:8]: by NodeLog',
                     '[WARN] [probe] [<module>:10]: throttled 0', '[INFO] [probe] [<module>:12]: twice 0',
                     '[INFO] [probe] [<module>:12]: twice 1', '[ERROR] [probe] [<module>:13]: an error'], lines
