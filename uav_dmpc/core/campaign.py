"""Campaigns: one file saying what to vary, expanded into fully resolved runs, and each run's measures.

A campaign file names a base configuration and the keys to vary (config/campaigns/*.yaml,
docs/campaigns.md). This module is the pure part: it reads and checks the file, expands it into
runs (each a configuration ``sim`` flies as it is), flies one run and takes its measures. Where
the runs are flown (a Dask cluster) and what is written (Parquet) live in launch.campaign and
storage.campaign.

The runs of a campaign are a union of grids. A grid is the product of its axes (a list of values,
``{range: [a, b]}``, ``{linspace: [a, b, n]}``, ``cases``: named sets of keys) times ``draws``
runs for its random keys (``{uniform: [lo, hi]}``, ``{normal: [mean, std]}``, ``{choice: [...]}``,
``{integers: [lo, hi]}``, ``{obstacle_field: {...}}``). Every draw is seeded by the campaign's
seed, the grid point's values, the draw's number and the key, so adding a value, a key or a draw
leaves every other run as it was.
"""
from __future__ import annotations

import copy
import difflib
import hashlib
import itertools
import json
import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, cast

import numpy as np
import yaml

from .checks import check_rows, ticks_outside
from .config import CUSTOM_KEYS, KEYS, SLACK_KINDS, SwarmConfig, build_config, load_raw
from .errors import ConfigError, InputError
from .parameters import input_text
from .records import MetricsRow, TrajectoryRow
from .simulator import Simulator
from .summary import HEADLINE_METRICS, SLACK_UNITS, slack_stats, solve_time_stats

GRID_FORMS = ('range', 'linspace')
DRAW_FORMS = ('uniform', 'normal', 'choice', 'integers', 'obstacle_field')
CASES = 'case'            # the column of a grid's named cases
CAMPAIGN_KEYS = ('base', 'ticks', 'seed', 'vary', 'draws', 'measures', 'keep')
KEEP = ('trajectories',)   # keep: what a run's folder holds beyond its metrics (a run folder sim, plot, report read)
# a generated obstacle field that cannot place its obstacles this clear of each start after so many
# tries per obstacle says so instead of looping: the region is too small for the count
FIELD_TRIES = 1000
KEY_LENGTH = 16           # hex digits of the configuration's SHA-256 that name a run (runs/<key>/)

Value = float | int | str | bool | list[Any] | dict[str, Any] | None


class CampaignError(InputError):
    """A campaign file is wrong; the message names the file and the place in it."""

    def __init__(self, source: object, where: str | None, message: str) -> None:
        super().__init__(f'{source}: {where}: {message}' if where else f'{source}: {message}')


# ---- the measures ----------------------------------------------------------------------------------

@dataclass(frozen=True)
class Flown:
    """A flown run as the measures read it: its configuration, trajectory rows and metrics rows."""

    cfg: SwarmConfig
    rows: list[TrajectoryRow]
    metrics: list[MetricsRow]


@dataclass(frozen=True)
class Measure:
    name: str
    unit: str
    what: str
    take: Callable[[dict[str, float]], float]
    timing: bool = False      # wall-clock: two flights of one configuration differ in it

    @property
    def worse_high(self) -> bool:
        """A count, a slack, an excursion or a time is worse high; a distance or a metric is worse low."""
        return not self.name.startswith(('min_', 'final_', 'mean_'))


def figures(run: Flown) -> dict[str, float]:
    """Every summary figure of a run, the measures' one pass over its rows."""
    report = check_rows(run.cfg, run.rows)
    outside = ticks_outside(run.cfg, run.rows)
    used, largest = slack_stats(run.rows)
    solves = solve_time_stats(run.rows) or (math.nan,) * 4 + (0,)
    m = run.metrics
    out = {'min_obstacle_distance': report.min_obstacle, 'min_inter_uav_distance': report.min_inter_uav,
           'min_neighbour_distance': report.min_neighbour, 'fallbacks': float(report.fallbacks),
           'slack_uav_ticks': float(used), 'max_slack': max(largest.values(), default=0.0),
           'solve_median': solves[0], 'solve_p99': solves[2], 'solve_max': solves[3]}
    for kind, value in largest.items():
        out[f'slack_{kind}'] = value
    for name, value in report.worst.items():
        out[f'{name.split(" ")[0].replace("-", "_").lower()}_excursion'] = value
    for kind, ticks in outside.items():
        out[f'ticks_outside_{kind}'] = float(len(ticks))
    for name in HEADLINE_METRICS if m else ():
        series = [getattr(r, name) for r in m]
        out |= {f'min_{name}': min(series), f'mean_{name}': float(np.mean(series)), f'final_{name}': series[-1]}
    return out


