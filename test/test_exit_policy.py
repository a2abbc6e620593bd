"""bringup's exit policy on given facts and times: no processes, no sleeps (launch.policy)."""
import pytest

from uav_dmpc.launch.policy import ExitPolicy, Verdict

TICKS = 200


def judge(option, code=1, finished=False, agents=True, single=True, respawns=0, last=50):
    return ExitPolicy(option, TICKS).judge(code, finished, agents, single, respawns, last)


@pytest.mark.parametrize('option', ['continue', 'respawn', 'stop'])
def test_a_clean_exit_is_finished_and_a_failure_after_done_is_excused_whatever_the_option(option):
    assert judge(option, code=0) is Verdict.FINISHED
    assert judge(option, code=-9, finished=True) is Verdict.EXCUSED       # hung in DDS shutdown, results complete
    assert judge(option, code=1, finished=True, agents=False) is Verdict.EXCUSED


def test_a_dead_agent_is_lost_respawned_or_fatal_by_the_option():
    assert judge('continue') is Verdict.LOST
    assert judge('respawn') is Verdict.RESPAWN
    assert judge('stop') is Verdict.FATAL
    assert judge('continue', agents=False, single=False) is Verdict.FATAL   # the leader, the metrics, the world


def test_respawn_needs_a_single_agent_with_a_plan_before_the_last_tick_and_respawns_left():
    assert judge('respawn', single=False) is Verdict.LOST        # an agent group: its agents are lost
    assert judge('respawn', last=None) is Verdict.LOST           # no plan heard: nothing to go on from
    assert judge('respawn', last=TICKS) is Verdict.LOST          # its run was over
    assert judge('respawn', respawns=2) is Verdict.RESPAWN
    assert judge('respawn', respawns=3) is Verdict.LOST          # MAX_RESPAWNS: one that keeps dying is lost


def test_a_hang_and_stragglers_are_judged_on_the_given_clock():
    policy = ExitPolicy('continue', TICKS, grace=10.0)
    assert not policy.hung(None, 1e9)                   # not done: not a shutdown hang
    assert not policy.hung(100.0, 110.0) and policy.hung(100.0, 110.1)
    assert not policy.stragglers_due(100.0, None, 1e9)
    assert not policy.stragglers_due(100.0, 105.0, 114.9) and policy.stragglers_due(100.0, 105.0, 115.0)


LEAVE = '''
import sys, time
from uav_dmpc.cli.common import Progress
from uav_dmpc.launch import supervisor
from uav_dmpc.ros import shm, swarm_node

supervisor.LEAVE_TIMEOUT = 0.5
swarm_node.shutdown_rclpy = lambda node, executor: time.sleep(3600 if sys.argv[1] == 'hang' else 0)
shm.clean_after_exit = lambda: []
s = supervisor.Supervisor.__new__(supervisor.Supervisor)
s.node, s.executor, s.progress = object(), object(), Progress(enabled=False)
s.close(3)
print('closed', flush=True)
'''


@pytest.mark.parametrize('leave', ['hang', 'leave'])
def test_a_bringup_whose_own_dds_shutdown_hangs_exits_with_the_runs_code(leave):
    # a clean clone's bringup hung leaving DDS after a complete run; its watchdog's exit 1 said nothing
    import subprocess
    import sys
    proc = subprocess.run([sys.executable, '-c', LEAVE, leave], capture_output=True, text=True, timeout=60)
    if leave == 'hang':
        assert (proc.returncode, proc.stdout) == (3, ''), proc.stderr
        assert proc.stderr.strip() == ('uav_dmpc.bringup: its own DDS shutdown hung for 0.5 s after the run; '
                                       'exiting without it')
    else:
        assert (proc.returncode, proc.stdout, proc.stderr) == (0, 'closed\n', '')
