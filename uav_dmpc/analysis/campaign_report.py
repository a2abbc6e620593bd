"""The report of a campaign: each measure against each varied key, one self-contained HTML file (plotly).

For each measure a row of panels, one per varied key: a scatter over a key of many numeric values,
else a box per level with every run's point; the runs that failed (or whose draws were invalid) are
red crosses along the panel's foot, their error in the hover. The worst run of each measure is
flown again from its config.yaml (exactly the run: the simulator is deterministic) into its own
folder and gets its own report (analysis.report), linked from the page.
"""
from __future__ import annotations

import html
import json
import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ..core.campaign import MEASURES, fly
from ..core.errors import InputError
from ..storage.campaign import CONFIG, RUNS, CampaignTable, Row, read_table, write_run_folder
from ..storage.records import write_atomic
from ..storage.runs import load_folder
from .report import CONFIG as PLOT_CONFIG
from .report import DRAW, _script_safe

SCATTER_LEVELS = 8     # a numeric key with more distinct values than this is a scatter, else a box per level
PANEL_HEIGHT = 320
FAILED = '#d62728'
REPORT = 'report.html'


def _ok(row: Row, m: str) -> bool:
    v = row.get(m)
    return row['status'] == 'ok' and isinstance(v, (int, float)) and math.isfinite(v)


def _numeric(values: Sequence[object]) -> bool:
    return all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values)


def _hover(row: Row, columns: Sequence[str]) -> str:
    parts = [f'run {row["key"]}'] + [f'{c} = {row.get(c)}' for c in columns]
    if row['status'] != 'ok':
        parts.append(f'{row["status"]}: {row["error"]}')
    return '<br>'.join(html.escape(str(p))[:200] for p in parts)


def measure_figure(table: CampaignTable, m: str) -> Any:
    """One measure against every varied key: a panel each."""
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots
    columns = table.columns or ['key']
    fig = make_subplots(rows=1, cols=len(columns), shared_yaxes=True, horizontal_spacing=0.03,
                        subplot_titles=columns)
    good = [r for r in table.rows if _ok(r, m)]
    bad = [r for r in table.rows if not _ok(r, m)]
    floor = min((r[m] for r in good), default=0.0)
    for n, col in enumerate(columns, start=1):
        values = [r.get(col) for r in table.rows]
        scatter = _numeric(values) and len(set(values)) > SCATTER_LEVELS
        x = [r.get(col) if scatter else str(r.get(col)) for r in good]
        y = [r[m] for r in good]
        text = [_hover(r, table.columns) for r in good]
        if scatter:
            fig.add_trace(go.Scatter(x=x, y=y, mode='markers', text=text, hoverinfo='text', name='runs',
                                     marker={'color': '#1f77b4', 'size': 6}, showlegend=n == 1), 1, n)
        else:
            fig.add_trace(go.Box(x=x, y=y, boxpoints='all', jitter=0.4, pointpos=0, text=text, hoverinfo='text',
                                 name='runs', marker={'color': '#1f77b4', 'size': 5}, showlegend=n == 1), 1, n)
        if bad:
            fig.add_trace(go.Scatter(x=[r.get(col) if scatter else str(r.get(col)) for r in bad], y=[floor] * len(bad),
                                     mode='markers', name='failed or invalid (no value)', hoverinfo='text',
                                     text=[_hover(r, table.columns) for r in bad], showlegend=n == 1,
                                     marker={'color': FAILED, 'symbol': 'x', 'size': 9}), 1, n)
    unit = MEASURES[m].unit if m in MEASURES else ''
    fig.update_yaxes(title_text=f'{m}{f" ({unit})" if unit else ""}', row=1, col=1)
    fig.update_layout(height=PANEL_HEIGHT, margin={'l': 70, 'r': 20, 't': 40, 'b': 40},
                      legend={'orientation': 'h', 'y': -0.2})
    return fig


def worst_rows(table: CampaignTable) -> dict[str, Row]:
    """Each measure's worst run among those that flew (lowest distance or metric, highest count or time).

    A measure equal in every run has none.
    """
    out: dict[str, Row] = {}
    for m in table.measures:
        good = [r for r in table.rows if _ok(r, m)]
        if len({r[m] for r in good}) > 1:
            high = MEASURES[m].worse_high if m in MEASURES else False
            ranked = sorted(good, key=lambda r: float(r[m]))   # noqa: B023  (used at once, in this turn)
            out[m] = ranked[-1] if high else ranked[0]
    return out


