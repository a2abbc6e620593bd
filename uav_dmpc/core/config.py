"""Loading and validating a run's configuration (YAML) into typed, immutable objects.

A file may ``include:`` another (a path relative to itself): the including file's
mappings are merged over the included one key by key, lists and scalars replace.
Every error names the file that set the offending key and the key's dotted path.
"""
from __future__ import annotations

import difflib
import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, NoReturn

import numpy as np
import yaml

from . import formation
from .budget import budget_problems
from .errors import ConfigError
from .graph import Graph
from .scheme import scheme_problem

BACKENDS = ('ipopt', 'sqp', 'sqp_lbfgs')   # sqp_lbfgs: SQP on a limited-memory BFGS Hessian (always convex)
PLANT_MODELS = ('ideal', 'lag', 'crazyflow')
# crazyflow's drones (core.quadrotor): four Crazyflie 2.x builds and the Holybro X500
QUADROTORS = ('cf2x_L250', 'cf2x_P250', 'cf2x_T350', 'cf21B_500', 'hb_x500')
QUADROTOR_CONTROL_RATE = 100   # Hz: the Crazyflie firmware's position-controller rate, which crazyflow runs
PREDICTION_MODELS = ('double_integrator', 'lag')   # mpc.model: what the local MPCs predict with (core.model.Dynamics)
FILTERS = ('none', 'kalman')                       # estimation.filter (core.estimation)
QP_SOLVERS = ('qrqp', 'qpoases', 'osqp', 'daqp', 'hpipm', 'proxqp')
CONSTRAINT_MODES = ('soft', 'hard')
# The state and safety constraints that mpc.constraints: soft turns into exact penalties, in the
# order of Plan.slack: speed (14c) m/s, height (14d) m, inter-UAV distance (5)/(14f) m, obstacle
# distance d_o,saf of (9) m. The input bounds (14e) stay hard: they are the actuator's.
SLACK_KINDS = ('speed', 'height', 'inter_uav', 'obstacle')


@dataclass(frozen=True)
class Limits:
    speed_min: float      # V_min, eq. (2)
    speed_max: float      # V_max
    height_min: float     # Xi_min, eq. (3)
    height_max: float     # Xi_max
    input_min: float      # U_min, eq. (4)
    input_max: float      # U_max


@dataclass(frozen=True)
class Safety:
    inter_uav_distance: float   # d_c,saf, eq. (5)
    obstacle_distance: float    # d_o,saf, eq. (9)
    detection_range: float      # d_i,det, eq. (9)


@dataclass(frozen=True)
class Communication:
    transmit_power_dbm: float   # P
    noise_power_dbm: float      # sigma_ij^2
    channel_gain_db: float      # rho, at 1 m
    bandwidth_hz: float         # B_ij

    @property
    def snr_at_1m(self) -> float:
        """alpha_ij * d^2 = P rho / sigma^2 (linear), from eq. (20)'s definitions."""
        p_w = 10.0 ** (self.transmit_power_dbm / 10.0) * 1e-3
        noise_w = 10.0 ** (self.noise_power_dbm / 10.0) * 1e-3
        rho = 10.0 ** (self.channel_gain_db / 10.0)
        return p_w * rho / noise_w


@dataclass(frozen=True)
class SolverOptions:
    backend: str = 'ipopt'
    qpsol: str = 'qpoases'       # the QP solver of the 'sqp' backend
    rescue: str = ''             # a backend tried when the first fails ('' = none)
    budget_rescue: str = ''      # under a time budget, a backend tried before ``rescue`` ('' = none)
    tolerance: float = 1e-8
    max_iterations: int = 200
    time_budget: float = 0.05    # s: a solve stops here with its best iterate (real time; see LocalMPC.solve)


@dataclass(frozen=True)
class Constraints:
    """mpc.constraints: (14c), (14d), (14f) and d >= d_o,saf as hard bounds, or softened with slacks.

    soft: each constraint c(x) <= 0 becomes c(x) <= s with s >= 0 and l1 * s + l2 * s^2 added to
    eq. (10), one s per predicted step and kind (SLACK_KINDS). An exact penalty: where the hard
    problem is feasible and l1 exceeds the constraints' multipliers, the optimum is the hard one.
    """

    mode: str = 'soft'
    l1_weight: float = 1.0e4     # per unit of slack (m or m/s): above every multiplier met (bench/soft_constraints.py)
    l2_weight: float = 1.0e2     # per unit^2: conditioning only; zero at s = 0

    @property
    def soft(self) -> bool:
        return self.mode == 'soft'


