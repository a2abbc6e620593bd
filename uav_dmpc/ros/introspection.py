"""Messages as plain data and as the YAML of `ros2 topic echo` (rosidl_runtime_py has no wheel)."""
from __future__ import annotations

import array
import math
from typing import Any

import numpy as np
import yaml

from ..core.errors import InputError


def message_to_dict(msg: Any) -> Any:
    """A message as nested dicts/lists of Python scalars, fields in definition order."""
    if hasattr(msg, 'get_fields_and_field_types'):
        return {name: message_to_dict(getattr(msg, name)) for name in msg.get_fields_and_field_types()}
    if isinstance(msg, (list, tuple, array.array, np.ndarray)):
        return [message_to_dict(x) for x in msg]
    if isinstance(msg, np.generic):
        return msg.item()
    if isinstance(msg, bytes):
        return list(msg)
    return msg


class _EchoDumper(yaml.SafeDumper):
    pass


def _float(dumper: yaml.SafeDumper, value: float) -> yaml.ScalarNode:
    if math.isnan(value):
        text = '.nan'
    elif math.isinf(value):
        text = '.inf' if value > 0 else '-.inf'
    else:
        text = repr(value)
    return dumper.represent_scalar('tag:yaml.org,2002:float', text)


_EchoDumper.add_representer(float, _float)


def to_yaml(data: Any) -> str:
    """Plain data as `ros2 topic echo` prints it (a bare scalar without YAML's '...' end marker)."""
    text = yaml.dump(data, Dumper=_EchoDumper, default_flow_style=False, sort_keys=False, allow_unicode=True,
                     width=10 ** 6)
    return text[:-4] if text.endswith('\n...\n') else text


def message_to_yaml(msg: Any) -> str:
    """The text `ros2 topic echo` prints for one message (without the '---' separator)."""
    return to_yaml(message_to_dict(msg))


def pick(data: Any, field: str, type_name: str = 'the message') -> Any:
    """The field at a dotted path (``header.stamp``) of a message's dict; InputError if it has none."""
    for part in field.split('.'):
        if not isinstance(data, dict) or part not in data:
            raise InputError(f'{type_name} has no field {field}')
        data = data[part]
    return data
