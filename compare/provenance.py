"""What produced a result: versions of the project and of the numerical stack."""

from __future__ import annotations

import json
import os
import platform
import tempfile
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any

from kinematic.trajectory import _jsonable

__all__ = ["versions", "write_json"]


def _version(dist: str) -> str | None:
    try:
        return version(dist)
    except PackageNotFoundError:
        return None


def versions() -> dict[str, str | None]:
    """Versions of the project, PyBullet, numpy, scipy, rerun-sdk and Python."""
    return {
        "tractor-trailer-xval": _version("tractor-trailer-xval"),
        "pybullet": _version("pybullet"),
        "numpy": _version("numpy"),
        "scipy": _version("scipy"),
        "rerun-sdk": _version("rerun-sdk"),
        "python": platform.python_version(),
    }


def write_json(path: str | Path, obj: Any) -> Path:
    """Write ``obj`` as strict JSON (no NaN), atomically: readers never see half a file.

    ``path = "-"`` writes to standard output.
    """
    text = json.dumps(_jsonable(obj), indent=2, allow_nan=False) + "\n"
    if str(path) == "-":
        print(text, end="")
        return Path("-")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name, suffix=".tmp")
    with os.fdopen(fd, "w") as f:
        f.write(text)
    os.replace(tmp, path)
    return path
