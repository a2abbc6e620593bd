"""An interactive report of runs: one self-contained HTML file (plotly, no network needed to open it).

Per run: the swarm's top-down and 3D trajectories with the obstacles and their d_o,saf / d_det
circles, each with a time slider that moves every UAV and its predicted horizon (from the plans
of a bag; a folder without its bag has no horizons). For all runs overlaid: the four metrics and the
comparison metrics against time, with the obstacle-avoidance windows shaded; the margins of
(14c)-(14f) and the slack the plans used (soft constraints); the fallback and late-plan events. Then
each run's summary and configuration.
"""
from __future__ import annotations

import html
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..core.checks import CONSTRAINTS, tick_margins
from ..core.config import SLACK_KINDS
from ..core.parameters import config_text
from ..core.records import TrajectoryRow
from ..core.summary import SLACK_UNITS, format_summary
from ..storage.bag import is_bag
from ..storage.records import write_atomic
from ..storage.runs import Run

MAX_FRAMES = 200          # slider positions: a long run is sampled (the file stays small and opens fast)
CIRCLE_POINTS = 48
METRIC_PANELS = (('velocity_consistency', 'E1,1 velocity consistency (15)'),
                 ('position_matching', 'E1,2 position matching (17)'),
                 ('communication_equilibrium', 'E2 communication equilibrium (19)'),
                 ('safety', 'E3 safety (21)'),
                 ('velocity_alignment_baseline', 'velocity alignment, comparison (23)'),
                 ('position_matching_baseline', 'position matching, comparison (24)'))
DASHES = ('solid', 'dash', 'dot', 'dashdot', 'longdash')
RUN_COLOURS = ('#1f77b4', '#d62728', '#2ca02c', '#9467bd', '#ff7f0e', '#8c564b')   # one per source, every panel


def _style(n: int) -> dict[str, str]:
    return {'dash': DASHES[n % len(DASHES)], 'color': RUN_COLOURS[n % len(RUN_COLOURS)]}


def _go() -> Any:
    import plotly.graph_objects as go
    return go


def _colour(uav: int) -> str:
    if uav == 0:
        return '#000000'
    palette = ('#1f77b4', '#ff7f0e', '#2ca02c', '#d62728', '#9467bd', '#8c564b', '#e377c2', '#7f7f7f',
               '#bcbd22', '#17becf')
    return palette[(uav - 1) % len(palette)]


def positions(run: Run) -> tuple[list[int], dict[int, np.ndarray]]:
    """The ticks and, per UAV (0 = the leader), its positions at them (NaN where it has no row)."""
    rows = run.trajectories()
    ticks = sorted({r.tick for r in rows})
    index = {k: n for n, k in enumerate(ticks)}
    out: dict[int, np.ndarray] = {}
    for r in rows:
        out.setdefault(r.uav, np.full((len(ticks), 3), np.nan))[index[r.tick]] = r.position
    return ticks, out


def obstacle_tracks(run: Run) -> dict[int, tuple[float, np.ndarray]]:
    """Every obstacle of the run (the configuration's and its scripted commands'), as core.scene flew them.

    Its radius and its centre at each tick of ``positions(run)`` it was in the set (nan elsewhere).
    """
    ticks, _ = positions(run)
    scene = run.cfg.scene()
    out: dict[int, tuple[float, np.ndarray]] = {}
    for n, k in enumerate(ticks):
        scene.at(k)
        for o, p in zip(scene.obstacles, scene.obstacle_positions(k)[:, 0], strict=True):
            out.setdefault(o.id, (o.radius, np.full((len(ticks), 2), np.nan)))[1][n] = p
    return out


def avoidance_windows(run: Run) -> list[tuple[float, float]]:
    """[t0, t1] intervals during which some UAV was within d_det of an obstacle's surface (eqs. 9, 22 active)."""
    cfg = run.cfg
    tracks = obstacle_tracks(run)
    if not tracks:
        return []
    ticks, _ = positions(run)
    index = {k: n for n, k in enumerate(ticks)}
    near: dict[float, bool] = {}
    for r in run.trajectories():
        if r.uav:
            d = min((float(np.linalg.norm(track[index[r.tick]] - [r.px, r.py])) - radius
                     for radius, track in tracks.values() if np.isfinite(track[index[r.tick]]).all()),
                    default=np.inf)
            near[r.t] = near.get(r.t, False) or d <= cfg.safety.detection_range
    out: list[tuple[float, float]] = []
    for t in sorted(near):
        if near[t]:
            if out and abs(t - out[-1][1] - cfg.dt) < 1e-9:
                out[-1] = (out[-1][0], t)
            else:
                out.append((t, t))
    return out


