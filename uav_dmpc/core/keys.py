"""A configuration key, declared once: on the dataclass field that holds it.

``key(...)`` is a dataclass field whose metadata is a :class:`Key`: the YAML path, the flat ROS
parameter, the default, the unit, the range, the choices and what the key is for. From the
``@section`` dataclasses of core.config the rest is derived: the YAML key check and its reading
(core.config), the flat parameters both ways and the ROS parameter declarations
(core.parameters), and the key table of docs/configuration.md (``sim --list-keys``). A new key is
one field line; its use is the only other change.

Checks between keys (d_i,det > d_o,saf, a lag model needs a lag > 0, ...) stay in code beside
build_config: they are the keys' use, not their declaration.
"""
from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Iterable, Iterator, Mapping
from typing import Any, TypeVar, dataclass_transform, overload

_T = TypeVar('_T')


class _Required:
    def __repr__(self) -> str:
        return 'REQUIRED'


REQUIRED: Any = _Required()   # no default: a configuration must give the key
DEFAULT: Any = object()       # Key.recorded: parameters recorded without the key mean its default


@dataclasses.dataclass(frozen=True)
class Key:
    path: str                     # the dotted YAML key, e.g. run.stall_timeout
    doc: str                      # what it is, and why its default where the paper gives none
    kind: str                     # float | int | bool | str | vector | interval
    default: object = REQUIRED
    unit: str = ''
    param: str = ''               # the flat ROS parameter ('' = the path's last part, '-' = input only)
    low: float | None = None      # range: value >= low (> low with low_open)
    low_open: bool = False
    high: float | None = None     # value <= high (< high with high_open)
    high_open: bool = False
    choices: tuple[str, ...] = ()   # a str key: one of these ('' = may be empty)
    length: int = 0               # a vector: how many numbers
    follows: str = ''             # unset, the default is this other key's value times ``scale``
    scale: float = 1.0
    # a flat parameter set recorded before the key existed: REQUIRED (it cannot lack it), DEFAULT
    # (it means the default) or the value it means (runs before mpc.constraints flew 'hard')
    recorded: object = REQUIRED
    array: bool = False           # a vector held as a numpy array (else a tuple)

    @property
    def name(self) -> str:
        """The flat (ROS) parameter name."""
        return self.param or self.path.rsplit('.', 1)[-1]

    @property
    def param_kind(self) -> str:
        """The ROS parameter type of core.parameters: float, int, bool, str or float[]."""
        return 'float[]' if self.kind in ('vector', 'interval') else self.kind

    def problem(self, value: object) -> str | None:
        """Why ``value`` is not a value of this key, or None."""
        if self.kind == 'bool':
            return None if isinstance(value, bool) else f'must be true or false, got {value!r}'
        if self.kind == 'str':
            if value in self.choices:
                return None
            named = [c for c in self.choices if c]
            empty = ' or empty' if '' in self.choices else ''
            return f'must be one of {", ".join(named)}{empty}, got {value!r}'
        if self.kind in ('float', 'int'):
            return _number_problem(value, self)
        return None   # vectors and intervals: core.config's reader checks their shape

    def range_text(self) -> str:
        """The range as docs and ROS parameter descriptors state it ('' = any)."""
        parts = []
        if self.low is not None:
            parts.append(f'{">" if self.low_open else ">="} {_num(self.low)}')
        if self.high is not None:
            parts.append(f'{"<" if self.high_open else "<="} {_num(self.high)}')
        if self.choices:
            parts.append(' | '.join(c or "''" for c in self.choices))
        if self.kind == 'interval':
            parts.append('[min, max], min <= max')
        elif self.kind == 'vector':
            parts.append(f'{self.length} numbers')
        return ', '.join(parts)

    def default_text(self) -> str:
        if self.follows:
            return f'{self.follows}' + ('' if self.scale == 1.0 else f' × {_num(self.scale)}')
        if self.default is None:
            return '—'
        if self.default is REQUIRED:
            return 'required'
        if isinstance(self.default, bool):
            return str(self.default).lower()
        if isinstance(self.default, str):
            return self.default or "''"
        if isinstance(self.default, tuple):
            return '[' + ', '.join(_num(x) for x in self.default) + ']'
        return _num(self.default)


def _num(x: object) -> str:
    return f'{x:g}' if isinstance(x, float) else str(x)


def _number_problem(value: object, k: Key) -> str | None:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return f'must be a number, got {value!r}'
    if not math.isfinite(value):
        return f'must be finite, got {value!r}'
    if k.kind == 'int' and float(value) != int(value):
        return f'must be a whole number, got {value!r}'
    if k.low is not None and (value <= k.low if k.low_open else value < k.low):
        return f'must be {">" if k.low_open else ">="} {k.low}, got {value!r}'
    if k.high is not None and (value >= k.high if k.high_open else value > k.high):
        return f'must be {"<" if k.high_open else "<="} {k.high}, got {value!r}'
    return None


