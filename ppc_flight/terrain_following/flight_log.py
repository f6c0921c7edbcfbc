"""The step log of a flight (:class:`~ppc_flight.core.step_log.StepLog`), and what identifies a
flight: every control step is written as it is flown, so a flight is never lost.

``OUT/steps.jsonl`` holds a header with the flight's fingerprint, one record per control step
(``y_k``, ``u_k``, the plan ``u*_k``, the wall time and the ``Flight.steps`` row) and an end record
(:mod:`ppc_flight.core.step_log` describes the format).

**Fingerprint.**  The header holds everything that determines the flight
(:func:`flight_fingerprint`): the configuration (less the planner's
:data:`~ppc_flight.core.config.COMPUTE_ONLY_FIELDS`, which change where the plans are computed but
not the plans), the plant configuration, the seed, SHA-256 digests of the terrain grid and of the
reference trajectory, the step-record columns and the numpy / numba / jsbsim versions; a log of
another flight is a one-line error naming what differs.

**Resuming** (:func:`ppc_flight.terrain_following.flight.fly` with a ``log``): the logged steps are
replayed by the closed loop (the plant re-flown on the logged controls, each observation checked
bit for bit, the particle filter replayed on the same per-step random streams), then it plans on
from the first step not logged.  Every ``checkpoint_every`` logged steps the flight so far goes to
``on_checkpoint`` (the ``fly`` command rewrites ``summary.json`` with status ``"in_progress"``).
"""

from __future__ import annotations

import hashlib
from dataclasses import fields
from pathlib import Path
from typing import Callable

import numpy as np

from ppc_flight.core.config import without_compute_only
from ppc_flight.core.step_log import FORMAT, LOG_NAME, StepLog
from ppc_flight.util.validation import to_dict

__all__ = ["FORMAT", "LOG_NAME", "FlightInterrupted", "FlightLog", "flight_fingerprint"]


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


class FlightLog(StepLog):
    """The step log ``folder/steps.jsonl`` of one flight; ``on_checkpoint(flight_so_far)`` every
    ``checkpoint_every`` steps (:class:`~ppc_flight.core.step_log.StepLog`)."""

    def __init__(self, folder: str | Path, *, checkpoint_every: int | None = None,
                 on_checkpoint: Callable[[object], None] | None = None):
        super().__init__(folder, what="flight", checkpoint_every=checkpoint_every,
                         on_checkpoint=on_checkpoint)
