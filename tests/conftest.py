"""Shared test settings."""

from __future__ import annotations

import functools

from hypothesis import HealthCheck, settings


def property_settings(max_examples: int):
    """Deterministic, modest property runs: CI must not depend on a random seed."""
    return settings(
        max_examples=max_examples,
        deadline=None,
        derandomize=True,
        database=None,  # no replay of examples saved by earlier runs: CI sees the same set
        suppress_health_check=[HealthCheck.too_slow],
    )


# -- runs shared by the test modules --------------------------------------------------------
# The default 0.22 m/s lane change on each engine is what several modules check (the golden
# regression, the comparison, the Rerun recording, each engine's adapter): run once per test
# session, not once per module. Every shared array is made read-only, so a test that would
# change a shared run fails at once instead of corrupting another module's input; a test
# that needs to change a run copies it first.
def _read_only(traj):
    for arr in (*traj.channels.values(), *traj.extra.values()):
        arr.setflags(write=False)
    return traj


def default_comparison(speed: float = 0.22):
    """``compare_models(*default_setup(speed))``: the default lane change at ``speed`` on
    the linear and exact models and every engine, default settings and build, as
    ``trailer-xval compare --speed V`` runs it; computed once per test session."""
    return _default_comparison(float(speed))


def default_run(engine: str, steps: int = 240, speed: float = 0.22):
    """One engine on the default lane change at ``speed``, at ``steps`` steps per second
    (:func:`campaigns.converge.settings_at` of the default settings, as the convergence
    study runs it), the whole trajectory; once per test session. At the default 240 steps
    per second it is :func:`default_comparison`'s own run."""
    return _default_run(engine, int(steps), float(speed))  # one cache key per run


@functools.cache
def _default_comparison(speed: float):
    from compare.comparison import compare_models, default_setup

    comp = compare_models(*default_setup(speed))
    for traj in comp.trajectories.values():
        _read_only(traj)
    return comp


@functools.cache
def _default_run(engine: str, steps: int, speed: float):
    from campaigns.converge import settings_at
    from compare.comparison import default_setup
    from study.cases import Case
    from study.runner import run_case

    scenario, params, driver, settings, build = default_setup(speed)
    if steps == round(1 / settings.rig.time_step):
        return default_comparison(speed).trajectories[engine]
    case = Case(engine, scenario, params, driver, settings_at(settings, steps), build, "full")
    return _read_only(run_case(case).trajectory)


# -- the workers (pytest-xdist) ---------------------------------------------------------------
#: The modules that share this file's session runs (the default 0.22 m/s comparison on every
#: model, and its engines' runs): one worker runs them all, so that no shared run is made twice.
SHARED_RUN_MODULES = frozenset({
    "test_comparison.py", "test_mujoco_engine.py", "test_pybullet_engine.py",
    "test_regression.py", "test_rerun_log.py", "test_vehicle_presets.py",
})  # fmt: skip


#: The costliest test files, costliest first (CPU seconds in the suite, from ``PYTHONPATH=bench
#: python -m pytest -p suite_cpu`` and ``python bench/suite_cpu.py``, 2026-12-23): the shared
#: runs' group about 60 s, test_scenarios_rigid 25, test_sweep 14, test_tyre_limit 13,
#: test_cornering 11, test_install 11, test_settings_spread 10, then 5-8 s each (the second
#: stop's cuts took test_tyre_limit to 9 s and test_install to 6 s; the order was kept).
#: With ``--dist loadfile`` a free worker takes the next file in collection order, so the
#: long files start first and the short ones even out the two workers' ends (longest
#: first). The other files follow in their own order; within a file the order is unchanged.
LONGEST_FIRST = (
    *sorted(SHARED_RUN_MODULES), "test_scenarios_rigid.py", "test_sweep.py",
    "test_tyre_limit.py", "test_cornering.py", "test_install.py", "test_settings_spread.py",
    "test_studies.py", "test_converge.py", "test_reverse.py", "test_executors.py",
    "test_measured.py", "test_replay.py", "test_dynamic.py", "test_cli.py",
)  # fmt: skip


def pytest_collection_modifyitems(session, config, items):
    """The files of :data:`LONGEST_FIRST` first, in its order (a stable sort)."""
    rank = {name: k for k, name in enumerate(LONGEST_FIRST)}
    items.sort(key=lambda item: rank.get(item.path.name, len(rank)))


def pytest_xdist_make_scheduler(config, log):
    """With ``--dist loadfile`` (pyproject.toml): one test file per worker, as xdist's own
    scheduling, but :data:`SHARED_RUN_MODULES` count as one file."""
    if config.getoption("dist") != "loadfile":
        return None
    from pathlib import Path

    from xdist.scheduler import LoadFileScheduling

    class SharedRunScheduling(LoadFileScheduling):
        def _split_scope(self, nodeid: str) -> str:
            path = super()._split_scope(nodeid)
            return "shared runs" if Path(path).name in SHARED_RUN_MODULES else path

    return SharedRunScheduling(config, log)
