"""Benchmarks with targets: `python bench/run.py [--quick] [--json FILE]`.

Everything is measured in one run, so that ratios hold on a noisy machine; each figure is
the median over repeats. Prints a table and writes it as JSON (default
bench/results.json). Timings live here, never in the tests.

1. Per engine, the closed-loop run vs bare stepping of the same URDF for the same number
   of steps (``stepSimulation``: target <= 1.2x; ``mj_step``: <= 1.3x; 1/240 s, the driver
   at every step), the wall time of a 45 m run at 0.22 m/s (PyBullet: target < 4 s) and the
   Python memory a run keeps per step (target <= 0.5 KB); MuJoCo's closed loop against
   PyBullet's (target >= 1.5x faster); the run loop's own cost per step (driver, wheel
   targets, logs and the engine protocol's dispatch) on an engine that does nothing.
2. The linear model's closed-form response vs ``solve_ivp`` of the same system at rtol 1e-9
   for 10,000 output points (target >= 20x).
3. The default sweep (both engines) with --jobs 1 and --jobs 2: speed-up (target >= 1.8x)
   and the main job's wall time (target < 20 s with the Rerun file).
4. Rerun logging of one compare run as a share of that run's wall time, excluding the
   one-time ``import rerun`` (target < 5 %), and the import itself.
5. Physics wall time at 15, 45 and 135 m (should grow linearly) and at 1/240 and 1/1000 s.
6. The study layer's overhead per case (scheduling, pickling, transferring results) on a
   process pool, against the cases' own run times (target < 50 ms).
7. Both wheel contacts on both engines (issue 23): the closed loop's steps per second on
   the 45 m lane change at 1 m/s, 1/240 s, with the engine's own contact and with the tyre
   (``--contact tyre``, tractor-mid), interleaved; target: each engine keeps at least half
   its engine-contact steps per second with the tyre. ``--only contacts`` runs this part
   alone and replaces only its entry of the JSON file (it is self-contained: its ratio
   comes from one run).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp
from scipy.linalg import expm

from campaigns.sweep import DEFAULT_SPEEDS, run_sweep
from compare.comparison import compare_models
from compare.provenance import output_path, versions
from kinematic import HODFDriver, LinearModel, Scenario, VehicleParams, default_gains
from kinematic.linear import _recurrence, simulate_linear
from kinematic.trajectory import vehicle_state
from physics.loop import open_engine, run_loop, simulate_rigid
from physics.pybullet_engine import pb
from physics.rig import SAMPLE_FIELDS, Pose, VehicleBuild, start_state
from physics.settings import PhysicsSettings
from physics.start import place

PARAMS = VehicleParams()
GAINS = default_gains(PARAMS)


def median_time(fn, repeats: int) -> tuple[float, list[float]]:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), times


def driver_for(scenario: Scenario) -> HODFDriver:
    return HODFDriver.for_scenario(scenario, GAINS)


# -- 1. closed loop vs bare stepping ---------------------------------------------------------
#: Targets of the closed loop against bare stepping, per engine (the issues' figures).
LOOP_TARGETS = {"pybullet": 1.2, "mujoco": 1.3}


def _bare_run(engine: str, scenario: Scenario, driver, settings, steps: int) -> float:
    """World, settling and start as in a run, then ``steps`` bare engine steps (no reads,
    driver or commands); the rear wheels get their speed once. Returns the stepping time."""
    with open_engine(engine, settings=settings) as eng:
        alpha0 = driver.command(vehicle_state(0.0, 0.0, 0.0, 0.0, 0.0, PARAMS))
        start = start_state(scenario, PARAMS, eng.build, alpha0, settings.rig.start)
        place(eng, start, settings.rig.settle_time)
        spin = scenario.speed / eng.build.rear_wheel_radius
        if engine == "pybullet":
            cid = eng.cid
            idx = [eng.joints["rear_left_spin"], eng.joints["rear_right_spin"]]
            pb.setJointMotorControlArray(
                eng.body, idx, pb.VELOCITY_CONTROL, targetVelocities=[spin] * 2,
                forces=[eng.build.drive_effort] * 2, physicsClientId=cid,
            )  # fmt: skip
            t0 = time.perf_counter()
            for _ in range(steps):
                pb.stepSimulation(physicsClientId=cid)
            return time.perf_counter() - t0
        import mujoco

        m, d = eng.model, eng.data
        d.ctrl[2:4] = spin
        t0 = time.perf_counter()
        for _ in range(steps):
            mujoco.mj_step(m, d)
        return time.perf_counter() - t0


def bench_physics_overhead(repeats: int, scenario: Scenario) -> dict:
    """Per engine: the closed loop against bare stepping (interleaved repeats), the loop's
    own cost and the memory a run keeps; and MuJoCo's closed loop against PyBullet's."""
    settings = PhysicsSettings()
    driver = driver_for(scenario)
    out: dict = {}
    for engine in ("pybullet", "mujoco"):
        steps = len(simulate_rigid(scenario, PARAMS, driver, settings, engine=engine)) - 1
        loop_times, bare_times, bare_total = [], [], []
        for _ in range(repeats):  # interleaved, so that machine noise hits both alike
            t0 = time.perf_counter()
            simulate_rigid(scenario, PARAMS, driver, settings, engine=engine)
            loop_times.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            bare_times.append(_bare_run(engine, scenario, driver, settings, steps))
            bare_total.append(time.perf_counter() - t0)
        # The closed-loop run includes building the world and settling; the ratio compares
        # like with like: the whole run against the whole bare run (world, settling and
        # the same number of steps).
        loop_med, bare_med = statistics.median(loop_times), statistics.median(bare_total)
        memory = bench_memory(scenario, engine)
        target = LOOP_TARGETS[engine]
        out[engine] = {
            "steps": steps,
            "closed_loop_s": loop_med,
            "bare_run_s": bare_med,
            "bare_step_loop_only_s": statistics.median(bare_times),
            "bare_steps_per_s": steps / statistics.median(bare_times),
            "closed_loop_steps_per_s": steps / loop_med,
            "ratio": loop_med / bare_med,
            **memory,
            "target_ratio": target,
            "ok": loop_med / bare_med <= target and memory["bytes_per_step"] <= 512,
        }
    own = bench_loop_own_cost(repeats, scenario, out["pybullet"]["steps"])
    out["loop_own_us_per_step"] = own
    out["mujoco_speedup_over_pybullet"] = (
        out["pybullet"]["closed_loop_s"] / out["mujoco"]["closed_loop_s"]
    )
    out["target_mujoco_speedup"] = 1.5
    out["target_wall_s"] = 4.0
    out["target_bytes_per_step"] = 512
    out["ok"] = (
        out["pybullet"]["ok"]
        and out["mujoco"]["ok"]
        and out["mujoco_speedup_over_pybullet"] >= 1.5
        and out["pybullet"]["closed_loop_s"] < 4.0
    )
    return out


class _NullEngine:
    """An engine that does nothing: run_loop on it costs the loop's own work per step."""

    name = "null"

    def __init__(self, steps: int, speed: float, every: int) -> None:
        self.params, self.build = PARAMS, VehicleBuild()
        self._pose = Pose(1.32, 0.0, 0.0, 0.0, -0.42, 0.0, -2.02, 0.0, 0.0, 0.0, 0, 0, 1, 1)
        self._ds, self._i = speed * 1 / 240, 0
        self._sample = tuple(1000.0 if f.endswith("_load") else 0.0 for f in SAMPLE_FIELDS)

    def preset(self, start):
        pass

    def hold_still(self, duration):
        pass

    def recentre(self, start):
        pass

    def set_velocities(self, start):
        pass

    def read(self):
        self._i += 1
        return self._pose._replace(x_B=self._i * self._ds, x_A=1.32 + self._i * self._ds)

    def command(self, *targets):
        pass

    def step(self):
        pass

    def sample(self):
        return self._sample