def margins(run: Run) -> dict[str, tuple[list[float], list[float]]]:
    """Per constraint of (14c)-(14f): t and the smallest margin over the UAVs at t (< 0: violated)."""
    ticks = tick_margins(run.cfg, run.trajectories()).values()
    return {k: ([t for t, _ in ticks], [m[k] for _, m in ticks]) for k in CONSTRAINTS}


def events(run: Run) -> dict[str, tuple[list[float], list[int]]]:
    """(t, uav) of every fallback plan and of every tick with late neighbour plans (from a bag's plans)."""
    fallback: tuple[list[float], list[int]] = ([], [])
    late: tuple[list[float], list[int]] = ([], [])
    for r in run.trajectories():
        if r.uav and r.status == 'fallback':
            fallback[0].append(r.t)
            fallback[1].append(r.uav)
    for tick, plans in sorted(run.plans.items()):
        for uav, plan in plans.items():
            if uav and plan.late_neighbours:
                late[0].append(tick * run.cfg.dt)
                late[1].append(uav)
    return {'fallback plan': fallback, 'late neighbour plans': late}


def _circle(x: float, y: float, r: float) -> tuple[np.ndarray, np.ndarray]:
    a = np.linspace(0.0, 2.0 * np.pi, CIRCLE_POINTS)
    return x + r * np.cos(a), y + r * np.sin(a)


def _horizons(run: Run, tick: int) -> tuple[list[float | None], list[float | None], list[float | None]]:
    """The predicted positions p(0..Np|k) of every UAV's plan of ``tick``, as one line broken by None."""
    xs: list[float | None] = []
    ys: list[float | None] = []
    zs: list[float | None] = []
    for uav, plan in sorted(run.plans.get(tick, {}).items()):
        if uav:
            xs += [*plan.states[:, 0].tolist(), None]
            ys += [*plan.states[:, 1].tolist(), None]
            zs += [*plan.states[:, 2].tolist(), None]
    return xs, ys, zs


def _slider(fig: Any, shown: list[int], dt: float) -> None:
    """The time slider and play / pause buttons over the frames named by tick."""
    steps = [{'method': 'animate', 'label': f'{k * dt:.1f}',
              'args': [[str(k)], {'mode': 'immediate', 'frame': {'duration': 0, 'redraw': True},
                                  'transition': {'duration': 0}}]} for k in shown]
    fig.update_layout(sliders=[{'active': 0, 'steps': steps, 'currentvalue': {'prefix': 't = ', 'suffix': ' s'},
                                'pad': {'t': 40}}],
                      updatemenus=[{'type': 'buttons', 'showactive': False, 'x': 0.0, 'y': -0.12, 'buttons': [
                          {'label': 'play', 'method': 'animate',
                           'args': [None, {'frame': {'duration': 60, 'redraw': True}, 'fromcurrent': True}]},
                          {'label': 'pause', 'method': 'animate',
                           'args': [[None], {'mode': 'immediate', 'frame': {'duration': 0, 'redraw': False}}]}]}])


