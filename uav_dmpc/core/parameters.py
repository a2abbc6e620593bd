"""A SwarmConfig as flat, typed parameters (the ROS parameters of every node) and back.

Flat names, one value each: scalars, strings and homogeneous lists, so a ROS params file
carries them. Lists that can be empty travel with a count (an empty list in a ROS params
file arrives as an unset parameter). The way back goes through the same validation as a
YAML file, so a node started with hand-written parameters gets the same clear errors.
"""
from __future__ import annotations

import dataclasses
from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np
import yaml

from .config import Estimation, PlantModel, PredictionModel, SwarmConfig, build_config
from .errors import ConfigError

# name -> (kind, description); kind is one of float, int, str, bool, float[], int[]
SCHEMA = {
    'dt': ('float', 'sampling period Delta T (s)'),
    'horizon': ('int', 'prediction horizon N_p'),
    'obstacle_weight': ('float', 'lambda_{i,1}, eq. (10)'),
    'terminal_weight': ('float[]', 'P_i, 6x6 row by row, eq. (11)'),
    'speed_limits': ('float[]', '[V_min, V_max] (m/s), eq. (2)'),
    'height_limits': ('float[]', '[Xi_min, Xi_max] (m), eq. (3)'),
    'input_limits': ('float[]', '[U_min, U_max] (m/s^2), eq. (4)'),
    'inter_uav_distance': ('float', 'd_c,saf (m), eq. (5)'),
    'obstacle_distance': ('float', 'd_o,saf (m), eq. (9)'),
    'detection_range': ('float', 'd_i,det (m), eq. (9)'),
    'transmit_power_dbm': ('float', 'P, eq. (20)'),
    'noise_power_dbm': ('float', 'sigma^2, eq. (20)'),
    'channel_gain_db': ('float', 'rho at 1 m, eq. (20)'),
    'bandwidth_hz': ('float', 'B_ij, eq. (20)'),
    'scheme': ('str', 'the DMPC scheme: paper | relay (core.scheme)'),
    'relay_weight': ('float', 'b~ of the relayed leader term in eq. (7), relay scheme only'),
    'solver_backend': ('str', 'ipopt | sqp | sqp_lbfgs'),
    'solver_qpsol': ('str', 'QP solver of sqp'),
    'solver_rescue': ('str', 'backend tried when the first fails ("" = none)'),
    'solver_budget_rescue': ('str', 'under a time budget, backend tried before solver_rescue ("" = none)'),
    'solver_tolerance': ('float', 'solver tolerance'),
    'solver_max_iterations': ('int', 'solver iteration limit'),
    'solver_time_budget': ('float', 's of wall time a solve may take in real time'),
    'constraints': ('str', 'the state and safety constraints: soft | hard'),
    'mpc_model': ('str', 'the prediction model: double_integrator | lag'),
    'mpc_actuator_lag': ('float', 's, the actuator lag the prediction model assumes'),
    'estimation_filter': ('str', 'the state estimate planned from: none (the odometry) | kalman'),
    'estimation_disturbance': ('bool', 'estimate the unknown acceleration (wind) and predict with it'),
    'estimation_position_std': ('float', 'm, odometry noise the filter assumes'),
    'estimation_velocity_std': ('float', 'm/s, odometry noise the filter assumes'),
    'estimation_disturbance_walk': ('float', 'm/s^2 per tick, random walk of the disturbance estimate'),
    'estimation_velocity_walk': ('float', 'm/s per tick, the prediction model error on v'),
    'slack_l1_weight': ('float', 'exact-penalty weight of a slack (per m or m/s)'),
    'slack_l2_weight': ('float', 'quadratic weight of a slack (per m^2 or (m/s)^2)'),
    'ticks': ('int', 'the run flies ticks 0..ticks'),
    'deadline': ('float', 'real time: a plan is late after this fraction of dt'),
    'neighbour_timeout': ('float', 'seconds of silence after which a UAV is lost and flown without'),
    'stall_timeout': ('float', '--rate max: seconds a UAV that did not die is waited for before it is lost'),
    'catch_up': ('int', 'real time: ticks behind the clock after which an agent coasts to the current tick'),
    'odometry_max_age': ('float', 's: older odometry is stale; the agent flies its own prediction, flagged'),
    'plant_model': ('str', 'the vehicles: ideal | lag | crazyflow'),
    'plant_drone': ('str', 'the crazyflow quadrotor of plant_model crazyflow, e.g. cf2x_L250 or hb_x500'),
    'plant_actuator_lag': ('float', 's, first-order actuator lag'),
    'plant_disturbance_mean': ('float[]', 'm/s^2, steady wind [x, y, z]'),
    'plant_disturbance_std': ('float', 'm/s^2, Ornstein-Uhlenbeck gusts per axis'),
    'plant_correlation_time': ('float', 's, of the gusts'),
    'plant_position_std': ('float', 'm, odometry noise'),
    'plant_velocity_std': ('float', 'm/s, odometry noise'),
    'plant_seed': ('int', 'seed of the gusts and the odometry noise'),
    'leader_initial_state': ('float[]', 'x_r(0) = [p, v] of the tracked UAV'),
    'uav_ids': ('int[]', 'tracking UAV ids 1..M'),
    'uav_initial_states': ('float[]', 'x_i(0), 6 per UAV in uav_ids order'),
    'uav_offsets': ('float[]', 'p_ir, 3 per UAV in uav_ids order'),
    'leader_links': ('int[]', 'UAVs with b_i = 1'),
    'edge_count': ('int', 'number of undirected edges'),
    'edges': ('int[]', 'edges as i1, j1, i2, j2, ... (unset when edge_count = 0)'),
    'obstacle_count': ('int', 'number of obstacles'),
    'obstacles': ('float[]', 'obstacles as x1, y1, x2, y2, ... (unset when obstacle_count = 0)'),
}
EMPTYABLE = {'edges': 'edge_count', 'obstacles': 'obstacle_count'}
# added after runs were recorded: a configuration (e.g. a bag's) without them means these values
# (a run recorded before mpc.constraints existed flew the hard problem)
OPTIONAL = {'scheme': 'paper', 'relay_weight': 1.0, 'constraints': 'hard', 'slack_l1_weight': 1.0e4,
            'slack_l2_weight': 1.0e2, 'solver_time_budget': None,
            'solver_budget_rescue': '',   # a run recorded before it existed had no budget rescue
            # the prediction model, the estimation and the quadrotor came later: the dataclasses' own defaults
            'mpc_model': PredictionModel.kind, 'mpc_actuator_lag': PredictionModel.actuator_lag,
            **{f'estimation_{f.name}': f.default for f in dataclasses.fields(Estimation)},
            'plant_drone': PlantModel.drone, 'stall_timeout': SwarmConfig.stall_timeout}


