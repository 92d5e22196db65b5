"""Import PyBullet without its "pybullet build time: ..." line on standard error.

The line is printed by the C extension at import; a command's error output should hold
only what the command says (bad input is one line).
"""

from __future__ import annotations

import ctypes
import os
import sys


def import_pybullet():
    """Return the ``pybullet`` module, imported with the C-level stderr silenced."""
    if "pybullet" in sys.modules:
        return sys.modules["pybullet"]
    sys.stderr.flush()
    try:
        saved = os.dup(2)
    except OSError:  # no file descriptor 2 (embedded interpreters): import as is
        import pybullet

        return pybullet
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 2)
        import pybullet

        ctypes.CDLL(None).fflush(None)  # flush C stdio while it still goes to /dev/null
    finally:
        os.dup2(saved, 2)
        os.close(saved)
        os.close(devnull)
    return pybullet
