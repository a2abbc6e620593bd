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
from typing import Any, NoReturn, cast

import numpy as np
import yaml

from . import formation
from .budget import budget_problems
from .errors import ConfigError
from .graph import Graph
from .keys import DEFAULT, REQUIRED, Key, all_keys, build_section, key, markdown_table, section
from .leader import Leader
from .mission import KINDS, Command, Guidance, command_problem
from .scene import FRAMES, FormationChange, Obstacle, Scene, formation_problem, obstacles_problem
from .scheme import SCHEMES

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


@section
class Limits:
    speed: tuple[float, float] = key('limits.speed', kind='interval', unit='m/s', param='speed_limits', low=0.0,
                                     doc='[V_min, V_max], eq. (2)')
    height: tuple[float, float] = key('limits.height', kind='interval', unit='m', param='height_limits',
                                      doc='[Xi_min, Xi_max], eq. (3)')
    input: tuple[float, float] = key('limits.input', kind='interval', unit='m/s^2', param='input_limits',
                                     doc='[U_min, U_max], eq. (4); contains 0, which the leader and the fallback fly')

    @property
    def speed_min(self) -> float:   # V_min, eq. (2)
        return self.speed[0]

    @property
    def speed_max(self) -> float:   # V_max
        return self.speed[1]

    @property
    def height_min(self) -> float:  # Xi_min, eq. (3)
        return self.height[0]

    @property
    def height_max(self) -> float:  # Xi_max
        return self.height[1]

    @property
    def input_min(self) -> float:   # U_min, eq. (4)
        return self.input[0]

    @property
    def input_max(self) -> float:   # U_max
        return self.input[1]


@section
class Safety:
    inter_uav_distance: float = key('safety.inter_uav_distance', kind='float', unit='m', low=0.0,
                                    doc='d_c,saf, eq. (5)')
    obstacle_distance: float = key('safety.obstacle_distance', kind='float', unit='m', low=0.0,
                                   doc='d_o,saf, eqs. (9), (22)')
    detection_range: float = key('safety.detection_range', kind='float', unit='m', low=0.0, low_open=True,
                                 doc='d_i,det, eqs. (9), (22); exceeds d_o,saf (they divide by the difference)')


@section
class Communication:
    transmit_power_dbm: float = key('communication.transmit_power_dbm', kind='float', unit='dBm', doc='P, eq. (20)')
    noise_power_dbm: float = key('communication.noise_power_dbm', kind='float', unit='dBm',
                                 doc='sigma_ij^2, eq. (20)')
    channel_gain_db: float = key('communication.channel_gain_db', kind='float', unit='dB',
                                 doc='rho at 1 m, eq. (20)')
    bandwidth_hz: float = key('communication.bandwidth_hz', kind='float', unit='Hz', low=0.0, low_open=True,
                              doc='B_ij, eq. (20)')

    @property
    def snr_at_1m(self) -> float:
        """alpha_ij * d^2 = P rho / sigma^2 (linear), from eq. (20)'s definitions."""
        p_w = 10.0 ** (self.transmit_power_dbm / 10.0) * 1e-3
        noise_w = 10.0 ** (self.noise_power_dbm / 10.0) * 1e-3
        rho = 10.0 ** (self.channel_gain_db / 10.0)
        return p_w * rho / noise_w


@section
class SolverOptions:
    backend: str = key('mpc.solver.backend', default='ipopt', param='solver_backend', choices=BACKENDS,
                       doc='the local NLP solver; sqp_lbfgs: SQP on a limited-memory BFGS Hessian (always convex)')
    qpsol: str = key('mpc.solver.qpsol', default='qpoases', param='solver_qpsol', choices=QP_SOLVERS,
                     doc='the QP solver of the sqp backends')
    rescue: str = key('mpc.solver.rescue', default='', param='solver_rescue', choices=('', *BACKENDS),
                      doc='a backend tried when the first fails, before the shifted-plan fallback')
    budget_rescue: str = key('mpc.solver.budget_rescue', default='', param='solver_budget_rescue',
                             choices=('', *BACKENDS), recorded=DEFAULT,
                             doc='under a time budget (real time), a backend tried before rescue')
    rescue_start: float = key('mpc.solver.rescue_start', default=0.5, param='solver_rescue_start', low=0.0, high=1.0,
                              recorded=DEFAULT, doc='of the time budget: past it the rescue is not started and the '
                                                    "shifted plan is flown (IPOPT's set-up alone takes ms)")
    tolerance: float = key('mpc.solver.tolerance', default=1e-8, param='solver_tolerance', low=0.0, low_open=True,
                           doc='the solver\'s convergence tolerance')
    max_iterations: int = key('mpc.solver.max_iterations', default=200, param='solver_max_iterations', low=1,
                              doc='the solver\'s iteration limit')
    time_budget: float = key('mpc.solver.time_budget', default=0.05, param='solver_time_budget', unit='s',
                             low=0.0, low_open=True, follows='dynamics.dt', scale=0.25, recorded=DEFAULT,
                             doc='real time: a solve stops here with its best iterate, leaving the tick '
                                 'time to send (see LocalMPC.solve)')


