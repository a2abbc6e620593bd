"""Every tool answers bad input with one line on stderr and exit 2, and a signal with 128 + N.

The exit codes are the ones README documents: 0 success, 1 the run failed, 2 bad input,
128 + N on signal N.
"""
import os
import signal
import subprocess
import sys
import time

import pytest

from uav_dmpc.tools import TOOLS  # the one list of the tools


def cpu_seconds(pid):
    fields = open(f'/proc/{pid}/stat').read().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')   # utime + stime


def wait_until_flying(proc, cpu=2.5, timeout=60):
    """Until ``proc`` has computed ``cpu`` s: past its imports (~0.4 s) and solver set-up, into the ticks."""
    end = time.monotonic() + timeout
    while cpu_seconds(proc.pid) < cpu:
        assert proc.poll() is None and time.monotonic() < end, 'the run ended or never started'
        time.sleep(0.05)


def run_tool(tool, *args, cwd=None, timeout=120):
    return subprocess.run([sys.executable, '-m', f'uav_dmpc.{tool}', *map(str, args)], cwd=cwd,
                          capture_output=True, text=True, timeout=timeout)


def assert_bad_input(proc, tool, *words):
    """Exit 2 and exactly one line on stderr, naming the tool and the words."""
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2, proc.stderr
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith(f'python -m uav_dmpc.{tool}: error: '), lines[0]
    for w in words:
        assert w in lines[0], (w, lines[0])


@pytest.fixture
def read_only_dir(tmp_path):
    """A directory nothing can be written into, also for root (a read-only tmpfs, else /sys)."""
    if os.geteuid() != 0:
        d = tmp_path / 'ro'
        d.mkdir()
        d.chmod(0o555)
        yield d
        d.chmod(0o755)
        return
    d = tmp_path / 'ro'
    d.mkdir()
    mounted = subprocess.run(['mount', '-t', 'tmpfs', '-o', 'ro,size=64k', 'tmpfs', str(d)],
                             capture_output=True).returncode == 0
    yield d if mounted else '/sys'
    if mounted:
        subprocess.run(['umount', str(d)], check=True)


@pytest.fixture(scope='module')
def paths(tmp_path_factory):
    base = tmp_path_factory.mktemp('cli')
    a_file = base / 'a_file'
    a_file.write_text('not a folder\n')
    binary = base / 'binary.yaml'
    binary.write_bytes(bytes(range(256)))
    (base / 'not_a_bag').mkdir()
    return {'file': a_file, 'binary': binary, 'folder': base / 'not_a_bag', 'missing': base / 'missing'}


@pytest.mark.parametrize('tool', TOOLS)
def test_unknown_option_is_one_line(tool):
    args = {'topic': ('echo', '/x', '--nope'), 'sim': ('paper.yaml', '--nope'), 'tune': ('paper.yaml', '--nope'),
            'bringup': ('paper.yaml', '--nope'), 'replay': ('bag', '--nope'), 'export': ('bag', '--out', 'x', '--nope'),
            'plot': ('run', '--out', 'x', '--nope'), 'reproduce': ('--nope',),
            'evaluate': ('bag', '--config', 'paper.yaml', '--nope'), 'stability': ('paper.yaml', '--nope'),
            'report': ('run', '--out', 'x.html', '--nope'), 'command': ('stop', '--nope'),
            'campaign': ('c.yaml', '--out', 'x', '--nope')}[tool]
    assert_bad_input(run_tool(tool, *args), tool, '--nope', '--help')


@pytest.mark.parametrize('tool', ['sim', 'tune', 'bringup'])
def test_config_path_errors(tool, repo, paths):
    assert_bad_input(run_tool(tool, repo / 'config'), tool, 'is a directory')
    assert_bad_input(run_tool(tool, paths['missing']), tool, 'no such file')
    assert_bad_input(run_tool(tool, paths['binary']), tool, 'not UTF-8')


@pytest.mark.parametrize('tool', ['sim', 'bringup'])
def test_out_that_is_a_file_or_read_only(tool, paths, read_only_dir):
    assert_bad_input(run_tool(tool, 'paper.yaml', '--ticks', 1, '--out', paths['file']), tool, 'not a directory')
    assert_bad_input(run_tool(tool, 'paper.yaml', '--ticks', 1, '--out', f'{read_only_dir}/run'), tool,
                     'cannot write there')


def test_campaign_argument_errors(repo, paths):
    example = repo / 'config' / 'campaigns' / 'example.yaml'
    assert_bad_input(run_tool('campaign', paths['missing'], '--out', paths['missing']), 'campaign',
                     'no such campaign file')
    assert_bad_input(run_tool('campaign', example, '--out', paths['file']), 'campaign', 'not a directory')
    assert_bad_input(run_tool('campaign', example), 'campaign', '--out DIR is required')
    assert_bad_input(run_tool('campaign', example, '--out', paths['missing'], '--workers', 0), 'campaign',
                     '--workers must be >= 1')
    assert_bad_input(run_tool('tune', '--campaign', example), 'tune', '--campaign needs --out DIR')
    assert_bad_input(run_tool('tune', '--campaign', example, '--out', paths['missing']), 'tune',
                     'varies mpc.obstacle_weight, the weight tune searches')
    assert not paths['missing'].exists()


