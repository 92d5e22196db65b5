"""Regression across speeds: recompute the golden figures and say exactly what moved.

What is bit-identical and what only holds to a tolerance (docs/regression.md):

* On one machine with one set of versions every figure comes back bit-identical, run after
  run and process after process (each engine builds a fresh world per run). So the sweep's
  rows (worker processes) are compared with the comparison computed in this test run, in
  this process, for the same cases, at :data:`TOL_SAME_RUN`.
* Across machines (another CPU, the same versions) round-off in the last bits differs, and
  a closed loop can carry it along (MuJoCo's 0.22 m/s D figure moved by 3.2e-12 m on
  another CPU, issue 19). Every comparison with the golden file is made at the golden
  tolerances below, one per engine, set 10x above the spread that the perturbation study
  ``python bench/cross_machine.py`` (bench/cross_machine.json) measured on the golden
  cases. A pair of models is held to the looser of its two models' tolerances.

The golden tolerances, per model (``kinematic``: the linear and exact models, plain
numpy/scipy):

* cross-track deviations (m): :data:`TOL_DEV`;
* peak slip angles (deg): :data:`TOL_SLIP`;
* peak lateral acceleration (m/s^2): :data:`TOL_AY`;
* run status: equal;
* limit speed and its bracket (m/s): :data:`TOL_SPEED`;
* the step-convergence figures (R, p, f_ext, GCI): recomputed from the stored deviations
  with the formulas, to 1e-15 of each (the same arithmetic on the same numbers).

A failure names the figure, its old and new value and the tolerance, and which versions
differ from the golden file's (a version mismatch, not a regression, may explain it).
Regenerate the file, when a change was intended, with the command in
``campaigns.regression.REGEN_COMMAND``.
"""

from __future__ import annotations

import functools
import json
from pathlib import Path

import pytest
from conftest import default_comparison, default_run

from campaigns.regression import (
    CONVERGENCE_SPEEDS,
    GOLDEN_SPEEDS,
    REGEN_COMMAND,
    TYRE_SPEEDS,
    golden_figures,
    golden_machine,
    golden_sweep,
    golden_tyre_case,
    golden_versions,
)
from compare.comparison import ENGINES, default_setup
from study.verification import richardson

GOLDEN = json.loads((Path(__file__).parent / "golden" / "regression.json").read_text())
#: The golden tolerances, one per model group, each at least 10x above the largest change
#: that ``python bench/cross_machine.py`` measured on the golden cases (ulp changes of the
#: start state and the time step, reordered per-step arithmetic, one-ulp nudges of the
#: engine's state each step, MuJoCo's solver stopping threshold x0.5 and x2), and above the
#: one change seen on another CPU (MuJoCo, 0.22 m/s, D: 3.2e-12 m). docs/regression.md.
#: PyBullet: measured 9.8e-15 m, 5.3e-13 deg, 1.2e-13 m/s^2, 2.7e-14 m/s; kept at the old
#: 1e-9 m, 1e-7 deg, 1e-8 m/s^2, 1e-9 m/s (1e5, 2e5, 8e4, 4e4 times above).
#: MuJoCo: measured 1.0e-7 m, 5.8e-6 deg, 9.7e-6 m/s^2 (all at 8 m/s, sliding, from the
#: solver's stopping threshold; every perturbation but the solver's stays below 1e-14 m)
#: and 0.0 m/s; so 2e-6 m, 1e-4 deg, 1e-4 m/s^2 (19x, 17x, 10x above; raised from 1e-9,
#: 1e-7, 1e-8: the measured spread, not a loosening to pass) and 1e-9 m/s (the limit is
#: the midpoint of its bracket, which no perturbation moved).
#: kinematic (linear and exact models, numpy/scipy): not perturbed; kept at 1e-9 m.
TOL_DEV = {"kinematic": 1e-9, "pybullet": 1e-9, "mujoco": 2e-6}  # m
TOL_SLIP = {"pybullet": 1e-7, "mujoco": 1e-4}  # deg
TOL_AY = {"pybullet": 1e-8, "mujoco": 1e-4}  # m/s^2
TOL_SPEED = {"pybullet": 1e-9, "mujoco": 1e-9}  # m/s
#: The same runs in one test run on one machine: bit-identical (measured difference 0.0).
TOL_SAME_RUN = 1e-12  # m