def _figure(name: str) -> Callable[[dict[str, float]], float]:
    return lambda f: f.get(name, math.nan)


_MEASURES = (
    ('min_obstacle_distance', 'm', 'the closest a tracking UAV came to an obstacle surface (horizontal)'),
    ('min_inter_uav_distance', 'm', 'the closest two UAVs came (every pair, the leader too)'),
    ('min_neighbour_distance', 'm', 'the closest two neighbours came (the pairs eq. (14f) constrains)'),
    *((f'{kind}_{name}', '', f'{symbol} {what}, eq. ({eq})')
      for name, symbol, eq in (('velocity_consistency', 'E1,1', 15), ('position_matching', 'E1,2', 17),
                               ('communication_equilibrium', 'E2', 19), ('safety', 'E3', 21))
      for kind, what in (('min', 'at its lowest over the run'), ('mean', 'averaged over the run'),
                         ('final', 'at the last tick'))),
    ('fallbacks', 'UAV-ticks', 'ticks flown on the shifted previous plan'),
    ('slack_uav_ticks', 'UAV-ticks', 'plans that used any slack (soft constraints)'),
    ('max_slack', 'm or m/s', 'the largest slack of any kind'),
    *((f'slack_{k}', SLACK_UNITS[k], f'the largest {k} slack') for k in SLACK_KINDS),
    ('speed_excursion', 'm/s', 'how far a UAV left the speed band, eq. (14c)'),
    ('height_excursion', 'm', 'how far a UAV left the height band, eq. (14d)'),
    ('input_excursion', 'm/s^2', 'how far an input left its bounds, eq. (14e)'),
    ('inter_uav_excursion', 'm', 'how far two neighbours came inside d_c,saf, eq. (14f)'),
    *((f'ticks_outside_{k}', 'ticks', f'ticks at which a UAV was outside the {k} constraint')
      for k in ('speed', 'height', 'inter_uav', 'obstacle')),
)
MEASURES: dict[str, Measure] = {
    **{n: Measure(n, u, w, _figure(n)) for n, u, w in _MEASURES},
    **{n: Measure(n, 's', w, _figure(n), timing=True) for n, w in (
        ('solve_median', 'the median solve time per UAV-tick'),
        ('solve_p99', 'the 99th percentile solve time per UAV-tick'),
        ('solve_max', 'the longest solve'))},
}
DEFAULT_MEASURES = ('min_obstacle_distance', 'min_inter_uav_distance', 'min_safety', 'final_position_matching',
                    'fallbacks', 'max_slack', 'solve_p99')


def measure_table() -> str:
    """Every measure as a Markdown table (docs/campaigns.md; ``campaign --list-measures``)."""
    lines = ['| measure | unit | what it is | worse |', '|---|---|---|---|']
    lines += [f'| `{m.name}` | {m.unit} | {m.what}{" (wall clock: two flights differ)" if m.timing else ""} | '
              f'{"high" if m.worse_high else "low"} |' for m in MEASURES.values()]
    return '\n'.join(lines) + '\n'


def measure(run: Flown, names: Sequence[str]) -> dict[str, float]:
    """The measures ``names`` of a flown run, by name."""
    f = figures(run)
    return {n: float(MEASURES[n].take(f)) for n in names}


# ---- the file --------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Axis:
    """A grid axis: the key and its values (for ``cases``: each value a mapping of keys to set)."""

    key: str
    values: tuple[Value, ...]
    labels: tuple[str, ...] = ()    # cases only: each case's name


@dataclass(frozen=True)
class Draw:
    """A random key: drawn anew for each run."""

    key: str
    form: str
    args: Value


@dataclass(frozen=True)
class Grid:
    axes: tuple[Axis, ...]
    draws: tuple[Draw, ...]