@dataclass(frozen=True)
class PlantModel:
    """The vehicles' true motion (core.plant), which the controllers do not know: they plan with eq. (1)."""

    model: str = 'ideal'              # ideal: eq. (1) exactly | lag: first-order actuator lag | crazyflow: quadrotors
    drone: str = 'cf2x_L250'          # crazyflow's quadrotor (core.quadrotor.DRONES): the Crazyflie 2.1 by default
    actuator_lag: float = 0.0         # s, the lag's time constant
    disturbance_mean: tuple[float, float, float] = (0.0, 0.0, 0.0)   # m/s^2, a steady wind
    disturbance_std: float = 0.0      # m/s^2, gusts: Ornstein-Uhlenbeck per axis
    correlation_time: float = 2.0     # s, of the gusts
    position_std: float = 0.0         # m, odometry noise
    velocity_std: float = 0.0         # m/s
    seed: int = 0

    @property
    def exact(self) -> bool:
        """The vehicles fly eq. (1) exactly and report their state exactly (the paper's assumption)."""
        return (self.model == 'ideal' and not any(self.disturbance_mean) and not self.disturbance_std
                and not self.position_std and not self.velocity_std)


@dataclass(frozen=True)
class PredictionModel:
    """mpc.model: the vehicle the local MPCs plan with (core.model.Dynamics)."""

    kind: str = 'double_integrator'   # eq. (1) | lag: eq. (1) behind a first-order actuator lag
    actuator_lag: float = 0.0         # s, the lag's time constant (mpc.actuator_lag)

    @property
    def lag(self) -> float:
        return self.actuator_lag if self.kind == 'lag' else 0.0


@dataclass(frozen=True)
class Estimation:
    """estimation: what each agent makes of its odometry (core.estimation); off, it plans from it raw."""

    filter: str = 'none'              # none: plan from the odometry | kalman: from its Kalman estimate
    disturbance: bool = False         # estimate the unknown acceleration d (wind) and predict with it
    position_std: float = 0.0         # m, the odometry noise the filter assumes (default plant.noise)
    velocity_std: float = 0.0         # m/s
    disturbance_walk: float = 0.1     # m/s^2 per tick: how fast d may change (a random walk)
    # m/s per tick: the model's own error on v; small, for d (when estimated) takes the rest and 0.002
    # keeps 0.1 m noise to E1,2 0.91 x ideal (0.02: 0.85; bench/vehicle_models.py)
    velocity_walk: float = 0.002

    @property
    def active(self) -> bool:
        return self.filter != 'none' or self.disturbance


@dataclass(frozen=True)
class Uav:
    id: int
    initial_state: np.ndarray = field(compare=False)   # x_i(0) = [p, v]
    offset: np.ndarray = field(compare=False)          # p_ir: x_ir = [p_ir, 0, 0, 0]