def bench_loop_own_cost(repeats: int, scenario: Scenario, steps: int) -> float:
    """Microseconds per step of run_loop on an engine that does nothing (median)."""
    settings = PhysicsSettings()
    driver = driver_for(scenario)
    times = []
    for _ in range(repeats):
        eng = _NullEngine(steps, scenario.speed, settings.rig.diagnostics_every)
        t0 = time.perf_counter()
        out, _, _, _ = run_loop(eng, scenario, PARAMS, eng.build, driver, settings.rig)
        times.append((time.perf_counter() - t0) / len(out["t"]) * 1e6)
    return statistics.median(times)


def bench_memory(scenario: Scenario, engine: str = "pybullet") -> dict:
    """Peak Python memory of a whole run (tracemalloc), per physics step."""
    import tracemalloc

    driver = driver_for(scenario)
    tracemalloc.start()
    traj = simulate_rigid(scenario, PARAMS, driver, engine=engine)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    return {"peak_python_bytes": peak, "bytes_per_step": peak / len(traj)}


# -- 7. both contacts on both engines ----------------------------------------------------
CONTACT_TARGET = 0.5  # the tyre's steps per second over the engine contact's, at least


def bench_contacts(repeats: int) -> dict:
    """Per engine and contact: the closed loop's steps per second (whole runs: world,
    settle, start and the 45 m at 1 m/s), interleaved repeats, medians; and per engine the
    tyre's figure over the engine contact's."""
    from physics.rig import RigSettings
    from physics.tyre_contact import TyreContact

    scenario = Scenario(speed=1.0)
    driver = driver_for(scenario)
    settings = {
        "engine": PhysicsSettings(),
        "tyre": PhysicsSettings(rig=RigSettings(tyre=TyreContact.from_preset("tractor-mid"))),
    }
    out: dict = {"scenario": "lane change, 45 m at 1 m/s, 1/240 s", "target": CONTACT_TARGET}
    # The machine's 1, 5 and 15 minute load averages at the start and the end: the ratio
    # follows the load of the other processes on the same cores (docs/performance.md).
    load_start = os.getloadavg()
    for engine in ("pybullet", "mujoco"):
        times: dict[str, list[float]] = {c: [] for c in settings}
        steps = {}
        for _ in range(repeats):
            for contact, s in settings.items():
                t0 = time.perf_counter()
                traj = simulate_rigid(scenario, PARAMS, driver, s, engine=engine)
                times[contact].append(time.perf_counter() - t0)
                steps[contact] = len(traj) - 1
        row = {
            c: {
                "steps": steps[c],
                "wall_s": statistics.median(times[c]),
                "steps_per_s": steps[c] / statistics.median(times[c]),
            }
            for c in settings
        }
        row["tyre_over_engine"] = row["tyre"]["steps_per_s"] / row["engine"]["steps_per_s"]
        # each repeat's own ratio (its two runs ran one after the other), for the spread
        row["tyre_over_engine_per_repeat"] = [
            (steps["tyre"] / t) / (steps["engine"] / e)
            for e, t in zip(times["engine"], times["tyre"], strict=True)
        ]
        row["ok"] = row["tyre_over_engine"] >= CONTACT_TARGET
        out[engine] = row
    out["load_average"] = {"start": list(load_start), "end": list(os.getloadavg())}
    out["ok"] = out["pybullet"]["ok"] and out["mujoco"]["ok"]
    return out