@section
class Constraints:
    """mpc.constraints: (14c), (14d), (14f) and d >= d_o,saf as hard bounds, or softened with slacks.

    soft: each constraint c(x) <= 0 becomes c(x) <= s with s >= 0 and l1 * s + l2 * s^2 added to
    eq. (10), one s per predicted step and kind (SLACK_KINDS). An exact penalty: where the hard
    problem is feasible and l1 exceeds the constraints' multipliers, the optimum is the hard one.
    """

    mode: str = key('mpc.constraints', default='soft', choices=CONSTRAINT_MODES, recorded='hard',
                    doc='the state and safety constraints: soft (exact penalties, always an answer) or hard')
    l1_weight: float = key('mpc.slack.l1_weight', default=1.0e4, param='slack_l1_weight', unit='per m or m/s',
                           low=0.0, low_open=True, recorded=DEFAULT,
                           doc='exact-penalty weight of a slack: above every multiplier met '
                               '(bench/soft_constraints.py)')
    l2_weight: float = key('mpc.slack.l2_weight', default=1.0e2, param='slack_l2_weight', unit='per m^2',
                           low=0.0, recorded=DEFAULT, doc='quadratic weight of a slack: conditioning only, '
                                                          'zero at s = 0')

    @property
    def soft(self) -> bool:
        return self.mode == 'soft'


@section
class PlantModel:
    """The vehicles' true motion (core.plant), which the controllers do not know: they plan with eq. (1)."""

    model: str = key('plant.model', default='ideal', param='plant_model', choices=PLANT_MODELS,
                     doc='the vehicles: ideal (eq. (1) exactly) | lag (first-order actuator lag) | '
                         'crazyflow (quadrotors, core.quadrotor)')
    drone: str = key('plant.drone', default='cf2x_L250', param='plant_drone', choices=QUADROTORS, recorded=DEFAULT,
                     doc="crazyflow's quadrotor: the Crazyflie 2.1 by default, hb_x500 the Holybro X500")
    actuator_lag: float = key('plant.actuator_lag', default=0.0, param='plant_actuator_lag', unit='s', low=0.0,
                              doc="the lag's time constant (> 0 with plant.model lag)")
    disturbance_mean: tuple[float, float, float] = key(
        'plant.disturbance.mean', default=(0.0, 0.0, 0.0), param='plant_disturbance_mean', unit='m/s^2',
        doc='a steady wind [x, y, z]')
    disturbance_std: float = key('plant.disturbance.std', default=0.0, param='plant_disturbance_std', unit='m/s^2',
                                 low=0.0, doc='gusts: Ornstein-Uhlenbeck per axis')
    correlation_time: float = key('plant.disturbance.correlation_time', default=2.0,
                                  param='plant_correlation_time', unit='s', low=0.0, low_open=True,
                                  doc='of the gusts')
    position_std: float = key('plant.noise.position_std', default=0.0, param='plant_position_std', unit='m',
                              low=0.0, doc='odometry noise')
    velocity_std: float = key('plant.noise.velocity_std', default=0.0, param='plant_velocity_std', unit='m/s',
                              low=0.0, doc='odometry noise')
    seed: int = key('plant.seed', default=0, param='plant_seed', low=0,
                    doc='seed of the gusts and the odometry noise')

    @property
    def exact(self) -> bool:
        """The vehicles fly eq. (1) exactly and report their state exactly (the paper's assumption)."""
        return (self.model == 'ideal' and not any(self.disturbance_mean) and not self.disturbance_std
                and not self.position_std and not self.velocity_std)