@dataclass(frozen=True)
class SwarmConfig:
    source: str
    dt: float
    horizon: int
    obstacle_weight: float          # lambda_{i,1}, eq. (10)
    terminal_weight: np.ndarray = field(compare=False)   # P_i (6x6), eq. (11)
    limits: Limits
    safety: Safety
    communication: Communication
    solver: SolverOptions
    constraints: Constraints
    leader_initial_state: np.ndarray = field(compare=False)
    uavs: tuple[Uav, ...]
    graph: Graph
    obstacles: np.ndarray = field(compare=False)   # (No, 2)
    ticks: int = 0                  # the run flies ticks 0..ticks
    deadline: float = 0.5           # real time: a tick-k-1 plan is late after this fraction of dt
    neighbour_timeout: float = 1.0  # s: real time: a UAV silent this long is lost; the others fly on without it
    stall_timeout: float = 30.0     # s: --rate max: a UAV that did not die is waited for this long (core.liveness)
    catch_up: int = 2               # real time: an agent this many ticks behind the clock coasts to the current one
    odometry_max_age: float = 0.3   # s: older odometry is stale; the agent flies on its own prediction, flagged
    plant: PlantModel = PlantModel()
    scheme: str = 'paper'           # mpc.scheme (core.scheme): paper | relay
    relay_weight: float = 1.0       # mpc.relay_weight: b~ of the relayed leader term in eq. (7), relay only
    model: PredictionModel = PredictionModel()
    estimation: Estimation = Estimation()

    @property
    def ids(self) -> tuple[int, ...]:
        return tuple(u.id for u in self.uavs)

    def uav(self, uav_id: int) -> Uav:
        for u in self.uavs:
            if u.id == uav_id:
                return u
        raise KeyError(f'no UAV {uav_id} in {self.source}')

    def budget_problems(self) -> list[tuple[str, str]]:
        """(key, message) for every limit of the machine this run would exceed (core.budget)."""
        degree = max((self.graph.in_degree(u) for u in self.ids), default=0)
        return budget_problems(len(self.uavs), self.horizon, self.ticks, degree, len(self.obstacles))

    def with_overrides(self, *, obstacle_weight: float | None = None, ticks: int | None = None,
                       scheme: str | None = None, constraints: str | None = None,
                       initial_states: Mapping[int, Sequence[float]] | None = None) -> SwarmConfig:
        """A copy with the run-time overrides of the command-line tools."""
        out = self
        if constraints is not None:
            if constraints not in CONSTRAINT_MODES:
                raise ConfigError('--constraints', 'mpc.constraints',
                                  f'must be one of {", ".join(CONSTRAINT_MODES)}, got {constraints!r}')
            out = replace(out, constraints=replace(out.constraints, mode=constraints))
        for uav_id, state in (initial_states or {}).items():
            x = np.array(state, dtype=float)
            if uav_id not in out.ids:
                raise ConfigError('--initial-state', 'uavs',
                                  f'no tracking UAV {uav_id} (the run has 1..{len(out.ids)})')
            if x.shape != (6,) or not np.isfinite(x).all():
                raise ConfigError('--initial-state', f'uavs[{uav_id - 1}].initial_state',
                                  f'must be 6 finite numbers, got {list(state)}')
            out = replace(out, uavs=tuple(replace(u, initial_state=x) if u.id == uav_id else u for u in out.uavs))
        if scheme is not None:
            problem = scheme_problem(scheme)
            if problem:
                raise ConfigError('--scheme', 'mpc.scheme', problem)
            out = replace(out, scheme=scheme)
        if obstacle_weight is not None:
            if not (math.isfinite(obstacle_weight) and obstacle_weight >= 0):
                raise ConfigError('--lambda', 'mpc.obstacle_weight',
                                  f'must be a finite number >= 0, got {obstacle_weight}')
            out = replace(out, obstacle_weight=float(obstacle_weight))
        if ticks is not None:
            if ticks < 0:
                raise ConfigError('--ticks', 'run.ticks', f'must be >= 0, got {ticks}')
            out = replace(out, ticks=int(ticks))
            for _, message in out.budget_problems():
                raise ConfigError('--ticks', 'run.ticks', message)
        return out


def _read_yaml(path: Path) -> dict[str, Any]:
    if path.is_dir():
        raise ConfigError(path, None, 'is a directory, not a configuration file')
    try:
        text = path.read_text(encoding='utf-8')
    except OSError as exc:
        raise ConfigError(path, None, f'cannot read: {exc.strerror or exc}') from None
    except UnicodeDecodeError as exc:
        raise ConfigError(path, None, f'not a YAML text file (not UTF-8: byte {exc.start} is '
                                      f'{exc.object[exc.start]:#04x})') from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ConfigError(path, None, f'not valid YAML: {exc}') from None
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(path, None, 'the top level must be a mapping')
    return data


def _merge(base: dict[str, Any], over: Mapping[str, Any], origins: dict[str, str], source: str,
           prefix: str = '') -> None:
    """Merge ``over`` into ``base`` in place; record which file set each key."""
    for key, value in over.items():
        dotted = f'{prefix}{key}'
        if isinstance(value, dict) and isinstance(base.get(key), dict):
            _merge(base[key], value, origins, source, dotted + '.')
        else:
            base[key] = value
            for k in [k for k in origins if k.startswith(dotted + '.')]:
                del origins[k]
            _record(value, dotted, origins, source)


def _record(value: object, dotted: str, origins: dict[str, str], source: str) -> None:
    """Note ``source`` as the setter of every leaf under ``dotted`` (newest setters come last)."""
    if isinstance(value, dict) and value:
        for key, child in value.items():
            _record(child, f'{dotted}.{key}', origins, source)
    else:
        origins.pop(dotted, None)
        origins[dotted] = source


def load_raw(path: str | Path, _stack: tuple[Path, ...] = ()) -> tuple[dict[str, Any], dict[str, str]]:
    """The merged mapping of ``path`` and its includes, and which file set each key."""
    path = Path(path).resolve()
    if path in _stack:
        chain = ' -> '.join(str(p) for p in (*_stack, path))
        raise ConfigError(path, 'include', f'include cycle: {chain}')
    data = _read_yaml(path)
    merged: dict[str, Any] = {}
    origins: dict[str, str] = {}
    include = data.pop('include', None)
    if include is not None:
        if not isinstance(include, str):
            raise ConfigError(path, 'include', 'must be a path (string)')
        target = (path.parent / include)
        if not target.exists():
            raise ConfigError(path, 'include', f'included file {target} does not exist')
        merged, origins = load_raw(target, (*_stack, path))
        _drop_replaced(merged, data)
    _merge(merged, data, origins, str(path))
    return merged, origins


