"""Start a run's node processes by forking one process that imported rclpy and CasADi once.

Each node process of a run spends most of its start-up importing (rclpy, CasADi, numpy: about
0.4 s of CPU); six of them on two cores take over a second before any node exists. The fork
server imports the nodes' modules once, while bringup looks for another live run, and then forks
one child per node: a child starts with everything imported and runs its module's ``main()``
with the arguments it would have had as ``python -m MODULE ARGS``. A child is in its own
session, its output goes to its log, and its ``/proc/PID/cmdline`` is the command it stands for,
so ``ps`` and ``pgrep -f`` see each node as they would a spawned one.

Nothing here joins DDS: the server never calls ``rclpy.init``, so a child forks from a process
without DDS threads, and each child makes its own participant. The server dies with bringup
(PR_SET_PDEATHSIG), and its children die with it.

    bringup ─ ForkServer ─(stdin: one JSON request a line)─▶ python -m uav_dmpc.launch.forkserver MODULE...
                         ◀─(stdout: {"pid"} or {"error"} per request, {"exit", "code"} per child ended)─
"""
from __future__ import annotations

import ctypes
import gc
import importlib
import json
import os
import select
import signal
import subprocess
import sys
import threading
import time
import traceback
from dataclasses import asdict, dataclass
from pathlib import Path
from queue import Empty, Queue

from ..ros.environment import SUPERVISOR_PID, exit_with_supervisor

MODULE = 'uav_dmpc.launch.forkserver'
TITLE_ROOM = 8192        # bytes of the server's argv the children's command lines are written into
REPLY_TIMEOUT = 120.0    # s to wait for a fork: the first one waits for the server's imports (0.4 s here)


class ForkServerGone(RuntimeError):
    """The fork server ended, or did not answer a request."""


@dataclass(frozen=True)
class Request:
    """One child to fork: ``cmd`` (``[python, '-m', MODULE, *ARGS]``, what it shows as), its output to ``log``."""

    cmd: list[str]
    log: str

    @property
    def module(self) -> str:
        return self.cmd[2]

    @property
    def argv(self) -> list[str]:
        return self.cmd[3:]

    @classmethod
    def parse(cls, line: bytes) -> Request:
        data = json.loads(line)
        return cls([str(a) for a in data['cmd']], str(data['log']))


class ForkedProcess:
    """A child of the fork server, with the part of ``subprocess.Popen`` bringup uses."""

    def __init__(self, server: ForkServer, pid: int) -> None:
        self.server = server
        self.pid = pid
        self.returncode: int | None = None

    def poll(self) -> int | None:
        if self.returncode is None:
            self.returncode = self.server.exit_code(self.pid)
        return self.returncode

    def wait(self, timeout: float | None = None) -> int:
        end = None if timeout is None else time.monotonic() + timeout
        while self.poll() is None:
            left = None if end is None else end - time.monotonic()
            if left is not None and left <= 0:
                raise subprocess.TimeoutExpired(f'pid {self.pid}', timeout or 0.0)
            self.server.wait_for_exit(0.1 if left is None else min(left, 0.1))
        assert self.returncode is not None
        return self.returncode


