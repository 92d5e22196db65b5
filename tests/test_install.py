"""`pip install .` (not -e) into a fresh virtual environment gives a working trailer-xval.

To keep this fast and offline, the fresh environment borrows the already-installed
third-party dependencies through a ``.pth`` line (pip installs the project itself with
``--no-deps``): what is tested is the project's own packaging, that the wheel carries
``kinematic``, ``physics``, ``compare`` and the URDF files, and that the console script
runs from a directory outside the checkout.
"""

from __future__ import annotations

import json
import subprocess
import sys
import sysconfig
import venv
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.slow  # builds and installs the wheel: about 8 s


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    base = tmp_path_factory.mktemp("install")
    env_dir = base / "venv"
    # No pip of its own (ensurepip alone took 7.6 s of 12.7): the test environment's pip
    # installs into it through ``--python``.
    venv.EnvBuilder(with_pip=False).create(env_dir)
    py = env_dir / "bin" / "python"
    site = subprocess.check_output(
        [str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"], text=True
    ).strip()
    # Third-party dependencies from the test environment; not the project itself. The wheel
    # is built with the test environment's setuptools (the build-system's requirement, in the
    # test extra), not in an isolated build environment of its own: 3.2 s against 7.5 s.
    Path(site, "_deps_from_test_env.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "--python",
            str(py),
            "install",
            "--no-deps",
            "--no-build-isolation",
            "-q",
            str(ROOT),
        ],
        check=True,
        cwd=base,
        capture_output=True,
    )
    script = env_dir / "bin" / "trailer-xval"
    assert script.exists()
    outside = base / "elsewhere"
    outside.mkdir()
    return py, script, outside


def test_installed_package_is_not_the_checkout(installed):
    py, _, outside = installed
    where = subprocess.check_output(
        [str(py), "-c", "import kinematic, physics, compare; print(kinematic.__file__)"],
        cwd=outside,
        text=True,
    ).strip()
    assert not where.startswith(str(ROOT)), where


@pytest.mark.parametrize("engine", ["pybullet", "mujoco"])
def test_installed_cli_runs_each_engine_with_the_shipped_urdf(installed, engine):
    _, script, outside = installed
    res = subprocess.run(
        [
            str(script),
            "simulate",
            "--model",
            engine,
            "--speed",
            "2",
            "--distance",
            "2",
            "--out",
            f"{engine}.csv",
        ],
        cwd=outside,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert res.returncode == 0, res.stderr
    meta = json.loads((outside / f"{engine}.json").read_text())
    assert meta["model"] == engine
    assert meta["status"] == "ok"


def test_installed_cli_analyze(installed):
    _, script, outside = installed
    res = subprocess.run(
        [str(script), "analyze", "--json", "-"],
        cwd=outside,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert res.returncode == 0, res.stderr
    assert json.loads(res.stdout)["stable"] is True
