"""A SwarmConfig as flat, typed parameters (the ROS parameters of every node) and back.

Flat names, one value each: scalars, strings and homogeneous lists, so a ROS params file
carries them. Lists that can be empty travel with a count (an empty list in a ROS params
file arrives as an unset parameter). The way back goes through the same validation as a
YAML file, so a node started with hand-written parameters gets the same clear errors.
"""
from __future__ import annotations

import json
from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np
import yaml

from .config import KEYS, SwarmConfig, build_config
from .errors import ConfigError
from .keys import DEFAULT, REQUIRED, Key, keyed_values
from .mission import command_data

# The parameters of code of their own (core.config.CUSTOM_KEYS): a matrix and lists
_CUSTOM = {
    'terminal_weight': ('float[]', 'P_i, 6x6 row by row, eq. (11)'),
    'uav_ids': ('int[]', 'tracking UAV ids 1..M'),
    'uav_initial_states': ('float[]', 'x_i(0), 6 per UAV in uav_ids order'),
    'uav_offsets': ('float[]', 'p_ir, 3 per UAV in uav_ids order'),
    'leader_links': ('int[]', 'UAVs with b_i = 1'),
    'edge_count': ('int', 'number of undirected edges'),
    'edges': ('int[]', 'edges as i1, j1, i2, j2, ... (unset when edge_count = 0)'),
    'obstacle_count': ('int', 'number of obstacles'),
    'obstacles': ('float[]', 'obstacles as x1, y1, x2, y2, ... (unset when obstacle_count = 0)'),
    'obstacle_motion': ('float[]', 'their velocities and radii as vx1, vy1, r1, ... (unset when none moves or has '
                                   'a radius)'),
    'commands': ('str', 'scripted commands as JSON: [{"tick": 40, "command": "path", "path": [[x, y, z]]}]'),
}
_BY_NAME: dict[str, Key] = {k.name: k for k in KEYS.values()}


def _description(k: Key) -> str:
    unit = f' ({k.unit})' if k.unit else ''
    return f'{k.path}{unit}: {k.doc}'


# name -> (kind, description); kind is one of float, int, str, bool, float[], int[]
SCHEMA: dict[str, tuple[str, str]] = {**{k.name: (k.param_kind, _description(k)) for k in KEYS.values()}, **_CUSTOM}
# name -> the range a node's parameter descriptor states (ParameterDescriptor.additional_constraints)
RANGES: dict[str, str] = {k.name: k.range_text() for k in KEYS.values() if k.range_text()}
EMPTYABLE = {'edges': 'edge_count', 'obstacles': 'obstacle_count', 'obstacle_motion': 'obstacle_count'}


def to_parameters(cfg: SwarmConfig) -> dict[str, Any]:
    """The flat parameters of a validated SwarmConfig."""
    out: dict[str, Any] = {k.name: _param_value(v) for k, v in keyed_values(cfg)}
    out.update({
        'terminal_weight': _floats(cfg.terminal_weight),
        'uav_ids': [int(u.id) for u in cfg.uavs],
        'uav_initial_states': _floats([u.initial_state for u in cfg.uavs]),
        'uav_offsets': _floats([u.offset for u in cfg.uavs]),
        'leader_links': [int(x) for x in cfg.graph.leader_links],
        'edge_count': len(cfg.graph.edges), 'edges': [int(x) for e in cfg.graph.edges for x in e],
        'obstacle_count': len(cfg.obstacles), 'obstacles': _floats(cfg.obstacles),
        'commands': json.dumps([command_data(c) for c in cfg.commands]),
    })
    if any(o.moving or o.radius for o in cfg.obstacle_set):
        out['obstacle_motion'] = [float(x) for o in cfg.obstacle_set for x in (*o.velocity, o.radius)]
    return {k: _plain(v) for k, v in out.items() if not (k in EMPTYABLE and not v)}


def _param_value(value: object) -> object:
    if isinstance(value, (tuple, np.ndarray)):
        return _floats(value)
    return value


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
    missing = [k for k in SCHEMA if k not in params and k not in EMPTYABLE and k != 'commands'
               and (k not in _BY_NAME or _BY_NAME[k].recorded is REQUIRED)]
    if missing:
        raise ConfigError(source, missing[0], 'parameter is not set')
    for key, count in EMPTYABLE.items():
        if params[count] and key not in params and key != 'obstacle_motion':   # unset: all fixed, radius 0
            raise ConfigError(source, key, f'parameter is not set but {count} = {params[count]}')
    p = params
    ids = list(p['uav_ids'])
    states = _chunks(p['uav_initial_states'], 6, 'uav_initial_states', source)
    offsets = _chunks(p['uav_offsets'], 3, 'uav_offsets', source)
    if not len(ids) == len(states) == len(offsets):
        raise ConfigError(source, 'uav_ids', f'{len(ids)} ids, {len(states)} initial states, {len(offsets)} offsets')
    tw = list(p['terminal_weight'])
    data: dict[str, Any] = {}
    for k in KEYS.values():
        if k.name in p:
            value = p[k.name]
        elif k.recorded is DEFAULT:
            continue   # recorded before the key existed: the reader's default
        else:
            value = k.recorded
        _put(data, k.path, list(value) if k.param_kind == 'float[]' else value)
    _put(data, 'mpc.terminal_weight', [tw[i:i + 6] for i in range(0, 36, 6)] if len(tw) == 36 else tw)
    data['uavs'] = [{'id': i, 'initial_state': s, 'offset': o} for i, s, o in zip(ids, states, offsets, strict=True)]
    data['topology'] = {'leader_links': list(p['leader_links']),
                        'edges': _chunks(p.get('edges', []), 2, 'edges', source)}
    centres = _chunks(p.get('obstacles', []), 2, 'obstacles', source)
    motion = _chunks(p.get('obstacle_motion', []), 3, 'obstacle_motion', source)
    if motion and len(motion) != len(centres):
        raise ConfigError(source, 'obstacle_motion', f'{len(motion)} entries for {len(centres)} obstacles')
    data['obstacles'] = [{'position': c, 'velocity': m[:2], 'radius': m[2]} if m else c
                         for c, m in zip(centres, motion or [[]] * len(centres), strict=True)]
    try:   # a run recorded before commands existed had none
        data['commands'] = json.loads(p.get('commands', '[]'))
    except (TypeError, ValueError):
        raise ConfigError(source, 'commands', f'not a JSON list of commands: {p.get("commands")!r}') from None
    return data


def _put(data: dict[str, Any], path: str, value: object) -> None:
    *parents, leaf = path.split('.')
    for part in parents:
        data = data.setdefault(part, {})
    data[leaf] = value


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