def _drop_replaced(included: dict[str, Any], data: Mapping[str, Any]) -> None:
    """A file giving the UAVs or the edges one way (listed, generated) replaces what its include gave the other."""
    if 'formation' in data:
        included.pop('uavs', None)
    if 'uavs' in data:
        included.pop('formation', None)
    mine, theirs = data.get('topology'), included.get('topology')
    if isinstance(mine, dict) and isinstance(theirs, dict):
        if 'generate' in mine:
            theirs.pop('edges', None)
        if 'edges' in mine:
            theirs.pop('generate', None)
            theirs.pop('k', None)


_EXPONENT_FLOAT = re.compile(r'^[-+]?(\d+\.?\d*|\.\d+)[eE][-+]?\d+$')


def _yaml11_float(value: object) -> object:
    """'1.0e6' is a string to YAML 1.1 (PyYAML wants '1.0e+6'); read it as the number meant."""
    if isinstance(value, str) and _EXPONENT_FLOAT.match(value.strip()):
        return float(value)
    return value


class _Reader:
    """Typed access to the merged mapping, with errors that name file and key."""

    def __init__(self, data: Mapping[str, Any], origins: Mapping[str, str], default_source: str) -> None:
        self.data = data
        self.origins = origins
        self.default_source = default_source

    def source(self, key: str) -> str:
        parts = re.sub(r'\[\d+\]', '', key).split('.')
        for n in range(len(parts), 0, -1):
            k = '.'.join(parts[:n])
            if k in self.origins:
                return self.origins[k]
            if n == len(parts):   # a mapping whose keys came from files: the last file that set one
                children = [v for c, v in self.origins.items() if c.startswith(k + '.')]
                if children:
                    return children[-1]
        return self.default_source

    def fail(self, key: str, message: str) -> NoReturn:
        raise ConfigError(self.source(key), key, message)

    def get(self, key: str, default: Any = ...) -> Any:
        node = self.data
        for part in key.split('.'):
            if not isinstance(node, dict) or part not in node:
                if default is ...:
                    self.fail(key, 'is missing')
                return default
            node = node[part]
        return node

    def number(self, key: str, default: Any = ..., *, minimum: float | None = None, positive: bool = False,
               integer: bool = False) -> Any:
        value = _yaml11_float(self.get(key, default))
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            self.fail(key, f'must be a number, got {value!r}')
        if not math.isfinite(value):
            self.fail(key, f'must be finite, got {value!r}')
        if integer and float(value) != int(value):
            self.fail(key, f'must be a whole number, got {value!r}')
        if positive and value <= 0:
            self.fail(key, f'must be > 0, got {value!r}')
        if minimum is not None and value < minimum:
            self.fail(key, f'must be >= {minimum}, got {value!r}')
        return int(value) if integer else float(value)

    def vector(self, key: str, length: int, value: Any = ...) -> np.ndarray:
        if value is ...:
            value = self.get(key)
        if not isinstance(value, (list, tuple)) or len(value) != length:
            self.fail(key, f'must be a list of {length} numbers, got {value!r}')
        value = [_yaml11_float(x) for x in value]
        for x in value:
            if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x):
                self.fail(key, f'must be a list of {length} finite numbers, got {value!r}')
        return np.array(value, dtype=float)

    def interval(self, key: str) -> tuple[float, float]:
        lo, hi = self.vector(key, 2)
        if lo > hi:
            self.fail(key, f'must be [min, max] with min <= max, got {[lo, hi]}')
        return lo, hi


def _terminal_weight(r: _Reader) -> np.ndarray:
    value = r.get('mpc.terminal_weight', 1.0)
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        p = r.number('mpc.terminal_weight', positive=True) * np.eye(6)
    elif isinstance(value, list) and len(value) == 6 and not any(isinstance(x, list) for x in value):
        diag = r.vector('mpc.terminal_weight', 6)
        p = np.diag(diag)
    elif isinstance(value, list) and len(value) == 6:
        p = np.array([r.vector(f'mpc.terminal_weight[{n}]', 6, row) for n, row in enumerate(value)])
    else:
        r.fail('mpc.terminal_weight', 'must be a number (times I6), 6 diagonal entries or a 6x6 matrix')
    if not np.allclose(p, p.T) or np.linalg.eigvalsh(0.5 * (p + p.T)).min() <= 0:
        r.fail('mpc.terminal_weight', 'P_i must be symmetric positive definite (eq. 11)')
    return p


