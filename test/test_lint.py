"""Style and types are tests, as ament_flake8 / ament_pep257 are in ROS packages.

ruff (pycodestyle, pyflakes, bugbear, import order, the pep257 docstring rules) and mypy
(the core, storage and ROS layers fully annotated) with the configuration in pyproject.toml.
"""
import subprocess
import sys


def test_ruff_finds_nothing(repo):
    proc = subprocess.run([sys.executable, '-m', 'ruff', 'check', '--no-cache', '--output-format', 'concise', '.'],
                          cwd=repo, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_mypy_finds_nothing(repo, tmp_path):
    proc = subprocess.run([sys.executable, '-m', 'mypy', '--cache-dir', str(tmp_path / 'mypy')],
                          cwd=repo, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert 'Success: no issues found' in proc.stdout