@dataclass(frozen=True)
class Campaign:
    source: Path
    base: Path
    data: dict[str, Any]
    origins: dict[str, str]
    grids: tuple[Grid, ...]
    ticks: int | None
    seed: int
    draws: int
    measures: tuple[str, ...]
    keep_trajectories: bool = False

    @property
    def columns(self) -> tuple[str, ...]:
        """The varied keys as the table names them, in the order of the file."""
        seen: dict[str, None] = {}
        for g in self.grids:
            for a in g.axes:
                seen[CASES if a.labels else a.key] = None
            for d in g.draws:
                seen[d.key] = None
        return tuple(seen)


@dataclass(frozen=True)
class RunSpec:
    """One run of a campaign: its varied values, its configuration text (re-flyable) and its key.

    ``problem`` is set when the drawn values do not make a valid configuration: such a run is
    recorded, with the reason, and not flown.
    """

    key: str
    values: dict[str, Value]
    text: str
    problem: str = ''
    grid: int = 0
    draw: int = 0


def _locate(base: str, here: Path, find: Callable[[str], Path] | None) -> Path:
    """``base:`` relative to the campaign file, else as ``find`` resolves it (a path, an installed name)."""
    path = Path(base)
    if not path.is_absolute() and (here.parent / path).is_file():
        return (here.parent / path).resolve()
    try:
        if find is not None:
            return Path(find(base)).resolve()
    except InputError:
        pass
    if path.is_file():
        return path.resolve()
    raise CampaignError(here, 'base', f'no configuration {base} (relative to this file, a path or an installed '
                                      'name such as paper.yaml)')


def _unknown(what: str, name: str, options: Sequence[str], hint: str = '') -> str:
    """'unknown measure 'x' (did you mean 'y'?)': the one wording of every unknown name in a campaign file."""
    close = difflib.get_close_matches(name, list(options), n=1)
    told = f'did you mean {close[0]!r}?' if close else hint or 'expected one of ' + ', '.join(options)
    return f'unknown {what} ({told})'


def _key_problem(key: str, data: Mapping[str, Any]) -> str | None:
    """Why ``key`` is not a key a campaign can vary in ``data``, or None."""
    parts = key.split('.')
    if parts[0] == 'uavs' and len(parts) >= 2:
        if not isinstance(data.get('uavs'), list):
            return 'the base configuration generates its formation: vary formation.* instead of uavs.<id>.*'
        ids = [u.get('id') for u in data['uavs'] if isinstance(u, dict)]
        if not parts[1].isdigit() or int(parts[1]) not in ids:
            return f'no UAV {parts[1]} in the base configuration (ids {ids})'
        if len(parts) != 3 or parts[2] not in ('initial_state', 'offset'):
            return 'a UAV key is uavs.<id>.initial_state or uavs.<id>.offset'
        return None
    known = [*KEYS, *(k.path for k in CUSTOM_KEYS)]
    if key in known:
        return None
    return _unknown('key', key, known, 'sim --list-keys lists them')


def set_key(data: dict[str, Any], key: str, value: Value) -> None:
    """Set the dotted ``key`` of a configuration mapping in place (``uavs.<id>.<field>`` by the UAV's id)."""
    parts = key.split('.')
    if parts[0] == 'uavs' and len(parts) == 3:
        uav = next(u for u in data['uavs'] if u.get('id') == int(parts[1]))
        uav[parts[2]] = copy.deepcopy(value)
        return
    node = data
    for part in parts[:-1]:
        if not isinstance(node.get(part), dict):
            node[part] = {}
        node = node[part]
    node[parts[-1]] = copy.deepcopy(value)
    if key == 'run.ticks':
        node.pop('duration', None)
    if key == 'run.duration':
        node.pop('ticks', None)


def _number_pair(where: str, form: str, args: object, source: Path) -> tuple[float, float]:
    if not (isinstance(args, list) and len(args) == 2 and all(_is_number(a) for a in args)):
        raise CampaignError(source, where, f'{form} needs [low, high] (two numbers), got {args!r}')
    return float(args[0]), float(args[1])


