"""The paper's figures of runs, as PNG files (matplotlib, no display needed).

3D and 2D trajectories with the leader, the obstacles and their d_o,saf / d_det circles (Figs. 2, 3, 8, 9), speeds with
their bounds (Fig. 4), the four metrics over time (Figs. 5, 10, 11) and the paper's
metrics against the comparison metrics (Figs. 6, 7). Several sources overlay their
metrics (e.g. the lambda cases of Table 4); trajectories and speeds get one file each.
"""
from __future__ import annotations

from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..storage.runs import Run

METRIC_TITLES = [('velocity_consistency', 'velocity consistency $E_{1,1}$ (15)'),
                 ('position_matching', 'position matching $E_{1,2}$ (17)'),
                 ('communication_equilibrium', 'communication equilibrium $E_2$ (19)'),
                 ('safety', 'safety $E_3$ (21)')]


def _plt() -> Any:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    return plt


def series(run: Run) -> dict[int, dict[str, np.ndarray]]:
    """Uav -> dict of arrays t, p (n, 3), v (n, 3) from a run's trajectory rows."""
    out: dict[int, dict[str, list[Any]]] = {}
    for r in run.trajectories():
        s = out.setdefault(r.uav, {'t': [], 'p': [], 'v': []})
        s['t'].append(r.t)
        s['p'].append(r.position)
        s['v'].append(r.velocity)
    return {u: {k: np.array(v) for k, v in s.items()} for u, s in out.items()}


def _colours(n: int) -> list[Any]:
    plt = _plt()
    cmap = plt.get_cmap('tab10' if n <= 10 else 'tab20')
    return [cmap(i % cmap.N) for i in range(n)]


def uav_styles(s: dict[int, dict[str, np.ndarray]]) -> Iterator[tuple[dict[str, np.ndarray], dict[str, Any], str]]:
    """(series, line style, legend label) of each UAV, the tracked UAV 0 dashed black."""
    for (uav, d), c in zip(sorted(s.items()), _colours(len(s)), strict=True):
        if uav == 0:
            yield d, dict(color="k", lw=2.0, ls="--"), "tracked UAV 0"
        else:
            yield d, dict(color=c, lw=1.2), f"UAV {uav}"


def finish_axes(fig: Any, ax: Any, path: Path, title: str, xlabel: str, ylabel: str) -> None:
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(loc='center left', bbox_to_anchor=(1.01, 0.5), fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    _plt().close(fig)


def plot_trajectories_2d(run: Run, path: Path) -> None:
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


def plot_trajectories_3d(run: Run, path: Path) -> None:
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


def plot_speeds(run: Run, path: Path) -> None:
    plt = _plt()
    s = series(run)
    fig, ax = plt.subplots(figsize=(10, 5))
    for d, style, label in uav_styles(s):
        ax.plot(d['t'], np.linalg.norm(d['v'], axis=1), label=label, **style)
    for bound, name in ((run.cfg.limits.speed_min, '$V_{min}$'), (run.cfg.limits.speed_max, '$V_{max}$')):
        ax.axhline(bound, color='tab:red', ls=':', lw=1.2)
        ax.annotate(name, (0, bound), textcoords='offset points', xytext=(4, 3), color='tab:red')
    finish_axes(fig, ax, path, f'Flight speeds: {run.label}', 't (s)', 'speed $\\|v_i\\|$ (m/s)')


def plot_metrics(runs: Sequence[Run], path: Path) -> None:
    plt = _plt()
    fig, axes = plt.subplots(2, 2, figsize=(12, 7), sharex=True)
    for ax, (name, title) in zip(axes.ravel(), METRIC_TITLES, strict=True):
        for run in runs:
            m = run.metrics()
            ax.plot([r.t for r in m], [getattr(r, name) for r in m], label=run.label, lw=1.3)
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


def plot_comparison(runs: Sequence[Run], path: Path) -> None:
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5))
    pairs = (('velocity_consistency', 'velocity_alignment_baseline', 'velocity consistency', '$E_{1,1}$ (15)',
              'eq. (23)'),
             ('position_matching', 'position_matching_baseline', 'position matching', '$E_{1,2}$ (17)', 'eq. (24)'))
    for ax, (ours, theirs, title, a, b) in zip(axes, pairs, strict=True):
        for run in runs:
            m = run.metrics()
            t = [r.t for r in m]
            suffix = f' ({run.label})' if len(runs) > 1 else ''
            line, = ax.plot(t, [getattr(r, ours) for r in m], lw=1.4, label=f'{a}{suffix}')
            ax.plot(t, [getattr(r, theirs) for r in m], lw=1.2, ls='--', color=line.get_color(), label=f'{b}{suffix}')
        ax.set_title(f'{title}: paper vs comparison metric')
        ax.set_xlabel('t (s)')
        ax.set_ylabel('value')
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_all(runs: Sequence[Run], out: str | Path) -> list[Path]:
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for run in runs:
        prefix = f'{run.label}_' if len(runs) > 1 else ''
        for one, name in ((plot_trajectories_2d, 'trajectories_2d'), (plot_trajectories_3d, 'trajectories_3d'),
                          (plot_speeds, 'speeds')):
            written.append(out / f'{prefix}{name}.png')
            one(run, written[-1])
    for overlay, name in ((plot_metrics, 'metrics'), (plot_comparison, 'comparison')):
        written.append(out / f'{name}.png')
        overlay(runs, written[-1])
    return written