@section
class PredictionModel:
    """mpc.model: the vehicle the local MPCs plan with (core.model.Dynamics)."""

    kind: str = key('mpc.model', default='double_integrator', param='mpc_model', choices=PREDICTION_MODELS,
                    recorded=DEFAULT, doc='what the local MPCs predict with: eq. (1) | lag: eq. (1) behind a '
                                          'first-order actuator lag')
    actuator_lag: float = key('mpc.actuator_lag', default=0.0, param='mpc_actuator_lag', unit='s', low=0.0,
                              recorded=DEFAULT, doc='the lag the prediction model assumes (> 0 with mpc.model lag)')

    @property
    def lag(self) -> float:
        return self.actuator_lag if self.kind == 'lag' else 0.0


@section
class Estimation:
    """estimation: what each agent makes of its odometry (core.estimation); off, it plans from it raw."""

    filter: str = key('estimation.filter', default='none', param='estimation_filter', choices=FILTERS,
                      recorded=DEFAULT, doc='the state planned from: none (the odometry) | kalman (its estimate)')
    disturbance: bool = key('estimation.disturbance', default=False, param='estimation_disturbance',
                            recorded=DEFAULT, doc='estimate the unknown acceleration d (wind) and predict with it')
    position_std: float = key('estimation.position_std', default=0.0, param='estimation_position_std', unit='m',
                              low=0.0, follows='plant.noise.position_std', recorded=DEFAULT,
                              doc='the odometry noise the filter assumes')
    velocity_std: float = key('estimation.velocity_std', default=0.0, param='estimation_velocity_std', unit='m/s',
                              low=0.0, follows='plant.noise.velocity_std', recorded=DEFAULT,
                              doc='the odometry noise the filter assumes')
    disturbance_walk: float = key('estimation.disturbance_walk', default=0.1, param='estimation_disturbance_walk',
                                  unit='m/s^2 per tick', low=0.0, low_open=True, recorded=DEFAULT,
                                  doc='how fast d may change (a random walk)')
    velocity_walk: float = key('estimation.velocity_walk', default=0.002, param='estimation_velocity_walk',
                               unit='m/s per tick', low=0.0, low_open=True, recorded=DEFAULT,
                               doc="the model's own error on v: small, for d (when estimated) takes the rest; "
                                   '0.002 keeps 0.1 m noise to E1,2 0.91 x ideal (bench/vehicle_models.py)')

    @property
    def active(self) -> bool:
        return self.filter != 'none' or self.disturbance


@dataclass(frozen=True)
class Uav:
    id: int
    initial_state: np.ndarray = field(compare=False)   # x_i(0) = [p, v]
    offset: np.ndarray = field(compare=False)          # p_ir: x_ir = [p_ir, 0, 0, 0]


