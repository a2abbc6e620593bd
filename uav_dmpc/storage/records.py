"""trajectories.csv and metrics.csv: the run records of the simulator, bringup and export.

Floats are written with repr() so a CSV reads back to the very same float64 values.
"""
from __future__ import annotations

import csv
import math
from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np

from ..core.errors import InputError
from ..core.records import (
    METRICS_COLUMNS,
    TRAJECTORY_COLUMNS,
    DropRow,
    MetricsRow,
    NodeCounts,
    RunRecord,
    RunTiming,
    TrajectoryRow,
)

TRAJECTORIES_CSV = 'trajectories.csv'
METRICS_CSV = 'metrics.csv'
EVENTS_CSV = 'events.csv'            # what happened to the swarm: a UAV lost, from which tick
EVENT_COLUMNS = ('tick', 'uav', 'event', 'detail')
NODES_CSV = 'nodes.csv'              # a distributed run: what each node counted (its DONE status)
DROPS_CSV = 'drops.csv'              # and the invalid messages each dropped, by sender and kind
TIMING_CSV = 'timing.csv'            # and where its wall time went
_TEXT_COLUMNS = {'status', 'event', 'detail', 'node', 'sender', 'kind'}
_INT_COLUMNS = {'tick', 'uav', *NodeCounts._fields[1:], 'messages', 'processes'}


def _fmt(x: object) -> str:
    if isinstance(x, (int, np.integer)) and not isinstance(x, bool):
        return str(int(x))
    if isinstance(x, str):
        return x
    x = float(x)   # type: ignore[arg-type]
    return repr(x) if math.isfinite(x) else ('inf' if x > 0 else '-inf' if x < 0 else 'nan')


def write_record(record: RunRecord, out_dir: str | Path) -> Path:
    """Write ``record`` as OUT/trajectories.csv and OUT/metrics.csv (each atomically); returns OUT."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    _write(out / TRAJECTORIES_CSV, TRAJECTORY_COLUMNS, record.sorted_trajectories())
    _write(out / METRICS_CSV, METRICS_COLUMNS, record.sorted_metrics())
    return out


def write_events(events: Iterable[tuple[int, int, str, str]], out_dir: str | Path) -> Path:
    """OUT/events.csv: one (tick, uav, event, detail) row per event, in tick order (a header alone: none)."""
    path = Path(out_dir) / EVENTS_CSV
    _write(path, EVENT_COLUMNS, sorted(events))
    return path


def write_node_counts(nodes: Iterable[NodeCounts], drops: Iterable[DropRow], out_dir: str | Path) -> Path:
    """OUT/nodes.csv and OUT/drops.csv of a distributed run, in node order; returns nodes.csv's path."""
    out = Path(out_dir)
    _write(out / DROPS_CSV, DropRow._fields, sorted(drops))
    _write(out / NODES_CSV, NodeCounts._fields, sorted(nodes))
    return out / NODES_CSV


def read_node_counts(folder: str | Path) -> tuple[dict[str, NodeCounts], list[DropRow]]:
    """nodes.csv (node -> its counts) and drops.csv of a bringup's run folder."""
    folder = Path(folder)
    nodes = {str(r['node']): NodeCounts(**r) for r in read_csv(folder / NODES_CSV)}   # type: ignore[arg-type]
    return nodes, [DropRow(**r) for r in read_csv(folder / DROPS_CSV)]   # type: ignore[arg-type]


def write_timing(timing: RunTiming, out_dir: str | Path) -> Path:
    """OUT/timing.csv of a distributed run: one row."""
    path = Path(out_dir) / TIMING_CSV
    _write(path, RunTiming._fields, [timing])
    return path


def read_timing(folder: str | Path) -> RunTiming:
    """timing.csv of a bringup's run folder."""
    rows = read_csv(Path(folder) / TIMING_CSV)
    if len(rows) != 1:
        raise InputError(f'{Path(folder) / TIMING_CSV}: not one row of run timing')
    return RunTiming(**rows[0])   # type: ignore[arg-type]


def read_record(folder: str | Path, dt: float) -> RunRecord:
    """The RunRecord of the two CSVs in ``folder``."""
    folder = Path(folder)
    return RunRecord(dt, [TrajectoryRow(**r) for r in read_csv(folder / TRAJECTORIES_CSV)],   # type: ignore[arg-type]
                     [MetricsRow(**r) for r in read_csv(folder / METRICS_CSV)])   # type: ignore[arg-type]


def _write(path: Path, columns: Sequence[str], rows: Iterable[Sequence[object]]) -> None:
    tmp = _part(path)
    with open(tmp, 'w', newline='') as f:
        w = csv.writer(f, lineterminator='\n')
        w.writerow(columns)
        for row in rows:
            w.writerow([_fmt(x) for x in row])
    tmp.replace(path)


def _part(path: Path) -> Path:
    return path.with_name(path.name + '.part')


def write_atomic(path: Path, data: bytes | str) -> Path:
    """``path`` written whole or not at all: to PATH.part, then renamed (a reader never sees half a file)."""
    tmp = _part(path)
    if isinstance(data, str):
        tmp.write_text(data, encoding='utf-8')
    else:
        tmp.write_bytes(data)
    tmp.replace(path)
    return path


def read_csv(path: str | Path) -> list[dict[str, int | float | str]]:
    """A CSV of this module as a list of dicts with numbers parsed (status stays text)."""
    try:
        with open(path, newline='') as f:
            return [{k: v if k in _TEXT_COLUMNS else int(v) if k in _INT_COLUMNS else float(v) for k, v in row.items()}
                    for row in csv.DictReader(f)]
    except (OSError, ValueError, TypeError, UnicodeDecodeError) as exc:
        raise InputError(f'{path}: not a readable run record ({exc})') from None
