"""The colcon workflow of README works as written.

Both packages build, and the installed tools run from outside the source tree with the
installed configurations.

The ROS 2 wheels of the venv stand in for /opt/ros/jazzy (AMENT_PREFIX_PATH and
CMAKE_PREFIX_PATH point at them, as sourcing /opt/ros/jazzy/setup.bash would).
"""
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

VENV = Path(sys.prefix)
BUILD = ['colcon', 'build', '--paths', 'src/uav_dmpc', 'src/uav_dmpc/msg_defs']   # README's command


def source_files(repo):
    """The files a fresh clone has: tracked, and new ones not ignored (this test runs before a commit too)."""
    out = subprocess.run(['git', 'ls-files', '-co', '--exclude-standard'], cwd=repo, capture_output=True, text=True,
                         check=True)
    return [p for p in out.stdout.splitlines() if not p.startswith('docs/figures/') and (repo / p).is_file()]


@pytest.fixture(scope='module')
def workspace(repo, tmp_path_factory):
    if shutil.which('colcon', path=str(VENV / 'bin')) is None:
        pytest.fail('colcon is not installed in the venv (requirements.txt pins colcon-common-extensions)')
    ws = tmp_path_factory.mktemp('ws')
    for rel in source_files(repo):
        (ws / 'src' / 'uav_dmpc' / rel).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(repo / rel, ws / 'src' / 'uav_dmpc' / rel)
    env = dict(os.environ, AMENT_PREFIX_PATH=str(VENV), CMAKE_PREFIX_PATH=str(VENV),
               PATH=f'{VENV / "bin"}{os.pathsep}{os.environ["PATH"]}')
    env.pop('PYTHONPATH', None)
    build = subprocess.run(BUILD, cwd=ws, env=env, capture_output=True, text=True, timeout=900)
    assert build.returncode == 0, build.stdout[-3000:] + build.stderr[-3000:]
    assert 'ignoring unknown package' not in build.stdout + build.stderr
    assert 'Summary: 2 packages finished' in build.stdout, build.stdout
    return ws, env


def installed(ws, env, command, cwd, timeout=300):
    """``command`` in a shell that sourced the workspace's install/setup.bash, as a ROS user runs it."""
    script = f'source {ws}/install/setup.bash && {command}'
    return subprocess.run(['bash', '-c', script], cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)


def test_both_packages_install_and_import_from_the_install_tree(workspace, tmp_path):
    ws, env = workspace
    proc = installed(ws, env, 'python3 -c "import json, uav_dmpc, uav_dmpc_msgs.msg; '
                              'from ament_index_python import get_resource, get_package_share_directory; '
                              'print(json.dumps([uav_dmpc.__file__, uav_dmpc_msgs.msg.__file__, '
                              'get_resource(\'rosidl_interfaces\', \'uav_dmpc_msgs\')[0], '
                              'get_package_share_directory(\'uav_dmpc\')]))"', cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    module, msgs, interfaces, share = json.loads(proc.stdout)
    assert module.startswith(f'{ws}/install/uav_dmpc/') and msgs.startswith(f'{ws}/install/uav_dmpc_msgs/')
    assert 'msg/SwarmMetrics.msg' in interfaces    # what `ros2 interface show` reads
    assert share == f'{ws}/install/uav_dmpc/share/uav_dmpc'
    assert (Path(share) / 'config' / 'scenarios' / 'scenario2.yaml').is_file()


def test_installed_bringup_runs_from_outside_the_source_tree(workspace, tmp_path, domain_factory):
    ws, env = workspace
    bringup = ws / 'install' / 'uav_dmpc' / 'lib' / 'uav_dmpc' / 'bringup'   # where `ros2 run uav_dmpc bringup` looks
    proc = installed(ws, env, f'{bringup} paper.yaml --rate max --ticks 3 --no-progress --out run '
                              f'--domain-id {domain_factory()}', cwd=tmp_path)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert f'distributed run: {ws}/install/uav_dmpc/share/uav_dmpc/config/paper.yaml' in proc.stdout
    assert 'constraints (14c)-(14f): all hold' in proc.stdout
    assert len((tmp_path / 'run' / 'metrics.csv').read_text().splitlines()) == 5
    assert (tmp_path / 'run' / 'bag' / 'metadata.yaml').is_file()


def test_installed_sim_takes_a_scenario_name(workspace, tmp_path):
    ws, env = workspace
    sim = ws / 'install' / 'uav_dmpc' / 'lib' / 'uav_dmpc' / 'sim'
    proc = installed(ws, env, f'{sim} scenarios/scenario2.yaml --ticks 2 --out run --quiet', cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert 'share/uav_dmpc/config/scenarios/scenario2.yaml' in proc.stdout
