"""The fork server (launch.forkserver): a forked child is its module's ``python -m`` run, seen and ended as one."""
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from uav_dmpc.launch.children import spawn
from uav_dmpc.launch.forkserver import ForkServer, ForkServerGone

TEST_DIR = Path(__file__).resolve().parent
MODULE = 'helpers.forked'


@pytest.fixture
def server(tmp_path):
    env = {**os.environ, 'PYTHONPATH': f'{TEST_DIR}{os.pathsep}{os.environ.get("PYTHONPATH", "")}',
           'FORKED_VALUE': 'from the server', 'UAV_DMPC_SUPERVISOR_PID': str(os.getpid())}
    s = ForkServer([MODULE], env, tmp_path / 'forkserver.log')
    yield s, env
    s.close()


def cmd(*args):
    return [sys.executable, '-m', MODULE, *args]


def wait_for(path, text, timeout=30.0):
    end = time.monotonic() + timeout
    while text not in (path.read_text() if path.exists() else ''):
        assert time.monotonic() < end, f'{path} never said {text!r}'
        time.sleep(0.05)


def test_a_forked_child_is_its_module_run_with_its_arguments_in_its_own_session(server, tmp_path):
    s, env = server
    forked = s.start(cmd('print', 'a b', '--x'), tmp_path / 'one.log')
    spawned = spawn(cmd('print', 'a b', '--x'), env, tmp_path / 'two.log')
    assert forked.wait(timeout=30) == 0 and spawned.wait(timeout=30) == 0
    out = (tmp_path / 'one.log').read_text()
    assert out == (tmp_path / 'two.log').read_text()
    assert out == "argv ['a b', '--x'] value from the server sid True\n"


def test_exit_codes_come_back_as_popen_gives_them(server, tmp_path):
    s, _ = server
    assert s.start(cmd('exit', '7'), tmp_path / 'exit.log').wait(timeout=30) == 7
    raised = s.start(cmd('raise'), tmp_path / 'raise.log')
    assert raised.wait(timeout=30) == 1
    assert 'RuntimeError: raised in the child' in (tmp_path / 'raise.log').read_text()
    sleeper = s.start(cmd('sleep'), tmp_path / 'sleeper.log')
    wait_for(tmp_path / 'sleeper.log', 'sleeping')
    assert sleeper.poll() is None
    with pytest.raises(subprocess.TimeoutExpired):
        sleeper.wait(timeout=0.2)
    os.killpg(sleeper.pid, signal.SIGKILL)           # its own process group, as a spawned child's
    assert sleeper.wait(timeout=30) == -signal.SIGKILL


def test_ps_and_pgrep_see_a_forked_child_by_its_command_and_its_name(server, tmp_path):
    s, _ = server
    sleeper = s.start(cmd('sleep', f'--tag={tmp_path}'), tmp_path / 'uav7.log')
    wait_for(tmp_path / 'uav7.log', 'sleeping')
    cmdline = Path(f'/proc/{sleeper.pid}/cmdline').read_bytes().rstrip(b'\0').split(b'\0')
    assert cmdline == [os.fsencode(a) for a in cmd('sleep', f'--tag={tmp_path}')]
    assert Path(f'/proc/{sleeper.pid}/comm').read_text().strip() == 'uav7'
    found = subprocess.run(['pgrep', '-f', str(tmp_path)], capture_output=True, text=True, timeout=10).stdout
    assert found.split() == [str(sleeper.pid)]
    os.kill(sleeper.pid, signal.SIGTERM)
    assert sleeper.wait(timeout=30) == -signal.SIGTERM


def test_the_children_die_with_the_server_and_a_dead_server_is_said(server, tmp_path):
    s, _ = server
    sleeper = s.start(cmd('sleep'), tmp_path / 'sleeper.log')
    wait_for(tmp_path / 'sleeper.log', 'sleeping')
    s.proc.kill()
    end = time.monotonic() + 10
    while sleeper.poll() is None:    # PR_SET_PDEATHSIG: SIGTERM when the server is gone
        assert time.monotonic() < end, 'the child outlived its fork server'
        time.sleep(0.05)
    assert not Path(f'/proc/{sleeper.pid}').exists() or 'Z' in Path(f'/proc/{sleeper.pid}/stat').read_text()
    with pytest.raises(ForkServerGone):
        s.start(cmd('print'), tmp_path / 'late.log')


def test_bringup_starts_its_nodes_as_new_processes_when_the_fork_server_is_gone(server, tmp_path, capsys):
    from uav_dmpc.launch.children import Children
    s, env = server
    s.proc.kill()
    s.proc.wait(timeout=30)
    children = Children.__new__(Children)     # only its way of starting a process, without a run plan
    children.server = s
    started = children._start(cmd('print', 'x'), env, tmp_path / 'after.log')
    assert started.wait(timeout=60) == 0
    assert isinstance(started, subprocess.Popen) and children.server is None
    assert "argv ['x']" in (tmp_path / 'after.log').read_text()
    assert 'warning: the fork server' in capsys.readouterr().err