def contact_rows(c: dict) -> list[tuple[str, str, str]]:
    rows = []
    for engine in ("pybullet", "mujoco"):
        e = c[engine]
        rows.append(
            (
                f"{engine} lane change 1 m/s, steps/s: engine / tyre contact",
                f"{e['engine']['steps_per_s']:.0f} / {e['tyre']['steps_per_s']:.0f} "
                f"({e['tyre_over_engine']:.2f}x)",
                f">= {CONTACT_TARGET}x",
            )
        )
        if "tyre_over_engine_per_repeat" in e:
            per = " ".join(f"{x:.2f}" for x in e["tyre_over_engine_per_repeat"])
            rows.append((f"  {engine} tyre / engine per repeat", per, ""))
    if "load_average" in c:
        la = c["load_average"]
        rows.append(
            (
                "load average (1, 5, 15 min): start / end",
                " ".join(f"{x:.2f}" for x in la["start"])
                + " / "
                + " ".join(f"{x:.2f}" for x in la["end"]),
                "",
            )
        )
    return rows


# -- 2. closed form vs solve_ivp --------------------------------------------------------
def bench_linear(repeats: int) -> dict:
    scenario = Scenario(sample_distance=45.0 / 10_000)
    driver = driver_for(scenario)
    model = LinearModel(PARAMS, scenario.speed)
    a_cl, b = model.closed_loop(driver)
    n = 10_000
    t = np.linspace(0.0, scenario.duration, n + 1)
    x0 = np.zeros(3)

    def closed_form():
        m = np.zeros((4, 4))
        m[:3, :3], m[:3, 3] = a_cl, b
        return _recurrence(expm(m * (t[1] - t[0])), np.array([*x0, 1.0]), n + 1)[:, :3]

    def ivp():
        sol = solve_ivp(
            lambda _t, x: a_cl @ x + b,
            (0.0, t[-1]),
            x0,
            method="DOP853",
            t_eval=t,
            rtol=1e-9,
            atol=1e-12,
        )
        return sol.y.T

    err = float(np.max(np.abs(closed_form()[:, 1] - ivp()[:, 1])))
    cf, _ = median_time(closed_form, repeats * 5)
    iv, _ = median_time(ivp, repeats * 5)
    full_cf, _ = median_time(lambda: simulate_linear(scenario, PARAMS, driver), repeats * 5)
    full_iv, _ = median_time(
        lambda: simulate_linear(scenario, PARAMS, driver, method="ivp"), repeats * 5
    )
    return {
        "output_points": n + 1,
        "closed_form_s": cf,
        "solve_ivp_s": iv,
        "ratio": iv / cf,
        "max_abs_y_B_difference_m": err,
        "simulate_linear_closed_form_s": full_cf,
        "simulate_linear_ivp_s": full_iv,
        "simulate_linear_ratio": full_iv / full_cf,
        "target_ratio": 20.0,
        "ok": iv / cf >= 20.0,
    }


