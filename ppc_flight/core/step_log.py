"""The step log of an episode: every control step is written as it is taken, so an episode is never
lost and resumes bit-identically.

``steps.jsonl`` in the log's folder is a :class:`~ppc_flight.util.io.JsonLines` file (one JSON
record a line, each appended, flushed and fsync'd before the control is applied; a line torn by a
kill is dropped on reading)::

    {"kind": "header", "format": 1, "fingerprint": {everything that determines the episode}}
    {"kind": "step", "k": 0, "y": [y_0 (ny,)], "u": [u_0 (nu,)], "plan": [u*_0 (N, nu)],
     "wall_s": 1.7, "cpu_s": 1.7, "load": 0.4, "evaluations": 5000, "work": [250],
     "row": [the problem's own numbers of the step]}
    ...                                                    one "step" record per control step k
    {"kind": "end", "status": "ok", "control_steps": K}    the episode ended (any status)

Floats are written with Python's shortest round-trip repr, so every number reads back bit for bit.

**Fingerprint.**  :meth:`StepLog.open` with a fingerprint other than the header's is a one-line
:class:`~ppc_flight.errors.PPCInputError` naming what differs (``restart=True`` discards the log).

**Resuming.**  The logged steps are :class:`~ppc_flight.core.controller.TakenStep` records that
the closed loop replays (:func:`ppc_flight.core.loop.run_closed_loop`: the plant re-run on the
logged controls, each observation checked against the logged one bit for bit, the filter replayed
on the same per-step random streams), then it plans on from the first step not logged.

**Checkpoints.**  Every ``checkpoint_every`` logged steps :meth:`StepLog.step` hands the episode so
far to ``on_checkpoint`` (e.g. to rewrite a summary with status ``"in_progress"``), so even a
SIGKILL leaves partial results beside the log.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Callable

import numpy as np

from ppc_flight.core.controller import TakenStep
from ppc_flight.errors import PPCInputError
from ppc_flight.util.io import JsonLines, atomic_file

#: name of the step log in its folder
LOG_NAME = "steps.jsonl"
#: version of the record layout (part of the header)
FORMAT = 1
#: default steps between checkpoints (:class:`StepLog`)
CHECKPOINT_EVERY = 10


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


class StepLog:
    """The step log ``folder/steps.jsonl`` of one episode (module docstring); ``what`` names the
    episode in messages (e.g. ``"flight"``); ``identity`` is added to the fingerprint that
    :meth:`open` is given (what the caller knows of the episode and the problem does not, e.g. the
    controller).

    ``on_checkpoint(so_far)`` is called every ``checkpoint_every`` steps written by :meth:`step`
    (default :data:`CHECKPOINT_EVERY`).  After :meth:`open`: ``taken`` (the logged steps,
    :class:`TakenStep`), ``rows`` (their problem rows) and ``complete`` (an end record was
    written)."""

    def __init__(self, folder: str | Path, *, what: str = "episode", identity: dict | None = None,
                 checkpoint_every: int | None = None,
                 on_checkpoint: Callable[[object], None] | None = None):
        self.path = Path(folder) / LOG_NAME
        self.what = what
        self.identity = dict(identity or {})
        self.lines = JsonLines(self.path)
        self.checkpoint_every = checkpoint_every or CHECKPOINT_EVERY
        self.on_checkpoint = on_checkpoint
        self.fingerprint: dict | None = None
        self.taken: list[TakenStep] = []
        self.rows: list[np.ndarray] = []
        self.complete = False
        self.end: dict | None = None

    def open(self, fingerprint: dict, *, restart: bool = False) -> list[TakenStep]:
        """Read the log for the episode ``fingerprint``: a new (or ``restart``: emptied) log gets
        its header; a log of another episode is a one-line PPCInputError naming what differs.
        Returns the logged steps to replay."""
        records = [] if restart else self.lines.read()
        self.taken, self.rows, self.complete, self.end = [], [], False, None
        fingerprint = {**fingerprint, **self.identity}
        self.fingerprint = fingerprint
        if not records:
            self.path.parent.mkdir(parents=True, exist_ok=True)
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
            raise PPCInputError(f"{self.path} logs another {self.what} ({shown} differ); choose "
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
                                        float(rec["wall_s"]), int(rec.get("evaluations", 0)),
                                        tuple(int(n) for n in rec.get("work", ())),
                                        float(rec.get("cpu_s", 0.0)),
                                        float(rec.get("load", 0.0))))
            self.rows.append(np.array(rec["row"], dtype=np.float64))
        return list(self.taken)

    def step(self, decision, y: np.ndarray, row: np.ndarray,
             so_far: Callable[[], object] | None = None) -> None:
        """Append the control step ``decision`` (a
        :class:`~ppc_flight.core.controller.ControlStep`: its control, plan, wall and CPU time,
        load, the planner's evaluations and work) taken after observing ``y``, with the problem's
        ``row`` (flushed to disk); every ``checkpoint_every`` steps call
        ``on_checkpoint(so_far())``."""
        k, plan = decision.k, decision.plan
        self.lines.append({"kind": "step", "k": int(k), "y": np.asarray(y, float).tolist(),
                           "u": np.asarray(decision.u, float).tolist(),
                           "plan": np.asarray(plan.u, float).tolist(),
                           "wall_s": float(decision.wall_s),
                           "cpu_s": float(getattr(decision, "cpu_s", 0.0)),
                           "load": float(getattr(decision, "load", 0.0)),
                           "evaluations": int(plan.evaluations),
                           "work": [int(n) for n in getattr(plan, "work", ())],
                           "row": np.asarray(row, float).tolist()})
        if self.on_checkpoint is not None and so_far is not None \
                and (k + 1) % self.checkpoint_every == 0:
            self.on_checkpoint(so_far())

    def finish(self, status: str, control_steps: int) -> None:
        """The end record (once)."""
        if not self.complete:
            self.end = {"kind": "end", "status": status, "control_steps": int(control_steps)}
            self.lines.append(self.end)
            self.complete = True