@section
class SwarmConfig:
    source: str
    dt: float = key('dynamics.dt', kind='float', unit='s', low=0.0, low_open=True, doc='Delta T, Table 2')
    horizon: int = key('mpc.horizon', kind='int', low=1, doc='N_p, Table 2')
    obstacle_weight: float = key('mpc.obstacle_weight', kind='float', low=0.0, doc='lambda_{i,1}, eq. (10)')
    terminal_weight: np.ndarray = field(compare=False)   # P_i (6x6), eq. (11): CUSTOM_KEYS
    limits: Limits
    safety: Safety
    communication: Communication
    solver: SolverOptions
    constraints: Constraints
    leader_initial_state: np.ndarray = key('leader.initial_state', kind='vector', length=6, array=True,
                                           param='leader_initial_state', compare=False,
                                           doc='x_r(0) = [p, v] of the tracked UAV 0')
    uavs: tuple[Uav, ...]                           # CUSTOM_KEYS
    graph: Graph
    obstacles: np.ndarray = field(compare=False)   # (No, 2): their centres at tick 0
    obstacle_set: tuple[Obstacle, ...]              # the same with ids, velocities and radii (core.scene)
    ticks: int = key('run.ticks', kind='int', low=0, doc='the run flies ticks 0..ticks (or give run.duration)')
    deadline: float = key('run.deadline', default=0.5, low=0.0, low_open=True, high=1.0, high_open=True,
                          doc='real time: a neighbour plan later than this fraction of dt into a tick is '
                              'extrapolated (eq. 8)')
    neighbour_timeout: float = key('run.neighbour_timeout', default=1.0, unit='s', low=0.0, low_open=True,
                                   doc='real time: a UAV silent this long is lost and flown without; long enough '
                                       'for a slow solve, short enough to keep flying (>= dt)')
    stall_timeout: float = key('run.stall_timeout', default=30.0, unit='s', low=0.0, low_open=True,
                               recorded=DEFAULT,
                               doc='--rate max: a UAV that did not die is waited for this long (core.liveness); '
                                   'losing a live one would make a run other than the simulator\'s')
    catch_up: int = key('run.catch_up', default=2, low=1, unit='ticks',
                        doc='real time: an agent this many ticks behind the clock coasts to the current one')
    odometry_max_age: float = key('run.odometry_max_age', default=0.3, unit='s', low=0.0, low_open=True,
                                  doc='older odometry is stale: the agent flies its own prediction, flagged')
    plant: PlantModel = PlantModel()
    scheme: str = key('mpc.scheme', default='paper', choices=SCHEMES, recorded=DEFAULT,
                      doc='the DMPC scheme (core.scheme): paper | relay (the leader relayed down long chains)')
    relay_weight: float = key('mpc.relay_weight', default=1.0, low=0.0, low_open=True, recorded=DEFAULT,
                              doc='b~ of the relayed leader term in eq. (7), relay scheme only')
    model: PredictionModel = PredictionModel()
    estimation: Estimation = Estimation()
    cruise_speed: float = key('leader.cruise_speed', default=3.0, unit='m/s', low=0.0, low_open=True,
                              recorded=DEFAULT, doc="UAV 0's speed along a path (core.mission), within the speed "
                                                    "band: the paper's leader flies 3 m/s")
    waypoint_radius: float = key('leader.waypoint_radius', default=2.0, unit='m', low=0.0, low_open=True,
                                 recorded=DEFAULT, doc='UAV 0 has passed a waypoint once this close to it '
                                                       '(horizontally) and flies to the next')
    frame: str = key('formation.frame', default='heading', choices=FRAMES, recorded=DEFAULT,
                     doc="the offsets' frame: heading turns them with UAV 0's heading (a V stays a V through a "
                         "turn); world keeps the paper's fixed offsets. The same on a straight run along +x")
    commands: tuple[Command, ...] = ()   # scripted commands (core.mission, core.scene): CUSTOM_KEYS

    def scene(self) -> Scene:
        """The offsets and obstacles at tick 0 and the scripted commands that change them (core.scene)."""
        return Scene({u.id: u.offset for u in self.uavs}, self.obstacle_set, self.dt, self.frame, self.commands)

    def leader(self, external: bool = False) -> Leader:
        """UAV 0 under this configuration: its guidance and scripted commands (none if it flies itself)."""
        return Leader(self.leader_initial_state, self.dt, self.horizon, None if external else self.guidance(),
                      () if external else self.commands, {u.id: u.offset for u in self.uavs}, self.frame)

    def guidance(self) -> Guidance:
        """UAV 0's flight law under this configuration (core.mission)."""
        return Guidance(self.dt, self.limits.speed, self.limits.input, self.cruise_speed, self.waypoint_radius)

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
            _check_override('--constraints', 'mpc.constraints', constraints)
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
            _check_override('--scheme', 'mpc.scheme', scheme)
            out = replace(out, scheme=scheme)
        if obstacle_weight is not None:
            _check_override('--lambda', 'mpc.obstacle_weight', obstacle_weight)
            out = replace(out, obstacle_weight=float(obstacle_weight))
        if ticks is not None:
            _check_override('--ticks', 'run.ticks', ticks)
            out = replace(out, ticks=int(ticks))
            for _, message in out.budget_problems():
                raise ConfigError('--ticks', 'run.ticks', message)
        return out


def _check_override(option: str, path: str, value: object) -> None:
    """A command-line override is checked as the key it overrides."""
    problem = KEYS[path].problem(value)
    if problem:
        raise ConfigError(option, path, problem)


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
    for name, value in over.items():
        dotted = f'{prefix}{name}'
        if isinstance(value, dict) and isinstance(base.get(name), dict):
            _merge(base[name], value, origins, source, dotted + '.')
        else:
            base[name] = value
            for k in [k for k in origins if k.startswith(dotted + '.')]:
                del origins[k]
            _record(value, dotted, origins, source)


