"""python -m uav_dmpc.plot SOURCE [SOURCE ...] --out DIR [--labels L ...]

PNG figures of runs (bags or run folders), as in the paper: 3D and 2D trajectories with
the leader, the obstacles and their d_o,saf / d_det circles (Figs. 2, 3, 8, 9), speeds with
their bounds (Fig. 4), the four metrics over time (Figs. 5, 10, 11) and the paper's
metrics against the comparison metrics (Figs. 6, 7). Several sources overlay their
metrics (e.g. the lambda cases of Table 4); trajectories and speeds get one file each.
"""
import argparse
import sys
from pathlib import Path

import numpy as np

from .cli import guarded

METRIC_TITLES = [('velocity_consistency', 'velocity consistency $E_{1,1}$ (15)'),
                 ('position_matching', 'position matching $E_{1,2}$ (17)'),
                 ('communication_equilibrium', 'communication equilibrium $E_2$ (19)'),
                 ('safety', 'safety $E_3$ (21)')]


def _plt():
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    return plt


def series(run):
    """uav -> dict of arrays t, p (n, 3), v (n, 3) from a run's trajectory rows."""
    out = {}
    for r in run.trajectories():
        s = out.setdefault(r['uav'], {'t': [], 'p': [], 'v': []})
        s['t'].append(r['t'])
        s['p'].append((r['px'], r['py'], r['pz']))
        s['v'].append((r['vx'], r['vy'], r['vz']))
    return {u: {k: np.array(v) for k, v in s.items()} for u, s in out.items()}


def _colours(n):
    plt = _plt()
    cmap = plt.get_cmap('tab10' if n <= 10 else 'tab20')
    return [cmap(i % cmap.N) for i in range(n)]


def uav_styles(s):
    """(series, line style, legend label) of each UAV, the tracked UAV 0 dashed black."""
    for (uav, d), c in zip(sorted(s.items()), _colours(len(s))):
        if uav == 0:
            yield d, dict(color="k", lw=2.0, ls="--"), "tracked UAV 0"
        else:
            yield d, dict(color=c, lw=1.2), f"UAV {uav}"