@overload
def key(path: str, *, doc: str, kind: str = ..., unit: str = ..., param: str = ..., low: float | None = ...,
        low_open: bool = ..., high: float | None = ..., high_open: bool = ..., choices: tuple[str, ...] = ...,
        length: int = ..., follows: str = ..., scale: float = ..., recorded: object = ..., array: bool = ...,
        compare: bool = ...) -> Any: ...


@overload
def key(path: str, *, default: _T, doc: str, kind: str = ..., unit: str = ..., param: str = ...,
        low: float | None = ..., low_open: bool = ..., high: float | None = ..., high_open: bool = ...,
        choices: tuple[str, ...] = ..., length: int = ..., follows: str = ..., scale: float = ...,
        recorded: object = ..., array: bool = ..., compare: bool = ...) -> _T: ...


def key(path: str, *, default: object = REQUIRED, doc: str, kind: str = '', unit: str = '', param: str = '',
        low: float | None = None, low_open: bool = False, high: float | None = None, high_open: bool = False,
        choices: tuple[str, ...] = (), length: int = 0, follows: str = '', scale: float = 1.0,
        recorded: object = REQUIRED, array: bool = False, compare: bool = True) -> Any:
    """A dataclass field that is the configuration key ``path`` (see the module's docstring)."""
    if not kind:
        kind = {bool: 'bool', int: 'int', float: 'float', str: 'str'}.get(type(default), '')
        if isinstance(default, tuple):
            kind, length = 'vector', length or len(default)
        if not kind:
            raise TypeError(f'{path}: give kind= for a key without a default')
    meta = Key(path=path, doc=doc, kind=kind, default=default, unit=unit, param=param, low=low, low_open=low_open,
               high=high, high_open=high_open, choices=choices, length=length, follows=follows, scale=scale,
               recorded=recorded, array=array)
    if default is REQUIRED:
        return dataclasses.field(compare=compare, metadata={'key': meta})
    return dataclasses.field(default=default, compare=compare, metadata={'key': meta})


@dataclass_transform(field_specifiers=(dataclasses.field, key))
def section(cls: type[_T]) -> type[_T]:
    """A frozen dataclass some of whose fields are configuration keys."""
    setattr(cls, '__config_section__', True)   # noqa: B010 - nested sections are found by this mark
    return dataclasses.dataclass(frozen=True)(cls)


def keyed_fields(cls: type) -> Iterator[tuple[dataclasses.Field[Any], Key | None, type | None]]:
    """(field, its Key or None, the section class of a nested section or None) of a section class."""
    hints = _hints(cls)
    for f in dataclasses.fields(cls):
        meta = f.metadata.get('key')
        nested = hints.get(f.name)
        yield f, meta, nested if isinstance(nested, type) and getattr(nested, '__config_section__', False) else None


def all_keys(cls: type) -> list[Key]:
    """Every Key of a section class and of its nested sections, in declaration order."""
    out: list[Key] = []
    for _, meta, nested in keyed_fields(cls):
        if meta is not None:
            out.append(meta)
        elif nested is not None:
            out.extend(all_keys(nested))
    return out


def keyed_values(obj: object) -> Iterator[tuple[Key, object]]:
    """(Key, value) of every key an instance of a section (and its nested sections) holds."""
    for f, meta, nested in keyed_fields(type(obj)):
        value = getattr(obj, f.name)
        if meta is not None:
            yield meta, value
        elif nested is not None:
            yield from keyed_values(value)


_HINTS: dict[type, dict[str, object]] = {}


def _hints(cls: type) -> dict[str, object]:
    if cls not in _HINTS:
        import typing
        _HINTS[cls] = typing.get_type_hints(cls)
    return _HINTS[cls]


def build_section(cls: type[_T], value_of: Callable[[Key, object], object],
                  **given: Callable[[Mapping[str, object]], object]) -> _T:
    """An instance of section ``cls``, built in field order (errors come in the declarations' order).

    Each key's value is ``value_of(key, default)``, a nested section is built likewise, and the
    other fields are ``given[name](the fields built so far)``.
    """
    kwargs: dict[str, object] = {}
    for f, meta, nested in keyed_fields(cls):
        if f.name in given:
            kwargs[f.name] = given[f.name](kwargs)
        elif meta is not None:
            kwargs[f.name] = value_of(meta, meta.default)
        elif nested is not None:
            kwargs[f.name] = build_section(nested, value_of)
    return cls(**kwargs)


def markdown_table(keys: Iterable[Key]) -> str:
    """The keys as the Markdown table of docs/configuration.md."""
    rows = ['| key | type | default | unit | range | ROS parameter | what it is |',
            '|---|---|---|---|---|---|---|']
    for k in keys:
        param = '—' if k.param == '-' else ', '.join(f'`{p.strip()}`' for p in k.name.split(','))
        cells = (f'`{k.path}`', k.kind, k.default_text(), k.unit, k.range_text(), param, k.doc)
        rows.append('| ' + ' | '.join(c.replace('|', '\\|') for c in cells) + ' |')
    return '\n'.join(rows) + '\n'