def _record(value: object, dotted: str, origins: dict[str, str], source: str) -> None:
    """Note ``source`` as the setter of every leaf under ``dotted`` (newest setters come last)."""
    if isinstance(value, dict) and value:
        for name, child in value.items():
            _record(child, f'{dotted}.{name}', origins, source)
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
    """A file giving the UAVs, the edges or the run length one way replaces what its include gave the other."""
    form = data.get('formation')
    if form is not None and not (isinstance(form, dict) and set(form) <= {'frame'}):   # formation.frame alone: no
        included.pop('uavs', None)
    if 'uavs' in data and isinstance(included.get('formation'), dict):
        frame = included['formation'].get('frame')
        included.pop('formation', None)
        if frame is not None:
            included['formation'] = {'frame': frame}
    mine, theirs = data.get('run'), included.get('run')
    if isinstance(mine, dict) and isinstance(theirs, dict):
        for given, other in (('ticks', 'duration'), ('duration', 'ticks')):
            if given in mine:
                theirs.pop(other, None)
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
    if isinstance(form, dict) and set(form) <= {'frame'}:
        form = None                 # formation.frame alone: the offsets' frame of listed UAVs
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
        frame = form.get('frame')
        del data['formation']
        if frame is not None:
            data['formation'] = {'frame': frame}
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
    return np.array([o.position for o in _obstacle_set(r)], dtype=float).reshape(-1, 2)


def _obstacle_entries(r: _Reader, at: str, items: object) -> tuple[Obstacle, ...]:
    """Obstacles as [x, y] or {position: [x, y], velocity: [vx, vy], radius: r, id: n} (ids 1.. by order)."""
    if items is None:
        items = []
    if not isinstance(items, list):
        r.fail(at, 'must be a list of [x, y] positions or {position, velocity, radius} entries')
    out = []
    for n, item in enumerate(items):
        key = f'{at}[{n}]'
        if isinstance(item, dict):
            unknown = set(item) - {'id', 'position', 'velocity', 'radius'}
            if unknown or 'position' not in item:
                r.fail(key, f'must be {{position: [x, y], velocity: [vx, vy], radius: r}}, got {item!r}')
            obstacle_id = item.get('id', n + 1)
            if isinstance(obstacle_id, bool) or not isinstance(obstacle_id, int) or obstacle_id < 0:
                r.fail(f'{key}.id', f'must be an integer >= 0, got {obstacle_id!r}')
            position = r.vector(f'{key}.position', 2, item['position'])
            velocity = r.vector(f'{key}.velocity', 2, item.get('velocity', [0.0, 0.0]))
            radius = _yaml11_float(item.get('radius', 0.0))
            if not isinstance(radius, float) or not math.isfinite(radius) or radius < 0:
                r.fail(f'{key}.radius', f'must be a number of m >= 0, got {item.get("radius")!r}')
            out.append(Obstacle(obstacle_id, (float(position[0]), float(position[1])),
                                (float(velocity[0]), float(velocity[1])), radius))
        else:
            position = r.vector(key, 2, item)
            out.append(Obstacle(n + 1, (float(position[0]), float(position[1]))))
    problem = obstacles_problem(out)
    if problem:
        r.fail(at, problem)
    return tuple(out)


def _obstacle_set(r: _Reader) -> tuple[Obstacle, ...]:
    return _obstacle_entries(r, 'obstacles', r.get('obstacles', []))