def to_parameters(cfg: SwarmConfig) -> dict[str, Any]:
    """The flat parameters of a validated SwarmConfig."""
    lim, saf, com, sol = cfg.limits, cfg.safety, cfg.communication, cfg.solver
    out = {
        'dt': float(cfg.dt), 'horizon': int(cfg.horizon), 'obstacle_weight': float(cfg.obstacle_weight),
        'terminal_weight': _floats(cfg.terminal_weight),
        'speed_limits': [lim.speed_min, lim.speed_max], 'height_limits': [lim.height_min, lim.height_max],
        'input_limits': [lim.input_min, lim.input_max],
        'inter_uav_distance': saf.inter_uav_distance, 'obstacle_distance': saf.obstacle_distance,
        'detection_range': saf.detection_range,
        'transmit_power_dbm': com.transmit_power_dbm, 'noise_power_dbm': com.noise_power_dbm,
        'channel_gain_db': com.channel_gain_db, 'bandwidth_hz': com.bandwidth_hz,
        'scheme': cfg.scheme, 'relay_weight': float(cfg.relay_weight),
        'solver_backend': sol.backend, 'solver_qpsol': sol.qpsol, 'solver_rescue': sol.rescue,
        'solver_budget_rescue': sol.budget_rescue,
        'solver_tolerance': sol.tolerance, 'solver_max_iterations': int(sol.max_iterations),
        'solver_time_budget': float(sol.time_budget), 'constraints': cfg.constraints.mode,
        'mpc_model': cfg.model.kind, 'mpc_actuator_lag': float(cfg.model.actuator_lag),
        'estimation_filter': cfg.estimation.filter, 'estimation_disturbance': bool(cfg.estimation.disturbance),
        'estimation_position_std': float(cfg.estimation.position_std),
        'estimation_velocity_std': float(cfg.estimation.velocity_std),
        'estimation_disturbance_walk': float(cfg.estimation.disturbance_walk),
        'estimation_velocity_walk': float(cfg.estimation.velocity_walk),
        'slack_l1_weight': float(cfg.constraints.l1_weight), 'slack_l2_weight': float(cfg.constraints.l2_weight),
        'ticks': int(cfg.ticks), 'deadline': float(cfg.deadline), 'neighbour_timeout': float(cfg.neighbour_timeout),
        'stall_timeout': float(cfg.stall_timeout),
        'catch_up': int(cfg.catch_up), 'odometry_max_age': float(cfg.odometry_max_age),
        'plant_model': cfg.plant.model, 'plant_drone': cfg.plant.drone,
        'plant_actuator_lag': float(cfg.plant.actuator_lag),
        'plant_disturbance_mean': [float(x) for x in cfg.plant.disturbance_mean],
        'plant_disturbance_std': float(cfg.plant.disturbance_std),
        'plant_correlation_time': float(cfg.plant.correlation_time),
        'plant_position_std': float(cfg.plant.position_std), 'plant_velocity_std': float(cfg.plant.velocity_std),
        'plant_seed': int(cfg.plant.seed),
        'leader_initial_state': _floats(cfg.leader_initial_state),
        'uav_ids': [int(u.id) for u in cfg.uavs],
        'uav_initial_states': _floats([u.initial_state for u in cfg.uavs]),
        'uav_offsets': _floats([u.offset for u in cfg.uavs]),
        'leader_links': [int(x) for x in cfg.graph.leader_links],
        'edge_count': len(cfg.graph.edges), 'edges': [int(x) for e in cfg.graph.edges for x in e],
        'obstacle_count': len(cfg.obstacles), 'obstacles': _floats(cfg.obstacles),
    }
    return {k: _plain(v) for k, v in out.items() if not (k in EMPTYABLE and not v)}


