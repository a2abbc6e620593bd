"""Messages as plain data and as the YAML of `ros2 topic echo` (rosidl_runtime_py has no wheel)."""
import array
import math

import numpy as np
import yaml


def message_to_dict(msg):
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


def _float(dumper, value):
    if math.isnan(value):
        text = '.nan'
    elif math.isinf(value):
        text = '.inf' if value > 0 else '-.inf'
    else:
        text = repr(value)
    return dumper.represent_scalar('tag:yaml.org,2002:float', text)


_EchoDumper.add_representer(float, _float)


def message_to_yaml(msg):
    """The text `ros2 topic echo` prints for one message (without the '---' separator)."""
    return yaml.dump(message_to_dict(msg), Dumper=_EchoDumper, default_flow_style=False, sort_keys=False,
                     allow_unicode=True, width=10 ** 6)
