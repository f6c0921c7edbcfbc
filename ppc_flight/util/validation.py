"""Frozen, validated configuration dataclasses, loadable from TOML.

Every configuration of the project is a frozen dataclass whose fields are declared with
:func:`param`, which records the allowed range (or the allowed choices) and a one-line doc.
``validate(self)`` is called from ``__post_init__`` and raises :class:`ConfigError` naming the
field, the value and the allowed range.  :func:`from_mapping` builds a config from a (nested) dict,
rejecting unknown keys, and :func:`load_toml` from a TOML file.

Example
-------
>>> from dataclasses import dataclass
>>> @dataclass(frozen=True)
... class Demo:
...     steps: int = param(10, lo=1, doc="number of steps")
...     def __post_init__(self):
...         validate(self)
>>> from_mapping(Demo, {"steps": 3}).steps
3
>>> from_mapping(Demo, {"steps": 0})
Traceback (most recent call last):
...
ppc_flight.errors.ConfigError: steps = 0 is out of range: allowed [1, inf) (number of steps)
"""

from __future__ import annotations

import dataclasses
import math
import typing
from importlib.resources.abc import Traversable
from pathlib import Path
from typing import Any, Mapping

try:  # Python >= 3.11
    import tomllib
except ModuleNotFoundError:  # pragma: no cover - exercised on 3.10 only
    import tomli as tomllib

from ppc_flight.errors import ConfigError

_META = "ppc_param"


def param(default: Any = dataclasses.MISSING, *, lo: float | None = None, hi: float | None = None,
          lo_open: bool = False, hi_open: bool = False, choices: tuple | None = None,
          doc: str = "", default_factory: Any = dataclasses.MISSING) -> Any:
    """A dataclass field with an allowed range ``[lo, hi]`` (open ends optional) or choices.

    For sequence-valued fields the range applies to every element.
    """
    meta = {_META: dict(lo=lo, hi=hi, lo_open=lo_open, hi_open=hi_open, choices=choices, doc=doc)}
    if default_factory is not dataclasses.MISSING:
        return dataclasses.field(default_factory=default_factory, metadata=meta)
    return dataclasses.field(default=default, metadata=meta)


def new_default(base: type, name: str, default: Any = dataclasses.MISSING, *,
                default_factory: Any = dataclasses.MISSING) -> Any:
    """The field ``name`` of the dataclass ``base`` with another default, keeping its range and
    doc: how a subclass sets its own defaults (``particles: int = new_default(Base, "particles",
    50)``)."""
    f = next(f for f in dataclasses.fields(base) if f.name == name)
    if default_factory is not dataclasses.MISSING:
        return dataclasses.field(default_factory=default_factory, metadata=f.metadata)
    return dataclasses.field(default=default, metadata=f.metadata)


def _range_text(m: dict) -> str:
    lo = "-inf" if m["lo"] is None else repr(m["lo"])
    hi = "inf" if m["hi"] is None else repr(m["hi"])
    left = "(" if (m["lo_open"] or m["lo"] is None) else "["
    right = ")" if (m["hi_open"] or m["hi"] is None) else "]"
    return f"{left}{lo}, {hi}{right}"


def _in_range(v: float, m: dict) -> bool:
    if not math.isfinite(v) and not (m["lo"] is None and m["hi"] is None):
        return False
    if m["lo"] is not None and (v < m["lo"] or (m["lo_open"] and v == m["lo"])):
        return False
    if m["hi"] is not None and (v > m["hi"] or (m["hi_open"] and v == m["hi"])):
        return False
    return True


def validate(obj: Any, prefix: str = "") -> None:
    """Check every :func:`param` field of the dataclass instance ``obj``; raise ConfigError."""
    for f in dataclasses.fields(obj):
        m = f.metadata.get(_META)
        value = getattr(obj, f.name)
        name = prefix + f.name
        if m is None:
            continue
        if m["choices"] is not None:
            if value not in m["choices"]:
                raise ConfigError(f"{name} = {value!r} is not allowed: choose one of "
                                  f"{', '.join(repr(c) for c in m['choices'])}"
                                  + (f" ({m['doc']})" if m["doc"] else ""))
            continue
        if m["lo"] is None and m["hi"] is None:
            continue
        values = value if isinstance(value, (tuple, list)) else (value,)
        for v in values:
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not _in_range(float(v), m):
                raise ConfigError(f"{name} = {value!r} is out of range: allowed {_range_text(m)}"
                                  + (f" ({m['doc']})" if m["doc"] else ""))