class ForkServer:
    """bringup's end: starts the server, asks it for children, hears their exits."""

    def __init__(self, modules: list[str], env: dict[str, str], log_path: Path) -> None:
        """Start the server on ``modules``; what it prints goes to ``log_path`` (removed at close if empty)."""
        self.log_path = log_path
        self.log = open(log_path, 'wb')
        self.proc = subprocess.Popen([sys.executable, '-m', MODULE, *modules, '-' * TITLE_ROOM], env=env,
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=self.log,
                                     start_new_session=True)
        self.replies: Queue[dict[str, object]] = Queue()
        self.codes: dict[int, int] = {}
        self.changed = threading.Condition()
        self.gone = False
        self.reader = threading.Thread(target=self._read, name='forkserver-reader', daemon=True)
        self.reader.start()

    def _read(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            reply = json.loads(line)
            if 'exit' in reply:
                with self.changed:
                    self.codes[int(reply['exit'])] = int(reply['code'])
                    self.changed.notify_all()
            else:
                self.replies.put(reply)
        with self.changed:
            self.gone = True
            self.changed.notify_all()
        self.replies.put({'error': f'the fork server ended (exit code {self.proc.wait()})'})

    def start(self, cmd: list[str], log_path: Path) -> ForkedProcess:
        """Fork ``cmd`` (``[python, '-m', MODULE, *ARGS]``) with its output to ``log_path``."""
        if self.gone or self.proc.stdin is None:
            raise ForkServerGone('the fork server has ended')
        request = json.dumps(asdict(Request(cmd, str(log_path))))
        try:
            self.proc.stdin.write(request.encode() + b'\n')
            self.proc.stdin.flush()
            reply = self.replies.get(timeout=REPLY_TIMEOUT)
        except (OSError, Empty) as exc:
            raise ForkServerGone(f'the fork server did not answer ({exc or "timeout"})') from None
        if 'pid' not in reply:
            raise ForkServerGone(str(reply.get('error')))
        return ForkedProcess(self, int(str(reply['pid'])))

    def exit_code(self, pid: int) -> int | None:
        with self.changed:
            if pid in self.codes:
                return self.codes[pid]
            if not self.gone:
                return None
        # the server died first: the child had SIGTERM from it (PR_SET_PDEATHSIG) and is no longer ours
        return None if _alive(pid) else -signal.SIGTERM

    def said(self) -> str:
        """' (log PATH)' if the server printed anything, else ''."""
        return f' (log {self.log_path})' if self.log_path.stat().st_size else ''

    def ended(self) -> int | None:
        """The server's exit code once it has ended (its output closed), else None."""
        with self.changed:
            if not self.gone:
                return None
        return self.proc.wait()

    def wait_for_exit(self, timeout: float) -> None:
        with self.changed:
            self.changed.wait(timeout)

    def close(self) -> None:
        """End the server (after its children): it exits when its input closes. Once; again does nothing."""
        if self.log.closed:
            return
        if self.proc.stdin is not None:
            try:
                self.proc.stdin.close()
            except OSError:
                pass
        try:
            self.proc.wait(timeout=2.0)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        self.reader.join(timeout=2.0)
        self.log.close()
        if self.log_path.stat().st_size == 0:
            self.log_path.unlink()     # it had nothing to say: the run's logs are the nodes' own


def proc_stat(pid: int | str) -> list[str]:
    """The fields of /proc/PID/stat after the command name (field 3, the state, first); [] if gone."""
    try:
        return Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    except (OSError, IndexError):
        return []


def _alive(pid: int) -> bool:
    state = proc_stat(pid)[:1]
    return bool(state) and state[0] != 'Z'


# ---- the server process -------------------------------------------------------------------------

class _Tracer:
    """LTTng-UST's fork protocol, which its liblttng-ust-fork.so runs around fork() when preloaded.

    rclpy loads the tracer (ros2_tracing), whose listener threads take its lock: a fork while one
    holds it would leave the child's copy locked for good. Before the fork the tracer's lock is
    taken and its signals blocked; after it the parent goes on and the child starts its own
    listeners.
    """

    def __init__(self, lib: ctypes.CDLL | None) -> None:
        self.lib = lib
        self.sigset = ctypes.create_string_buffer(128)    # a glibc sigset_t

    @classmethod
    def loaded(cls) -> _Tracer:
        """The tracer this process loaded (a wheel's bundled liblttng-ust), or none."""
        try:
            maps = Path('/proc/self/maps').read_text().splitlines()
        except OSError:
            return cls(None)
        paths = {line.split()[-1] for line in maps if '/liblttng-ust-' in line and 'tracepoint' not in line}
        for path in sorted(paths):
            lib = ctypes.CDLL(path)
            if all(hasattr(lib, f'ust_{step}') for step in ('before_fork', 'after_fork_parent', 'after_fork_child')):
                return cls(lib)
        return cls(None)

    def fork(self) -> int:
        if self.lib is None:
            return os.fork()
        self.lib.ust_before_fork(self.sigset)
        try:
            pid = os.fork()
        except OSError:
            self.lib.ust_after_fork_parent(self.sigset)
            raise
        (self.lib.ust_after_fork_child if pid == 0 else self.lib.ust_after_fork_parent)(self.sigset)
        return pid


def _argv_area() -> tuple[int, int] | None:
    """Where this process's argv lies in its memory (fields arg_start, arg_end of /proc/self/stat)."""
    try:
        fields = proc_stat('self')
        return int(fields[45]), int(fields[46])
    except (IndexError, ValueError):
        return None


def _set_cmdline(area: tuple[int, int] | None, argv: list[str]) -> None:
    """Write ``argv`` over the inherited argv, NUL-separated and NUL-padded, so /proc/PID/cmdline shows it.

    CPython keeps its own copy of its arguments: the original strings are free to overwrite. The last
    byte stays NUL, or the kernel would take the area for one string (setproctitle's format).
    """
    if area is None:
        return
    start, end = area
    room = end - start
    text = b'\0'.join(os.fsencode(a) for a in argv)[:room - 1]
    ctypes.memmove(start, text.ljust(room, b'\0'), room)


def _child(request: Request, area: tuple[int, int] | None, wakeup: tuple[int, int]) -> None:
    """In the forked child: become the node's process and run its main(); never returns.

    It ends with ``os._exit``: not through the server's own exit path, whose atexit handlers and C
    library destructors belong to the server (its threads are not in the child).
    """
    code = 1
    try:
        os.setsid()
        signal.set_wakeup_fd(-1)
        signal.signal(signal.SIGCHLD, signal.SIG_DFL)
        for fd in wakeup:
            os.close(fd)
        exit_with_supervisor()      # SIGTERM when the server dies, whatever the module does
        log = os.open(request.log, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        null = os.open(os.devnull, os.O_RDONLY)
        os.dup2(null, 0)
        os.dup2(log, 1)
        os.dup2(log, 2)
        os.close(log)
        os.close(null)
        _set_cmdline(area, request.cmd)
        # PR_SET_NAME: ps -o comm, top and pgrep show the child by its name (its log's, e.g. uav3, agents1-5)
        ctypes.CDLL(None).prctl(15, Path(request.log).name.split('.')[0].encode()[:15], 0, 0, 0)
        mod = importlib.import_module(request.module)
        sys.argv = [str(mod.__file__), *request.argv]
        result = mod.main()
        code = result if isinstance(result, int) else 0
    except SystemExit as exc:
        code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
    except BaseException:
        traceback.print_exc()
    finally:
        try:
            sys.stdout.flush()
            sys.stderr.flush()
        finally:
            os._exit(code)


def serve(modules: list[str]) -> int:
    """The server's loop: import ``modules``, then fork a child per request and report each one's exit."""
    exit_with_supervisor()                       # die with bringup; the children die with this process
    os.environ[SUPERVISOR_PID] = str(os.getpid())
    area = _argv_area()
    _set_cmdline(area, [sys.executable, '-m', MODULE, *modules])
    for module in modules:
        importlib.import_module(module)
    from ..ros.swarm_node import preload
    preload()
    # the imported objects to a generation the collector never visits: a child's collections then
    # neither scan them nor write to their pages, which would copy each page the fork shares
    gc.freeze()
    tracer = _Tracer.loaded()
    wakeup = os.pipe()
    os.set_blocking(wakeup[0], False)
    os.set_blocking(wakeup[1], False)
    signal.set_wakeup_fd(wakeup[1])
    signal.signal(signal.SIGCHLD, lambda *_: None)   # a handler, so SIGCHLD writes to the wakeup pipe
    pending = b''
    children: set[int] = set()
    out = sys.stdout

    def say(reply: dict[str, object]) -> None:
        out.write(json.dumps(reply) + '\n')
        out.flush()

    while True:
        readable, _, _ = select.select([0, wakeup[0]], [], [])
        if wakeup[0] in readable:
            try:
                os.read(wakeup[0], 4096)
            except BlockingIOError:
                pass
        for pid in list(children):      # the exits, before a request's answer that may follow them
            done, status = os.waitpid(pid, os.WNOHANG)
            if done:
                children.discard(pid)
                say({'exit': pid, 'code': os.waitstatus_to_exitcode(status)})
        if 0 not in readable:
            continue
        chunk = os.read(0, 65536)
        if not chunk:
            break        # bringup is done with us: it stopped the children first
        pending += chunk
        while b'\n' in pending:
            line, pending = pending.split(b'\n', 1)
            request = Request.parse(line)
            try:
                pid = tracer.fork()
            except OSError as exc:
                say({'error': f'fork failed: {exc}'})
                continue
            if pid == 0:
                _child(request, area, wakeup)
            children.add(pid)
            say({'pid': pid})
    return 0


if __name__ == '__main__':
    raise SystemExit(serve([m for m in sys.argv[1:] if not m.startswith('-')]))
