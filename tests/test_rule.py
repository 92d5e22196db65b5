"""The limit as a rule (campaigns/rule.py, trailer-xval rule): the scaled manoeuvre, the
driver's length, the leave-one-out fit, one small search through the journal and its
resume, and bad input."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import pytest

from campaigns.rule import (
    GRAVITY,
    LapMeasure,
    RuleLimit,
    RuleSpec,
    ScaledManoeuvre,
    driver_length,
    fit_rule,
    load_rule_spec,
    run_rule,
    search_inputs,
    vehicle_length,
)
from cli.main import main
from kinematic.driver import default_gains
from kinematic.errors import InputError
from physics.vehicle_presets import vehicle_preset
from study.runner import run_case


def test_the_scaled_manoeuvre_is_the_default_on_table3_and_scales_with_the_length():
    s = ScaledManoeuvre.reference()
    t3 = search_inputs("table3", "tractor-bias-mid", "lane-change", s)
    assert t3.scenario.lane_width == pytest.approx(6.0, rel=1e-12)
    assert t3.scenario.distance == pytest.approx(45.0, rel=1e-12)
    assert t3.tolerance == pytest.approx(0.05, rel=1e-12)
    assert dataclasses.astuple(t3.steering.gains) == pytest.approx(
        dataclasses.astuple(default_gains(t3.params)), rel=1e-12
    )
    kraz = search_inputs("chrono-kraz-semitrailer", "truck80-tmeasy", "steady-turn", s)
    f = vehicle_length(kraz.params) / vehicle_length(t3.params)  # 12.23 / 3.34
    assert f == pytest.approx((4.78 - 0.14 + 7.59) / (1.32 + 0.42 + 1.60))
    assert kraz.tolerance == pytest.approx(0.05 * f)
    assert isinstance(kraz.measure, LapMeasure)
    assert kraz.measure.start == pytest.approx(60.0 * f)
    assert kraz.scenario.path.pieces[0].radius == pytest.approx(10.0 * f)


def test_the_drivers_length_is_three_over_the_pole_minus_l2():
    # Table 2 with a triple pole p: K1 / K2 = 3 / |p| - l2 (closed form).
    chrono = ("chrono-sedan-trailer", "chrono-kraz-semitrailer", "chrono-gator-trailer")
    for name in ("table3", *chrono):
        s = search_inputs(name, "tractor-bias-mid", "lane-change")
        pole = ScaledManoeuvre.reference().pole / vehicle_length(s.params)
        assert driver_length(s.steering.gains) == pytest.approx(
            3.0 / abs(pole) - s.params.l2, rel=1e-9
        )


def _limit(vehicle, tyre, speed, kappa=0.1, k=5.0, tol=0.05, driver=10.0):
    return RuleLimit(
        vehicle, tyre, "lane-change", "found", speed, speed - 0.01, speed + 0.01, k, 0.7,
        3.0, 2.0, tol, kappa, None, None, driver,
    )  # fmt: skip


def test_leave_one_out_predicts_the_left_out_limit_from_the_others_constant():
    # Two vehicles whose Pi differ by a factor 4: leaving one out predicts it from the
    # other's Pi*, so its speed is off by sqrt(4) (closed form: V ~ sqrt(Pi*)).
    a = _limit("a", "t", 2.0)
    b = dataclasses.replace(_limit("b", "t", 2.0), kappa_peak=0.4)  # Pi x4 at the same V
    assert b.pi / a.pi == pytest.approx(4.0)
    (fit,) = fit_rule([a, b])
    errors = {lo.vehicle: lo.errors[0][3] for lo in fit.left_out}
    assert errors["a"] == pytest.approx(1.0)  # predicted 2x too fast
    assert errors["b"] == pytest.approx(-0.5)
    assert fit.pi_star == pytest.approx(math.sqrt(a.pi * b.pi))
    assert a.pi == pytest.approx(4.0 * 0.1 * 10.0 / (5.0 * GRAVITY * 0.05))
    # The same Pi on both: no error, whatever k and T.
    c = dataclasses.replace(_limit("c", "t", 3.0, k=10.0), tolerance=0.05 * 9 / 8)
    (fit,) = fit_rule([a, c])
    assert c.pi == pytest.approx(a.pi)
    assert max(lo.worst for lo in fit.left_out) == pytest.approx(0.0, abs=1e-12)
    with pytest.raises(InputError, match="length = 'x' is not allowed"):
        fit_rule([a, b], "x")


def test_the_deviation_at_the_measured_limit_is_the_tolerance():
    # The study's table3 lane change on tractor-bias-mid: its limit 1.471 m/s (measured by
    # trailer-xval rule studies/rule.toml; docs/rule.md), where the worst deviation is T.
    s = search_inputs("table3", "tractor-bias-mid", "lane-change")
    sc = dataclasses.replace(s.scenario, speed=1.471)
    from study.cases import Case

    r = run_case(Case("dynamic", sc, s.params, s.steering, build=s.build, tyre=s.tyre), s.measure)
    worst = max(r.figures["max_dev"].values())
    assert worst == pytest.approx(0.05, abs=5e-5)  # measured 0.049983 m (1.7e-5 below T)
    # The plan's peak a_y of B, V^2 max|kappa_B|: measured 0.328885 m/s^2 (the dynamic
    # run's own peak at the limit, interpolated by the sweep, was 0.316 m/s^2). The exact
    # model is deterministic: a tolerance of a few ulps' worth of its sampling.
    assert s.kappa_peak() * 1.471**2 == pytest.approx(0.328885, rel=1e-5)


def test_a_search_runs_through_the_journal_and_resumes(tmp_path, capsys, monkeypatch):
    spec = RuleSpec(("table3",), ("tractor-bias-mid",), ("lane-change",), speeds=(1.45, 1.49))
    first = run_rule(spec, tmp_path, jobs=1)
    (lim,) = first.limits
    assert lim.status == "found"
    # measured 1.47109 m/s (the study, refined to 0.05 m/s from its own grid: 1.47121)
    assert lim.speed == pytest.approx(1.4711, abs=3e-4)
    assert (first.ran, first.skipped) == (2, 0)  # the grid's two: the bracket is 0.04 m/s
    again = run_rule(spec, tmp_path, jobs=1)
    assert (again.ran, again.skipped) == (0, 2)
    assert again.limits == first.limits
    lines = (tmp_path / "journal.jsonl").read_text().splitlines()
    assert len(lines) == 2 and all(json.loads(x)["status"] == "ok" for x in lines)
    # The command on the same study file resumes too; without matplotlib it says so.
    import compare.plot

    def no_matplotlib():
        raise InputError("--plot needs matplotlib: pip install 'tractor-trailer-xval[plot]'")

    monkeypatch.setattr(compare.plot, "pyplot", no_matplotlib)
    study = tmp_path / "one.toml"
    study.write_text(
        "[rule]\nvehicles = ['table3']\ntyres = ['tractor-bias-mid']\n"
        "manoeuvres = ['lane-change']\nspeeds = [1.45, 1.49]\n"
    )
    assert main(["rule", str(study), "--out-dir", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "0 cases ran, 2 from the journal" in out
    assert "no plot: --plot needs matplotlib" in out
    assert json.loads((tmp_path / "rule.json").read_text())["limits"][0]["speed"] == lim.speed


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("[rule]\nvehicles = ['commonroad-semitrailer']\ntyres = ['road-radial-mid']\n",
         "vehicles[0] = 'commonroad-semitrailer' is not allowed"),
        ("[rule]\nvehicles = ['table3']\ntyres = ['nope']\n", "tyres[0] = 'nope' is not allowed"),
        ("[rule]\nvehicles = ['table3']\ntyres = ['road-radial-mid']\nspeeds = [2.0, 1.0]\n",
         "speeds = [2.0, 1.0] is not allowed"),
        ("[rule]\nvehicles = ['table3']\ntyres = ['road-radial-mid']\nmanoeuvres = ['x']\n",
         "manoeuvres[0] = 'x' is not allowed"),
        ("[rule]\nvehicles = ['chrono-sedan-trailer']\ntyres = ['road-radial-mid']\n"
         "spot = [{vehicle = 'chrono-sedan-trailer', tyre = 'road-radial-mid', "
         "manoeuvre = 'lane-change'}]\n", "spot[0] vehicle = 'chrono-sedan-trailer' is not"),
        ("[rule]\nvehicles = ['table3']\ntyres = ['road-radial-mid']\nspeed = [1.0]\n",
         "[rule] speed is not allowed"),
    ],
)  # fmt: skip
def test_bad_input_is_one_line_and_exit_code_2(tmp_path, capsys, text, message):
    path = tmp_path / "r.toml"
    path.write_text(text)
    with pytest.raises(InputError, match=message.replace("[", r"\[")):
        load_rule_spec(path)
    assert main(["rule", str(path), "--out-dir", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and message in err


def test_the_study_file_in_studies_loads():
    spec = load_rule_spec(Path(__file__).resolve().parents[1] / "studies" / "rule.toml")
    assert len(spec.vehicles) >= 4 and len(spec.tyres) >= 3  # issue 25: at least 4 and 3
    assert spec.manoeuvres[:2] == ("lane-change", "steady-turn")
    assert all(vehicle_preset(p.vehicle).build is not None for p in spec.spot)
