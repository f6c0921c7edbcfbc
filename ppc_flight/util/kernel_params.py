"""The numbers a problem's kernels read, derived from its validated configuration.

A kernel takes its numbers as one NamedTuple argument ``p`` and reads ``p.<field>``: numba passes
it by value, and it pickles for the process pool.  :func:`kernel_params` declares that NamedTuple
from a config dataclass (:mod:`ppc_flight.util.validation`), one field per number (a ``float``,
``int`` or ``bool`` field) of the chosen sections, under the field's own name; ``Params.of(cfg)``
fills it from a config, so the config is the one place a number is written::

    Params = kernel_params("Params", CartConfig, "model", "reward")   # module level
    p = Params.of(cfg)                                               # p.dt_s == cfg.model.dt_s

A section is the dotted path of a nested config dataclass (``"model"``, ``"reward"``); no
section takes the class's own numbers.  Two sections with a field of the same name are refused
where the type is declared (the kernel's name would be ambiguous), and so are sections that give
no number.  A float field is passed as a Python float, an int as an int (a config built in Python
with ``dt_s=1`` compiles no second specialisation).

**Declare the type once, at module level, under its name.**  numba's disk cache and the process
pool pickle the type by its module and name (the module is the caller's), and a kernel compiles
once per type: :func:`kernel_params` returns the same class for the same arguments, and
``of`` refuses a type that its module does not hold under its name (say, one made inside a
function), which the cache could not load in another process.

The pendulum's (:mod:`ppc_flight.pendulum.problem`: the numbers of ``model`` and ``reward``):

>>> from ppc_flight.pendulum.config import load_config
>>> from ppc_flight.pendulum.problem import PendulumParams
>>> PendulumParams._fields[:3], PendulumParams.of(load_config()).scale
(('dt_s', 'gravity_mps2', 'mass_kg'), 50.0)
"""

from __future__ import annotations

import collections
import dataclasses
import operator
import sys
import typing
from typing import Any

from ppc_flight.util.validation import _META

#: the field types that go to a kernel
NUMBER_TYPES = (float, int, bool)

_DECLARED: dict[tuple, type] = {}


def _numbers(cls: type, section: str) -> list[tuple[str, type, str, str]]:
    """``(name, type, dotted path, doc)`` of the number fields of the dataclass ``cls`` (the
    section ``section`` of the config)."""
    hints = typing.get_type_hints(cls)
    out = []
    for f in dataclasses.fields(cls):
        if hints[f.name] in NUMBER_TYPES:
            doc = f.metadata.get(_META, {}).get("doc", "")
            out.append((f.name, hints[f.name], f"{section}.{f.name}" if section else f.name, doc))
    return out


def _section_class(config: type, section: str) -> type:
    cls = config
    for part in filter(None, section.split(".")):
        hints = typing.get_type_hints(cls)
        if not dataclasses.is_dataclass(cls) or part not in hints:
            raise TypeError(f"{config.__name__} has no section {section!r}")
        cls = hints[part]
    if not dataclasses.is_dataclass(cls):
        raise TypeError(f"{config.__name__}.{section} is not a config dataclass")
    return cls


def kernel_params(name: str, config: type, *sections: str, module: str | None = None) -> type:
    """The NamedTuple class ``name`` of the numbers of ``config``'s ``sections`` (module
    docstring), with the classmethod ``of(cfg)``; ``module`` (default: the caller's) is where it
    must be bound under ``name``."""
    module = module or sys._getframe(1).f_globals["__name__"]
    key = (module, name, config, sections)
    if key in _DECLARED:
        return _DECLARED[key]
    fields, seen = [], {}
    for section in sections or ("",):
        for field_name, tp, path, doc in _numbers(_section_class(config, section), section):
            if field_name in seen:
                raise TypeError(f"kernel_params {name}: {seen[field_name]} and {path} would both "
                                f"be p.{field_name}; rename one or leave a section out")
            seen[field_name] = path
            fields.append((field_name, tp, path, doc))
    if not fields:
        raise TypeError(f"kernel_params {name}: {config.__name__} {sections or ''} has no number")
    cls = collections.namedtuple(name, [f[0] for f in fields], module=module)
    cls.__annotations__ = {f[0]: f[1] for f in fields}
    cls.__doc__ = (f"The kernels' numbers from {config.__name__}: "
                   + "; ".join(f"``{n}`` ({path}{': ' + doc if doc else ''})"
                               for n, _, path, doc in fields) + ".")
    getters = [(operator.attrgetter(path), tp) for _, tp, path, _ in fields]

    def of(params_type: type, cfg: Any):
        """The kernels' numbers of the config ``cfg``."""
        if getattr(sys.modules.get(params_type.__module__), name, None) is not params_type:
            raise TypeError(f"kernel_params {name}: bind it at module level of "
                            f"{params_type.__module__} as {name} = kernel_params({name!r}, ...) "
                            "(numba's disk cache and the process pool find it there)")
        return params_type(*(tp(get(cfg)) for get, tp in getters))

    cls.of = classmethod(of)
    _DECLARED[key] = cls
    return cls
