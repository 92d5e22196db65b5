"""Run cases: one in the calling process, or many on any executor.

The exact no-slip model is the reference of every other model. It is speed-invariant in s
(docs/model.md), so it is computed once per direction of travel and distinct scenario,
driver and geometry, cached in the process that needs it (a worker computes it at most once
per distinct reference, instead of receiving it with every task), and put on each case's
time axis.
"""

from __future__ import annotations

import concurrent.futures as cf
import dataclasses
import functools
import json
import time
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from kinematic.driver import Steering
from kinematic.exact import simulate_exact
from kinematic.linear import simulate_linear
from kinematic.params import Scenario, VehicleParams
from kinematic.trajectory import Trajectory
from physics.dynamic import simulate_dynamic
from study.cases import DYNAMIC_MODEL, Case, CaseResult

__all__ = ["Measure", "decimate", "exact_reference", "run_all", "run_case", "run_cases"]

T = TypeVar("T")
R = TypeVar("R")

#: ``measure(trajectory, reference) -> figures``: what a result carries of its run. The
#: reference is the exact model on the same case (None when the case *is* the exact model).
Measure = Callable[[Trajectory, Trajectory | None], dict[str, Any]]
#: Rows a decimated trajectory keeps at most.
DECIMATED_ROWS = 5000


@functools.lru_cache(maxsize=16)
def _exact_unit(scenario_json: str, params: VehicleParams, steering: Steering) -> Trajectory:
    scenario = Scenario(**json.loads(scenario_json))
    return simulate_exact(scenario, params, steering)


def exact_reference(scenario: Scenario, params: VehicleParams, steering: Steering) -> Trajectory:
    """The exact model of ``scenario`` on its own time axis, from a per-process cache.

    Computed at speed +-1 m/s (one per direction and distinct case) and rescaled,
    ``t = s / V``: the model is speed-invariant in s.
    """
    unit = dataclasses.replace(scenario, speed=scenario.direction)
    traj = _exact_unit(json.dumps(unit.to_dict(), sort_keys=True), params, steering)
    return dataclasses.replace(
        traj,
        channels={**traj.channels, "t": traj["s"] / scenario.speed},
        extra=dict(traj.extra),
        scenario=scenario.to_dict(),
    )


