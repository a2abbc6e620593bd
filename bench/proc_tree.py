"""What the benches sample of a running bringup: every process of its tree, its RSS and CPU time."""
import os
import re
import subprocess
import time
from pathlib import Path

TICKS_PER_S = os.sysconf('SC_CLK_TCK')


def sample(root):
    """{pid: (name, RSS MiB, CPU s)} of process ``root`` and all its descendants (zombies left out)."""
    children, stats = {}, {}
    for stat in Path('/proc').glob('[0-9]*/stat'):
        try:
            fields = stat.read_text().rsplit(')', 1)[1].split()
        except OSError:
            continue
        pid = int(stat.parent.name)
        children.setdefault(int(fields[1]), []).append(pid)
        stats[pid] = fields
    out, todo = {}, [root]
    while todo:
        pid = todo.pop()
        todo.extend(children.get(pid, []))
        try:
            status = Path(f'/proc/{pid}/status').read_text()
            cmd = Path(f'/proc/{pid}/cmdline').read_bytes().replace(b'\0', b' ').decode()
        except OSError:
            continue
        rss = re.search(r'VmRSS:\s+(\d+)', status)
        if not rss or pid not in stats:
            continue
        cpu = (int(stats[pid][11]) + int(stats[pid][12])) / TICKS_PER_S    # utime + stime
        m = re.search(r'__node:=(\S+)', cmd) or re.search(r'agent_group --uavs (\S+)', cmd)
        group = re.search(r'node_group --nodes (\S+)', cmd)   # bringup --compose-nodes
        name = (m.group(1) if '__node' in m.group(0) else f'agents {m.group(1)}') if m else \
            group.group(1).replace(',', '+') if group else ('bringup' if 'uav_dmpc.bringup' in cmd else f'pid {pid}')
        out[pid] = (name, int(rss.group(1)) / 1024, cpu)
    return out


class Peaks:
    """The peak RSS and the last CPU time seen of every process of a tree, sampled while it runs."""

    def __init__(self):
        self.rss, self.cpu, self.names = {}, {}, {}

    def update(self, root):
        for pid, (name, rss, cpu) in sample(root).items():
            self.names[pid] = name
            self.rss[pid] = max(self.rss.get(pid, 0.0), rss)
            self.cpu[pid] = cpu

    def by_name(self, values):
        return {self.names[pid]: v for pid, v in values.items()}


def watch(cmd, cwd, env=None, interval=0.1):
    """Run ``cmd`` to its end, sampling its process tree: (return code, stdout, stderr, Peaks, wall s)."""
    start = time.monotonic()
    proc = subprocess.Popen(cmd, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    peaks = Peaks()
    while proc.poll() is None:
        peaks.update(proc.pid)
        time.sleep(interval)
    stdout, stderr = proc.communicate()
    return proc.returncode, stdout, stderr, peaks, time.monotonic() - start