def _floats(values: object) -> list[float]:
    return [float(x) for x in np.asarray(values, dtype=float).ravel()]


def _plain(value: Any) -> Any:
    """Python scalars instead of numpy ones, so a params file holds plain YAML numbers."""
    if isinstance(value, list):
        return [_plain(x) for x in value]
    return value.item() if isinstance(value, np.generic) else value


def _chunks(values: Iterable[Any], n: int, name: str, source: str) -> list[list[Any]]:
    values = list(values)
    if len(values) % n:
        raise ConfigError(source, name, f'must hold {n} numbers per entry, got {len(values)}')
    return [values[i:i + n] for i in range(0, len(values), n)]


def input_mapping(params: Mapping[str, Any], source: str) -> dict[str, Any]:
    """The configuration file's nested mapping (as a YAML input has it) of flat parameters, not yet validated."""
    missing = [k for k in SCHEMA if k not in params and k not in EMPTYABLE and k not in OPTIONAL]
    if missing:
        raise ConfigError(source, missing[0], 'parameter is not set')
    for key, count in EMPTYABLE.items():
        if params[count] and key not in params:
            raise ConfigError(source, key, f'parameter is not set but {count} = {params[count]}')
    p = params
    ids = list(p['uav_ids'])
    states = _chunks(p['uav_initial_states'], 6, 'uav_initial_states', source)
    offsets = _chunks(p['uav_offsets'], 3, 'uav_offsets', source)
    if not len(ids) == len(states) == len(offsets):
        raise ConfigError(source, 'uav_ids', f'{len(ids)} ids, {len(states)} initial states, {len(offsets)} offsets')
    tw = list(p['terminal_weight'])
    data = {
        'run': {'ticks': p['ticks'], 'deadline': p['deadline'], 'neighbour_timeout': p['neighbour_timeout'],
                'stall_timeout': p.get('stall_timeout', OPTIONAL['stall_timeout']),
                'catch_up': p['catch_up'], 'odometry_max_age': p['odometry_max_age']},
        'plant': {'model': p['plant_model'], 'drone': p.get('plant_drone', OPTIONAL['plant_drone']),
                  'actuator_lag': p['plant_actuator_lag'], 'seed': p['plant_seed'],
                  'disturbance': {'mean': list(p['plant_disturbance_mean']), 'std': p['plant_disturbance_std'],
                                  'correlation_time': p['plant_correlation_time']},
                  'noise': {'position_std': p['plant_position_std'], 'velocity_std': p['plant_velocity_std']}},
        'dynamics': {'dt': p['dt']},
        'mpc': {'horizon': p['horizon'], 'obstacle_weight': p['obstacle_weight'],
                'scheme': p.get('scheme', OPTIONAL['scheme']),
                'relay_weight': p.get('relay_weight', OPTIONAL['relay_weight']),
                'terminal_weight': [tw[i:i + 6] for i in range(0, 36, 6)] if len(tw) == 36 else tw,
                'constraints': p.get('constraints', OPTIONAL['constraints']),
                'model': p.get('mpc_model', OPTIONAL['mpc_model']),
                'actuator_lag': p.get('mpc_actuator_lag', OPTIONAL['mpc_actuator_lag']),
                'slack': {'l1_weight': p.get('slack_l1_weight', OPTIONAL['slack_l1_weight']),
                          'l2_weight': p.get('slack_l2_weight', OPTIONAL['slack_l2_weight'])},
                'solver': {'backend': p['solver_backend'], 'qpsol': p['solver_qpsol'], 'rescue': p['solver_rescue'],
                           'budget_rescue': p.get('solver_budget_rescue', OPTIONAL['solver_budget_rescue']),
                           'tolerance': p['solver_tolerance'], 'max_iterations': p['solver_max_iterations'],
                           **({'time_budget': p['solver_time_budget']} if p.get('solver_time_budget') else {})}},
        'limits': {'speed': list(p['speed_limits']), 'height': list(p['height_limits']),
                   'input': list(p['input_limits'])},
        'safety': {'inter_uav_distance': p['inter_uav_distance'], 'obstacle_distance': p['obstacle_distance'],
                   'detection_range': p['detection_range']},
        'communication': {'transmit_power_dbm': p['transmit_power_dbm'], 'noise_power_dbm': p['noise_power_dbm'],
                          'channel_gain_db': p['channel_gain_db'], 'bandwidth_hz': p['bandwidth_hz']},
        'leader': {'initial_state': list(p['leader_initial_state'])},
        'uavs': [{'id': i, 'initial_state': s, 'offset': o} for i, s, o in zip(ids, states, offsets, strict=True)],
        'topology': {'leader_links': list(p['leader_links']),
                     'edges': _chunks(p.get('edges', []), 2, 'edges', source)},
        'obstacles': _chunks(p.get('obstacles', []), 2, 'obstacles', source),
        'estimation': {f.name: p.get(f'estimation_{f.name}', OPTIONAL[f'estimation_{f.name}'])
                       for f in dataclasses.fields(Estimation)},
    }
    return data