# -- 3. sweep speed-up --------------------------------------------------------------------
def bench_sweep(repeats: int) -> dict:
    scenario = Scenario(speed=DEFAULT_SPEEDS[0])
    driver = driver_for(scenario)
    out = {}
    for jobs in (1, 2):
        out[jobs], _ = median_time(
            lambda jobs=jobs: run_sweep(
                DEFAULT_SPEEDS, scenario, PARAMS, driver, jobs=jobs, progress=False
            ),
            repeats,
        )
    # The main job at the default step (the step-converged job is bench/converge.py): the
    # CLI with its defaults otherwise, Rerun file included.
    with tempfile.TemporaryDirectory() as tmp:
        cli, _ = median_time(
            lambda: subprocess.run(
                [sys.executable, "-m", "cli.main", "sweep", "--single-step", "--no-progress"],
                cwd=tmp,
                check=True,
                capture_output=True,
            ),
            repeats,
        )
    return {
        "jobs1_s": out[1],
        "jobs2_s": out[2],
        "speedup": out[1] / out[2],
        "cli_default_sweep_s": cli,
        "target_speedup": 1.8,
        "target_cli_s": 20.0,
        "ok": out[1] / out[2] >= 1.8 and cli < 20.0,
    }


# -- 6. the study layer's cost per case -------------------------------------------------------
def bench_case_overhead(repeats: int, n_cases: int = 12) -> dict:
    """Scheduling, pickling and transferring results, per case: the wall time of
    ``run_cases`` on a one-worker process pool minus the cases' own run times (measured in
    the worker, world building included), over ``n_cases`` short PyBullet runs."""
    import concurrent.futures as cf

    from campaigns.sweep import measure
    from study.cases import Case
    from study.runner import run_cases

    scenario = Scenario(speed=2.0, lane_width=1.0, distance=2.0)
    driver = driver_for(scenario)
    cases = [
        Case("pybullet", dataclasses.replace(scenario, speed=2.0 + 0.01 * k), PARAMS, driver)
        for k in range(n_cases)
    ]
    overheads, runs = [], []
    for _ in range(repeats):
        with cf.ProcessPoolExecutor(1) as pool:
            run_cases(cases[:1], pool, measure=measure)  # start the worker, warm its caches
            t0 = time.perf_counter()
            results = run_cases(cases, pool, measure=measure)
            wall = time.perf_counter() - t0
        own = sum(r.wall_time for r in results)
        overheads.append((wall - own) / n_cases)
        runs.append(own / n_cases)
    per_case = statistics.median(overheads)
    return {
        "cases": n_cases,
        "overhead_per_case_s": per_case,
        "run_per_case_s": statistics.median(runs),
        "target_overhead_s": 0.05,
        "ok": per_case < 0.05,
    }


