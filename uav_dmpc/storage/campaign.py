"""A campaign's folder: one folder per run, and the table of every run (Parquet).

    DIR/campaign.yaml              the campaign file as it was run
    DIR/runs/<key>/config.yaml     the run's resolved configuration: python -m uav_dmpc.sim flies it again
    DIR/runs/<key>/metrics.parquet its metrics per tick (with a key column: DIR/runs is one Parquet dataset)
    DIR/runs/<key>/trajectories.csv, metrics.csv   with keep: [trajectories]: a run folder as sim writes it
    DIR/runs/<key>/row.json        its row: written last, so a run is done exactly when this file is there
    DIR/runs.parquet               one row per run: key, status, error, the varied keys, the measures,
                                   config_hash, worker, wall_time

Every file is written to a temporary name and renamed (storage.records.write_atomic), so a
campaign killed at any instant leaves each run either whole or not there, and a table that is the
previous one or the new one.
"""
from __future__ import annotations

import json
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq

from ..core.campaign import Outcome, RunSpec, Value, configuration_hash
from ..core.errors import InputError
from ..core.records import MetricsRow, RunRecord
from .records import write_atomic, write_record

RUNS = 'runs'
TABLE = 'runs.parquet'
ROW = 'row.json'
METRICS = 'metrics.parquet'
CONFIG = 'config.yaml'
FIXED = ('key', 'status', 'error')
META = 'uav_dmpc.campaign'   # the table's schema metadata: which columns are varied and which measured
AFTER = ('config_hash', 'worker', 'wall_time', 'grid', 'draw')
Row = dict[str, Any]   # a table row: its cells' types are its columns', which only the campaign file says


def run_dir(out: Path, key: str) -> Path:
    return out / RUNS / key


def prepare(out: Path, spec: RunSpec) -> None:
    """The run's folder and its config.yaml, before it flies (what a worker is given to fly)."""
    folder = run_dir(out, spec.key)
    folder.mkdir(parents=True, exist_ok=True)
    if spec.text:
        write_atomic(folder / CONFIG, spec.text.encode())


def _cell(value: Value) -> Value:
    """A varied value as a table cell: numbers and strings as they are, lists and mappings as JSON."""
    return json.dumps(value) if isinstance(value, (list, dict)) else value


def make_row(spec: RunSpec, outcome: Outcome, measures: Sequence[str]) -> Row:
    row: Row = {'key': spec.key, 'status': outcome.status, 'error': outcome.error}
    row |= {k: _cell(v) for k, v in spec.values.items()}
    row |= {m: outcome.measures.get(m, math.nan) for m in measures}
    row |= {'config_hash': configuration_hash(spec.text) if spec.text else '', 'worker': outcome.worker,
            'wall_time': outcome.wall_time, 'grid': spec.grid, 'draw': spec.draw}
    return row


def write_outcome(out: Path, spec: RunSpec, outcome: Outcome, measures: Sequence[str]) -> Row:
    """A finished run's files: its metrics per tick, then its row (the mark that it is done)."""
    folder = run_dir(out, spec.key)
    folder.mkdir(parents=True, exist_ok=True)
    if outcome.metrics:
        table = pa.Table.from_pylist([{'key': spec.key, **r._asdict()} for r in outcome.metrics])
        sink = pa.BufferOutputStream()
        pq.write_table(table, sink)
        write_atomic(folder / METRICS, sink.getvalue().to_pybytes())
    if outcome.trajectories:   # keep: [trajectories]: a whole run folder (sim's), for plot and report
        write_run_folder(folder, outcome)
    row = make_row(spec, outcome, measures)
    write_atomic(folder / ROW, json.dumps(row, allow_nan=True).encode())
    return row


def write_run_folder(folder: Path, outcome: Outcome) -> None:
    """trajectories.csv and metrics.csv of a run flown with its trajectories kept: the folder sim writes."""
    write_record(RunRecord(0.0, outcome.trajectories, outcome.metrics), folder)   # dt: only read back


def done_rows(out: Path, keys: Iterable[str], measures: Sequence[str]) -> dict[str, Row]:
    """The rows of the runs among ``keys`` that a previous start of the campaign finished.

    A row without one of ``measures`` (the file asks for more than when it flew) is not done: it flies again.
    """
    rows: dict[str, Row] = {}
    for key in keys:
        path = run_dir(out, key) / ROW
        if path.is_file():
            try:
                row = json.loads(path.read_text())
            except (OSError, json.JSONDecodeError):
                continue    # not whole (cannot happen with the rename; a hand-edited file): flown again
            if row.get('status') != 'ok' or all(m in row for m in measures):
                rows[key] = row
    return rows


def _column(values: list[Value]) -> pa.Array:
    """One column: a single type where the cells have one, else the cells as text."""
    try:
        return pa.array(values)
    except (pa.ArrowInvalid, pa.ArrowTypeError):
        return pa.array([None if v is None else v if isinstance(v, str) else json.dumps(v) for v in values])


def write_table(out: Path, rows: Sequence[Row], columns: Sequence[str], measures: Sequence[str]) -> Path:
    """DIR/runs.parquet: one row per run, the columns in the order key, status, error, varied, measures, rest."""
    names = [*FIXED, *columns, *measures, *AFTER]
    table = pa.table({n: _column([r.get(n) for r in rows]) for n in names})
    table = table.replace_schema_metadata({META: json.dumps({'columns': list(columns), 'measures': list(measures)})})
    sink = pa.BufferOutputStream()
    pq.write_table(table, sink)
    path = out / TABLE
    write_atomic(path, sink.getvalue().to_pybytes())
    return path


@dataclass(frozen=True)
class CampaignTable:
    """A runs.parquet read back: its rows, and which columns are the varied keys and which the measures."""

    path: Path
    rows: list[Row]
    columns: list[str]
    measures: list[str]


def read_table(path: str | Path) -> CampaignTable:
    """A runs.parquet (or the campaign folder holding it); InputError if it is not one."""
    path = Path(path)
    if path.is_dir():
        path = path / TABLE
    try:
        table = pq.read_table(path)
    except (OSError, pa.ArrowInvalid) as exc:
        raise InputError(f'{path}: not a campaign table (runs.parquet): {str(exc).splitlines()[0]}') from None
    meta = (table.schema.metadata or {}).get(META.encode())
    missing = [c for c in FIXED if c not in table.column_names]
    if missing or meta is None:
        raise InputError(f'{path}: not a campaign table: ' + (f'no column {missing[0]}' if missing else
                                                              'no campaign columns in its metadata'))
    names = json.loads(meta)
    return CampaignTable(path, table.to_pylist(), list(names['columns']), list(names['measures']))


def read_metrics(out: Path, key: str) -> list[MetricsRow]:
    """One run's metrics per tick, from its folder."""
    table = pq.read_table(run_dir(out, key) / METRICS)
    return [MetricsRow(**{f: r[f] for f in MetricsRow._fields}) for r in table.to_pylist()]
