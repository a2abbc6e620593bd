"""Zombie Fast DDS files are removed, live ones kept."""
import fcntl
import os
import time

from uav_dmpc.ros.shm import clean_zombies


def touch(d, name, age=10.0):
    p = d / name
    p.write_bytes(b'x')
    t = time.time() - age
    os.utime(p, (t, t))
    return p


def test_unlocked_segments_and_ports_go_locked_ones_stay(tmp_path):
    for n in ('fastrtps_0123456789abcdef', 'fastrtps_0123456789abcdef_el',
              'fastrtps_port7004', 'fastrtps_port7004_sl', 'sem.fastrtps_port7004_mutex',
              'fastrtps_fedcba9876543210', 'fastrtps_fedcba9876543210_el', 'unrelated'):
        touch(tmp_path, n)
    held = open(tmp_path / 'fastrtps_fedcba9876543210_el', 'ab')
    fcntl.flock(held, fcntl.LOCK_EX)   # a live owner
    try:
        removed = set(clean_zombies(tmp_path))
    finally:
        held.close()
    assert removed == {'fastrtps_0123456789abcdef', 'fastrtps_0123456789abcdef_el', 'fastrtps_port7004',
                       'fastrtps_port7004_sl', 'sem.fastrtps_port7004_mutex'}
    assert sorted(os.listdir(tmp_path)) == ['fastrtps_fedcba9876543210', 'fastrtps_fedcba9876543210_el', 'unrelated']


def test_lockless_file_goes_unless_open_and_fresh_files_stay(tmp_path):
    touch(tmp_path, 'fastrtps_port7410')
    touch(tmp_path, 'fastrtps_port7412')
    touch(tmp_path, 'fastrtps_port7414', age=0.0)   # being created by a peer right now
    # /proc shows files under /dev/shm only; a file open elsewhere is judged by its name there
    assert set(clean_zombies(tmp_path)) == {'fastrtps_port7410', 'fastrtps_port7412'}
    assert os.listdir(tmp_path) == ['fastrtps_port7414']


def test_a_fresh_zombie_is_reported_for_a_second_pass(tmp_path):
    touch(tmp_path, 'fastrtps_port7009', age=0.0)
    young = []
    assert clean_zombies(tmp_path, young=young) == [] and young == ['fastrtps_port7009']
    assert clean_zombies(tmp_path, min_age=0.0) == ['fastrtps_port7009']
