"""Provenance of what the tool writes: versions, and strict, atomic JSON files."""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path
from typing import Any

from kinematic.provenance import versions
from kinematic.trajectory import _jsonable

__all__ = ["versions", "write_json"]


def write_json(path: str | Path, obj: Any) -> Path:
    """Write ``obj`` as strict JSON (no NaN), atomically: readers never see half a file.

    ``path = "-"`` writes to standard output.
    """
    text = json.dumps(_jsonable(obj), indent=2, allow_nan=False) + "\n"
    if str(path) == "-":
        print(text, end="")
        return Path("-")
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name, suffix=".tmp")
    with os.fdopen(fd, "w") as f:
        f.write(text)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)  # as open() would have made it, not mkstemp's 0o600
    os.replace(tmp, path)
    return path