# The keys read by code of their own (a matrix, lists, generated lists), beside the keyed fields:
# declared here so the key check and the docs' table know them.
CUSTOM_KEYS: tuple[Key, ...] = (
    Key('run.duration', 'instead of run.ticks: a whole number of sampling periods', 'float', unit='s', param='-',
        default=None),
    Key('mpc.terminal_weight', 'P_i, eq. (11): a number (times I6), 6 diagonal entries or a 6x6 matrix; '
        'symmetric positive definite', 'matrix', default=1.0, param='terminal_weight'),
    Key('uavs', 'the tracking UAVs: a list of {id, initial_state [p, v], offset p_ir} (Table 1), ids 1..M',
        'list', param='uav_ids, uav_initial_states, uav_offsets'),
    Key('formation.shape', 'instead of uavs: a generated formation (core.formation)', 'str',
        choices=formation.SHAPES, param='-', default=None),
    Key('formation.count', 'its number of UAVs', 'int', low=1, param='-', default=None),
    Key('formation.spacing', 'between neighbouring slots', 'float', unit='m', low=0.0, low_open=True, param='-',
        default=None),
    Key('formation.initial_height', 'the UAVs start at this height', 'float', unit='m',
        follows='leader.initial_state', param='-', default=None),
    Key('formation.initial_velocity', "the UAVs' initial velocity", 'vector', length=3,
        follows='leader.initial_state', param='-', default=None),
    Key('topology.leader_links', 'the UAVs that hear the leader (b_i = 1)', 'list', param='leader_links'),
    Key('topology.edges', 'the undirected graph as [i, j] pairs, each UAV with a path to a leader-linked one',
        'list', param='edge_count, edges'),
    Key('topology.generate', 'instead of edges: a generated graph', 'str', choices=formation.GRAPHS, param='-',
        default=None),
    Key('topology.k', 'k of topology.generate k_nearest', 'int', default=2, low=1, param='-'),
    Key('obstacles', 'infinite vertical cylinders as [x, y] positions (eq. 9 uses the horizontal distance), or '
        '{position: [x, y], velocity: [vx, vy] (m/s, constant), radius: r (m, added to d_o,saf)}', 'list',
        unit='m', default=(), param='obstacle_count, obstacles, obstacle_motion'),
    Key('commands', 'scripted commands, each {tick, command: path | stop | resume | formation | obstacles, ...}: '
        'path: [[x, y, z], ...]; formation: {shape, spacing} or {ids, offsets}, reassign; obstacles: a list as '
        'obstacles:. Applied at their tick in the simulator and in bringup alike (core.mission, core.scene)',
        'list', default=(), param='commands'),
)


def _read_key(r: _Reader, k: Key, default: object) -> object:
    """The value of key ``k`` in the configuration, checked against its declaration."""
    if k.follows:
        followed = KEYS[k.follows]
        default = float(_read_key(r, followed, followed.default)) * k.scale   # type: ignore[arg-type]
    raw = r.get(k.path, ... if default is REQUIRED else default)
    if k.kind in ('float', 'int'):
        value = _yaml11_float(raw)
        problem = k.problem(value)
        if problem:
            r.fail(k.path, problem)
        number = cast(float, value)
        return int(number) if k.kind == 'int' else float(number)
    if k.kind in ('vector', 'interval'):
        length = 2 if k.kind == 'interval' else k.length
        vec = r.vector(k.path, length, list(raw) if isinstance(raw, tuple) else raw)
        if k.kind == 'interval':
            if vec[0] > vec[1]:
                r.fail(k.path, f'must be [min, max] with min <= max, got {vec.tolist()}')
            if k.low is not None and vec[0] < k.low:
                r.fail(k.path, f'min must be >= {k.low:g}, got {vec.tolist()}')
        return vec if k.array else tuple(float(x) for x in vec)
    if raw is None and '' in k.choices:
        raw = ''
    problem = k.problem(raw)
    if problem:
        r.fail(k.path, problem)
    return raw


def _duration(r: _Reader, dt: float) -> None:
    """run.duration, if given, becomes run.ticks."""
    duration = r.get('run.duration', None)
    if duration is None:
        return
    if r.get('run.ticks', None) is not None:
        r.fail('run.duration', 'give either run.duration or run.ticks, not both')
    duration = r.number('run.duration', positive=True)
    ticks = round(duration / dt)
    if abs(ticks * dt - duration) > 1e-9 * max(1.0, duration):
        r.fail('run.duration', f'must be a whole number of sampling periods ({dt} s)')
    run = dict(r.data.get('run') or {})
    run['ticks'] = ticks
    r.data = {**r.data, 'run': run}
    r.origins = {**r.origins, 'run.ticks': r.source('run.duration')}


