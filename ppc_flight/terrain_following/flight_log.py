"""The step log of a flight: every control step is written as it is flown, so a flight is never lost.

``OUT/steps.jsonl`` is a :class:`~ppc_flight.util.io.JsonLines` file (one JSON record a line,
each appended, flushed and fsync'd before the control is applied; a line torn by a kill is dropped
on reading)::

    {"kind": "header", "format": 1, "fingerprint": {config, plant, seed, terrain, reference, ...}}
    {"kind": "step", "k": 0, "y": [y_0 (NX_TF,)], "u": [u_0 (4,)], "plan": [u*_0 (N, 4)],
     "wall_s": 1.7, "row": [the Flight.steps row (STEP_COLUMNS)]}
    ...                                                    one "step" record per control step k
    {"kind": "end", "status": "ok", "control_steps": K}    the flight ended (any status)

Floats are written with Python's shortest round-trip repr, so every number reads back bit for bit.

**Fingerprint.**  The header holds everything that determines the flight
(:func:`flight_fingerprint`): the configuration (less the planner's
:data:`~ppc_flight.core.config.COMPUTE_ONLY_FIELDS`, which change where the plans are computed but
not the plans), the plant configuration, the seed, SHA-256 digests of the terrain grid and of the
reference trajectory, the step-record columns and the numpy / numba / jsbsim versions.  :meth:`FlightLog.open` with another fingerprint is a one-line
:class:`~ppc_flight.errors.PPCInputError` naming what differs (``restart=True`` discards the log).

**Resuming** (:func:`ppc_flight.terrain_following.flight.fly` with a ``log``): the logged steps
become :class:`~ppc_flight.core.controller.TakenStep` records that the closed loop replays
(:func:`ppc_flight.core.loop.run_closed_loop`: the plant re-flown on the logged controls, each
observation checked against the logged one bit for bit, the particle filter replayed on the same
per-step random streams), then it plans on from the first step not logged.

**Checkpoints.**  Every ``checkpoint_every`` logged steps :meth:`FlightLog.step` hands the flight so
far to ``on_checkpoint`` (the ``fly`` command rewrites ``summary.json`` atomically with status
``"in_progress"``), so even a SIGKILL leaves partial figures beside the log.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import fields
from pathlib import Path
from typing import Callable

import numpy as np

from ppc_flight.core.config import without_compute_only
from ppc_flight.core.controller import TakenStep
from ppc_flight.errors import PPCInputError
from ppc_flight.util.io import JsonLines, atomic_file
from ppc_flight.util.validation import to_dict

#: name of the step log in the output folder
LOG_NAME = "steps.jsonl"
#: version of the record layout (part of the fingerprint)
FORMAT = 1
#: default steps between checkpoints (:class:`FlightLog`)
CHECKPOINT_EVERY = 10


class FlightInterrupted(KeyboardInterrupt):
    """Ctrl-C during a flight; ``flight`` is the :class:`~ppc_flight.terrain_following.flight.Flight`
    flown so far (status ``"interrupted"``), every completed step of which is in the log."""

    def __init__(self, flight):
        super().__init__("flight interrupted")
        self.flight = flight


def _digest(*arrays) -> str:
    h = hashlib.sha256()
    for a in arrays:
        a = np.ascontiguousarray(a)
        h.update(f"{a.dtype.str}{a.shape}".encode())
        h.update(a.tobytes())
    return h.hexdigest()


def terrain_digest(terrain) -> str:
    """SHA-256 of the terrain grid, its placement and its CRS (not of where it was read from)."""
    geometry = np.array([terrain.x0_m, terrain.y0_m, terrain.dx_m, terrain.dy_m])
    return _digest(terrain.elevation, geometry, np.frombuffer(str(terrain.crs).encode(), np.uint8))


def reference_digest(reference) -> str:
    """SHA-256 of every field of the reference trajectory."""
    parts = []
    for f in fields(reference):
        value = getattr(reference, f.name)
        parts.append(np.asarray(value) if isinstance(value, np.ndarray)
                     else np.frombuffer(repr(value).encode(), np.uint8))
    return _digest(*parts)


def flight_fingerprint(config, terrain, reference, plant_config, seed: int,
                       step_columns: tuple[str, ...]) -> dict:
    """What determines a flight, as a JSON-ready dict (see the module docstring)."""
    import jsbsim
    import numba

    return {"format": FORMAT, "config": without_compute_only(to_dict(config)),
            "plant": to_dict(plant_config),
            "seed": int(seed), "terrain": terrain_digest(terrain),
            "reference": reference_digest(reference), "step_columns": list(step_columns),
            "software": {"numpy": np.__version__, "numba": numba.__version__,
                         "jsbsim": jsbsim.__version__}}


def _flatten(obj, prefix: str = "") -> dict[str, str]:
    """``{dotted.path: JSON text}`` of the leaves of nested dicts (NaN compares equal to NaN)."""
    if isinstance(obj, dict):
        out = {}
        for key, value in obj.items():
            out.update(_flatten(value, f"{prefix}.{key}" if prefix else str(key)))
        return out
    return {prefix: json.dumps(obj)}


def differences(logged: dict, now: dict) -> list[str]:
    """The dotted names of the fingerprint entries that differ, in order."""
    a, b = _flatten(logged), _flatten(now)
    return [key for key in list(b) + [k for k in a if k not in b] if a.get(key) != b.get(key)]


class FlightLog:
    """The step log ``folder/steps.jsonl`` of one flight (module docstring).

    ``on_checkpoint(flight_so_far)`` is called every ``checkpoint_every`` steps written by
    :meth:`step` (default :data:`CHECKPOINT_EVERY`).  After :meth:`open`: ``taken`` (the logged steps, :class:`TakenStep`), ``rows``
    (their ``Flight.steps`` rows) and ``complete`` (an end record was written)."""

    def __init__(self, folder: str | Path, *, checkpoint_every: int | None = None,
                 on_checkpoint: Callable[[object], None] | None = None):
        self.path = Path(folder) / LOG_NAME
        self.lines = JsonLines(self.path)
        self.checkpoint_every = checkpoint_every or CHECKPOINT_EVERY
        self.on_checkpoint = on_checkpoint
        self.fingerprint: dict | None = None
        self.taken: list[TakenStep] = []
        self.rows: list[np.ndarray] = []
        self.complete = False
        self.end: dict | None = None

    def open(self, fingerprint: dict, *, restart: bool = False) -> list[TakenStep]:
        """Read the log for the flight ``fingerprint``: a new (or ``restart``: emptied) log gets
        its header; a log of another flight is a one-line PPCInputError naming what differs.
        Returns the logged steps to replay."""
        records = [] if restart else self.lines.read()
        self.taken, self.rows, self.complete, self.end = [], [], False, None
        self.fingerprint = fingerprint
        if not records:
            with atomic_file(self.path) as fh:
                fh.write(json.dumps({"kind": "header", "format": FORMAT,
                                     "fingerprint": fingerprint}) + "\n")
            return []
        header = records[0]
        if header.get("kind") != "header" or "fingerprint" not in header:
            raise PPCInputError(f"{self.path} has no header record; remove it or use --restart")
        diff = differences(header["fingerprint"], fingerprint)
        if diff:
            shown = ", ".join(diff[:4]) + (f" and {len(diff) - 4} more" if len(diff) > 4 else "")
            raise PPCInputError(f"{self.path} logs another flight ({shown} differ); choose "
                                "another --out, or --restart to discard that log")
        for number, rec in enumerate(records[1:], start=2):
            if rec.get("kind") == "end":
                self.complete, self.end = True, rec
                continue
            if rec.get("kind") != "step" or rec.get("k") != len(self.taken) or self.complete:
                raise PPCInputError(f"{self.path} line {number} is not step {len(self.taken)}; "
                                    "remove the file or use --restart")
            self.taken.append(TakenStep(np.array(rec["y"], dtype=np.float64),
                                        np.array(rec["u"], dtype=np.float64),
                                        np.array(rec["plan"], dtype=np.float64),
                                        float(rec["wall_s"])))
            self.rows.append(np.array(rec["row"], dtype=np.float64))
        return list(self.taken)

    def step(self, k: int, y: np.ndarray, u: np.ndarray, plan: np.ndarray, wall_s: float,
             row: np.ndarray, flight_so_far: Callable[[], object]) -> None:
        """Append control step ``k`` (flushed to disk); every ``checkpoint_every`` steps call
        ``on_checkpoint(flight_so_far())``."""
        self.lines.append({"kind": "step", "k": int(k), "y": np.asarray(y, float).tolist(),
                           "u": np.asarray(u, float).tolist(),
                           "plan": np.asarray(plan, float).tolist(), "wall_s": float(wall_s),
                           "row": np.asarray(row, float).tolist()})
        if self.on_checkpoint is not None and (k + 1) % self.checkpoint_every == 0:
            self.on_checkpoint(flight_so_far())

    def finish(self, status: str, control_steps: int) -> None:
        """The end record (once)."""
        if not self.complete:
            self.end = {"kind": "end", "status": status, "control_steps": int(control_steps)}
            self.lines.append(self.end)
            self.complete = True