def _is_number(x: object) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def _axis(key: str, spec: object, source: Path) -> Axis | Draw:
    where = f'vary.{key}'
    if isinstance(spec, list):
        if not spec:
            raise CampaignError(source, where, 'an empty list: give at least one value')
        return Axis(key, tuple(spec))
    if not isinstance(spec, dict):
        return Axis(key, (cast(Value, spec),))
    if len(spec) != 1:
        raise CampaignError(source, where, f'a range or a draw is one of {", ".join(GRID_FORMS + DRAW_FORMS)}, '
                                           f'got {", ".join(map(str, spec)) or "an empty mapping"}')
    form, args = next(iter(spec.items()))
    if form == 'range':
        if not (isinstance(args, list) and len(args) in (2, 3) and all(isinstance(a, int) for a in args)):
            raise CampaignError(source, where, f'range needs [start, stop] or [start, stop, step] (integers), '
                                               f'got {args!r}')
        values = tuple(range(*args))
        if not values:
            raise CampaignError(source, where, f'range {args} is empty (stop is excluded, as in Python)')
        return Axis(key, values)
    if form == 'linspace':
        if not (isinstance(args, list) and len(args) == 3 and all(_is_number(a) for a in args[:2])
                and isinstance(args[2], int) and args[2] >= 1):
            raise CampaignError(source, where, f'linspace needs [start, stop, count >= 1], got {args!r}')
        return Axis(key, tuple(float(x) for x in np.linspace(args[0], args[1], args[2])))
    if form in ('uniform', 'integers'):
        lo, hi = _number_pair(where, form, args, source)
        if not lo <= hi or (form == 'integers' and not (float(lo).is_integer() and float(hi).is_integer())):
            kind = ' (integers)' if form == 'integers' else ''
            raise CampaignError(source, where, f'{form} needs low <= high{kind}, got {args!r}')
    elif form == 'normal':
        mean, std = _number_pair(where, form, args, source)
        if std < 0:
            raise CampaignError(source, where, f'normal needs [mean, std >= 0], got {args!r}')
    elif form == 'choice':
        if not (isinstance(args, list) and args):
            raise CampaignError(source, where, f'choice needs a non-empty list of values, got {args!r}')
    elif form == 'obstacle_field':
        _check_field(where, args, source)
    else:
        raise CampaignError(source, where, _unknown(f'range or distribution {form!r}', str(form),
                                                    GRID_FORMS + DRAW_FORMS))
    return Draw(key, str(form), args)


FIELD_KEYS = ('count', 'region', 'radius', 'clearance')


def _check_field(where: str, args: object, source: Path) -> None:
    """obstacle_field: {count: n or [lo, hi], region: [[x0, y0], [x1, y1]], radius: r or [lo, hi], clearance: m}."""
    if not isinstance(args, dict):
        raise CampaignError(source, where, 'obstacle_field needs a mapping {count, region, radius, clearance}')
    unknown = set(args) - set(FIELD_KEYS)
    if unknown:
        raise CampaignError(source, where, f'obstacle_field: unknown {", ".join(sorted(unknown))} '
                                           f'(expected {", ".join(FIELD_KEYS)})')
    count = args.get('count')
    if not ((isinstance(count, int) and count >= 0) or (isinstance(count, list) and len(count) == 2 and
                                                        all(isinstance(c, int) and c >= 0 for c in count)
                                                        and count[0] <= count[1])):
        raise CampaignError(source, where, f'obstacle_field.count: a whole number >= 0 or [low, high], got {count!r}')
    region = args.get('region')
    if not (isinstance(region, list) and len(region) == 2 and all(
            isinstance(p, list) and len(p) == 2 and all(_is_number(x) for x in p) for p in region)
            and region[0][0] < region[1][0] and region[0][1] < region[1][1]):
        raise CampaignError(source, where, f'obstacle_field.region: [[x_min, y_min], [x_max, y_max]] with min < max, '
                                           f'got {region!r}')
    radius = args.get('radius', 0.0)
    if not ((_is_number(radius) and radius >= 0) or (isinstance(radius, list) and len(radius) == 2 and all(
            _is_number(r) and r >= 0 for r in radius) and radius[0] <= radius[1])):
        raise CampaignError(source, where, f'obstacle_field.radius: a number >= 0 or [low, high], got {radius!r}')
    clearance = args.get('clearance', 0.0)
    if not (_is_number(clearance) and clearance >= 0):
        raise CampaignError(source, where, f'obstacle_field.clearance: a number >= 0 (m), got {clearance!r}')


