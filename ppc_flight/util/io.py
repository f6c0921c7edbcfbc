"""Results that survive interruptions: atomic writes and an append-only JSON-lines log.

``write_json_atomic`` writes to a temporary file in the same folder and renames it over the target,
so a reader never sees half a file.  ``JsonLines`` appends one record per line and flushes it to
disk; on reading, a torn last line (the process was killed mid-write) is dropped, so a re-run
resumes from every record that was completely written.
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path
from typing import Any


def write_json_atomic(path: str | Path, obj: Any) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name, suffix=".tmp")
    try:
        with os.fdopen(fd, "w") as fh:
            json.dump(obj, fh, indent=2, allow_nan=True)
            fh.write("\n")
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


class JsonLines:
    """An append-only file of JSON records, one per line."""

    def __init__(self, path: str | Path):
        self.path = Path(path)

    def read(self) -> list[dict]:
        """All complete records; a torn last line is ignored (and cut off before appending)."""
        if not self.path.exists():
            return []
        records, good_bytes = [], 0
        with self.path.open("rb") as fh:
            for line in fh:
                try:
                    records.append(json.loads(line))
                except json.JSONDecodeError:
                    break
                if not line.endswith(b"\n"):
                    records.pop()
                    break
                good_bytes += len(line)
        if good_bytes != self.path.stat().st_size:
            with self.path.open("r+b") as fh:
                fh.truncate(good_bytes)
        return records

    def append(self, record: dict) -> None:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        with self.path.open("a") as fh:
            fh.write(json.dumps(record) + "\n")
            fh.flush()
            os.fsync(fh.fileno())