def _group(model: str) -> str:
    return model if model in ENGINES else "kinematic"


def _tol_dev(pair: str) -> float:
    """The golden deviation tolerance of pair ``a/b``: the looser of its two models'."""
    return max(TOL_DEV[_group(m)] for m in pair.split("/"))


def version_note(golden: dict | None = None) -> str:
    """Which versions (and machine) differ from the golden file's, in one sentence; empty
    if none do. A key the golden file does not record is named as missing."""
    golden = GOLDEN if golden is None else golden
    recorded = golden.get("versions", {})
    now = golden_versions()
    differ = [
        f"{k} {recorded[k]} in the golden file, {now.get(k)} here"
        for k in sorted(set(recorded) | set(now))
        if k in recorded and recorded[k] != now.get(k)
    ]
    missing = sorted(k for k in now if k not in recorded)
    parts = []
    if differ:
        parts.append("versions differ: " + "; ".join(differ))
    if missing:
        parts.append(
            "the golden file does not record the version of "
            + ", ".join(f"{k} ({now[k]} here)" for k in missing)
        )
    machine = golden.get("machine")
    if machine is not None and machine != golden_machine():
        parts.append(
            f"the golden file was written on {machine}, this is {golden_machine()} (allowed: "
            "the tolerances cover another CPU's round-off, docs/regression.md)"
        )
    if not parts:
        return ""
    return (
        " [" + "; ".join(parts) + ". A version mismatch, not a regression, may explain "
        "this failure: compare with the same versions before calling it a regression]"
    )


#: Computed once, at import: the versions do not change under a running process.
VERSION_NOTE = version_note()


def _moved(where: str, old, new, tol) -> str:
    return (
        f"{where} moved from {old!r} to {new!r} (tolerance {tol:g}){VERSION_NOTE}. If the "
        f"change was intended, regenerate with `{REGEN_COMMAND}` and say why in the commit."
    )


def _check(where: str, old, new, tol, problems: list[str]) -> None:
    if old is None or new is None:
        if old != new:
            problems.append(_moved(where, old, new, tol))
    elif abs(new - old) > tol:
        problems.append(_moved(where, old, new, tol))


@functools.cache
def comparison_figures(speed: float) -> dict:
    """The figures of :func:`campaigns.regression.golden_case` at ``speed``: those of the
    comparison (:func:`compare.comparison.compare_models` on ``default_setup(speed)``, what
    ``trailer-xval compare`` runs), in this process; the comparison is computed once per
    test session (conftest.default_comparison) and shared with the modules that check the
    same default runs."""
    return golden_figures(default_comparison(speed))


def test_golden_file_covers_the_speeds_and_records_versions():
    assert [float(v) for v in GOLDEN["speeds"]] == list(GOLDEN_SPEEDS)
    for key in ("tractor-trailer-xval", "pybullet", "numpy", "scipy"):
        assert GOLDEN["versions"][key]
    # What the generator records: every engine's version and the arithmetic under them. A
    # file written before a key was recorded (MuJoCo's, until the next regeneration) is
    # not refused, but every failure message names the key as missing.
    now = golden_versions()
    for key in (*ENGINES, "numpy", "scipy", "numpy-blas", "python"):
        assert now[key], key
    for key in now:
        if key not in GOLDEN["versions"]:
            assert f"{key} ({now[key]} here)" in VERSION_NOTE, (key, VERSION_NOTE)


def test_a_version_mismatch_is_named():
    """The message names each version that differs and each one the file lacks."""
    now = golden_versions()
    fake = {"versions": {k: v for k, v in now.items() if k != "mujoco"} | {"pybullet": "0.0"}}
    note = version_note(fake)
    assert f"pybullet 0.0 in the golden file, {now['pybullet']} here" in note
    assert f"mujoco ({now['mujoco']} here)" in note
    assert "A version mismatch, not a regression, may explain" in note
    assert version_note({"versions": now, "machine": golden_machine()}) == ""