def worst_run_report(folder: Path, row: Row) -> Path:
    """The run's own report in its folder, flown again from its config.yaml if its trajectories are not kept."""
    page = folder / REPORT
    if page.is_file():
        return page
    if not (folder / 'trajectories.csv').is_file():
        exact = [m for m in MEASURES if not MEASURES[m].timing and m in row]
        again = fly(row['key'], (folder / CONFIG).read_text(), exact, keep_trajectories=True)
        if again.status != 'ok':
            raise InputError(f'{folder}: the run flown again failed: {again.error}')
        if any(again.measures[m] != row[m] for m in exact):   # the simulator is deterministic: this would be a bug
            raise InputError(f'{folder}: the run flown again differs from its row ({again.measures} against the table)')
        write_run_folder(folder, again)
    from .report import write_report
    return write_report([load_folder(folder, f'run {row["key"]}')], page, f'campaign run {row["key"]}')


def render(table: CampaignTable, links: dict[str, str], title: str) -> str:
    from plotly.offline import get_plotlyjs
    figures = [(f'measure-{n}', measure_figure(table, m)) for n, m in enumerate(table.measures)]
    ok = sum(r['status'] == 'ok' for r in table.rows)
    bad = [r for r in table.rows if r['status'] != 'ok']
    worst = worst_rows(table)
    places = []
    for (name, fig), m in zip(figures, table.measures, strict=True):
        w = worst.get(m)
        line = ''
        same = {r[m] for r in table.rows if _ok(r, m)}
        if len(same) == 1:
            line = f'<p>every run that flew: {html.escape(f"{same.pop():.6g}")}</p>'
        elif w is not None:
            values = ', '.join(f'{c} = {w.get(c)}' for c in table.columns)
            link = links.get(w['key'])
            ref = f'<a href="{html.escape(link)}">run {w["key"]}</a>' if link else f'run {w["key"]}'
            line = f'<p>worst: {html.escape(f"{w[m]:.6g}")} in {ref} ({html.escape(values)})</p>'
        places.append(f'<h2>{html.escape(m)}</h2><p>{html.escape(MEASURES[m].what if m in MEASURES else "")}</p>'
                      f'{line}<div id="{name}" style="height:{fig.layout.height}px">drawing ...</div>')
    failed = ''.join(f'<tr><td>{html.escape(r["key"])}</td><td>{html.escape(r["status"])}</td>'
                     f'<td>{html.escape(", ".join(f"{c} = {r.get(c)}" for c in table.columns))}</td>'
                     f'<td>{html.escape(str(r["error"]))}</td></tr>' for r in bad)
    data = ''.join(f'<script type="application/json" id="{name}-data">{_script_safe(fig.to_json())}</script>'
                   for name, fig in figures)
    return (f'<!DOCTYPE html><html><head><meta charset="utf-8"><title>{html.escape(title)}</title>'
            f'<script type="text/javascript">{get_plotlyjs()}</script>'
            '<style>body{font-family:sans-serif;margin:1em 2em}td{padding:0 .6em}</style></head><body>'
            f'<h1>{html.escape(title)}</h1><p>{len(table.rows)} runs: {ok} ok, {len(bad)} failed or invalid. '
            f'Varied: {html.escape(", ".join(table.columns))}.</p>{"".join(places)}'
            + (f'<h2>Failed and invalid runs</h2><table><tr><th>run</th><th>status</th><th>values</th>'
               f'<th>error</th></tr>{failed}</table>' if bad else '')
            + f'{data}{DRAW.format(names=json.dumps([n for n, _ in figures]), config=json.dumps(PLOT_CONFIG))}'
            '</body></html>')


def write_campaign_report(source: str | Path, out: str | Path | None = None, worst: bool = True) -> Path:
    """DIR/report.html (or ``out``) of the campaign table ``source`` (runs.parquet or its folder)."""
    table = read_table(source)
    folder = table.path.parent
    page = Path(out) if out is not None else folder / REPORT
    links: dict[str, str] = {}
    if worst:
        for row in {r['key']: r for r in worst_rows(table).values()}.values():
            run = folder / RUNS / row['key']
            if (run / CONFIG).is_file():
                links[row['key']] = os.path.relpath(worst_run_report(run, row).resolve(), page.parent.resolve())
    return write_atomic(page, render(table, links, f'uav_dmpc campaign: {folder.name}'))
