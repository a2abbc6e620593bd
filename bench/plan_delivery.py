"""What a plan's delivery costs through DDS: between two nodes of one process, and between two processes.

A paper plan's bytes (ros.conversions.plan_to_cdr) published --count times on a plan topic's QoS
to a raw subscription, one at a time (the next once the last has arrived), on the EventsExecutor
the nodes use. In one process: the CPU of the publish, the take and the callback together, per
plan (what an agent group's agents pay for each other's plans). Between processes: the
publisher's and the subscriber's CPU per plan, each from its own process' accounting. The
callback does nothing: reading and checking the plan (bench/tick_breakdown.py's 'plan in') is
apart.

    python bench/plan_delivery.py [--count 5000] [--domain-id 95]
"""
import argparse
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))


def cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def plan_bytes() -> bytes:
    from uav_dmpc.core.config import load_config
    from uav_dmpc.core.simulator import Simulator
    from uav_dmpc.ros.conversions import plan_to_cdr
    cfg = load_config(REPO / 'config' / 'paper.yaml').with_overrides(ticks=3)
    return plan_to_cdr(Simulator(cfg).run().plans[2][3], cfg.dt, 0, 7)


def subscriber(count: int) -> int:
    """The other process: take ``count`` plans, then print the CPU per plan spent taking them."""
    import rclpy
    from rclpy.experimental import EventsExecutor

    from uav_dmpc.ros import interface
    rclpy.init()
    node = rclpy.create_node('plan_delivery_sub')
    topic = interface.trajectory(3)
    got = [0]
    node.create_subscription(topic.msg_class, topic.name, lambda _: got.__setitem__(0, got[0] + 1), topic.profile(),
                             raw=True)
    executor = EventsExecutor()
    executor.add_node(node)
    print('READY', flush=True)
    start, end = cpu(), time.monotonic() + 120
    while got[0] < count and time.monotonic() < end:
        executor.spin_once(timeout_sec=0.1)
    print(f'{(cpu() - start) / max(got[0], 1)} {got[0]}', flush=True)
    return 0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--count', type=int, default=5000)
    ap.add_argument('--domain-id', type=int, default=95)
    ap.add_argument('--subscriber', action='store_true', help=argparse.SUPPRESS)
    ns = ap.parse_args()
    os.environ['ROS_DOMAIN_ID'] = str(ns.domain_id)
    from uav_dmpc.ros.environment import apply_dds_environment
    apply_dds_environment()
    if ns.subscriber:
        return subscriber(ns.count)
    import rclpy
    from rclpy.experimental import EventsExecutor

    from uav_dmpc.ros import interface
    data = plan_bytes()
    topic = interface.trajectory(3)
    rclpy.init()
    executor = EventsExecutor()
    publisher_node, reader_node = rclpy.create_node('plan_delivery_pub'), rclpy.create_node('plan_delivery_sub_here')
    publisher = publisher_node.create_publisher(topic.msg_class, topic.name, topic.profile())
    got = [0]
    sub = reader_node.create_subscription(topic.msg_class, topic.name, lambda _: got.__setitem__(0, got[0] + 1),
                                          topic.profile(), raw=True)
    executor.add_node(publisher_node)
    executor.add_node(reader_node)
    deadline = time.monotonic() + 10
    while publisher.get_subscription_count() < 1 and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)
    start = cpu()
    for i in range(ns.count):
        publisher.publish(data)
        while got[0] <= i:
            executor.spin_once(timeout_sec=1.0)
    in_process = (cpu() - start) / ns.count
    reader_node.destroy_subscription(sub)

    other = subprocess.Popen([sys.executable, __file__, '--subscriber', '--count', str(ns.count), '--domain-id',
                              str(ns.domain_id)], stdout=subprocess.PIPE, text=True)
    try:
        ready = other.stdout.readline() if other.stdout else ''   # the child prints READY or exits
        if ready.strip() != 'READY':
            raise SystemExit('the subscriber process did not start')
        deadline = time.monotonic() + 10
        while publisher.get_subscription_count() < 1 and time.monotonic() < deadline:
            time.sleep(0.05)
        time.sleep(0.5)     # the match settles both ways before the first plan
        start = cpu()
        for _ in range(ns.count):
            publisher.publish(data)
            time.sleep(0.0005)      # one at a time: the reader keeps up, as an agent's neighbour does
        sent = (cpu() - start) / ns.count
        out, _ = other.communicate(timeout=150)
    finally:
        if other.poll() is None:
            other.kill()
            other.wait(timeout=10)
    taken, count = out.split()
    rclpy.try_shutdown()
    print(f'a paper plan ({len(data)} bytes), {ns.count} deliveries each, CPU per plan:')
    print(f'  two nodes of one process (publish + take + callback): {in_process * 1e6:.1f} us')
    print(f'  two processes: the publisher {sent * 1e6:.1f} us (0.5 ms sleeps between plans included), '
          f'the subscriber {float(taken) * 1e6:.1f} us ({count} taken)')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