@pytest.mark.slow
@pytest.mark.parametrize("speed", GOLDEN_SPEEDS, ids=lambda v: f"V={v:g}")
def test_regression_at_speed(speed):
    old = GOLDEN["speeds"][repr(speed)]
    new = comparison_figures(speed)
    problems: list[str] = []
    at = f"V = {speed:g} m/s:"
    for engine, status in old["status"].items():
        if new["status"][engine] != status:
            problems.append(_moved(f"{at} {engine} status", status, new["status"][engine], 0))
    for pair, points in old["pairs"].items():
        for p, figs in points.items():
            for stat in ("max", "rms"):
                _check(
                    f"{at} {pair} {p} {stat} cross-track (m)",
                    figs[stat],
                    new["pairs"][pair][p][stat],
                    _tol_dev(pair),
                    problems,
                )
    for engine, slips in old["peak_slip_deg"].items():
        for k, v in slips.items():
            new_v = new["peak_slip_deg"][engine][k]
            _check(f"{at} {engine} peak {k} slip (deg)", v, new_v, TOL_SLIP[engine], problems)
        _check(
            f"{at} {engine} peak lateral acceleration (m/s^2)",
            old["peak_ay"][engine],
            new["peak_ay"][engine],
            TOL_AY[engine],
            problems,
        )
    assert not problems, "\n".join(problems)


#: The golden limits are the default sweep's (``campaigns.regression.golden_limit``, which
#: writes them). The test runs the same search on the default grid's speeds from 3 m/s on:
#: every grid speed below passes (the golden figures at 0.22-2 m/s, which
#: test_regression_at_speed recomputes; test_the_default_sweeps_bracket_starts_above_3_m_s
#: checks that they pass), so the default sweep's bracket comes from the same runs and its
#: limits are this sweep's bit for bit (compared once, 2026-12-23). That skips the 0.22-2
#: m/s grid runs: about 87,000 of 113,000 steps per engine (26.2 -> 10.7 s of CPU).
SWEEP_FROM = 3.0  # m/s


@pytest.fixture(scope="module")
def default_sweep_result():
    return golden_sweep(from_speed=SWEEP_FROM)


def test_the_default_sweeps_bracket_starts_above_3_m_s():
    """The premise of :data:`SWEEP_FROM`: at every golden speed below it both engines run to
    the end and stay within the sweep's tolerance at A, B and D, as the default sweep's
    grid rows there would."""
    from campaigns.sweep import DEFAULT_SPEEDS, DEFAULT_TOLERANCE

    below = [v for v in DEFAULT_SPEEDS if v < SWEEP_FROM]
    assert below == [0.22, 0.5, 1.0, 2.0] and set(below) <= set(GOLDEN_SPEEDS)
    for v in below:
        figs = GOLDEN["speeds"][repr(v)]
        for engine in ENGINES:
            assert figs["status"][engine] == "ok", (v, engine)
            worst = max(figs["pairs"][f"exact/{engine}"][p]["max"] for p in "ABD")
            assert worst < DEFAULT_TOLERANCE, (v, engine, worst)


@pytest.mark.slow
def test_regression_limit_speed(default_sweep_result):
    new_limits = {e: lim.to_dict() for e, lim in default_sweep_result.limits.items()}
    problems: list[str] = []
    assert set(new_limits) == set(GOLDEN["limit"])
    for engine, old in GOLDEN["limit"].items():
        new = new_limits[engine]
        if new["status"] != old["status"]:
            problems.append(_moved(f"{engine} limit status", old["status"], new["status"], 0))
        for k in ("limit", "lower", "upper"):
            _check(f"{engine} limit speed {k} (m/s)", old[k], new[k], TOL_SPEED[engine], problems)
    assert not problems, "\n".join(problems)


