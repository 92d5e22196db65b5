"""A reference revision's tyre contact against the worktree's, in one process:
`python bench/contacts_ab.py [--ref main] [--repeats 7]`.

The reference's run loop and adapters (``physics/{loop, tyre_contact, mujoco_engine,
mujoco_world, pybullet_engine, pybullet_world}.py`` of ``git show REF:``) are loaded as a
second package, ``physics_ref``, beside the worktree's; everything else is shared. Prints

1. whole runs of the 45 m lane change at 1 m/s, 1/240 s (world, settle, start and run,
   as ``bench/run.py`` part 7), both contacts on both engines, the two revisions
   alternated in every repeat: medians, each repeat's tyre/engine ratio, and whether
   every trajectory (channels and diagnostics) is bit-identical between them;
2. MuJoCo's tyre calls on the state after 6 m, the reference's call and the worktree's
   alternated call by call (so both see the same machine): medians of 20 rounds of 200.

The machine's load averages are printed at the start and the end. Timings only: nothing
is written (docs/performance.md, part 7, quotes a run).
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from kinematic import HODFDriver, Scenario, VehicleParams, default_gains
from physics.engine import engine_spec
from physics.rig import RigSettings, VehicleBuild
from physics.settings import PhysicsSettings
from physics.tyre_contact import TyreContact

MODULES = ("loop", "tyre_contact", "mujoco_engine", "mujoco_world", "pybullet_engine",
           "pybullet_world")  # fmt: skip
PARAMS, BUILD = VehicleParams(), VehicleBuild()
GAINS = default_gains(PARAMS)
SETTINGS = {
    "engine": PhysicsSettings(),
    "tyre": PhysicsSettings(rig=RigSettings(tyre=TyreContact.from_preset("tractor-mid"))),
}


def load_reference(ref: str, root: Path, into: Path) -> dict:
    """The reference's loop module and adapter classes, from ``git show REF:`` (imports
    of the copied modules renamed to ``physics_ref``)."""
    pkg = into / "physics_ref"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    for m in MODULES:
        text = subprocess.run(
            ["git", "-C", str(root), "show", f"{ref}:physics/{m}.py"],
            check=True, capture_output=True, text=True,
        ).stdout  # fmt: skip
        for other in MODULES:
            text = text.replace(f"physics.{other} ", f"physics_ref.{other} ")
            text = text.replace(f"physics.{other}\n", f"physics_ref.{other}\n")
            text = text.replace(f"from physics import {other}", f"from physics_ref import {other}")
        (pkg / f"{m}.py").write_text(text)
    sys.path.insert(0, str(into))
    import physics_ref.loop
    import physics_ref.mujoco_engine
    import physics_ref.pybullet_engine

    return {
        "loop": physics_ref.loop,
        "mujoco": physics_ref.mujoco_engine.MuJoCoEngine,
        "pybullet": physics_ref.pybullet_engine.PyBulletEngine,
    }


def worktree() -> dict:
    import physics.loop
    import physics.mujoco_engine
    import physics.pybullet_engine

    return {
        "loop": physics.loop,
        "mujoco": physics.mujoco_engine.MuJoCoEngine,
        "pybullet": physics.pybullet_engine.PyBulletEngine,
    }


def open_run(side: dict, engine: str, contact: str, scenario: Scenario):
    """A built engine of ``side`` (closed by the caller) after running ``scenario``, and
    the trajectory."""
    s = SETTINGS[contact]
    path = side["loop"].default_urdf_path()
    eng = side[engine](path, PARAMS, BUILD, s.rig, s.engine(engine_spec(engine).settings))
    eng.build_world()
    return eng, side["loop"].run_on(eng, scenario, HODFDriver.for_scenario(scenario, GAINS))


def differs(a, b) -> str:
    """'' if two trajectories are bit-identical, else the first channel that is not."""
    for part in ("channels", "extra"):
        for k, v in getattr(a, part).items():
            if not np.array_equal(np.asarray(v), np.asarray(getattr(b, part)[k]), equal_nan=True):
                return f"{part} {k}"
    return "" if a.status == b.status else "status"


def whole_runs(sides: dict, repeats: int) -> None:
    scenario = Scenario(speed=1.0)
    times: dict = {}
    last: dict = {}
    for r in range(repeats):
        for engine in ("mujoco", "pybullet"):
            for contact in SETTINGS:
                for name in sides if r % 2 == 0 else list(sides)[::-1]:
                    t0 = time.perf_counter()
                    eng, traj = open_run(sides[name], engine, contact, scenario)
                    times.setdefault((engine, contact, name), []).append(time.perf_counter() - t0)
                    eng.close()
                    last[(engine, contact, name)] = traj
    for engine in ("mujoco", "pybullet"):
        for name in sides:
            sps = {}
            for c in SETTINGS:
                steps = len(last[(engine, c, name)]) - 1
                sps[c] = [steps / t for t in times[(engine, c, name)]]
            per = " ".join(f"{t / e:.2f}" for e, t in zip(sps["engine"], sps["tyre"], strict=True))
            e, t = statistics.median(sps["engine"]), statistics.median(sps["tyre"])
            print(f"{engine:8s} {name:8s} engine {e:7.0f} steps/s, tyre {t:7.0f} steps/s, "
                  f"{t / e:.2f}x; each repeat {per}")  # fmt: skip
        for c in SETTINGS:
            d = differs(*(last[(engine, c, name)] for name in sides))
            print(f"  {engine} {c}: {'bit-identical' if not d else 'DIFFERS in ' + d}")


def per_call(sides: dict) -> None:
    scenario = Scenario(speed=1.0, distance=6.0)
    calls = {}
    for name, side in sides.items():
        eng, _ = open_run(side, "mujoco", "tyre", scenario)
        rig = SETTINGS["tyre"].rig
        forces = side["loop"].TyreForces(rig.tyre, rig.time_step, eng.total_mass()).forces
        sample = eng.tyre_sample()
        f = forces(sample, 1.0)
        calls[name] = {
            "tyre_sample": eng.tyre_sample,
            "TyreForces.forces": lambda forces=forces, sample=sample: forces(sample, 1.0),
            "tyre_apply": lambda eng=eng, f=f: eng.tyre_apply(f),
            "tyre_sample + _cache_loads": lambda eng=eng: (eng.tyre_sample(), eng._cache_loads()),
            "sample, forces, apply": lambda eng=eng, forces=forces: eng.tyre_apply(
                forces(eng.tyre_sample(), 1.0)
            ),
        }
    (a, ca), (b, cb) = calls.items()
    ns = time.perf_counter_ns
    for k in ca:
        fa, fb, ta, tb = ca[k], cb[k], [], []
        for _ in range(20):
            ra, rb = [], []
            for _ in range(200):
                t0 = ns()
                fa()
                t1 = ns()
                fb()
                t2 = ns()
                ra.append(t1 - t0)
                rb.append(t2 - t1)
            ta.append(statistics.median(ra))
            tb.append(statistics.median(rb))
        ma, mb = statistics.median(ta) / 1e3, statistics.median(tb) / 1e3
        print(f"{k:28s} {a} {ma:6.2f} us, {b} {mb:6.2f} us ({mb / ma:.2f}x)")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--ref", default="main", help="the reference revision (git)")
    ap.add_argument("--repeats", type=int, default=7, help="whole-run repeats (median)")
    args = ap.parse_args(argv)
    root = Path(__file__).resolve().parents[1]
    with tempfile.TemporaryDirectory(prefix="contacts_ab_") as tmp:
        sides = {args.ref: load_reference(args.ref, root, Path(tmp)), "worktree": worktree()}
        print("load average (1, 5, 15 min) at the start:", *(f"{x:.2f}" for x in os.getloadavg()))
        whole_runs(sides, args.repeats)
        per_call(sides)
        print("load average at the end:", *(f"{x:.2f}" for x in os.getloadavg()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