# -- 4. Rerun share -------------------------------------------------------------------------
def bench_rerun(repeats: int) -> dict:
    import_cmd = (
        "import time; t = time.perf_counter(); import rerun; print(time.perf_counter() - t)"
    )
    imports = [
        float(subprocess.check_output([sys.executable, "-c", import_cmd], text=True))
        for _ in range(repeats)
    ]
    from compare.rerun_log import log_comparison  # the one-time import, outside the timing

    scenario = Scenario()
    driver = driver_for(scenario)
    shares, logs, runs = [], [], []
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(repeats):
            t0 = time.perf_counter()
            comp = compare_models(scenario, PARAMS, driver)
            t1 = time.perf_counter()
            log_comparison(
                Path(tmp) / f"c{i}.rrd",
                comp.trajectories,
                recording_id=f"bench{i}",
                summary_markdown=comp.table(),
                deviations=comp.deviation_profiles(),  # as `trailer-xval compare` does
            )
            t2 = time.perf_counter()
            logs.append(t2 - t1)
            runs.append(t2 - t0)
            shares.append((t2 - t1) / (t2 - t0))
    share = statistics.median(shares)
    return {
        "import_rerun_s": statistics.median(imports),
        "logging_s": statistics.median(logs),
        "compare_run_s": statistics.median(runs),
        "share": share,
        "target_share": 0.05,
        "ok": share < 0.05,
    }


