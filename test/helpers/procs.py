"""Bounded waits on helper processes: a hung helper fails its test, it never hangs the suite."""
import os
import select
import subprocess
import time

import pytest

_PENDING = {}   # pid -> bytes read past the last line returned


def read_line(proc, timeout, expect=None):
    """The next line of ``proc``'s stdout within ``timeout`` s; fails the test if none comes or it exits first.

    With ``expect``, lines are read until one starts with it (a helper may say other things first).
    Reads the pipe's file descriptor directly, so a helper that writes half a line cannot block it.
    """
    deadline = time.monotonic() + timeout
    fd = proc.stdout.fileno()
    buf = _PENDING.pop(proc.pid, b'')
    while True:
        while b'\n' in buf:
            line, buf = buf.split(b'\n', 1)
            if expect is None or line.decode().strip().startswith(expect):
                _PENDING[proc.pid] = buf
                return line.decode().strip()
        left = deadline - time.monotonic()
        if left <= 0 or not select.select([fd], [], [], left)[0]:
            pytest.fail(f'no line {expect or ""!r} from {proc.args[1:2]} within {timeout} s')
        chunk = os.read(fd, 65536)
        if not chunk:
            code = proc.wait(timeout=10)
            said = proc.stderr.read()[-2000:] if proc.stderr is not None else ''   # it has exited: no block
            pytest.fail(f'{proc.args[1:2]} exited ({code}) before saying {expect or "a line"!r}: {said}')
        buf += chunk


def reap(proc, timeout=30):
    """Kill ``proc`` if it still runs and wait for it, bounded (a process that outlives SIGKILL by 30 s is a bug)."""
    if proc.poll() is None:
        proc.kill()
    try:
        proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        pytest.fail(f'{proc.args[1:2]} did not die within {timeout} s of SIGKILL')


def start_helper(args, ready, env, timeout=120, **popen):
    """Start a helper process and return it once it has printed ``ready`` (within ``timeout`` s).

    A test starts its helpers this way before the run they watch or disturb: the helper is up
    before the run's first tick, however slow the machine is that day.
    """
    proc = subprocess.Popen(args, env=env, stdout=subprocess.PIPE, **popen)
    try:
        read_line(proc, timeout, expect=ready)
    except BaseException:
        reap(proc)
        raise
    return proc
