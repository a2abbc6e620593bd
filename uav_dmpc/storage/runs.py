"""Run folders: where a run's files go, and a finished run read back from them.

A run folder holds trajectories.csv, metrics.csv and config.yaml (written by sim, bringup or export).
"""
from __future__ import annotations

import os
import tempfile
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path

import yaml

from ..core.config import SwarmConfig, load_config
from ..core.errors import InputError
from ..core.metrics import MetricsValue
from ..core.parameters import config_from_text, input_text
from ..core.plan import Plan
from ..core.records import MetricsRow, RunRecord, TrajectoryRow
from .records import METRICS_CSV, TRAJECTORIES_CSV, read_record, write_record

CONFIG_YAML = 'config.yaml'
RUNS_DIR = 'runs'


@dataclass
class Run:
    """A finished run: its label, configuration, rows and (from a bag) the metrics as published live."""

    label: str
    cfg: SwarmConfig
    record: RunRecord
    recorded_metrics: dict[int, MetricsValue] = field(default_factory=dict)
    plans: dict[int, dict[int, Plan]] = field(default_factory=dict)   # tick -> uav -> Plan (from a bag)

    def trajectories(self) -> list[TrajectoryRow]:
        return self.record.sorted_trajectories()

    def metrics(self) -> list[MetricsRow]:
        return self.record.sorted_metrics()


def new_run_dir(kind: str, root: str | Path = RUNS_DIR) -> Path:
    """A new folder runs/<UTC time>-<kind>[-N]: two runs started in the same second get two folders."""
    stamp = datetime.now(timezone.utc).strftime('%Y%m%dT%H%M%SZ')
    root = Path(root)
    ensure_output_dir(root)
    for n in range(1000):
        path = root / (f'{stamp}-{kind}' if n == 0 else f'{stamp}-{kind}-{n}')
        try:
            path.mkdir()
            return path
        except FileExistsError:
            continue
    raise InputError(f'{root}: no free run folder name for {stamp}-{kind}')


def ensure_output_dir(path: str | Path) -> Path:
    """Create ``path`` (and parents) and prove it writable now, before any work is done; InputError if not."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise InputError(f'{path} exists and is not a directory')
    try:
        path.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(prefix='.write-test-', dir=path)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise InputError(f'{path}: cannot write there ({exc.strerror or exc})') from None
    return path


def write_run(run: Run, out_dir: str | Path) -> Path:
    out = write_record(run.record, ensure_output_dir(out_dir))
    write_config(run.cfg, out)
    return out


def write_config(cfg: SwarmConfig, out_dir: str | Path) -> Path:
    """OUT/config.yaml: the run's configuration as an input file (core.parameters.input_text), re-flyable."""
    path = Path(out_dir) / CONFIG_YAML
    path.write_text(input_text(cfg))
    return path


def read_config(path: Path) -> SwarmConfig:
    """A run folder's config.yaml: an input configuration, or the flat parameters older folders hold."""
    text = path.read_text()
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError:
        data = None
    flat = isinstance(data, dict) and 'dt' in data      # an input file has dynamics.dt, never a top-level dt
    return config_from_text(text, str(path)) if flat else load_config(path)


def load_folder(path: str | Path, label: str | None = None) -> Run:
    path = Path(path)
    for name in (TRAJECTORIES_CSV, METRICS_CSV, CONFIG_YAML):
        if not (path / name).is_file():
            raise InputError(f'{path}: no {name} (a run folder written by sim, bringup --out or export)')
    cfg = read_config(path / CONFIG_YAML)
    return Run(label or path.name, cfg, read_record(path, cfg.dt))
