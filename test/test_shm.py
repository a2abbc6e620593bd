"""Zombie Fast DDS files are removed, live ones kept."""
import fcntl
import os
import time

from uav_dmpc.ros.shm import SHM, clean_zombies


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


# Lock-less files are judged in use by their name in /proc: the tests use port numbers (< 100)
# no Fast DDS participant opens, so live runs on this machine cannot make them flaky.


def test_lockless_files_go_but_fresh_ones_stay(tmp_path):
    touch(tmp_path, 'fastrtps_port11')
    touch(tmp_path, 'fastrtps_port12')
    touch(tmp_path, 'fastrtps_port14', age=0.0)   # being created by a peer right now
    assert set(clean_zombies(tmp_path)) == {'fastrtps_port11', 'fastrtps_port12'}
    assert os.listdir(tmp_path) == ['fastrtps_port14']


def test_a_lockless_file_a_process_holds_open_stays():
    # /proc/<pid>/fd shows which /dev/shm files are open, so this runs in the real /dev/shm, with
    # port numbers far below the ones Fast DDS uses (7400+): only these two names are ours
    port = 100 + os.getpid() % 800
    held, loose = f'fastrtps_port{port}', f'fastrtps_port{port + 1000}'
    for name in (held, loose):
        touch(SHM, name)
    holder = open(SHM / held, 'rb')
    try:
        removed = clean_zombies(SHM)
        assert loose in removed and held not in removed
        assert (SHM / held).exists() and not (SHM / loose).exists()
    finally:
        holder.close()
        for name in (held, loose):
            (SHM / name).unlink(missing_ok=True)


def test_a_fresh_zombie_is_reported_for_a_second_pass(tmp_path):
    touch(tmp_path, 'fastrtps_port19', age=0.0)
    young = []
    assert clean_zombies(tmp_path, young=young) == [] and young == ['fastrtps_port19']
    assert clean_zombies(tmp_path, min_age=0.0) == ['fastrtps_port19']