def trajectory_figure(run: Run, three_d: bool) -> Any:
    """The trajectories in 3D or from above, the obstacles with their circles, a slider over the ticks.

    The slider moves every UAV (markers) and its predicted horizon p(0..Np|k) (lines).
    """
    go = _go()
    cfg = run.cfg
    fig = go.Figure()
    ticks, pos = positions(run)
    for uav in sorted(pos):
        name = 'tracked UAV 0' if uav == 0 else f'UAV {uav}'
        line = {'color': _colour(uav), 'width': 4 if three_d else (3 if uav == 0 else 2)}
        if not three_d and uav == 0:
            line['dash'] = 'dash'
        p = pos[uav]
        fig.add_trace(go.Scatter3d(x=p[:, 0], y=p[:, 1], z=p[:, 2], mode='lines', name=name, line=line) if three_d
                      else go.Scatter(x=p[:, 0], y=p[:, 1], mode='lines', name=name, line=line))
    heights = [cfg.limits.height_min, cfg.limits.height_max]
    for n, (size, track) in enumerate(obstacle_tracks(run).values()):
        seen = track[np.isfinite(track).all(axis=1)]
        ox, oy = seen[0]              # where it was first (a moving one: its track from there, dotted)
        if len(seen) > 1 and not np.allclose(seen, seen[0]):
            fig.add_trace(go.Scatter3d(x=seen[:, 0], y=seen[:, 1], z=np.full(len(seen), heights[1]), mode='lines',
                                       name='obstacle track', line={'color': '#d62728', 'dash': 'dot'})
                          if three_d else
                          go.Scatter(x=seen[:, 0], y=seen[:, 1], mode='lines', name='obstacle track',
                                     line={'color': '#d62728', 'dash': 'dot'}))
        for radius, label, colour in ((cfg.safety.obstacle_distance + size, 'd_o,saf', '#d62728'),
                                      (cfg.safety.detection_range + size, 'd_det', '#ff9896')):
            cx, cy = _circle(float(ox), float(oy), radius)
            common = {'mode': 'lines', 'name': f'obstacle {label}', 'legendgroup': label, 'showlegend': n == 0}
            if three_d:     # the cylinder's rims at the height limits (14d)
                fig.add_trace(go.Scatter3d(x=[*cx, None, *cx], y=[*cy, None, *cy],
                                           z=[*np.full(cx.size, heights[0]), None, *np.full(cx.size, heights[1])],
                                           line={'color': colour, 'width': 2}, **common))
            else:
                fig.add_trace(go.Scatter(x=cx, y=cy, line={'color': colour, 'width': 1.5}, fill='toself',
                                         opacity=0.35 if label == 'd_o,saf' else 0.15, **common))
    index = {k: n for n, k in enumerate(ticks)}
    shown = ticks[::max(1, -(-len(ticks) // MAX_FRAMES))]
    if ticks and shown[-1] != ticks[-1]:
        shown.append(ticks[-1])
    moving_from = len(fig.data)

    def moving(k: int) -> list[Any]:
        at = np.array([pos[u][index[k]] for u in sorted(pos)])
        colours = [_colour(u) for u in sorted(pos)]
        hx, hy, hz = _horizons(run, k)
        if three_d:
            return [go.Scatter3d(x=at[:, 0], y=at[:, 1], z=at[:, 2], mode='markers', name='UAVs', showlegend=False,
                                 marker={'size': 4, 'color': colours}),
                    go.Scatter3d(x=hx, y=hy, z=hz, mode='lines', name='predicted horizons', showlegend=False,
                                 line={'color': '#444444', 'width': 3})]
        return [go.Scatter(x=at[:, 0], y=at[:, 1], mode='markers', name='UAVs', showlegend=False,
                           marker={'size': 8, 'color': colours}),
                go.Scatter(x=hx, y=hy, mode='lines', name='predicted horizons', showlegend=False,
                           line={'color': '#444444', 'width': 1.5})]
    if ticks:
        for trace in moving(ticks[0]):
            fig.add_trace(trace)
        fig.frames = [go.Frame(name=str(k), data=moving(k), traces=[moving_from, moving_from + 1]) for k in shown]
        _slider(fig, shown, cfg.dt)
    note = '' if run.plans else ' (no predicted horizons: this source has no plans)'
    if three_d:
        fig.update_layout(height=620, title=f'{run.label}: trajectories in 3D{note}',
                          scene={'xaxis_title': 'x (m)', 'yaxis_title': 'y (m)', 'zaxis_title': 'z (m)',
                                 'aspectmode': 'data'})
    else:
        fig.update_layout(height=560, title=f'{run.label}: trajectories from above (x east, y north){note}',
                          xaxis_title='x (m)', yaxis={'title': 'y (m)', 'scaleanchor': 'x', 'scaleratio': 1})
    return fig


def metrics_figure(runs: Sequence[Run]) -> Any:
    """The metrics and comparison metrics of every run against time, avoidance windows shaded, events marked."""
    go = _go()
    from plotly.subplots import make_subplots
    titles = [t for _, t in METRIC_PANELS] + ['min distances (m)', 'events (UAV)']
    fig = make_subplots(rows=4, cols=2, subplot_titles=titles, shared_xaxes=True, vertical_spacing=0.07)
    for n, run in enumerate(runs):
        rows = run.metrics()
        t = [m.t for m in rows]
        style = _style(n)
        for p, (key, _) in enumerate(METRIC_PANELS):
            fig.add_trace(go.Scatter(x=t, y=[getattr(m, key) for m in rows], mode='lines', name=run.label,
                                     legendgroup=run.label, showlegend=p == 0, line=style),
                          row=p // 2 + 1, col=p % 2 + 1)
        for key, label in (('min_inter_uav_distance', 'inter-UAV'), ('min_obstacle_distance', 'obstacle')):
            values = [getattr(m, key) if np.isfinite(getattr(m, key)) else None for m in rows]
            fig.add_trace(go.Scatter(x=t, y=values, mode='lines', name=f'{run.label}: {label}',
                                     legendgroup=run.label, showlegend=False,
                                     line={**style, 'width': 1 if label == 'obstacle' else 2}), row=4, col=1)
        for label, (et, uavs) in events(run).items():
            fig.add_trace(go.Scatter(x=et, y=uavs, mode='markers', name=f'{run.label}: {label}',
                                     legendgroup=run.label, showlegend=True,
                                     marker={'symbol': 'x' if label.startswith('fallback') else 'circle-open',
                                             'size': 8, 'color': style['color']}), row=4, col=2)
    windows = avoidance_windows(runs[0]) if runs else []
    for t0, t1 in windows:
        fig.add_vrect(x0=t0, x1=t1, fillcolor='#ff9896', opacity=0.2, line_width=0, row='all', col='all')
    fig.update_layout(height=900, title='Cooperative capability over time'
                      + (f' (shaded: a UAV of {runs[0].label} within d_det of an obstacle)' if windows else ''))
    fig.update_xaxes(title_text='t (s)', row=4)
    return fig


def margins_figure(runs: Sequence[Run]) -> Any:
    """The smallest margin of each constraint (14c)-(14f) over the UAVs against time."""
    go = _go()
    from plotly.subplots import make_subplots
    fig = make_subplots(rows=2, cols=2, subplot_titles=[f'{k} margin' for k in CONSTRAINTS], shared_xaxes=True)
    for n, run in enumerate(runs):
        for p, (t, values) in enumerate(margins(run).values()):
            fig.add_trace(go.Scatter(x=t, y=values, mode='lines', name=run.label, legendgroup=run.label,
                                     showlegend=p == 0, line=_style(n)),
                          row=p // 2 + 1, col=p % 2 + 1)
    fig.add_hline(y=0.0, line_color='#d62728', line_width=1, row='all', col='all')
    fig.update_layout(height=560, title='Constraint margins, the smallest over the UAVs (< 0: violated)')
    fig.update_xaxes(title_text='t (s)', row=2)
    return fig


def slack_figure(runs: Sequence[Run]) -> Any:
    """The largest slack of each constraint kind over the UAVs' plans against time (soft constraints; 0: none)."""
    go = _go()
    from plotly.subplots import make_subplots
    fig = make_subplots(rows=2, cols=2, shared_xaxes=True,
                        subplot_titles=[f'{k} slack ({SLACK_UNITS[k]})' for k in SLACK_KINDS])
    for n, run in enumerate(runs):
        largest: dict[float, list[float]] = {}
        for r in run.trajectories():
            if r.uav:
                largest[r.t] = [max(a, b) for a, b in zip(largest.get(r.t, [0.0] * 4), r.slack, strict=True)]
        t = sorted(largest)
        for p in range(len(SLACK_KINDS)):
            fig.add_trace(go.Scatter(x=t, y=[largest[x][p] for x in t], mode='lines', name=run.label,
                                     legendgroup=run.label, showlegend=p == 0, line=_style(n)),
                          row=p // 2 + 1, col=p % 2 + 1)
    fig.update_layout(height=560, title='Slack used by the plans, the largest over the UAVs (0: inside every '
                                        'constraint)')
    fig.update_xaxes(title_text='t (s)', row=2)
    return fig


def disturbance_figure(runs: Sequence[Run]) -> Any | None:
    """Each UAV's disturbance estimate d^ (estimation.disturbance) against time, per axis; None if no run has one."""
    flown = [run for run in runs if run.cfg.estimation.disturbance]
    if not flown:
        return None
    go = _go()
    from plotly.subplots import make_subplots
    fig = make_subplots(rows=1, cols=3, shared_yaxes=True, subplot_titles=[f'd^_{a} (m/s^2)' for a in 'xyz'])
    for n, run in enumerate(flown):
        by_uav: dict[int, list[TrajectoryRow]] = {}
        for r in run.trajectories():
            if r.uav:
                by_uav.setdefault(r.uav, []).append(r)
        for m, (uav, rows) in enumerate(sorted(by_uav.items())):
            rows.sort(key=lambda r: r.t)
            for axis in range(3):
                fig.add_trace(go.Scatter(x=[r.t for r in rows], y=[r.disturbance[axis] for r in rows], mode='lines',
                                         name=f'{run.label} UAV {uav}', legendgroup=f'{run.label} {uav}',
                                         showlegend=axis == 0, line=dict(_style(n), width=1),
                                         opacity=0.4 + 0.6 * (m == 0)), row=1, col=axis + 1)
    fig.update_layout(height=380, title='The disturbance each UAV estimates and predicts with (estimation.disturbance)')
    fig.update_xaxes(title_text='t (s)')
    return fig


def with_plans(run: Run, bag: str | Path | None) -> Run:
    """The run with the plans (predicted horizons, late neighbours) of ``bag``, if it has none and that is a bag."""
    if run.plans or bag is None or not is_bag(bag):
        return run
    from ..ros.recorded import load_bag
    run.plans.update(load_bag(bag).plans)
    return run


DRAW = """<script>
// The figures are drawn one after the other once the page has loaded, the 2D ones first, their
// data parsed (JSON.parse, fast) just before: the page is readable at once, and WebGL (slow to
// start without a GPU) holds up nothing else. The sliders' frames come once all are drawn.
const FIGURES = {names};
window.addEventListener('load', () => {{
  const figs = [];
  const next = (n) => {{
    if (n >= FIGURES.length) {{
      Promise.all(figs.map(([div, fig]) => fig.frames ? Plotly.addFrames(div, fig.frames) : null))
        .then(() => {{ document.body.dataset.drawn = 'all'; }});
      return;
    }}
    const div = document.getElementById(FIGURES[n]);
    const fig = JSON.parse(document.getElementById(FIGURES[n] + '-data').textContent);
    figs.push([div, fig]);
    div.textContent = '';
    Plotly.newPlot(div, fig.data, fig.layout, {config}).then(() => setTimeout(() => next(n + 1), 0));
  }};
  next(0);
}});
</script>"""
CONFIG = {'displaylogo': False, 'responsive': True}


def _script_safe(text: str) -> str:
    """JSON that cannot end its script element early: '</' escaped as JSON allows (it reads the same)."""
    return text.replace('</', '<\\/')


def render(runs: Sequence[Run], title: str) -> str:
    """The report's HTML, plotly.js inline (opens offline); ``body[data-drawn=all]`` once every figure is drawn."""
    import json

    from plotly.offline import get_plotlyjs
    figures = [(f'trajectories-{n}', trajectory_figure(r, three_d=False)) for n, r in enumerate(runs)]
    figures += [('metrics', metrics_figure(runs)), ('margins', margins_figure(runs)), ('slack', slack_figure(runs))]
    disturbance = disturbance_figure(runs)
    if disturbance is not None:
        figures.append(('disturbance', disturbance))
    figures += [(f'trajectories-3d-{n}', trajectory_figure(r, three_d=True)) for n, r in enumerate(runs)]

    places = [f'<div id="{name}" style="height:{fig.layout.height}px">drawing ...</div>' for name, fig in figures]
    n = len(runs)
    summaries = ''.join(
        f'<h2>{html.escape(r.label)}</h2><pre>{html.escape(format_summary(r.cfg, r.record, r.label))}</pre>'
        f'<details><summary>configuration (as flown)</summary><pre>{html.escape(config_text(r.cfg))}</pre></details>'
        for r in runs)
    data = ''.join(f'<script type="application/json" id="{name}-data">{_script_safe(fig.to_json())}</script>'
                   for name, fig in figures)
    return (f'<!DOCTYPE html><html><head><meta charset="utf-8"><title>{html.escape(title)}</title>'
            f'<script type="text/javascript">{get_plotlyjs()}</script>'
            '<style>body{font-family:sans-serif;margin:1em 2em}pre{background:#f6f6f6;padding:.6em;'
            'overflow-x:auto}</style></head><body>'
            f'<h1>{html.escape(title)}</h1>{"".join(places[:n + 2])}<h1>In 3D</h1>{"".join(places[n + 2:])}'
            f'<h1>Summaries</h1>{summaries}{data}'
            f'{DRAW.format(names=json.dumps([name for name, _ in figures]), config=json.dumps(CONFIG))}</body></html>')


def write_report(runs: Sequence[Run], out: str | Path, title: str | None = None) -> Path:
    """Write the report of ``runs`` to ``out`` (an .html file) through a temporary file: never half written."""
    return write_atomic(Path(out), render(runs, title or f'uav_dmpc report: {", ".join(r.label for r in runs)}'))