def _cases(spec: object, data: Mapping[str, Any], source: Path, where: str) -> Axis:
    if not (isinstance(spec, list) and spec):
        raise CampaignError(source, where, 'cases: a non-empty list of {name: ..., <key>: <value>, ...}')
    names: list[str] = []
    sets: list[dict[str, Any]] = []
    for n, case in enumerate(spec):
        if not (isinstance(case, dict) and isinstance(case.get('name'), str) and case['name']):
            raise CampaignError(source, f'{where}[{n}]', 'a case is a mapping with a name: {name: ..., <key>: <value>}')
        if case['name'] in names:
            raise CampaignError(source, f'{where}[{n}]', f'two cases are named {case["name"]!r}')
        keys = {k: v for k, v in case.items() if k != 'name'}
        for k in keys:
            problem = _key_problem(k, data)
            if problem:
                raise CampaignError(source, f'{where}[{n}].{k}', problem)
        names.append(case['name'])
        sets.append(keys)
    return Axis(CASES, tuple(sets), tuple(names))


def _grid(spec: object, data: Mapping[str, Any], source: Path, where: str) -> Grid:
    if not isinstance(spec, dict) or not spec:
        raise CampaignError(source, where, 'a mapping of the keys to vary (or a list of such mappings)')
    axes: list[Axis] = []
    draws: list[Draw] = []
    for key, value in spec.items():
        if key == 'cases':
            axes.append(_cases(value, data, source, f'{where}.cases'))
            continue
        problem = _key_problem(str(key), data)
        if problem:
            raise CampaignError(source, f'{where}.{key}', problem)
        got = _axis(str(key), value, source)
        (axes if isinstance(got, Axis) else draws).append(got)    # type: ignore[arg-type]
    return Grid(tuple(axes), tuple(draws))


def load_campaign(path: str | Path, find: Callable[[str], Path] | None = None) -> Campaign:
    """Read and check a campaign file; CampaignError (one line) if anything in it is wrong.

    ``find`` resolves a ``base:`` that is not beside the file (storage.share.find_config: installed names).
    """
    source = Path(path)
    if not source.is_file():
        raise CampaignError(source, None, 'no such campaign file')
    try:
        spec = yaml.safe_load(source.read_text(encoding='utf-8'))
    except (yaml.YAMLError, UnicodeDecodeError) as exc:
        raise CampaignError(source, None, f'not valid YAML: {str(exc).splitlines()[0]}') from None
    return campaign_from_mapping(spec, source, find)


def campaign_from_mapping(spec: object, source: Path, find: Callable[[str], Path] | None = None) -> Campaign:
    """A campaign from the mapping a campaign file holds (``source``: the file its ``base:`` is relative to)."""
    source = source.resolve()
    if not isinstance(spec, dict):
        raise CampaignError(source, None, 'the top level must be a mapping (base, vary, ...)')
    unknown = set(spec) - set(CAMPAIGN_KEYS)
    if unknown:
        raise CampaignError(source, sorted(unknown)[0], f'unknown key (expected {", ".join(CAMPAIGN_KEYS)})')
    if 'base' not in spec or not isinstance(spec['base'], str):
        raise CampaignError(source, 'base', 'required: the configuration every run starts from')
    base = _locate(spec['base'], source, find)
    try:
        data, origins = load_raw(base)
    except ConfigError as exc:
        raise CampaignError(source, 'base', str(exc)) from None
    ticks = spec.get('ticks')
    if ticks is not None and not (isinstance(ticks, int) and not isinstance(ticks, bool) and ticks >= 0):
        raise CampaignError(source, 'ticks', f'a whole number >= 0, got {ticks!r}')
    seed = spec.get('seed', 0)
    if not (isinstance(seed, int) and seed >= 0):
        raise CampaignError(source, 'seed', f'a whole number >= 0, got {seed!r}')
    draws = spec.get('draws', 1)
    if not (isinstance(draws, int) and not isinstance(draws, bool) and draws >= 1):
        raise CampaignError(source, 'draws', f'a whole number >= 1, got {draws!r}')
    vary = spec.get('vary')
    if vary is None:
        raise CampaignError(source, 'vary', 'required: the keys to vary')
    grids = tuple(_grid(g, data, source, f'vary[{n}]') for n, g in enumerate(vary)) if isinstance(vary, list) \
        else (_grid(vary, data, source, 'vary'),)
    measures = spec.get('measures', list(DEFAULT_MEASURES))
    if measures == 'all':
        measures = list(MEASURES)
    if not (isinstance(measures, list) and measures and all(isinstance(m, str) for m in measures)):
        raise CampaignError(source, 'measures', 'a non-empty list of measure names (or all)')
    for m in measures:
        if m not in MEASURES:
            raise CampaignError(source, 'measures', _unknown(f'measure {m!r}', m, list(MEASURES)))
    keep = spec.get('keep', [])
    if not (isinstance(keep, list) and set(keep) <= set(KEEP)):
        raise CampaignError(source, 'keep', f'a list of {", ".join(KEEP)}, got {keep!r}')
    return Campaign(source, base, data, origins, grids, ticks, seed, draws, tuple(dict.fromkeys(measures)),
                    'trajectories' in keep)