def from_parameters(params: Mapping[str, Any], source: str) -> SwarmConfig:
    """A SwarmConfig from flat parameters (a mapping; unset ones absent), validated."""
    return build_config(input_mapping(params, source), {}, source)


def input_text(cfg: SwarmConfig) -> str:
    """The run's configuration as an input file: every key explicit, generated lists written out.

    What a run folder's config.yaml holds, so ``python -m uav_dmpc.sim runs/<time>/config.yaml``
    flies the run again.
    """
    data = input_mapping(to_parameters(cfg), cfg.source)
    header = (f'# The configuration this run flew (from {cfg.source}), every key explicit and generated lists\n'
              '# written out: python -m uav_dmpc.sim config.yaml flies it again.\n')
    return header + yaml.safe_dump(_plain_tree(data), sort_keys=False, default_flow_style=None, width=120)


def _plain_tree(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _plain_tree(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain_tree(v) for v in value]
    return _plain(value)


def config_text(cfg: SwarmConfig) -> str:
    """The run's configuration as YAML text (its flat parameters): what /swarm/config carries."""
    return yaml.safe_dump(to_parameters(cfg), sort_keys=False, default_flow_style=None, width=10 ** 6)


def config_from_text(text: str, source: str) -> SwarmConfig:
    """The inverse of config_text; ConfigError if ``text`` is not such a configuration."""
    try:
        params = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ConfigError(source, None, f'not valid YAML: {exc}') from None
    if not isinstance(params, dict):
        raise ConfigError(source, None, 'not a uav_dmpc configuration (expected a mapping of parameters)')
    return from_parameters(params, source)