def _commands(r: _Reader, ticks: int, height: tuple[float, float], ids: Sequence[int]) -> tuple[Command, ...]:
    items = r.get('commands', []) or []
    if not isinstance(items, list):
        r.fail('commands', 'must be a list of {tick, command, ...} entries')
    out = []
    for n, item in enumerate(items):
        at = f'commands[{n}]'
        if not isinstance(item, dict) or set(item) - {'tick', 'command', 'path', 'formation', 'obstacles'} or \
                'tick' not in item:
            r.fail(at, f'must be a mapping of tick, command ({", ".join(KINDS)}) and its path, formation or '
                       f'obstacles, got {item!r}')
        tick = item['tick']
        if isinstance(tick, bool) or not isinstance(tick, int) or not 0 <= tick <= ticks:
            r.fail(f'{at}.tick', f'must be a tick of the run (0..{ticks}), got {tick!r}')
        kind = item.get('command', 'path' if 'path' in item else None)
        if kind == 'formation':
            out.append(Command(tick, 'formation', formation=_formation_change(r, f'{at}.formation',
                                                                             item.get('formation'), ids)))
            continue
        if kind == 'obstacles':
            out.append(Command(tick, 'obstacles', obstacles=_obstacle_entries(r, f'{at}.obstacles',
                                                                             item.get('obstacles', []))))
            continue
        waypoints = item.get('path', [])
        if not isinstance(waypoints, list) or not all(isinstance(w, list) for w in waypoints):
            r.fail(f'{at}.path', f'must be a list of [x, y, z] poses, got {waypoints!r}')
        waypoints = [[_yaml11_float(x) for x in w] for w in waypoints]
        problem = command_problem(str(kind), waypoints, height)
        if problem:
            r.fail(at, problem)
        out.append(Command(tick, str(kind), tuple((float(w[0]), float(w[1]), float(w[2])) for w in waypoints)))
    return tuple(sorted(out, key=lambda c: c.tick))


def _formation_change(r: _Reader, at: str, item: object, ids: Sequence[int]) -> FormationChange:
    """{shape, spacing, reassign} or {ids, offsets, reassign}."""
    if not isinstance(item, dict) or set(item) - {'shape', 'spacing', 'ids', 'offsets', 'reassign'}:
        r.fail(at, f'must be {{shape, spacing, reassign}} or {{ids, offsets, reassign}}, got {item!r}')
    reassign = item.get('reassign', False)
    if not isinstance(reassign, bool):
        r.fail(f'{at}.reassign', f'must be true or false, got {reassign!r}')
    offsets = item.get('offsets', [])
    if not isinstance(offsets, list) or not all(isinstance(o, list) for o in offsets):
        r.fail(f'{at}.offsets', f'must be a list of [x, y, z] offsets, got {offsets!r}')
    raw_ids = item.get('ids', [])
    if not isinstance(raw_ids, list) or not all(isinstance(i, int) and not isinstance(i, bool) for i in raw_ids):
        r.fail(f'{at}.ids', f'must be a list of UAV ids, got {raw_ids!r}')
    spacing = _yaml11_float(item.get('spacing', 0.0))
    change = FormationChange(str(item.get('shape', '') or ''), spacing if isinstance(spacing, float) else math.nan,
                             tuple(raw_ids), tuple(_point(o) for o in offsets), reassign)
    problem = formation_problem(change, ids)
    if problem:
        r.fail(at, problem)
    return change


def _point(values: list[Any]) -> tuple[float, float, float]:
    """An [x, y, z] of a formation's offsets (nan where not a number: formation_problem says so)."""
    out = [v if isinstance(v := _yaml11_float(x), float) else math.nan for x in values]
    return (out[0], out[1], out[2]) if len(out) == 3 else (math.nan, math.nan, math.nan)


def _check_between(r: _Reader, cfg: SwarmConfig) -> None:
    """The checks that involve more than one key."""
    if not cfg.limits.speed_min <= cfg.cruise_speed <= cfg.limits.speed_max:
        r.fail('leader.cruise_speed', f'must be within the speed band {list(cfg.limits.speed)}, got {cfg.cruise_speed}')
    if cfg.limits.input_min > 0 or cfg.limits.input_max < 0:
        r.fail('limits.input', 'must contain 0 (the leader and the fallback fly u = 0)')
    if cfg.safety.detection_range <= cfg.safety.obstacle_distance:
        r.fail('safety.detection_range', 'd_i,det must exceed d_o,saf (eqs. 9, 22 divide by their difference)')
    if cfg.neighbour_timeout < cfg.dt:
        r.fail('run.neighbour_timeout', f'must be at least one sampling period ({cfg.dt} s), '
                                        f'got {cfg.neighbour_timeout}')
    if cfg.stall_timeout < cfg.neighbour_timeout:
        r.fail('run.stall_timeout', f'must be at least run.neighbour_timeout ({cfg.neighbour_timeout} s), '
                                    f'got {cfg.stall_timeout}')
    for part, model, lag in (('plant', cfg.plant.model, cfg.plant.actuator_lag),
                             ('mpc', cfg.model.kind, cfg.model.actuator_lag)):
        if model == 'lag' and lag <= 0:
            r.fail(f'{part}.actuator_lag', f'must be > 0 s with {part}.model lag, got {lag}')
    steps = cfg.dt * QUADROTOR_CONTROL_RATE
    if cfg.plant.model == 'crazyflow' and (abs(steps - round(steps)) > 1e-9 or round(steps) < 1):
        r.fail('dynamics.dt', f'must be a multiple of 1/{QUADROTOR_CONTROL_RATE} s with plant.model crazyflow '
               f'(its position controller\'s rate), got {cfg.dt}')


