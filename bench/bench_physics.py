"""Cost of the closed-loop physics run against a bare ``stepSimulation`` loop of the same model.

The closed loop is :func:`physics.sim.simulate_physics` (world build, settling, start state,
loop, trajectory assembly). The bare loop builds and starts the same world with
:meth:`PhysicsSimulation.start`, sets constant motor targets and calls only
``stepSimulation`` for the same number of steps. Reported: the median over repeats of each
and of their ratio (the issue asks for < 4 s and a ratio <= 1.3 for 45 m at 0.22 m/s).

Run: ``python bench/bench_physics.py [--speed 0.22] [--distance 45] [--repeats 5]``.
"""

from __future__ import annotations

import argparse
import statistics
import time

import pybullet as pb

from kinematic import HODFDriver, Scenario, VehicleParams, default_gains
from physics.sim import PhysicsSettings, PhysicsSimulation, simulate_physics


def bare_loop(
    scenario: Scenario, driver: HODFDriver, settings: PhysicsSettings, n: int
) -> tuple[float, float]:
    """Wall and CPU time of ``n`` bare ``stepSimulation`` calls after the same start, s."""
    params = VehicleParams()
    with PhysicsSimulation(params, settings) as sim:
        sim.start(scenario, driver)
        cid, step = sim.cid, pb.stepSimulation
        t0, c0 = time.perf_counter(), time.process_time()
        for _ in range(n):
            step(cid)
        return time.perf_counter() - t0, time.process_time() - c0


def closed_loop(
    scenario: Scenario, driver: HODFDriver, settings: PhysicsSettings
) -> tuple[float, float, int, str]:
    """Wall and CPU time of one :func:`simulate_physics` run, its step count and status."""
    t0, c0 = time.perf_counter(), time.process_time()
    traj = simulate_physics(scenario, VehicleParams(), driver, settings)
    return time.perf_counter() - t0, time.process_time() - c0, len(traj) - 1, traj.status


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--speed", type=float, default=0.22, help="m/s")
    parser.add_argument("--distance", type=float, default=45.0, help="m")
    parser.add_argument("--time-step", type=float, default=1.0 / 240.0, help="s")
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args(argv)
    params = VehicleParams()
    scenario = Scenario(speed=args.speed, distance=args.distance)
    driver = HODFDriver.for_scenario(scenario, default_gains(params))
    settings = PhysicsSettings(time_step=args.time_step)
    rows = []
    for _ in range(args.repeats):
        wc, cc, n, status = closed_loop(scenario, driver, settings)
        wb, cb = bare_loop(scenario, driver, settings, n)
        rows.append((wc, wb, wc / wb, cc, cb, cc / cb))
        print(
            f"steps {n} ({status}): wall closed {wc:.3f} s, bare {wb:.3f} s, ratio {wc / wb:.3f};"
            f" CPU closed {cc:.3f} s, bare {cb:.3f} s, ratio {cc / cb:.3f}"
        )
    med = [statistics.median(col) for col in zip(*rows, strict=True)]
    print(
        f"median of {args.repeats}: wall closed {med[0]:.3f} s, bare {med[1]:.3f} s, "
        f"ratio {med[2]:.3f}; CPU closed {med[3]:.3f} s, bare {med[4]:.3f} s, ratio {med[5]:.3f}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