def test_command_argument_errors():
    assert_bad_input(run_tool('command', 'path', '1,2'), 'command', 'a pose is X,Y,Z')
    assert_bad_input(run_tool('command', 'path', '1,2,nan'), 'command', 'three finite numbers')
    assert_bad_input(run_tool('command', 'stop', '--timeout', 0), 'command', '--timeout must be > 0')
    assert_bad_input(run_tool('command', 'obstacles', '1,2,-1'), 'command', "an obstacle's radius must be >= 0")
    assert_bad_input(run_tool('command', 'obstacles', '1,2'), 'command', 'an obstacle is X,Y,R or X,Y,R,VX,VY')
    assert_bad_input(run_tool('command', 'formation', 'line', '--spacing', 0), 'command', '--spacing must be > 0')
    assert_bad_input(run_tool('sim', 'paper.yaml', '--jobs', 0), 'sim', '--jobs must be >= 1')


def test_bringup_argument_errors(paths, tmp_path):
    assert_bad_input(run_tool('bringup', 'paper.yaml', '--domain-id', 999), 'bringup', '--domain-id must be in 0..232')
    assert_bad_input(run_tool('bringup', 'paper.yaml', '--inject-crash', 'three'), 'bringup', 'UAV:VALUE')
    assert_bad_input(run_tool('bringup', 'paper.yaml', '--inject-delay', '42:0.1'), 'bringup', 'no tracking UAV 42')
    assert_bad_input(run_tool('bringup', 'paper.yaml', '--record', paths['folder'], '--out', tmp_path / 'r'),
                     'bringup', 'exists already')
    assert_bad_input(run_tool('bringup', 'paper.yaml', '--ticks', 'ten'), 'bringup', 'invalid int value')
    assert_bad_input(run_tool('bringup', 'paper.yaml', '--namespace', 'a b'), 'bringup', 'not a ROS namespace')
    assert_bad_input(run_tool('bringup', 'paper.yaml', '--vehicles', 'external', '--rate', 'max'), 'bringup',
                     '--vehicles external needs --rate realtime')


def test_sim_and_tune_argument_errors():
    assert_bad_input(run_tool('sim', 'paper.yaml', '--ticks', -3), 'sim', 'run.ticks: must be >= 0')
    assert_bad_input(run_tool('sim', 'paper.yaml', '--lambda', 'nan'), 'sim', 'mpc.obstacle_weight: must be finite')
    assert_bad_input(run_tool('sim', 'paper.yaml', '--inject-crash', '11:3'), 'sim', 'no tracking UAV 11')
    assert_bad_input(run_tool('tune', 'paper.yaml', '--low', 5, '--high', 1), 'tune', '--low < --high')


@pytest.mark.parametrize('tool', ['replay', 'export', 'plot'])
def test_sources_that_are_not_bags_or_runs(tool, paths):
    extra = () if tool == 'replay' else ('--out', paths['folder'].parent / f'{tool}-out')
    assert_bad_input(run_tool(tool, paths['folder'], *extra), tool, str(paths['folder']))
    assert_bad_input(run_tool(tool, paths['missing'], *extra), tool, 'no such')
    assert_bad_input(run_tool(tool, paths['file'], *extra), tool, str(paths['file']))


def test_a_damaged_bag_is_one_line(paths, tmp_path):
    bag = tmp_path / 'damaged'
    bag.mkdir()
    (bag / 'metadata.yaml').write_text('rosbag2_bagfile_information: {version: 8}\n')
    for tool, extra in (('replay', ()), ('export', ('--out', tmp_path / 'out')),
                        ('evaluate', ('--config', 'paper.yaml', '--out', tmp_path / 'ev'))):
        assert_bad_input(run_tool(tool, bag, *extra), tool, 'cannot read the bag')


def test_replay_and_topic_argument_errors(paths):
    assert_bad_input(run_tool('replay', paths['folder'], '--rate', 0), 'replay', '--rate must be > 0')
    assert_bad_input(run_tool('topic'), 'topic', 'required')
    assert_bad_input(run_tool('topic', 'echo', '/swarm/metrics', '--timeout', -1), 'topic', '--timeout must be > 0')


def test_a_bad_only_is_one_line_and_leaves_no_run_folder(tmp_path):
    # issue 18 item 5: --only is checked before the run folder (and its logs/) is made
    out = tmp_path / 'run'
    assert_bad_input(run_tool('bringup', 'paper.yaml', '--only', 'uav99', '--run-id', '0x1', '--out', out),
                     'bringup', '--only', 'uav99')
    assert not out.exists()


