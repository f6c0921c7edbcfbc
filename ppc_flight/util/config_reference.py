"""The configuration reference, generated from the config dataclasses themselves.

Every field of a configuration is declared with :func:`~ppc_flight.util.validation.param`, which
records its allowed range or choices and a one-line doc; this module turns the configurations a
user writes in TOML (:data:`DOCUMENTED`) into Markdown tables, one section per table of the TOML
file, so that the reference cannot drift from the code.  :func:`undocumented` lists the fields
that lack their doc (a test keeps it empty).

>>> from ppc_flight.core.schedules import StepSchedule
>>> print(section_rows(StepSchedule, "schedule")[0])
| `schedule.hold` | int | `0` | [0, inf) | iterations at the starting rho |
"""

from __future__ import annotations

import dataclasses
import typing
from typing import Any

from ppc_flight.util.validation import _META, _range_text

#: ``(title, TOML file it configures, root dataclass path)`` of each documented configuration
DOCUMENTED = (
    ("F-16 terrain following (`ppc-flight fly --config FILE`)",
     "ppc_flight.terrain_following.config", "TFConfig"),
    ("Car up the hill (`ppc-flight carhill --config FILE`)",
     "ppc_flight.carhill.config", "CarHillConfig"),
    ("Pendulum swing-up (`ppc-flight run --problem pendulum --config FILE`)",
     "ppc_flight.pendulum.config", "PendulumConfig"),
    ("MPPI baseline (`[mppi]` overrides of a tuned file)", "ppc_flight.baselines.mppi",
     "MPPIConfig"),
    ("CEM baseline (`[cem]` overrides of a tuned file)", "ppc_flight.baselines.cem", "CEMConfig"),
    ("NMPC baseline (`[nmpc]` overrides of a tuned file)", "ppc_flight.baselines.nmpc",
     "NMPCConfig"),
    ("iLQR baseline (`[ilqr]` overrides of a tuned file)", "ppc_flight.baselines.ilqr",
     "ILQRConfig"),
)


def _root(module: str, name: str) -> type:
    import importlib

    return getattr(importlib.import_module(module), name)


def _nested(tp: Any) -> type | None:
    """The config dataclass a field of type ``tp`` holds (itself, or inside ``X | None``)."""
    if dataclasses.is_dataclass(tp):
        return tp
    for arg in typing.get_args(tp):
        if dataclasses.is_dataclass(arg):
            return arg
    return None


def _type_text(tp: Any) -> str:
    text = getattr(tp, "__name__", None) if not typing.get_args(tp) else None
    return (text or str(tp).replace("typing.", "")).replace("|", "or")


def _default_text(f: dataclasses.Field) -> str:
    if f.default is not dataclasses.MISSING:
        value = f.default
    elif f.default_factory is not dataclasses.MISSING:
        value = f.default_factory()
    else:
        return "required"
    if isinstance(value, tuple):
        value = list(value)
    return f"`{value!r}`".replace("|", "\\|")


def _allowed_text(meta: dict) -> str:
    if meta["choices"] is not None:
        return ", ".join(f"`{c!r}`" for c in meta["choices"])
    if meta["lo"] is None and meta["hi"] is None:
        return "any"
    return _range_text(meta)


def _walk(cls: type, prefix: str):
    """``(path, field, metadata)`` of every field under ``cls``; nested configs recursed."""
    hints = typing.get_type_hints(cls)
    for f in dataclasses.fields(cls):
        path = f"{prefix}.{f.name}" if prefix else f.name
        nested = _nested(hints.get(f.name))
        if nested is not None and _META not in f.metadata:
            yield from _walk(nested, path)
        else:
            yield path, f, hints.get(f.name), f.metadata.get(_META)


def section_rows(cls: type, prefix: str = "") -> list[str]:
    """The table rows of every field under ``cls`` (paths from ``prefix``)."""
    rows = []
    for path, f, tp, meta in _walk(cls, prefix):
        meta = meta or {"choices": None, "lo": None, "hi": None, "doc": ""}
        rows.append(f"| `{path}` | {_type_text(tp)} | {_default_text(f)} | "
                    f"{_allowed_text(meta)} | {meta['doc'].replace('|', chr(92) + '|')} |")
    return rows


def undocumented() -> list[str]:
    """The paths of the documented configurations' fields without a doc (should be none)."""
    missing = []
    for _, module, name in DOCUMENTED:
        for path, _, _, meta in _walk(_root(module, name), ""):
            if not (meta and meta["doc"].strip()):
                missing.append(f"{name}.{path}")
    return missing


def reference_markdown() -> str:
    """The whole configuration reference page (Markdown)."""
    lines = ["# Configuration reference", "",
             "Generated from the configuration dataclasses (`python -m "
             "ppc_flight.util.config_reference`); every field, its type, default, allowed "
             "values and meaning.  A TOML file names only the fields it changes, by these paths "
             "(`[planner.same]` then `step_size = ...`).  A value out of range is refused before "
             "anything runs, with the field, the value and the range.", ""]
    for title, module, name in DOCUMENTED:
        lines += [f"## {title}", "", f"`{module}.{name}`", "",
                  "| field | type | default | allowed | meaning |",
                  "|---|---|---|---|---|", *section_rows(_root(module, name)), ""]
    return "\n".join(lines)


if __name__ == "__main__":
    import sys

    sys.stdout.write(reference_markdown())