def finish_axes(fig, ax, path, title, xlabel, ylabel):
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(loc='center left', bbox_to_anchor=(1.01, 0.5), fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    _plt().close(fig)


def plot_trajectories_2d(run, path):
    plt = _plt()
    s = series(run)
    fig, ax = plt.subplots(figsize=(11, 6))
    for d, style, label in uav_styles(s):
        ax.plot(d['p'][:, 0], d['p'][:, 1], label=label, **style)
        ax.plot(*d['p'][0, :2], 'o', color=style['color'], ms=4)
        ax.plot(*d['p'][-1, :2], '>', color=style['color'], ms=5)
    saf = run.cfg.safety
    for h, (ox, oy) in enumerate(run.cfg.obstacles):
        ax.add_patch(plt.Circle((ox, oy), saf.obstacle_distance, color='tab:red', alpha=0.35,
                                label='$d_{o,saf}$' if h == 0 else None))
        ax.add_patch(plt.Circle((ox, oy), saf.detection_range, fill=False, ls=':', color='tab:red',
                                label='$d_{i,det}$' if h == 0 else None))
        ax.plot(ox, oy, 'x', color='tab:red')
    ax.set_aspect('equal', adjustable='datalim')
    finish_axes(fig, ax, path, f'2D formation trajectories: {run.label}', 'x (m)', 'y (m)')


def plot_trajectories_3d(run, path):
    plt = _plt()
    s = series(run)
    fig = plt.figure(figsize=(10, 7))
    ax = fig.add_subplot(projection='3d')
    for d, style, label in uav_styles(s):
        ax.plot(d['p'][:, 0], d['p'][:, 1], d['p'][:, 2], label=label, **style)
    lim = run.cfg.limits
    theta = np.linspace(0, 2 * np.pi, 60)
    for ox, oy in run.cfg.obstacles:
        for radius, alpha in ((run.cfg.safety.obstacle_distance, 0.5), (run.cfg.safety.detection_range, 0.15)):
            for z in (lim.height_min, lim.height_max):
                ax.plot(ox + radius * np.cos(theta), oy + radius * np.sin(theta), z, color='tab:red', alpha=alpha)
    ax.set_xlabel('x (m)')
    ax.set_ylabel('y (m)')
    ax.set_zlabel('z (m)')
    ax.set_zlim(lim.height_min - 0.25, lim.height_max + 0.25)
    ax.set_title(f'3D formation trajectories: {run.label}')
    ax.legend(loc='upper left', fontsize=7, ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_speeds(run, path):
    plt = _plt()
    s = series(run)
    fig, ax = plt.subplots(figsize=(10, 5))
    for d, style, label in uav_styles(s):
        ax.plot(d['t'], np.linalg.norm(d['v'], axis=1), label=label, **style)
    for bound, name in ((run.cfg.limits.speed_min, '$V_{min}$'), (run.cfg.limits.speed_max, '$V_{max}$')):
        ax.axhline(bound, color='tab:red', ls=':', lw=1.2)
        ax.annotate(name, (0, bound), textcoords='offset points', xytext=(4, 3), color='tab:red')
    finish_axes(fig, ax, path, f'Flight speeds: {run.label}', 't (s)', 'speed $\\|v_i\\|$ (m/s)')


def plot_metrics(runs, path):
    plt = _plt()
    fig, axes = plt.subplots(2, 2, figsize=(12, 7), sharex=True)
    for ax, (name, title) in zip(axes.ravel(), METRIC_TITLES):
        for run in runs:
            m = run.metrics()
            ax.plot([r['t'] for r in m], [r[name] for r in m], label=run.label, lw=1.3)
        ax.set_title(title)
        ax.set_ylabel('value')
        if name == 'safety':
            ax.set_ylim(-0.05, 1.05)   # E3 lives in [0, 1]; a flat 1 must read as 'safe', not as noise
        ax.grid(alpha=0.3)
    for ax in axes[1]:
        ax.set_xlabel('t (s)')
    axes[0, 0].legend(fontsize=8)
    fig.suptitle("Swarm's cooperative capability")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_comparison(runs, path):
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5))
    pairs = (('velocity_consistency', 'velocity_alignment_baseline', 'velocity consistency', '$E_{1,1}$ (15)',
              'eq. (23)'),
             ('position_matching', 'position_matching_baseline', 'position matching', '$E_{1,2}$ (17)', 'eq. (24)'))
    for ax, (ours, theirs, title, a, b) in zip(axes, pairs):
        for run in runs:
            m = run.metrics()
            t = [r['t'] for r in m]
            suffix = f' ({run.label})' if len(runs) > 1 else ''
            line, = ax.plot(t, [r[ours] for r in m], lw=1.4, label=f'{a}{suffix}')
            ax.plot(t, [r[theirs] for r in m], lw=1.2, ls='--', color=line.get_color(), label=f'{b}{suffix}')
        ax.set_title(f'{title}: paper vs comparison metric')
        ax.set_xlabel('t (s)')
        ax.set_ylabel('value')
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_all(runs, out):
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for run in runs:
        prefix = f'{run.label}_' if len(runs) > 1 else ''
        for fn, name in ((plot_trajectories_2d, 'trajectories_2d'), (plot_trajectories_3d, 'trajectories_3d'),
                         (plot_speeds, 'speeds')):
            path = out / f'{prefix}{name}.png'
            fn(run, path)
            written.append(path)
    for fn, name in ((plot_metrics, 'metrics'), (plot_comparison, 'comparison')):
        path = out / f'{name}.png'
        fn(runs, path)
        written.append(path)
    return written


@guarded('uav_dmpc.plot')
def main(args=None):
    ap = argparse.ArgumentParser(prog='python -m uav_dmpc.plot', description=__doc__.split('\n\n')[1])
    ap.add_argument('sources', nargs='+', help='bags or run folders (sim --out, bringup --out, export --out)')
    ap.add_argument('--out', required=True)
    ap.add_argument('--labels', nargs='+', default=None, help='one legend label per source')
    ns = ap.parse_args(sys.argv[1:] if args is None else args)
    from .runs import RunError, load_run
    if ns.labels and len(ns.labels) != len(ns.sources):
        print('uav_dmpc.plot: error: give one --labels entry per source', file=sys.stderr)
        return 2
    labels = ns.labels or [None] * len(ns.sources)
    try:
        runs = [load_run(s, label) for s, label in zip(ns.sources, labels)]
    except RunError as exc:
        print(f'uav_dmpc.plot: error: {exc}', file=sys.stderr)
        return 2
    for path in plot_all(runs, ns.out):
        print(path)
    return 0


if __name__ == '__main__':
    sys.exit(main())