def _generate(r: _Reader) -> None:
    """Replace ``formation:`` and ``topology.generate`` by the lists they generate (core.formation)."""
    data = dict(r.data)
    origins = dict(r.origins)
    form = data.get('formation')
    shape = 'grid'                  # listed UAVs: a generated chain goes by id
    if form is not None:
        if not isinstance(form, dict):
            r.fail('formation', 'must be a mapping with shape, count and spacing')
        if 'uavs' in data:
            r.fail('formation', 'give either formation: (generated) or uavs: (listed), not both')
        shape = r.get('formation.shape')
        if shape not in formation.SHAPES:
            r.fail('formation.shape', f'must be one of {", ".join(formation.SHAPES)}, got {shape!r}')
        count = r.number('formation.count', integer=True, minimum=1)
        spacing = r.number('formation.spacing', positive=True)
        leader = r.vector('leader.initial_state', 6)
        height = r.number('formation.initial_height', float(leader[2]))
        velocity = r.vector('formation.initial_velocity', 3, r.get('formation.initial_velocity', leader[3:].tolist()))
        offs = formation.offsets(shape, count, spacing)
        states = formation.initial_states(offs, leader, height, velocity.tolist())
        data['uavs'] = [{'id': i + 1, 'initial_state': [round(float(x), 12) for x in s],
                         'offset': [round(float(x), 12) for x in o]}
                        for i, (s, o) in enumerate(zip(states, offs, strict=True))]
        origins['uavs'] = r.source('formation')
        del data['formation']
    topology = data.get('topology')
    if isinstance(topology, dict) and 'generate' in topology:
        if 'edges' in topology:
            r.fail('topology.generate', 'give either topology.generate or topology.edges, not both')
        kind = topology['generate']
        if kind not in formation.GRAPHS:
            r.fail('topology.generate', f'must be one of {", ".join(formation.GRAPHS)}, got {kind!r}')
        uavs = data.get('uavs')
        if not isinstance(uavs, list) or not all(isinstance(u, dict) and 'offset' in u for u in uavs):
            r.fail('topology.generate', 'needs the UAVs (uavs: or formation:) with their offsets')
        offs = [np.array(u['offset'], dtype=float) for u in sorted(uavs, key=lambda u: u.get('id', 0))]
        try:
            pairs = formation.edges(kind, shape, offs, r.number('topology.k', 2, integer=True, minimum=1))
        except ValueError as exc:
            r.fail('topology.k', str(exc))
        generated = {key: v for key, v in topology.items() if key not in ('generate', 'k')}
        generated['edges'] = [list(p) for p in pairs]
        generated.setdefault('leader_links', formation.nearest_to_leader(offs))
        data['topology'] = generated
        origins.setdefault('topology.edges', r.source('topology.generate'))
    r.data, r.origins = data, origins


def _uavs(r: _Reader) -> tuple[Uav, ...]:
    items = r.get('uavs')
    if not isinstance(items, list) or not items:
        r.fail('uavs', 'must be a non-empty list of tracking UAVs')
    uavs = []
    for n, item in enumerate(items):
        key = f'uavs[{n}]'
        if not isinstance(item, dict):
            r.fail(key, 'must be a mapping with id, initial_state and offset')
        unknown = set(item) - {'id', 'initial_state', 'offset'}
        if unknown:
            r.fail(f'{key}.{sorted(unknown)[0]}', 'unknown key (expected id, initial_state, offset)')
        uav_id = item.get('id')
        if isinstance(uav_id, bool) or not isinstance(uav_id, int) or uav_id < 1:
            r.fail(f'{key}.id', f'must be an integer >= 1 (0 is the tracked UAV), got {uav_id!r}')
        for k in ('initial_state', 'offset'):
            if k not in item:
                r.fail(f'{key}.{k}', 'is missing')
        uavs.append(Uav(uav_id, r.vector(f'{key}.initial_state', 6, item['initial_state']),
                        r.vector(f'{key}.offset', 3, item['offset'])))
    ids = [u.id for u in uavs]
    if sorted(ids) != list(range(1, len(ids) + 1)):
        r.fail('uavs', f'ids must be 1..M without gaps or repeats, got {ids}')
    return tuple(sorted(uavs, key=lambda u: u.id))


