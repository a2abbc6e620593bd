"""The distributed run at 10, 25, 50 and 100 UAVs (issue 11, item 6).

For each size, a bringup of the V formation of config/scenarios/v25.yaml with that many UAVs
(generated, chain topology, the relay scheme: the paper's chatters beyond ~16 UAVs in a chain),
at --rate max and, up to 50 UAVs, in real time at 5 Hz, with --agents-per-process as given.
Prints per run: wall time, start-up (processes + discovery), per-tick time, late plans (summed
from the run folder's nodes.csv), peak RSS (the sum over the processes of each one's peak, sampled from
/proc every 0.1 s) and the processes; and, as the baseline of the same machine and moment, the
in-process simulator's time per tick on the same ticks.

    python bench/scale.py [--ticks 100] [--sizes 10,25,50,100] [--agents-per-process 25] [--realtime-max 50]
                          [--compose-nodes]
"""
import argparse
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from proc_tree import watch  # noqa: E402

from uav_dmpc.cli.common import Progress  # noqa: E402
from uav_dmpc.core.config import load_config  # noqa: E402
from uav_dmpc.core.simulator import Simulator  # noqa: E402
from uav_dmpc.storage.records import read_node_counts, read_timing  # noqa: E402


def config_for(count, folder):
    path = Path(folder) / f'v{count}.yaml'
    path.write_text(f'include: {REPO / "config" / "scenarios" / "v25.yaml"}\n'
                    f'formation: {{shape: v, count: {count}, spacing: 5, initial_height: 1.8, '
                    f'initial_velocity: [2.5, 0, 0]}}\nmpc: {{scheme: relay}}\n')
    return path


def bringup(cfg_path, count, ticks, rate, per_process, domain, compose=False):
    out = Path(tempfile.mkdtemp(prefix=f'bench-scale-{count}-{rate}-'))
    cmd = [sys.executable, '-m', 'uav_dmpc.bringup', str(cfg_path), '--rate', rate, '--ticks', str(ticks),
           '--out', str(out), '--no-progress', '--no-record', '--domain-id', str(domain),
           '--agents-per-process', str(per_process), *(['--compose-nodes'] if compose else [])]
    code, stdout, stderr, peaks, wall = watch(cmd, REPO)
    if code not in (0, 3):
        raise SystemExit(f'bringup of {count} UAVs ({rate}) failed ({code}):\n{stderr[-3000:]}')
    timing = read_timing(out)
    nodes = read_node_counts(out)[0].values()
    late = sum(n.late_plans for n in nodes)
    coasted = sum(n.coasted_ticks for n in nodes)
    return {'wall': wall, 'startup': timing.startup_s, 'ticking': timing.span_s, 'late': late,
            'coasted': coasted, 'rss': sum(peaks.rss.values()), 'processes': timing.processes, 'code': code}


def simulator_per_tick(cfg_path, ticks):
    cfg = load_config(cfg_path).with_overrides(ticks=ticks)
    sim = Simulator(cfg)
    sim.run()
    return sim.wall_time / (ticks + 1)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('--ticks', type=int, default=100)
    ap.add_argument('--sizes', default='10,25,50,100')
    ap.add_argument('--agents-per-process', type=int, default=25)
    ap.add_argument('--realtime-max', type=int, default=50, help='real-time runs up to this many UAVs')
    ap.add_argument('--compose-nodes', action='store_true',
                    help="bringup's: the metrics, world and leader in one process")
    ap.add_argument('--domain-id', type=int, default=91)
    ns = ap.parse_args()
    folder = tempfile.mkdtemp(prefix='bench-scale-')
    print(f'{ns.ticks} ticks per run, dt 0.2 s, V formation, chain, relay scheme, '
          f'--agents-per-process {ns.agents_per_process}{" --compose-nodes" if ns.compose_nodes else ""}')
    print(f'{"UAVs":>5} {"rate":>9} {"procs":>5} {"wall s":>7} {"start s":>7} {"ms/tick":>8} {"sim ms/tick":>11} '
          f'{"ratio":>6} {"late":>5} {"coasted":>7} {"peak RSS MiB":>12}')
    progress = Progress()
    for count in (int(x) for x in ns.sizes.split(',')):
        path = config_for(count, folder)
        progress.update(f'{count} UAVs: the simulator ...')
        sim = simulator_per_tick(path, ns.ticks)
        for rate in ('max', 'realtime'):
            if rate == 'realtime' and count > ns.realtime_max:
                continue
            progress.update(f'{count} UAVs: bringup --rate {rate} ...')
            r = bringup(path, count, ns.ticks, rate, min(ns.agents_per_process, count), ns.domain_id,
                        ns.compose_nodes)
            progress.end()
            per_tick = r['ticking'] / ns.ticks
            print(f'{count:>5} {rate:>9} {r["processes"]:>5} {r["wall"]:>7.2f} {r["startup"]:>7.2f} '
                  f'{per_tick * 1e3:>8.1f} {sim * 1e3:>11.1f} '
                  f'{f"{per_tick / sim:.2f}" if rate == "max" else "paced":>6} {r["late"]:>5} '
                  f'{r["coasted"]:>7} {r["rss"]:>12.0f}' + ('' if r['code'] == 0 else '  (degraded: exit 3)'),
                  flush=True)


if __name__ == '__main__':
    main()