@pytest.mark.slow
def test_the_sweeps_rows_are_the_comparisons_figures(default_sweep_result):
    """The sweep (through the study layer, in worker processes) and the comparison (in
    this process, this test run, the same cases) measure the same runs: their max
    deviations agree to 1e-12 m. The golden file plays no part: on another CPU both move
    together, within the golden tolerance that test_regression_at_speed checks."""
    grid = {(r.engine, r.speed): r for r in default_sweep_result.grid}
    problems = []
    for speed in (4.0, 6.0, 8.0):  # grid speeds of the sweep from SWEEP_FROM
        comp = comparison_figures(speed)
        for engine in ENGINES:
            row = grid[(engine, speed)]
            for p in "ABD":
                here = comp["pairs"][f"exact/{engine}"][p]["max"]
                if not abs(row.max_dev[p] - here) <= TOL_SAME_RUN:
                    problems.append(
                        f"V = {speed:g} m/s, {engine}, {p}: the sweep's row says "
                        f"{row.max_dev[p]!r} m, the comparison in this process {here!r} m "
                        f"(allowed {TOL_SAME_RUN:g} m: the same runs on one machine)"
                    )
    assert not problems, "\n".join(problems)


def test_golden_uncertainty_is_the_formulas_on_the_golden_deviations():
    """Each engine's figure with its uncertainty (0.22 and 4 m/s): R, verdict, p, f_ext and
    GCI per point are what the formulas give for the stored deviations at 480/960/1920."""
    conv = GOLDEN["convergence"]
    assert conv["steps"] == [480, 960, 1920]
    assert [float(v) for v in conv["speeds"]] == list(CONVERGENCE_SPEEDS)
    for v, per_engine in conv["speeds"].items():
        assert set(per_engine) == {"pybullet", "mujoco"}
        for engine, rec in per_engine.items():
            assert rec["status"] == ["ok"] * 3, (v, engine)
            for p in "ABD":
                rich = richardson(
                    conv["steps"], rec["deviation"][p], formal_order=rec["formal_order"]
                )
                where = (v, engine, p)
                assert rec["verdict"][p] == rich.verdict, where
                assert rec["ratio"][p] == pytest.approx(rich.R, rel=1e-15), where
                assert rec["extrapolated"][p] == pytest.approx(rich.extrapolated, rel=1e-15)
                assert rec["gci"][p] == pytest.approx(rich.gci, rel=1e-15), where
    # The figures docs/uncertainty.md quotes, measured with the pitch-free hitch: at 0.22 m/s
    # PyBullet converges from above (2.01 / 0.60 / 0.39 mm at A) to 0.18 +- 0.64 mm (p 2.7,
    # formal order with Fs 3; 0.10 +- 0.12 mm at D with the yaw-only hitch); MuJoCo from
    # below (1.18 / 1.27 / 1.32 mm at D) to 1.37 +- 0.06 mm (p 1.00).
    pyb, mj = conv["speeds"]["0.22"]["pybullet"], conv["speeds"]["0.22"]["mujoco"]
    assert pyb["worst_verdict"] == mj["worst_verdict"] == "monotone"
    assert pyb["worst_extrapolated"] < pyb["deviation"][pyb["worst_point"]][-1]  # from above
    assert mj["worst_extrapolated"] > mj["deviation"][mj["worst_point"]][-1]  # from below
    assert 0.0 < pyb["worst_extrapolated"] < 0.0005 and pyb["worst_gci"] < 0.0015
    assert 0.0010 < mj["worst_extrapolated"] < 0.0020 and mj["worst_gci"] < 0.0002