def _check_keys(r: _Reader, data: Mapping[str, Any], schema: Mapping[str, Any], prefix: str = '') -> None:
    """Fail on the first key no schema entry names, with the closest known key (a typo is an error)."""
    for name, value in data.items():
        dotted = f'{prefix}{name}'
        if name not in schema:
            close = difflib.get_close_matches(str(name), list(schema), n=1, cutoff=0.5)
            hint = f"did you mean '{prefix}{close[0]}'?" if close else f'expected one of {", ".join(sorted(schema))}'
            r.fail(dotted, f'unknown key ({hint})')
        if isinstance(schema[name], dict) and isinstance(value, dict):
            _check_keys(r, value, schema[name], dotted + '.')


def _check_budget(r: _Reader, cfg: SwarmConfig) -> None:
    for path, message in cfg.budget_problems():
        r.fail(path, message)


def build_config(data: Mapping[str, Any], origins: Mapping[str, str], source: str) -> SwarmConfig:
    """Validate a merged mapping into a SwarmConfig."""
    r = _Reader(data, origins, source)
    _check_keys(r, data, SCHEMA)
    _generate(r)
    _duration(r, float(_read_key(r, KEYS['dynamics.dt'], REQUIRED)))   # type: ignore[arg-type]
    # The initial states are what the vehicles report at tick 0 (hovering below the speed band, too
    # low, too close to an obstacle or to each other): the swarm engages from them (mpc.constraints: soft).
    cfg = build_section(SwarmConfig, lambda k, default: _read_key(r, k, default),
                        source=lambda _: str(source), terminal_weight=lambda _: _terminal_weight(r),
                        uavs=lambda _: _uavs(r), obstacles=lambda _: _obstacles(r),
                        graph=lambda got: _graph(r, [u.id for u in got['uavs']]),   # type: ignore[attr-defined]
                        obstacle_set=lambda _: _obstacle_set(r),
                        commands=lambda got: _commands(r, cast(int, got['ticks']), cast(Limits, got['limits']).height,
                                                       [u.id for u in got['uavs']]))   # type: ignore[attr-defined]
    _check_between(r, cfg)
    _check_budget(r, cfg)
    return cfg


def load_config(path: str | Path) -> SwarmConfig:
    """Load, merge the includes of, and validate ``path``; raises ConfigError."""
    data, origins = load_raw(path)
    return build_config(data, origins, str(Path(path).resolve()))


# every keyed field's Key by its path, and every key a configuration may hold as nested mappings
# (a mapping's value lists its own keys, None is a leaf), both derived from the declarations
KEYS: dict[str, Key] = {k.path: k for k in all_keys(SwarmConfig)}


def _schema(paths: Sequence[str]) -> dict[str, Any]:
    tree: dict[str, Any] = {}
    for path in paths:
        *parents, leaf = path.split('.')
        node = tree
        for part in parents:
            node = node.setdefault(part, {})
        node[leaf] = None
    return tree


SCHEMA: dict[str, Any] = _schema([*KEYS, *(k.path for k in CUSTOM_KEYS)])



# the order of the sections in config/paper.yaml, for the docs' table
_SECTIONS = ('run', 'dynamics', 'plant', 'mpc', 'estimation', 'limits', 'safety', 'communication', 'leader',
             'uavs', 'formation', 'topology', 'obstacles', 'commands')


def key_table() -> str:
    """Every configuration key as a Markdown table (docs/configuration.md; ``sim --list-keys``)."""
    def rank(k: Key) -> int:
        head = k.path.split('.', 1)[0]
        return _SECTIONS.index(head) if head in _SECTIONS else len(_SECTIONS)
    return markdown_table(sorted([*KEYS.values(), *CUSTOM_KEYS], key=rank))