# ---- the runs --------------------------------------------------------------------------------------

def _seed(*parts: object) -> int:
    """A draw's seed from what identifies it (JSON of the parts), stable across Python processes."""
    digest = hashlib.sha256(json.dumps(parts, sort_keys=True, default=str).encode()).digest()
    return int.from_bytes(digest[:8], 'little')


def draw_value(d: Draw, rng: np.random.Generator, data: Mapping[str, Any]) -> Value:
    """One value of a random key."""
    if d.form == 'choice':
        options = cast(list[Value], d.args)
        return copy.deepcopy(options[int(rng.integers(len(options)))])
    if d.form == 'obstacle_field':
        return obstacle_field(cast(dict[str, Any], d.args), rng, data)
    a, b = cast(list[float], d.args)   # checked by _axis: two numbers
    if d.form == 'uniform':
        return float(rng.uniform(a, b))
    if d.form == 'normal':
        return float(rng.normal(a, b))
    return int(rng.integers(int(a), int(b), endpoint=True))


def _starts(data: Mapping[str, Any]) -> np.ndarray:
    """The horizontal start positions of the leader and of the UAVs the base lists (generated ones: none)."""
    points = []
    leader = data.get('leader', {}).get('initial_state')
    if isinstance(leader, list) and len(leader) >= 2:
        points.append(leader[:2])
    for u in data.get('uavs', []) if isinstance(data.get('uavs'), list) else []:
        if isinstance(u, dict) and isinstance(u.get('initial_state'), list):
            points.append(u['initial_state'][:2])
    return np.array(points, dtype=float).reshape(-1, 2)


def obstacle_field(spec: Mapping[str, Any], rng: np.random.Generator, data: Mapping[str, Any]) -> list[Any]:
    """``count`` obstacles uniform in ``region``, each at least ``clearance`` m plus its radius from every start.

    A list as the configuration's ``obstacles:`` holds it: [x, y], or {position, radius} when r > 0.
    """
    count = spec['count']
    n = int(rng.integers(count[0], count[1], endpoint=True)) if isinstance(count, list) else int(count)
    (x0, y0), (x1, y1) = spec['region']
    radius = spec.get('radius', 0.0)
    clearance = float(spec.get('clearance', 0.0))
    starts = _starts(data)
    out: list[Any] = []
    for _ in range(n):
        r = float(rng.uniform(*radius)) if isinstance(radius, list) else float(radius)
        for _ in range(FIELD_TRIES):
            p = np.array([rng.uniform(x0, x1), rng.uniform(y0, y1)])
            if not len(starts) or np.min(np.linalg.norm(starts - p, axis=1)) >= clearance + r:
                break
        else:
            raise ValueError(f'obstacle_field: no place in the region {clearance:g} m + r clear of the starts '
                             f'after {FIELD_TRIES} tries')
        xy = [round(float(p[0]), 6), round(float(p[1]), 6)]    # 1 um: a readable config.yaml, the same run
        out.append({'position': xy, 'radius': round(r, 6)} if r > 0 else xy)
    return out


def configuration_hash(text: str) -> str:
    """The SHA-256 of a run's configuration text, without the comment naming where it came from."""
    body = '\n'.join(line for line in text.splitlines() if not line.startswith('#'))
    return hashlib.sha256(body.encode()).hexdigest()


def configuration_key(text: str) -> str:
    """The run's key (its folder runs/<key>/): the start of its configuration's hash."""
    return configuration_hash(text)[:KEY_LENGTH]