# -- 5. growth -----------------------------------------------------------------------------
def bench_growth(repeats: int, distances=(15.0, 45.0, 135.0)) -> dict:
    """Physics wall time against run distance and time step (repeats interleaved)."""
    cases = {f"distance_{d:g}m_s": (Scenario(distance=d), PhysicsSettings()) for d in distances}
    cases["dt_1_240_s"] = (Scenario(), PhysicsSettings.from_options(time_step=1 / 240))
    cases["dt_1_1000_s"] = (Scenario(), PhysicsSettings.from_options(time_step=1 / 1000))
    times: dict[str, list[float]] = {k: [] for k in cases}
    for _ in range(repeats):
        for name, (sc, st) in cases.items():
            t0 = time.perf_counter()
            simulate_rigid(sc, PARAMS, driver_for(sc), st)
            times[name].append(time.perf_counter() - t0)
    rows: dict = {k: statistics.median(v) for k, v in times.items()}
    # Linear growth: least-squares line through the medians, and its worst residual.
    y = np.array([rows[f"distance_{d:g}m_s"] for d in distances])
    slope, intercept = np.polyfit(np.array(distances), y, 1)
    rows["fit_seconds_per_metre"] = float(slope)
    rows["fit_intercept_s"] = float(intercept)
    rows["fit_worst_residual_fraction"] = float(
        np.max(np.abs(y - (slope * np.array(distances) + intercept)) / y)
    )
    rows["dt_cost_ratio_1000_over_240"] = rows["dt_1_1000_s"] / rows["dt_1_240_s"]
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--repeats", type=int, default=3, help="repeats per figure (median)")
    ap.add_argument("--json", default=str(Path(__file__).with_name("results.json")))
    ap.add_argument(
        "--only",
        choices=("contacts",),
        default=None,
        help="run one part alone and replace only its entry of the JSON file",
    )
    args = ap.parse_args(argv)
    r = args.repeats
    t0 = time.perf_counter()
    if args.only == "contacts":
        path = output_path(args.json)
        res = json.loads(path.read_text()) if path.exists() else {}
        res["contacts"] = bench_contacts(r) | {"versions": versions(), "repeats": r}
        path.write_text(json.dumps(res, indent=2) + "\n")
        for name, value, target in contact_rows(res["contacts"]):
            print(f"{name:<60} {value:>28}  {target}")
        return 0 if res["contacts"]["ok"] else 1
    res = {
        "machine": {
            "cpus": os.cpu_count(),
            "platform": platform.platform(),
            "processor": platform.processor() or platform.machine(),
        },
        "versions": versions(),
        "repeats": r,
        "physics_overhead": bench_physics_overhead(r, Scenario()),
        "linear_closed_form": bench_linear(r),
        "sweep": bench_sweep(r),
        "rerun": bench_rerun(r),
        "growth": bench_growth(r),
        "case_overhead": bench_case_overhead(r),
        "contacts": bench_contacts(r),
    }
    res["bench_wall_s"] = time.perf_counter() - t0
    output_path(args.json).write_text(json.dumps(res, indent=2) + "\n")
    p, lin, sw, rr, g, co = (
        res[k]
        for k in (
            "physics_overhead", "linear_closed_form", "sweep", "rerun", "growth", "case_overhead"
        )
    )  # fmt: skip
    pb_, mj = p["pybullet"], p["mujoco"]
    rows = [
        ("PyBullet 45 m @ 0.22 m/s, closed loop", f"{pb_['closed_loop_s']:.2f} s", "< 4 s"),
        (
            "  vs bare stepSimulation run",
            f"{pb_['ratio']:.2f}x ({pb_['bare_run_s']:.2f} s)",
            "<= 1.2x",
        ),
        (
            "  Python memory kept per step",
            f"{pb_['bytes_per_step']:.0f} B ({pb_['peak_python_bytes'] / 1e6:.1f} MB peak)",
            "<= 512 B",
        ),
        ("MuJoCo 45 m @ 0.22 m/s, closed loop", f"{mj['closed_loop_s']:.2f} s", "-"),
        ("  vs bare mj_step run", f"{mj['ratio']:.2f}x ({mj['bare_run_s']:.2f} s)", "<= 1.3x"),
        (
            "  steps/s: bare / closed loop",
            f"{mj['bare_steps_per_s']:.0f} / {mj['closed_loop_steps_per_s']:.0f}",
            "-",
        ),
        (
            "  Python memory kept per step",
            f"{mj['bytes_per_step']:.0f} B ({mj['peak_python_bytes'] / 1e6:.1f} MB peak)",
            "<= 512 B",
        ),
        (
            "MuJoCo's closed loop vs PyBullet's",
            f"{p['mujoco_speedup_over_pybullet']:.2f}x faster",
            ">= 1.5x",
        ),
        ("run loop's own cost (null engine)", f"{p['loop_own_us_per_step']:.1f} us/step", "-"),
        (
            "study layer: overhead per case",
            f"{co['overhead_per_case_s'] * 1e3:.1f} ms (run {co['run_per_case_s'] * 1e3:.0f} ms)",
            "< 50 ms",
        ),
        (
            "linear closed form vs solve_ivp, 10k pts",
            f"{lin['ratio']:.0f}x ({lin['closed_form_s'] * 1e3:.2f} vs "
            f"{lin['solve_ivp_s'] * 1e3:.1f} ms)",
            ">= 20x",
        ),
        ("  whole simulate_linear", f"{lin['simulate_linear_ratio']:.1f}x", "-"),
        (
            "default sweep --jobs 1 / --jobs 2",
            f"{sw['jobs1_s']:.1f} s / {sw['jobs2_s']:.1f} s = {sw['speedup']:.2f}x",
            ">= 1.8x",
        ),
        (
            "trailer-xval sweep --single-step (.rrd incl.)",
            f"{sw['cli_default_sweep_s']:.1f} s",
            "< 20 s",
        ),
        (
            "Rerun logging share of a compare run",
            f"{rr['share'] * 100:.1f} % ({rr['logging_s']:.2f} of {rr['compare_run_s']:.2f} s)",
            "< 5 %",
        ),
        ("import rerun (fresh interpreter)", f"{rr['import_rerun_s']:.2f} s", "-"),
        (
            "physics 15 / 45 / 135 m",
            " / ".join(f"{g[f'distance_{d:g}m_s']:.2f}" for d in (15, 45, 135)) + " s",
            "linear",
        ),
        (
            "  linear fit: s per metre, intercept",
            f"{g['fit_seconds_per_metre'] * 1e3:.1f} ms/m, {g['fit_intercept_s']:.2f} s "
            f"(worst residual {g['fit_worst_residual_fraction'] * 100:.1f} %)",
            "linear",
        ),
        (
            "physics dt 1/240 vs 1/1000 s",
            f"{g['dt_1_240_s']:.2f} / {g['dt_1_1000_s']:.2f} s "
            f"({g['dt_cost_ratio_1000_over_240']:.2f}x)",
            "-",
        ),
        *contact_rows(res["contacts"]),
    ]
    w = max(len(a) for a, _, _ in rows)
    print(f"{'benchmark':<{w}}  {'median':<36} target")
    for a, b, c in rows:
        print(f"{a:<{w}}  {b:<36} {c}")
    print(f"machine: {res['machine']}; repeats {r}; wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