def _graph(r: _Reader, ids: list[int]) -> Graph:
    links = r.get('topology.leader_links')
    if not isinstance(links, list) or not links:
        r.fail('topology.leader_links', 'must be a non-empty list of UAV ids (b_i = 1)')
    for x in links:
        if x not in ids or isinstance(x, bool):
            r.fail('topology.leader_links', f'{x!r} is not a tracking UAV id')
    edges = r.get('topology.edges')
    if not isinstance(edges, list):
        r.fail('topology.edges', 'must be a list of [i, j] pairs')
    clean = set()
    for n, e in enumerate(edges):
        key = f'topology.edges[{n}]'
        if not isinstance(e, list) or len(e) != 2 or any(x not in ids or isinstance(x, bool) for x in e):
            r.fail(key, f'must be [i, j] with both tracking UAV ids, got {e!r}')
        if e[0] == e[1]:
            r.fail(key, f'self loop {e!r} (the graph has i != j)')
        pair = tuple(sorted(e))
        if pair in clean:
            r.fail(key, f'edge {e!r} is listed twice (the graph is undirected)')
        clean.add(pair)
    graph = Graph(tuple(ids), tuple(sorted(clean)), tuple(sorted(set(links))))
    lost = graph.unreachable_from_leader()
    if lost:
        r.fail('topology', f'UAVs {list(lost)} have no path to a leader-linked UAV')
    return graph


def _obstacles(r: _Reader) -> np.ndarray:
    items = r.get('obstacles', [])
    if items is None:
        items = []
    if not isinstance(items, list):
        r.fail('obstacles', 'must be a list of [x, y] positions')
    rows = [r.vector(f'obstacles[{n}]', 2, o) for n, o in enumerate(items)]
    return np.array(rows, dtype=float).reshape(-1, 2)


def _lagged_model(r: _Reader, section: str, models: tuple[str, ...]) -> tuple[str, float]:
    """SECTION.model (one of ``models``) and SECTION.actuator_lag (s, > 0 with the model lag)."""
    model = r.get(f'{section}.model', models[0])
    if model not in models:
        r.fail(f'{section}.model', f'must be one of {", ".join(models)}, got {model!r}')
    lag = r.number(f'{section}.actuator_lag', 0.0, minimum=0.0)
    if model == 'lag' and lag <= 0:
        r.fail(f'{section}.actuator_lag', f'must be > 0 s with {section}.model lag, got {lag}')
    return str(model), float(lag)


def _plant(r: _Reader, dt: float) -> PlantModel:
    model, lag = _lagged_model(r, 'plant', PLANT_MODELS)
    steps = dt * QUADROTOR_CONTROL_RATE
    if model == 'crazyflow' and (abs(steps - round(steps)) > 1e-9 or round(steps) < 1):
        r.fail('dynamics.dt', f'must be a multiple of 1/{QUADROTOR_CONTROL_RATE} s with plant.model crazyflow '
               f'(its position controller\'s rate), got {dt}')
    mean = r.vector('plant.disturbance.mean', 3, r.get('plant.disturbance.mean', [0.0, 0.0, 0.0]))
    drone = r.get('plant.drone', PlantModel.drone)
    if drone not in QUADROTORS:
        r.fail('plant.drone', f'must be one of {", ".join(QUADROTORS)}, got {drone!r}')
    return PlantModel(model=model, drone=str(drone), actuator_lag=lag,
                      disturbance_mean=(float(mean[0]), float(mean[1]), float(mean[2])),
                      disturbance_std=r.number('plant.disturbance.std', 0.0, minimum=0.0),
                      correlation_time=r.number('plant.disturbance.correlation_time', 2.0, positive=True),
                      position_std=r.number('plant.noise.position_std', 0.0, minimum=0.0),
                      velocity_std=r.number('plant.noise.velocity_std', 0.0, minimum=0.0),
                      seed=r.number('plant.seed', 0, integer=True, minimum=0))


def _model(r: _Reader) -> PredictionModel:
    kind, lag = _lagged_model(r, 'mpc', PREDICTION_MODELS)
    return PredictionModel(kind=kind, actuator_lag=lag)


def _estimation(r: _Reader, plant: PlantModel) -> Estimation:
    kind = r.get('estimation.filter', 'none')
    if kind not in FILTERS:
        r.fail('estimation.filter', f'must be one of {", ".join(FILTERS)}, got {kind!r}')
    disturbance = r.get('estimation.disturbance', False)
    if not isinstance(disturbance, bool):
        r.fail('estimation.disturbance', f'must be true or false, got {disturbance!r}')
    default = Estimation()
    return Estimation(filter=str(kind), disturbance=disturbance,
                      position_std=r.number('estimation.position_std', plant.position_std, minimum=0.0),
                      velocity_std=r.number('estimation.velocity_std', plant.velocity_std, minimum=0.0),
                      disturbance_walk=r.number('estimation.disturbance_walk', default.disturbance_walk, positive=True),
                      velocity_walk=r.number('estimation.velocity_walk', default.velocity_walk, positive=True))