def test_plot_and_reproduce_out_errors(repo, paths, tmp_path, read_only_dir):
    run = tmp_path / 'run'
    assert run_tool('sim', 'paper.yaml', '--ticks', 2, '--out', run, '--quiet').returncode == 0
    assert_bad_input(run_tool('plot', run, '--out', paths['file']), 'plot', 'not a directory')
    assert_bad_input(run_tool('plot', run, '--out', f'{read_only_dir}/figs'), 'plot', 'cannot write there')
    assert_bad_input(run_tool('plot', run, run, '--labels', 'one', '--out', tmp_path / 'f'), 'plot', '--labels')
    assert_bad_input(run_tool('reproduce', '--out', paths['file']), 'reproduce', 'not a directory')


def test_a_bare_config_name_resolves_from_any_directory(tmp_path):
    proc = run_tool('sim', 'scenarios/scenario2.yaml', '--steps', 2, '--out', tmp_path / 'run', '--quiet', cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert 'config/scenarios/scenario2.yaml' in proc.stdout
    assert (tmp_path / 'run' / 'config.yaml').exists()


def test_sim_sigterm_writes_the_ticks_flown_and_exits_143(tmp_path):
    out = tmp_path / 'run'
    proc = subprocess.Popen([sys.executable, '-m', 'uav_dmpc.sim', 'paper.yaml', '--ticks', '3000', '--out', str(out),
                             '--quiet'], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    wait_until_flying(proc)   # a run of ~25 s
    proc.send_signal(signal.SIGTERM)
    stdout, stderr = proc.communicate(timeout=30)
    assert proc.returncode == 143, stderr
    assert 'Traceback' not in stderr
    rows = (out / 'metrics.csv').read_text().splitlines()
    assert 2 < len(rows) < 3002
    assert f'ticks 0..{len(rows) - 2}' in stdout


def test_sim_ctrl_c_exits_130(tmp_path):
    proc = subprocess.Popen([sys.executable, '-m', 'uav_dmpc.sim', 'paper.yaml', '--ticks', '3000', '--out',
                             str(tmp_path / 'run'), '--quiet'], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    wait_until_flying(proc)
    proc.send_signal(signal.SIGINT)
    _, stderr = proc.communicate(timeout=30)
    assert proc.returncode == 130, stderr
    assert 'Traceback' not in stderr


def test_a_stop_signal_whose_exception_c_code_lost_still_stops_the_tool_with_its_code(capsys):
    # a clean clone saw sim print a TypeError after Ctrl-C: CasADi, interrupted in a numeric call,
    # dropped the KeyboardInterrupt and tried its symbolic overload, whose result numpy refused
    from uav_dmpc.cli.common import tool

    def swallowed(_ns):
        try:
            signal.raise_signal(signal.SIGINT)
        except KeyboardInterrupt:
            pass                                  # what the C code did with it
        raise TypeError('Implicit conversion of symbolic CasADi type to numeric matrix not supported.')

    def unrelated(_ns):
        raise TypeError('a bug, with no signal')

    assert tool('prog', None, lambda ap: None)(swallowed)([]) == 130
    assert capsys.readouterr().err.strip() == 'prog: stopped by SIGINT'
    with pytest.raises(TypeError, match='a bug'):
        tool('prog', None, lambda ap: None)(unrelated)([])


def test_tune_that_finds_no_safe_lambda_fails_with_1():
    proc = run_tool('tune', 'paper.yaml', '--low', 0, '--high', 1, '--ticks', 100, timeout=300)
    assert proc.returncode == 1, proc.stderr
    assert 'no lambda up to 1 keeps E3 = 1' in proc.stderr and 'Traceback' not in proc.stderr


STOP_ON_IMPORT = '''
import importlib.abc, os, runpy, signal, sys
SIGNAL = int(sys.argv[2])
class StopOnImport(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path, target=None):
        if name == 'uav_dmpc.cli.common':       # every tool imports it, with its own modules
            os.kill(os.getpid(), SIGNAL)
        return None
sys.meta_path.insert(0, StopOnImport())
sys.argv = [sys.argv[1], '--help']
runpy.run_module(sys.argv[0], run_name='__main__', alter_sys=True)
'''


@pytest.mark.parametrize('name', sorted(TOOLS))
def test_a_stop_while_a_tool_imports_is_a_clean_stop(name):
    # a clean clone's SIGINT landed while bringup imported (1-2 s on a slow day): a traceback, exit -2
    sig = (signal.SIGINT, signal.SIGTERM)[sorted(TOOLS).index(name) % 2]
    proc = subprocess.run([sys.executable, '-c', STOP_ON_IMPORT, f'uav_dmpc.{name}', str(int(sig))],
                          capture_output=True, text=True, timeout=60)
    assert (proc.returncode, proc.stderr.strip()) == (128 + sig, f'python -m uav_dmpc.{name}: stopped by {sig.name}')
    assert proc.stdout == ''      # stopped before main() printed its help
