"""Golden figures for the regression tests across speeds, and the command that makes them.

Regenerate (after an intended change, and say why in the commit message)::

    .venv/bin/python dev/regression.py --write tests/golden/regression.json

The file holds, for the default lane change at each of :data:`GOLDEN_SPEEDS`, the max and
RMS cross-track deviation of A, B and D for every pair of :data:`compare.comparison.PAIRS`,
and per engine the peak slip angles, the peak lateral acceleration and the run status;
each engine's limit speed in the default sweep at the default tolerance (at the default
step); each engine's step convergence at :data:`CONVERGENCE_SPEEDS` (the deviations at
480/960/1920 steps per second, R, p, f_ext and GCI per point); beside these engine-contact
figures, the tyre contact's at :data:`TYRE_SPEEDS` (:func:`golden_tyre_case`: every engine
and the dynamic model on the default tyre preset, each model's max cross-track deviation
of A, B and D from the exact model, peak slips, peak a_y and status); the settings that
produced them; the versions of everything whose arithmetic the figures rest on
(:func:`golden_versions`: the project, both engines, numpy, scipy, their BLAS, the C
library and Python); and the machine they were computed on (:func:`golden_machine`).

What is bit-identical and what the tests allow across machines: docs/regression.md.
"""

from __future__ import annotations

import contextlib
import dataclasses
import platform
from pathlib import Path
from typing import Any

from campaigns.converge import DEFAULT_STEPS, run_convergence
from campaigns.sweep import DEFAULT_SPEEDS, SweepResult, default_sweep
from compare.comparison import (
    ENGINES,
    PAIRS,
    POINTS,
    Comparison,
    compare_models,
    default_setup,
    pair_metrics,
)
from compare.metrics import peak_abs, peak_slip_deg
from compare.provenance import versions
from physics.tyre_presets import DEFAULT_PRESET

__all__ = [
    "CONVERGENCE_SPEEDS",
    "GOLDEN_SPEEDS",
    "REGEN_COMMAND",
    "TYRE_SPEEDS",
    "golden_case",
    "golden_convergence",
    "golden_document",
    "golden_figures",
    "golden_limit",
    "golden_machine",
    "golden_sweep",
    "golden_tyre_case",
    "golden_versions",
    "tyre_setup",
]

GOLDEN_SPEEDS = (0.22, 0.5, 1.0, 2.0, 4.0, 6.0, 8.0)
#: Speeds whose figures are stored with their numerical uncertainty (campaigns.converge).
CONVERGENCE_SPEEDS = (0.22, 4.0)
#: Speeds of the tyre contact's golden figures (added beside the engine contact's).
TYRE_SPEEDS = (1.0,)
REGEN_COMMAND = ".venv/bin/python dev/regression.py --write tests/golden/regression.json"


def golden_case(speed: float) -> dict[str, Any]:
    """The figures of one speed: what the golden file stores and the test recomputes."""
    return golden_figures(compare_models(*default_setup(speed)))


def golden_figures(comp: Comparison) -> dict[str, Any]:
    """The golden figures of one comparison of the default lane change (what
    :func:`golden_case` stores): per pair and point the max and RMS cross-track deviation,
    per engine the peak slip angles, peak lateral acceleration and run status."""
    rigid = {e: comp.trajectories[e] for e in ENGINES}
    return {
        "pairs": {
            f"{a}/{b}": {
                p: {
                    "max": comp.pairs[f"{a}/{b}"].cross_track[p].max,
                    "rms": comp.pairs[f"{a}/{b}"].cross_track[p].rms,
                }
                for p in POINTS
            }
            for a, b in PAIRS
        },
        "peak_slip_deg": {e: peak_slip_deg(t) for e, t in rigid.items()},
        "peak_ay": {e: peak_abs(t, "ay_B") for e, t in rigid.items()},
        "status": {e: t.status for e, t in rigid.items()},
    }


def tyre_setup(speed: float):
    """The default lane change at ``speed`` on the default tyre preset: (scenario, params,
    driver, settings with the tyre contact, build, the dynamic model's brush law with the
    rigid bodies' relaxation length), as ``trailer-xval compare`` builds them."""
    from physics.dynamic import brush_tyre, tyre_preset
    from physics.tyre_contact import TyreContact
    from physics.tyre_presets import DEFAULT_PRESET, tyre_preset_spec

    scenario, params, driver, settings, build = default_setup(speed)
    radii = tuple(build.wheel_radius(a) for a in ("front", "rear", "trailer"))
    tyre = TyreContact.from_preset(DEFAULT_PRESET, radii)
    settings = dataclasses.replace(settings, rig=dataclasses.replace(settings.rig, tyre=tyre))
    mass = build.mass_properties(params)
    law = brush_tyre(tyre_preset(DEFAULT_PRESET, params, mass), params, mass,
                     tyre_preset_spec(DEFAULT_PRESET).mu, radii)  # fmt: skip
    return scenario, params, driver, settings, build, law


def golden_tyre_case(speed: float) -> dict[str, Any]:
    """The tyre contact's figures at ``speed``: per model (each engine and ``dynamic``) the
    max and RMS cross-track deviation of A, B and D from the exact model, peak slips, peak
    lateral acceleration of B and status."""
    scenario, params, driver, settings, build, law = tyre_setup(speed)
    comp = compare_models(scenario, params, driver, settings, build, tyre=law)
    return tyre_figures(comp.trajectories)