@pytest.mark.slow
def test_regression_convergence_runs():
    """The stored deviations come back: MuJoCo at 4 m/s at all three steps (PyBullet's
    4 m/s levels: tests/test_converge.py, the predictive check). Neither engine's 0.22 m/s
    levels are rerun: their 480 level alone is 98,000 steps (10 s of CPU for PyBullet), and
    their 240 level there is test_regression_at_speed's; PyBullet's step dependence at
    0.22 m/s is checked through its cause, the straight run's drift
    (tests/test_pybullet_engine.py).

    Each run is the convergence study's case (campaigns.converge.convergence_cases: the
    default settings at time step 1/N), run in this process once per test session
    (conftest.default_run), and measured as the sweep measures its rows."""
    from compare.runs import measure
    from study.runner import exact_reference

    runs = [("mujoco", 4.0, n) for n in (480, 960, 1920)]
    stored = GOLDEN["convergence"]
    problems: list[str] = []
    for engine, speed, steps in runs:
        traj = default_run(engine, steps, speed)
        scenario, params, driver, _, _ = default_setup(speed)
        max_dev = measure(traj, exact_reference(scenario, params, driver))["max_dev"]
        k = stored["steps"].index(steps)
        for p in "ABD":
            _check(
                f"{engine} at V = {speed:g} m/s, {steps} steps per s, {p} max (m)",
                stored["speeds"][repr(speed)][engine]["deviation"][p][k],
                max_dev[p],
                TOL_DEV[engine],
                problems,
            )
    assert not problems, "\n".join(problems)


#: The tyre contact's golden tolerances, per model: the engines' as for their own contact
#: (their largest measured change under the same perturbations, ``python
#: dev/tyre_spread.py`` at 1 m/s: PyBullet 1.7e-15 m, 1.2e-13 deg, 1.1e-14 m/s^2; MuJoCo
#: 5.5e-13 m, 2.6e-11 deg, 2.8e-12 m/s^2, so both far below these); the dynamic model's
#: Radau tolerance moved by one part in 10^6 moved its deviations by 2.6e-11 m, its slips
#: by 3.4e-13 deg and its a_y by 4.1e-13 m/s^2: 1e-9 m, 1e-9 deg, 1e-10 m/s^2 (38x, 3000x,
#: 250x above).
TOL_TYRE_DEV = {"pybullet": TOL_DEV["pybullet"], "mujoco": TOL_DEV["mujoco"], "dynamic": 1e-9}
TOL_TYRE_SLIP = {**TOL_SLIP, "dynamic": 1e-9}
TOL_TYRE_AY = {**TOL_AY, "dynamic": 1e-10}


@pytest.mark.parametrize("speed", TYRE_SPEEDS)
def test_regression_on_the_tyre(speed):
    """Every model on the default tyre preset (the engines with ``--contact tyre``, the
    dynamic model on the same brush law): the golden tyre figures come back, beside the
    engine contact's (which pin ``--contact engine``: the golden file's other figures)."""
    old = GOLDEN["tyre"]["speeds"][repr(speed)]
    assert GOLDEN["tyre"]["preset"] == "tractor-bias-mid"
    new = golden_tyre_case(speed)
    problems: list[str] = []
    at = f"V = {speed:g} m/s on the tyre:"
    for model, figs in old.items():
        if new[model]["status"] != figs["status"]:
            problems.append(_moved(f"{at} {model} status", figs["status"],
                                   new[model]["status"], 0))  # fmt: skip
        for stat in ("max", "rms"):
            for p, v in figs[stat].items():
                _check(f"{at} {model} {p} {stat} cross-track (m)", v, new[model][stat][p],
                       TOL_TYRE_DEV[model], problems)  # fmt: skip
        for k, v in figs["peak_slip_deg"].items():
            _check(f"{at} {model} peak {k} slip (deg)", v, new[model]["peak_slip_deg"][k],
                   TOL_TYRE_SLIP[model], problems)  # fmt: skip
        _check(f"{at} {model} peak lateral acceleration (m/s^2)", figs["peak_ay"],
               new[model]["peak_ay"], TOL_TYRE_AY[model], problems)  # fmt: skip
    # What the figures say (measured at 1 m/s, worst point D): dynamic 22.30 mm, PyBullet
    # 20.74 mm and MuJoCo 23.11 mm at the default step; the three within 12 % of each other.
    worst = {m: max(f["max"].values()) for m, f in old.items()}
    assert 0.015 < worst["dynamic"] < 0.03
    assert max(worst.values()) / min(worst.values()) < 1.25
    assert not problems, "\n".join(problems)
