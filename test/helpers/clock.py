"""Test helper process: a simulated clock on /clock, as a simulator or `ros2 bag play --clock` publishes it.

    python clock.py START_S SPEED

Publishes rosgraph_msgs/Clock every 5 ms of wall time: START_S seconds of ROS time at its start,
advancing SPEED seconds per wall second. It prints PUBLISHING once its publisher is up, before
the run that uses the clock is started, and publishes until killed.
"""
import sys
import time

import rclpy
from rosgraph_msgs.msg import Clock

from uav_dmpc.ros.conversions import time_of
from uav_dmpc.ros.environment import apply_dds_environment


def main():
    start_ns, speed = round(float(sys.argv[1]) * 1e9), float(sys.argv[2])
    apply_dds_environment()
    rclpy.init()
    node = rclpy.create_node('sim_clock')
    pub = node.create_publisher(Clock, '/clock', 10)
    t0 = time.monotonic()
    print('PUBLISHING', flush=True)
    try:
        while True:
            pub.publish(Clock(clock=time_of(start_ns + round((time.monotonic() - t0) * speed * 1e9))))
            time.sleep(0.005)
    except KeyboardInterrupt:
        pass


if __name__ == '__main__':
    main()