class Validated:
    """A base of the frozen config dataclasses that need no check besides their fields' ranges:
    :func:`validate` runs at construction."""

    def __post_init__(self):
        validate(self)


def _coerce(name: str, tp: Any, value: Any) -> Any:
    """Convert a TOML value to the declared field type, or raise ConfigError."""
    origin = typing.get_origin(tp)
    if dataclasses.is_dataclass(tp) and isinstance(value, Mapping):
        return from_mapping(tp, value, prefix=name + ".")
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{name} = {value!r} must be a number")
        return float(value)
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{name} = {value!r} must be an integer")
        return value
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{name} = {value!r} must be true or false")
        return value
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(f"{name} = {value!r} must be a string")
        return value
    if origin is tuple:
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"{name} = {value!r} must be a list")
        args = typing.get_args(tp)
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_coerce(f"{name}[{i}]", args[0], v) for i, v in enumerate(value))
        if len(args) != len(value):
            raise ConfigError(f"{name} = {value!r} must have {len(args)} entries")
        return tuple(_coerce(f"{name}[{i}]", a, v) for i, (a, v) in enumerate(zip(args, value)))
    if origin is typing.Union or str(origin) == "<class 'types.UnionType'>":
        if value is None and type(None) in typing.get_args(tp):
            return None
        errors = []
        for a in typing.get_args(tp):
            if a is type(None):
                continue
            try:
                return _coerce(name, a, value)
            except ConfigError as e:
                errors.append(str(e))
        raise ConfigError("; ".join(errors))
    return value


def from_mapping(cls: type, mapping: Mapping[str, Any], prefix: str = "") -> Any:
    """Build the dataclass ``cls`` from ``mapping``; unknown keys and bad values raise ConfigError.

    Nested dataclass fields accept nested mappings (TOML tables).  Missing keys take defaults.
    """
    if not isinstance(mapping, Mapping):
        raise ConfigError(f"{prefix.rstrip('.') or 'config'} must be a table, got {mapping!r}")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    unknown = sorted(set(mapping) - set(fields))
    if unknown:
        raise ConfigError(f"unknown field{'s' if len(unknown) > 1 else ''} "
                          f"{', '.join(prefix + u for u in unknown)}; allowed: "
                          f"{', '.join(prefix + f for f in fields)}")
    kwargs = {k: _coerce(prefix + k, hints[k], v) for k, v in mapping.items()}
    try:
        return cls(**kwargs)
    except ConfigError as e:
        if prefix and not str(e).startswith(prefix):
            raise ConfigError(prefix + str(e)) from None
        raise


def load_toml(cls: type, path: str | Path | Traversable) -> Any:
    """Load the dataclass ``cls`` from a TOML file (a path, or package data as a
    :class:`~importlib.resources.abc.Traversable`); a missing or malformed file is a ConfigError."""
    path = path if isinstance(path, Traversable) else Path(path)
    try:
        with path.open("rb") as fh:
            data = tomllib.load(fh)
    except FileNotFoundError:
        raise ConfigError(f"config file not found: {path}") from None
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(f"config file {path} is not valid TOML: {e}") from None
    return from_mapping(cls, data)


def to_dict(obj: Any) -> dict:
    """The config as plain nested dicts (tuples as lists), e.g. for ``summary.json``."""
    def conv(v: Any) -> Any:
        if dataclasses.is_dataclass(v):
            return {f.name: conv(getattr(v, f.name)) for f in dataclasses.fields(v)}
        if isinstance(v, tuple):
            return [conv(x) for x in v]
        return v
    return conv(obj)
