"""What produced a result: versions of the project and of the numerical stack.

Read from the installed distributions' metadata, so nothing heavy (PyBullet, Rerun) is
imported to report its version.
"""

from __future__ import annotations

import platform
from importlib.metadata import PackageNotFoundError, version

__all__ = ["versions"]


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