def _scheme(r: _Reader) -> str:
    scheme = r.get('mpc.scheme', 'paper')
    problem = scheme_problem(scheme)
    if problem:
        r.fail('mpc.scheme', problem)
    return str(scheme)


def _solver(r: _Reader, dt: float) -> SolverOptions:
    backend = r.get('mpc.solver.backend', 'ipopt')
    if backend not in BACKENDS:
        r.fail('mpc.solver.backend', f'must be one of {", ".join(BACKENDS)}, got {backend!r}')
    rescue = r.get('mpc.solver.rescue', '') or ''
    if rescue and rescue not in BACKENDS:
        r.fail('mpc.solver.rescue', f'must be one of {", ".join(BACKENDS)} or empty, got {rescue!r}')
    budget_rescue = r.get('mpc.solver.budget_rescue', '') or ''
    if budget_rescue and budget_rescue not in BACKENDS:
        r.fail('mpc.solver.budget_rescue', f'must be one of {", ".join(BACKENDS)} or empty, got {budget_rescue!r}')
    qpsol = r.get('mpc.solver.qpsol', 'qpoases')
    if qpsol not in QP_SOLVERS:
        r.fail('mpc.solver.qpsol', f'must be one of {", ".join(QP_SOLVERS)}, got {qpsol!r}')
    return SolverOptions(backend=backend, qpsol=qpsol, rescue=rescue, budget_rescue=budget_rescue,
                         tolerance=r.number('mpc.solver.tolerance', 1e-8, positive=True),
                         max_iterations=r.number('mpc.solver.max_iterations', 200, integer=True, minimum=1),
                         time_budget=r.number('mpc.solver.time_budget', dt / 4, positive=True))


def _constraints(r: _Reader) -> Constraints:
    mode = r.get('mpc.constraints', 'soft')
    if mode not in CONSTRAINT_MODES:
        r.fail('mpc.constraints', f'must be one of {", ".join(CONSTRAINT_MODES)}, got {mode!r}')
    default = Constraints()
    return Constraints(mode=str(mode), l1_weight=r.number('mpc.slack.l1_weight', default.l1_weight, positive=True),
                       l2_weight=r.number('mpc.slack.l2_weight', default.l2_weight, minimum=0.0))


# Every key a configuration may hold; a mapping's value lists its own keys, None is a leaf.
SCHEMA: dict[str, Any] = {
    'run': {'duration': None, 'ticks': None, 'deadline': None, 'neighbour_timeout': None, 'stall_timeout': None,
            'catch_up': None, 'odometry_max_age': None},
    'plant': {'model': None, 'drone': None, 'actuator_lag': None, 'seed': None,
              'disturbance': {'mean': None, 'std': None, 'correlation_time': None},
              'noise': {'position_std': None, 'velocity_std': None}},
    'dynamics': {'dt': None},
    'mpc': {'horizon': None, 'obstacle_weight': None, 'terminal_weight': None, 'scheme': None, 'relay_weight': None,
            'constraints': None, 'slack': {'l1_weight': None, 'l2_weight': None}, 'model': None, 'actuator_lag': None,
            'solver': {'backend': None, 'qpsol': None, 'rescue': None, 'budget_rescue': None, 'tolerance': None,
                       'max_iterations': None, 'time_budget': None}},
    'limits': {'speed': None, 'height': None, 'input': None},
    'safety': {'inter_uav_distance': None, 'obstacle_distance': None, 'detection_range': None},
    'communication': {'transmit_power_dbm': None, 'noise_power_dbm': None, 'channel_gain_db': None,
                      'bandwidth_hz': None},
    'leader': {'initial_state': None},
    'uavs': None,        # a list, checked entry by entry in _uavs
    'topology': {'leader_links': None, 'edges': None, 'generate': None, 'k': None},
    'formation': {'shape': None, 'count': None, 'spacing': None, 'initial_height': None, 'initial_velocity': None},
    'obstacles': None,
    'estimation': {'filter': None, 'disturbance': None, 'position_std': None, 'velocity_std': None,
                   'disturbance_walk': None, 'velocity_walk': None},
}


def _check_keys(r: _Reader, data: Mapping[str, Any], schema: Mapping[str, Any], prefix: str = '') -> None:
    """Fail on the first key no schema entry names, with the closest known key (a typo is an error)."""
    for key, value in data.items():
        dotted = f'{prefix}{key}'
        if key not in schema:
            close = difflib.get_close_matches(str(key), list(schema), n=1, cutoff=0.5)
            hint = f"did you mean '{prefix}{close[0]}'?" if close else f'expected one of {", ".join(sorted(schema))}'
            r.fail(dotted, f'unknown key ({hint})')
        if isinstance(schema[key], dict) and isinstance(value, dict):
            _check_keys(r, value, schema[key], dotted + '.')