def _resolve(c: Campaign, data: dict[str, Any], label: str) -> str:
    """The configuration text of one run (ConfigError if the values do not make a valid one)."""
    cfg = build_config(data, c.origins, f'{c.source} {label}')
    return input_text(cfg)


def expand(c: Campaign) -> list[RunSpec]:
    """Every run of the campaign, in order. CampaignError if a grid point (not a draw) is not a valid run.

    A run whose random draws make an invalid configuration is returned with its ``problem``:
    it is recorded as invalid, with the reason, and not flown.
    """
    runs: list[RunSpec] = []
    seen: dict[str, int] = {}
    for gi, g in enumerate(c.grids):
        for point in itertools.product(*(range(len(a.values)) for a in g.axes)):
            values: dict[str, Value] = {}
            data = copy.deepcopy(c.data)
            if c.ticks is not None:
                set_key(data, 'run.ticks', c.ticks)
            for a, i in zip(g.axes, point, strict=True):
                if a.labels:
                    values[CASES] = a.labels[i]
                    for k, v in a.values[i].items():   # type: ignore[union-attr]
                        set_key(data, k, v)
                else:
                    values[a.key] = a.values[i]
                    set_key(data, a.key, a.values[i])
            for n in range(c.draws if g.draws else 1):
                run_data = copy.deepcopy(data)
                run_values = dict(values)
                problem = ''
                for d in g.draws:
                    rng = np.random.default_rng(_seed(c.seed, gi, values, n, d.key))
                    try:
                        v = draw_value(d, rng, run_data)
                    except ValueError as exc:
                        problem = f'{d.key}: {exc}'
                        break
                    run_values[d.key] = v
                    set_key(run_data, d.key, v)
                label = ', '.join(f'{k}={_short(v)}' for k, v in run_values.items())
                text = ''
                if not problem:
                    try:
                        text = _resolve(c, run_data, f'[{label}]')
                    except ConfigError as exc:
                        if not g.draws:
                            raise CampaignError(c.source, 'vary', f'the run {label} is not a valid configuration: '
                                                                  f'{exc.key}: {exc.message}') from None
                        problem = f'{exc.key}: {exc.message}' if exc.key else exc.message
                key = configuration_key(text) if text else 'invalid-' + hashlib.sha256(
                    json.dumps([gi, run_values], sort_keys=True, default=str).encode()).hexdigest()[:KEY_LENGTH - 8]
                if key in seen:   # the same configuration twice (equal values, or keys that cancel): one run
                    continue
                seen[key] = len(runs)
                runs.append(RunSpec(key, run_values, text, problem, gi, n))
    return runs


def _short(v: object) -> str:
    text = json.dumps(v, default=str) if not isinstance(v, str) else v
    return text if len(text) <= 40 else text[:37] + '...'


# ---- one run ---------------------------------------------------------------------------------------

@dataclass
class Outcome:
    """What flying one run gave: its measures and per-tick metrics, or the error that stopped it."""

    key: str
    status: str                       # ok | failed | invalid
    error: str = ''
    measures: dict[str, float] = field(default_factory=dict)
    metrics: list[MetricsRow] = field(default_factory=list)
    wall_time: float = 0.0
    worker: str = ''
    trajectories: list[TrajectoryRow] = field(default_factory=list)   # with keep: [trajectories]


def config_of(text: str, source: str) -> SwarmConfig:
    """A run's configuration from its config.yaml text (what ``sim config.yaml`` reads)."""
    data = yaml.safe_load(text)
    return build_config(data, {}, source)


def fly(key: str, text: str, measures: Sequence[str], worker: str = '', keep_trajectories: bool = False) -> Outcome:
    """Fly one run in this process with the simulator; any error is the outcome's, not raised."""
    start = time.perf_counter()
    try:
        cfg = config_of(text, f'campaign run {key}')
        result = Simulator(cfg).run()
        flown = Flown(cfg, result.record.sorted_trajectories(), result.record.sorted_metrics())
        return Outcome(key, 'ok', '', measure(flown, measures), flown.metrics, time.perf_counter() - start, worker,
                       flown.rows if keep_trajectories else [])
    except Exception as exc:   # noqa: BLE001  (a run that fails is recorded with its error, never lost)
        reason = f'{type(exc).__name__}: {exc}'.splitlines()[0]
        return Outcome(key, 'failed', reason, {}, [], time.perf_counter() - start, worker)