def tyre_figures(trajectories: dict, models=(*ENGINES, "dynamic")) -> dict[str, Any]:
    """:func:`golden_tyre_case`'s figures of ``models`` among ``trajectories`` (which
    holds ``exact`` too)."""
    exact = trajectories["exact"]
    out: dict[str, Any] = {}
    for m in models:
        t = trajectories[m]
        pm = pair_metrics(exact, t)
        out[m] = {
            "max": {p: pm.cross_track[p].max for p in POINTS},
            "rms": {p: pm.cross_track[p].rms for p in POINTS},
            "peak_slip_deg": peak_slip_deg(t),
            "peak_ay": peak_abs(t, "ay_B"),
            "status": t.status,
        }
    return out


def golden_sweep(jobs: int | None = None, from_speed: float | None = None) -> SweepResult:
    """The default sweep (default speeds, tolerance and engines); with ``from_speed``, the
    same search on the default grid's speeds from ``from_speed`` on. Where every grid speed
    below ``from_speed`` passes, the default sweep's bracket comes from the speeds above,
    so both give the same limits bit for bit (each run builds a fresh world)."""
    scenario, params, driver, settings, build = default_setup(DEFAULT_SPEEDS[0])
    speeds = [v for v in DEFAULT_SPEEDS if from_speed is None or v >= from_speed]
    return default_sweep(scenario, params, driver, settings, build, jobs=jobs, speeds=speeds)


def golden_limit(jobs: int | None = None) -> dict[str, Any]:
    """Each engine's limit speed in the default sweep."""
    return {e: lim.to_dict() for e, lim in golden_sweep(jobs).limits.items()}


def golden_convergence(jobs: int | None = None) -> dict[str, Any]:
    """Each engine at :data:`CONVERGENCE_SPEEDS`, run at 480/960/1920 steps per second: the
    deviation of A, B, D at each step, and R, verdict, p, f_ext and GCI per point."""
    import os

    from study.executors import open_executor

    scenario, params, driver, settings, build = default_setup(CONVERGENCE_SPEEDS[0])
    targets = [(e, v) for e in ENGINES for v in CONVERGENCE_SPEEDS]
    workers = min(jobs or os.cpu_count() or 1, len(targets) * len(DEFAULT_STEPS))
    with open_executor(workers) as (pool, _):
        res = run_convergence(
            targets, scenario, params, driver, settings, build, DEFAULT_STEPS, executor=pool
        )

    def record(conv) -> dict[str, Any]:
        d = conv.to_dict()
        del d["wall_time"]  # timings live in bench/, not in the golden file
        return d

    return {
        "steps": list(DEFAULT_STEPS),
        "speeds": {repr(v): {e: record(res[(e, v)]) for e in ENGINES} for v in CONVERGENCE_SPEEDS},
    }


def _blas(module: Any) -> str | None:
    """Name and version of the BLAS ``module`` (numpy or scipy) was built against."""
    try:
        blas = module.show_config(mode="dicts")["Build Dependencies"]["blas"]
    except (TypeError, KeyError, AttributeError):  # an older build with no such record
        return None
    return f"{blas.get('name')} {blas.get('version')}"


def golden_versions() -> dict[str, str | None]:
    """The versions the golden figures rest on: :func:`compare.provenance.versions` (the
    project, PyBullet, MuJoCo, numpy, scipy, rerun-sdk, Python) and the libraries under
    them that do arithmetic: numpy's and scipy's BLAS and the C library (libm)."""
    import numpy
    import scipy

    libc, libc_version = platform.libc_ver()
    return versions() | {
        "numpy-blas": _blas(numpy),
        "scipy-blas": _blas(scipy),
        "libc": f"{libc} {libc_version}" if libc else None,
    }


def golden_machine() -> dict[str, str]:
    """The machine the figures were computed on: its architecture and CPU model. Not a
    version: another CPU is allowed, within the golden tolerances (docs/regression.md)."""
    cpu = platform.processor()
    with contextlib.suppress(OSError):
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    return {"arch": platform.machine(), "cpu": cpu or "unknown"}


def golden_document(jobs: int | None = None) -> dict[str, Any]:
    scenario, params, driver, settings, build = default_setup(GOLDEN_SPEEDS[0])
    return {
        "regenerate": REGEN_COMMAND,
        "scenario": {k: v for k, v in scenario.to_dict().items() if k != "speed"},
        "params": params.to_dict(),
        "gains": driver.gains.to_dict(),
        "physics_settings": settings.to_record(),
        "build": build.to_dict(),
        "metric": "cross-track deviation (compare/metrics.py), m",
        "speeds": {repr(v): golden_case(v) for v in GOLDEN_SPEEDS},
        "limit": golden_limit(jobs),
        "convergence": golden_convergence(jobs),
        "tyre": {
            "preset": DEFAULT_PRESET,
            "speeds": {repr(v): golden_tyre_case(v) for v in TYRE_SPEEDS},
        },
        "versions": golden_versions(),
        "machine": golden_machine(),
    }