def _check_budget(r: _Reader, cfg: SwarmConfig) -> None:
    for key, message in cfg.budget_problems():
        r.fail(key, message)


def build_config(data: Mapping[str, Any], origins: Mapping[str, str], source: str) -> SwarmConfig:
    """Validate a merged mapping into a SwarmConfig."""
    r = _Reader(data, origins, source)
    _check_keys(r, data, SCHEMA)
    _generate(r)
    dt = r.number('dynamics.dt', positive=True)
    horizon = r.number('mpc.horizon', integer=True, minimum=1)
    speed = r.interval('limits.speed')
    height = r.interval('limits.height')
    inputs = r.interval('limits.input')
    if speed[0] < 0:
        r.fail('limits.speed', 'V_min must be >= 0')
    if inputs[0] > 0 or inputs[1] < 0:
        r.fail('limits.input', 'must contain 0 (the leader and the fallback fly u = 0)')
    safety = Safety(r.number('safety.inter_uav_distance', minimum=0.0),
                    r.number('safety.obstacle_distance', minimum=0.0),
                    r.number('safety.detection_range', positive=True))
    if safety.detection_range <= safety.obstacle_distance:
        r.fail('safety.detection_range', 'd_i,det must exceed d_o,saf (eqs. 9, 22 divide by their difference)')
    comm = Communication(r.number('communication.transmit_power_dbm'),
                         r.number('communication.noise_power_dbm'),
                         r.number('communication.channel_gain_db'),
                         r.number('communication.bandwidth_hz', positive=True))
    uavs = _uavs(r)
    graph = _graph(r, [u.id for u in uavs])
    duration = r.get('run.duration', None)
    if duration is not None:
        duration = r.number('run.duration', positive=True)
        ticks = round(duration / dt)
        if abs(ticks * dt - duration) > 1e-9 * max(1.0, duration):
            r.fail('run.duration', f'must be a whole number of sampling periods ({dt} s)')
    else:
        ticks = r.number('run.ticks', integer=True, minimum=0)
    deadline = r.number('run.deadline', 0.5, positive=True)
    if deadline >= 1.0:
        r.fail('run.deadline', 'must be a fraction of dt in (0, 1)')
    neighbour_timeout = r.number('run.neighbour_timeout', 1.0, positive=True)
    if neighbour_timeout < dt:
        r.fail('run.neighbour_timeout', f'must be at least one sampling period ({dt} s), got {neighbour_timeout}')
    stall_timeout = r.number('run.stall_timeout', 30.0, positive=True)
    if stall_timeout < neighbour_timeout:
        r.fail('run.stall_timeout', f'must be at least run.neighbour_timeout ({neighbour_timeout} s), '
                                    f'got {stall_timeout}')
    catch_up = r.number('run.catch_up', 2, integer=True, minimum=1)
    odometry_max_age = r.number('run.odometry_max_age', 0.3, positive=True)
    plant = _plant(r, dt)
    # The initial states are what the vehicles report at tick 0 (hovering below the speed band, too
    # low, too close to an obstacle or to each other): the swarm engages from them (mpc.constraints: soft).
    cfg = SwarmConfig(
        source=str(source), dt=dt, horizon=horizon,
        obstacle_weight=r.number('mpc.obstacle_weight', minimum=0.0),
        terminal_weight=_terminal_weight(r),
        limits=Limits(*speed, *height, *inputs), safety=safety, communication=comm,
        solver=_solver(r, dt), constraints=_constraints(r),
        leader_initial_state=r.vector('leader.initial_state', 6),
        uavs=uavs, graph=graph, obstacles=_obstacles(r), ticks=ticks, deadline=deadline,
        neighbour_timeout=neighbour_timeout, stall_timeout=stall_timeout, catch_up=catch_up,
        odometry_max_age=odometry_max_age,
        plant=plant, scheme=_scheme(r), relay_weight=r.number('mpc.relay_weight', 1.0, positive=True),
        model=_model(r), estimation=_estimation(r, plant))
    _check_budget(r, cfg)
    return cfg


def load_config(path: str | Path) -> SwarmConfig:
    """Load, merge the includes of, and validate ``path``; raises ConfigError."""
    data, origins = load_raw(path)
    return build_config(data, origins, str(Path(path).resolve()))