def decimate(traj: Trajectory, rows: int = DECIMATED_ROWS) -> Trajectory:
    """Every k-th sample (and the last), at most about ``rows`` of them: for Rerun."""
    n = len(traj)
    if n <= rows:
        return traj
    idx = np.unique(np.r_[np.arange(0, n, -(-n // rows)), n - 1])
    return dataclasses.replace(
        traj,
        channels={k: v[idx] for k, v in traj.channels.items()},
        extra={k: v[idx] for k, v in traj.extra.items()},
    )


def _simulate(case: Case) -> Trajectory:
    if case.model == "linear":
        return simulate_linear(case.scenario, case.params, case.steering)
    if case.model == "exact":
        return exact_reference(case.scenario, case.params, case.steering)
    if case.model == DYNAMIC_MODEL:
        mass = case.build.mass_properties(case.params)
        tol = {} if case.rtol is None else {"rtol": case.rtol}
        return simulate_dynamic(
            case.scenario, case.params, case.steering, mass, case.tyre,
            start=case.settings.rig.start, **tol,
        )  # fmt: skip
    from physics.loop import simulate_rigid

    return simulate_rigid(
        case.scenario, case.params, case.steering, case.settings, case.build, engine=case.model
    )


def run_case(
    case: Case, measure: Measure | None = None, trajectory_dir: str | Path | None = None
) -> CaseResult:
    """Run one case and return its summary figures; exceptions propagate.

    Parameters
    ----------
    case : Case
    measure : callable, optional
        ``measure(trajectory, reference)``, see :data:`Measure`; no figures if omitted.
    trajectory_dir : path, optional
        Where a case with ``keep == "file"`` writes its CSV (named by its key).
    """
    t0 = time.perf_counter()
    key = case.key()
    traj = _simulate(case)
    reference = (
        None
        if case.model == "exact"
        else exact_reference(case.scenario, case.params, case.steering)
    )
    figures = measure(traj, reference) if measure else {}
    kept: Any = None
    if case.keep == "file":
        if trajectory_dir is None:
            raise ValueError("keep = 'file' needs a trajectory_dir")
        kept = str(Path(trajectory_dir) / f"{key}.csv")
        traj.write_csv(kept)  # and its metadata JSON beside it
    elif case.keep == "decimated":
        kept = decimate(traj)
    elif case.keep == "full":
        kept = traj
    return CaseResult(key, case, traj.status, traj.message, figures, time.perf_counter() - t0, kept)


def _failed(case: Case, exc: BaseException, wall: float) -> CaseResult:
    return CaseResult(case.key(), case, "error", f"{type(exc).__name__}: {exc}", {}, wall)


def _run_safely(
    case: Case, measure: Measure | None, trajectory_dir: str | Path | None
) -> CaseResult:
    t0 = time.perf_counter()
    try:
        return run_case(case, measure, trajectory_dir)
    except Exception as exc:  # a failed case is a result with its status, not a crash
        return _failed(case, exc, time.perf_counter() - t0)


def run_all(
    fn: Callable[..., R],
    items: Iterable[T],
    executor: cf.Executor | None = None,
    on_result: Callable[[R], None] | None = None,
    *,
    failed: Callable[[T, BaseException], R],
    args: tuple = (),
) -> list[R]:
    """``fn(item, *args)`` for each item on ``executor`` (in this process if None), the
    results in completion order: the one loop under every multi-run command.

    A call that raised, or whose worker died, becomes ``failed(item, exc)``: a failed run
    is a result, never an exception, and the others complete. On the way out (an
    interrupt included) the calls not yet started are cancelled, so the queue is not run
    out. On an executor, ``fn``, ``args`` and the items must be picklable.
    """
    results: list[R] = []

    def deliver(result: R) -> None:
        results.append(result)
        if on_result:
            on_result(result)

    if executor is None:
        for item in items:
            try:
                result = fn(item, *args)
            except Exception as exc:  # a failed run is a result with its status, not a crash
                result = failed(item, exc)
            deliver(result)
        return results
    futures = {executor.submit(fn, item, *args): item for item in items}
    try:
        for future in cf.as_completed(futures):
            try:
                result = future.result()
            except Exception as exc:  # the worker itself failed (pickling, a crash)
                result = failed(futures[future], exc)
            deliver(result)
    finally:
        for future in futures:
            future.cancel()  # an interrupt does not run the queue out
    return results


def run_cases(
    cases: Iterable[Case],
    executor: cf.Executor | None = None,
    on_result: Callable[[CaseResult], None] | None = None,
    *,
    measure: Measure | None = None,
    trajectory_dir: str | Path | None = None,
) -> list[CaseResult]:
    """Run ``cases`` on ``executor`` (in this process if None), in completion order.

    Parameters
    ----------
    cases : iterable of Case
        Submitted in the order given (put the longest first).
    executor : concurrent.futures.Executor, optional
        Any executor: a process pool, a Dask client's executor, ... ``measure`` must then
        be picklable (a module-level function).
    on_result : callable, optional
        Called in this process with each result as it arrives.
    measure, trajectory_dir
        As for :func:`run_case`.

    Returns
    -------
    list of CaseResult
        One per case, in completion order. A case that raised, or whose worker died, is a
        result with status ``error`` and the exception in its message; the others complete.
    """
    return run_all(
        _run_safely, cases, executor, on_result,
        failed=lambda case, exc: _failed(case, exc, 0.0), args=(measure, trajectory_dir),
    )  # fmt: skip
