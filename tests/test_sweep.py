"""The speed sweep and its limit-speed search, through the library and `trailer-xval sweep`."""

from __future__ import annotations

import contextlib
import csv
import dataclasses
import io
import json
import math
import re

import pytest

from campaigns.converge import DISAGREE, Convergence
from campaigns.sweep import (
    BRACKET,
    LimitSpeed,
    StepConvergence,
    SweepRow,
    _coarser_level,
    _converged_limit,
    _converged_search,
    find_limit,
)
from cli.main import main


def _row(v, worst, status="ok"):  # a PyBullet row
    return SweepRow(v, "grid", status, "", {"A": worst, "B": worst, "D": worst}, {}, {}, 0.0, 0.0)


def test_find_limit_takes_the_first_failing_speed_and_the_one_before():
    rows = [_row(1, 0.01), _row(2, 0.02), _row(3, 0.06), _row(4, 0.03)]
    lo, hi = find_limit(rows, 0.05)
    assert (lo.speed, hi.speed) == (2, 3)  # the first crossing, even if 4 passes again


def test_a_failed_run_counts_as_exceeding():
    rows = [_row(1, 0.01), _row(2, 0.001, status="jackknife")]
    lo, hi = find_limit(rows, 0.05)
    assert (lo.speed, hi.speed) == (1, 2)


def test_limit_line_formats():
    """The three forms defined once for every later issue (at one step)."""
    assert LimitSpeed(False, None, 8.0, None, 0.05, 8.0, "mujoco").line() == (
        "limit speed (mujoco): not reached up to 8.00 m/s (tolerance 0.050 m)"
    )
    found = LimitSpeed(True, 4.23, 4.2, 4.25, 0.05, 8.0, "pybullet")
    assert found.line() == (
        "limit speed (pybullet): 4.23 m/s (tolerance 0.050 m, between 4.20 and 4.25 m/s)"
    )
    assert LimitSpeed(True, None, None, 0.22, 0.05, 8.0, "pybullet").line() == (
        "limit speed (pybullet): below 0.22 m/s (tolerance 0.050 m, exceeded at the slowest speed)"
    )
    d = found.to_dict()
    assert (d["limit"], d["lower"], d["upper"], d["tolerance"], d["status"]) == (
        4.23, 4.2, 4.25, 0.05, "found",
    )  # fmt: skip
    with_slip = dataclasses.replace(found, peak_ay_mu_g=0.5, peak_slip_deg=2.081)
    assert with_slip.line().endswith("4.25 m/s, peak a_y 0.500 mu g, peak slip 2.08 deg)")
    assert with_slip.to_dict()["peak_slip_deg"] == 2.081


@pytest.fixture(scope="module")
def sweep_run(tmp_path_factory):
    """A short sweep whose tolerance falls between the deviations at 1 and 3 m/s.

    Over 20 m the measured max deviations are 3.3 mm at 1 m/s and 12.8 mm at 3 m/s, so a
    tolerance of 7 mm (about their geometric mean) must put the limit between them.
    """
    d = tmp_path_factory.mktemp("sweep")
    argv = [
        "sweep",
        "--contact",
        "engine",
        "--speeds",
        "1",
        "3",
        "--tolerance",
        "0.007",
        "--distance",
        "20",
        "--jobs",
        "2",
        "--models",
        "pybullet",
        "--single-step",
        "--no-progress",
        "--no-settings-spread",  # tests/test_settings_spread.py checks the spread
        "--json",
        str(d / "s.json"),
        "--csv",
        str(d / "s.csv"),
        "--rrd",
        "",
    ]
    code = main(argv)
    return code, d


def test_sweep_brackets_the_limit_between_the_two_speeds(sweep_run, capsys):
    code, d = sweep_run
    assert code == 0
    res = json.loads((d / "s.json").read_text())
    grid = {r["speed"]: r for r in res["grid"]}
    # The premise of the test, measured: 1 m/s passes and 3 m/s fails at 7 mm.
    assert grid[1.0]["worst_max"] < 0.007 < grid[3.0]["worst_max"]
    assert set(res["limits"]) == {"pybullet"}
    lim = res["limits"]["pybullet"]
    assert lim["status"] == "found"
    assert 1.0 <= lim["lower"] < lim["limit"] < lim["upper"] <= 3.0
    assert lim["upper"] - lim["lower"] <= 0.05 + 1e-12  # refined to 0.05 m/s
    assert res["complete"] is True
    # Every bracketing run is in the JSON with its deviation, and the bracket ends are there.
    brackets = {r["speed"]: r for r in res["bracketing_runs"]["pybullet"]}
    assert lim["lower"] in brackets and lim["upper"] in brackets
    assert brackets[lim["lower"]]["worst_max"] <= 0.007 < brackets[lim["upper"]]["worst_max"]
    # Trisection: two speeds per round, each round leaves a third of the bracket. From
    # 1-3 m/s that is 2/27 = 0.074 m/s after three rounds and 0.025 m/s after four.
    assert len(res["refinement"]) == 8
    assert {r["kind"] for r in res["refinement"]} == {"refinement"}
    assert res["versions"]["pybullet"]
    assert res["physics_settings"]["rig"]["friction"] == 0.9
    assert res["physics_settings"]["pybullet"]["contact_stiffness"] == 1e6


def test_sweep_plot_is_a_png_of_the_run(tmp_path):
    pytest.importorskip("matplotlib", reason="--plot needs matplotlib (the plot extra)")
    path = tmp_path / "plots" / "s.png"  # its directory is created, as for every output
    # At the default step only, without the settings spread: the plot is of the rows, and
    # the step-converged levels and the spread's searches tripled the runs for no pixel.
    argv = "sweep --contact engine --speeds 2 4 --distance 5 --jobs 1 --no-progress".split()
    argv += ["--single-step", "--no-settings-spread"]
    assert main([*argv, "--json", "", "--csv", "", "--rrd", "", "--plot", str(path)]) == 0
    png = path.read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    # 8 x 4.5 in at 120 dpi (compare/plot.py): 960 x 540 pixels in the IHDR chunk.
    assert int.from_bytes(png[16:20], "big") == 960
    assert int.from_bytes(png[20:24], "big") == 540


def test_sweep_csv_has_one_row_per_run(sweep_run):
    _, d = sweep_run
    res = json.loads((d / "s.json").read_text())
    with (d / "s.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == len(res["grid"]) + len(res["refinement"])
    assert sorted({r["kind"] for r in rows}) == ["grid", "refinement"]
    assert {r["status"] for r in rows} == {"ok"}
    assert {r["engine"] for r in rows} == {"pybullet"}
    for r in rows:
        assert all(math.isfinite(float(r[k])) for k in ("max_A", "max_B", "max_D"))


def test_a_run_forced_to_fail_is_a_status_row(tmp_path, capsys):
    # Reverse with the steering held straight: the open-loop trailer pole +|V|/l2 is
    # unstable, so a 5 deg trailer angle grows until the jackknife limit ends the run.
    code = main(
        [
            "sweep",
            "--contact",
            "engine",
            "--speeds",
            "-0.5",
            "--open-loop-steer",
            "0",
            "--beta0",
            "5",
            "--distance",
            "20",
            "--jobs",
            "1",
            "--single-step",
            "--no-progress",
            "--no-settings-spread",
            "--json",
            str(tmp_path / "r.json"),
            "--csv",
            "",
            "--rrd",
            "",
        ]
    )
    assert code == 0
    out = capsys.readouterr().out
    res = json.loads((tmp_path / "r.json").read_text())
    assert [(r["engine"], r["status"]) for r in res["grid"]] == [
        ("mujoco", "jackknife"), ("pybullet", "jackknife"),
    ]  # fmt: skip
    assert "jackknife" in out
    assert "limit speed (pybullet, engine contact, not a tyre): below 0.50 m/s" in out
    assert "limit speed (mujoco, engine contact, not a tyre): below 0.50 m/s" in out


def test_an_interrupted_sweep_keeps_the_finished_rows(tmp_path, monkeypatch, capsys):
    import study.runner

    real = study.runner.run_case
    calls = []

    def job(case, *args):
        calls.append(case.scenario.speed)
        if len(calls) > 1:
            raise KeyboardInterrupt
        return real(case, *args)

    monkeypatch.setattr(study.runner, "run_case", job)
    code = main(
        [
            "sweep",
            "--contact",
            "engine",
            "--speeds",
            "2",
            "4",
            "--distance",
            "10",
            "--jobs",
            "1",
            "--no-progress",
            "--no-settings-spread",
            "--json",
            str(tmp_path / "i.json"),
            "--csv",
            str(tmp_path / "i.csv"),
            "--rrd",
            "",
        ]
    )
    assert code == 130
    res = json.loads((tmp_path / "i.json").read_text())
    assert res["complete"] is False
    assert [r["speed"] for r in res["runs"]] == [calls[0]]
    with (tmp_path / "i.csv").open() as f:
        assert len(list(csv.DictReader(f))) == 1


# -- the step-converged limit --------------------------------------------------------------
STEPS = (480, 960, 1920)


def _conv(v, figure, c=1.0, status="ok", engine="pybullet"):
    """A Convergence whose worst figure extrapolates to ``figure`` exactly: the deviation at
    each step is figure + c h (order 1), so its GCI is 1.25 |c| h3 (R = 0.5, p = 1)."""
    rows = tuple(
        SweepRow(
            v,
            "converge",
            status,
            "",
            dict.fromkeys("ABD", figure + c / n),
            {},
            {},
            0.0,
            0.0,
            engine,
            n,
        )
        for n in STEPS
    )
    return Convergence(engine, v, STEPS, rows, 1.0)


def _search(lo, hi, figure, ladder, tol=0.05, **kw):
    """Drive the converged search with figure(v); returns (lo, hi, speeds run per round)."""
    gen = _converged_search(lo, hi, ladder, tol, **kw)
    rounds, got = [], None
    try:
        vs = next(gen)
        while True:
            rounds.append(vs)
            got = {v: figure(v) for v in vs}
            vs = gen.send(got)
    except StopIteration as stop:
        return (*stop.value, rounds)


LADDER = (1.0, 2.0, 3.0, 4.0, 5.0, 6.0)


def test_the_converged_search_moves_up_when_the_first_bracket_passes():
    # Crossing at 4.5 m/s; the first bracket (the default step's, 2-3 m/s) passes at both.
    c_lo, c_hi, rounds = _search(2.0, 3.0, lambda v: _conv(v, 0.01 * v + 0.005), LADDER)
    assert rounds[:3] == [[2.0, 3.0], [4.0], [5.0]]  # moved along the grid
    assert c_lo.speed <= 4.5 < c_hi.speed and c_hi.speed - c_lo.speed <= BRACKET + 1e-12
    # 4-5 m/s by trisection to 0.05 m/s: 1/3, 1/9, 1/27 = 0.037 m/s, three rounds.
    assert len(rounds) == 3 + 3


def test_the_converged_search_moves_down_when_the_first_bracket_fails():
    # MuJoCo-like: converging from below, so the converged crossing (2.5) is lower.
    c_lo, c_hi, rounds = _search(5.0, 6.0, lambda v: _conv(v, 0.02 * v), LADDER)
    assert rounds[:4] == [[5.0, 6.0], [4.0], [3.0], [2.0]]
    assert c_lo.speed <= 2.5 < c_hi.speed


def test_from_a_refined_bracket_the_lower_end_runs_first():
    """``lower_first`` (the tyre section's engines, started next to the crossing): where
    the lower end already exceeds, the upper one is never run at the converge steps."""
    fine = (1.38, 1.42, 1.46, 1.50, 1.54)

    def f(crossing):
        return lambda v: _conv(v, 0.05 * (v / crossing) ** 2)

    down = _search(1.46, 1.50, f(1.44), fine, lower_first=True)
    assert down[2] == [[1.46], [1.42]] and (down[0].speed, down[1].speed) == (1.42, 1.46)
    up = _search(1.42, 1.46, f(1.52), fine, lower_first=True)
    assert up[2] == [[1.42], [1.46], [1.50], [1.54]]
    assert (up[0].speed, up[1].speed) == (1.50, 1.54)
    both = _search(1.42, 1.46, f(1.44), fine, lower_first=True)
    assert both[2] == [[1.42], [1.46]] and (both[0].speed, both[1].speed) == (1.42, 1.46)


def test_not_reached_and_below_the_slowest():
    c_lo, c_hi, _ = _search(6.0, None, lambda v: _conv(v, 0.001 * v), LADDER)
    assert (c_lo.speed, c_hi) == (6.0, None)
    c_lo, c_hi, rounds = _search(None, 1.0, lambda v: _conv(v, 0.1), LADDER)
    assert (c_lo, c_hi.speed, rounds) == (None, 1.0, [[1.0]])
    # Passing everywhere at the default step but failing at the top once converged.
    c_lo, c_hi, _ = _search(6.0, None, lambda v: _conv(v, 0.01 * v), LADDER)
    assert c_lo.speed <= 5.0 < c_hi.speed


def test_the_uncertainty_combines_half_the_bracket_and_the_gci_turned_into_speed():
    a, v0, c = 0.02, 4.5, 4.0  # figure = tol + a (v - v0): slope 0.02 m per m/s
    evaluated = [_conv(v, 0.05 + a * (v - v0), c) for v in (4.4, 4.45, 4.48, 4.52, 4.6)]
    lo, hi = evaluated[2], evaluated[3]
    default = LimitSpeed(True, 4.2, 4.19, 4.23, 0.05, 6.0, "pybullet")
    lim = _converged_limit(lo, hi, 0.05, 6.0, "pybullet", STEPS, default, 240, evaluated)
    gci = 1.25 * c / 1920  # order 1, r = 2: 1.25 |f3 - f2| / (2 - 1)
    assert lim.speed == pytest.approx(v0, abs=1e-12)  # linear: the interpolation is exact
    conv = lim.convergence
    assert conv.gci == pytest.approx(gci, rel=1e-9)
    assert conv.slope == pytest.approx(a, rel=1e-9)
    assert conv.half_bracket == pytest.approx(0.02, abs=1e-12)
    assert conv.uncertainty == pytest.approx(math.hypot(0.02, gci / a), rel=1e-9)
    assert conv.converged and conv.verdict == "monotone"
    assert lim.line() == (
        "limit speed (pybullet): 4.50 m/s (tolerance 0.050 m, between 4.48 and 4.52 m/s, "
        f"+- {conv.uncertainty:.3f} m/s, step-converged, 480/960/1920 steps per s, 4.20 m/s "
        "at the default 240 steps per s)"
    )
    d = lim.to_dict()
    for key in ("uncertainty", "converged", "verdict", "steps", "limit_at_default_step"):
        assert key in d
    assert (d["limit_at_default_step"], d["steps"]) == (4.2, [480, 960, 1920])
    # In reverse the same figures give the same U (the slope is taken against |V|).
    back = [_conv(-c.speed, c.figure, 4.0) for c in evaluated]
    rev = _converged_limit(back[2], back[3], 0.05, 6.0, "pybullet", STEPS, default, 240, back)
    assert rev.speed == pytest.approx(-v0, abs=1e-12)
    assert rev.convergence.uncertainty == pytest.approx(conv.uncertainty, rel=1e-9)
    assert " in reverse (" in rev.line()


def test_an_end_that_is_not_step_converged_says_so_in_the_line():
    lo = _conv(4.48, 0.049)
    rows = tuple(
        SweepRow(
            4.52, "converge", "ok", "", dict.fromkeys("ABD", f), {}, {}, 0.0, 0.0, "pybullet", n
        )
        for n, f in zip(STEPS, (0.09, 0.11, 0.10), strict=True)
    )
    hi = Convergence("pybullet", 4.52, STEPS, rows, 1.0)  # R = -0.5
    default = LimitSpeed(False, None, 6.0, None, 0.05, 6.0, "pybullet")
    lim = _converged_limit(lo, hi, 0.05, 6.0, "pybullet", STEPS, default, 240, [lo, hi])
    assert not lim.convergence.converged and lim.convergence.verdict == "oscillating"
    assert lim.line().endswith(
        "between 4.48 and 4.52 m/s, not step-converged (oscillating), not reached up to "
        "6.00 m/s at the default 240 steps per s)"
    )  # no +- U: a limit that is not step-converged has no band
    # A failed end with no rise to measure: U is half the bracket, said by gci_speed None.
    failed = _conv(4.52, 0.02, status="wheel_off_ground")
    lim = _converged_limit(lo, failed, 0.05, 6.0, "pybullet", STEPS, default, 240, [lo, failed])
    assert lim.convergence.verdict == "failed" and lim.convergence.gci_speed is None
    assert lim.convergence.uncertainty == pytest.approx(0.02, abs=1e-12)
    assert lim.speed == pytest.approx(4.5, abs=1e-12)  # the middle of the bracket


def _with_coarser(c, value, status="ok"):
    """``c`` with a 240 steps per s run whose deviation is ``value`` at every point."""
    row = SweepRow(
        c.speed, "converge", status, "", dict.fromkeys("ABD", value), {}, {}, 0.0, 0.0,
        c.engine, 240,
    )  # fmt: skip
    return dataclasses.replace(c, coarser=row)


def test_the_four_level_check_of_the_bracket_ends():
    a, v0, c = 0.02, 4.5, 4.0
    evaluated = [_conv(v, 0.05 + a * (v - v0), c) for v in (4.4, 4.45, 4.48, 4.52, 4.6)]
    lo, hi = evaluated[2], evaluated[3]
    default = LimitSpeed(True, 4.2, 4.19, 4.23, 0.05, 6.0, "pybullet")

    def limit(lo, hi):
        return _converged_limit(lo, hi, 0.05, 6.0, "pybullet", STEPS, default, 240, evaluated)

    # Order 1 down to 240 as well (figure + c h): the triples agree, the figures and U are
    # those of the three finest levels.
    agree = limit(*(_with_coarser(e, e.figure + c / 240) for e in (lo, hi)))
    three = limit(lo, hi)
    conv = agree.convergence
    assert conv.converged and conv.verdict == "monotone" and conv.why == ""
    assert (agree.speed, conv.uncertainty) == (three.speed, three.convergence.uncertainty)
    assert conv.four_level["steps"] == [240, 480, 960, 1920]
    assert [e["agree"] for e in conv.four_level["ends"]] == [True, True]
    st = conv.four_level["ends"][0]["order_stability"]["A"]
    assert st["spread"] == pytest.approx(0.0, abs=1e-9) and st["allowed_spread"] == 0.25
    assert (
        f"+- {conv.uncertainty:.3f} m/s, step-converged, 480/960/1920 steps per s, triples "
        "agree from 240 steps per s, 4.20 m/s at the default 240 steps per s)"
    ) in agree.line()
    assert three.convergence.four_level is None
    assert "triples agree" not in three.line()
    # The 240 level closer to 480 than order 1 allows: 240/480/960 diverges (R = 2, at the
    # upper end, which is looked at first), though 480/960/1920 alone converges at p = 1.
    r_hi = _with_coarser(hi, hi.figure + c / 480 + 0.5 * c / 960)
    bad = limit(_with_coarser(lo, lo.figure + c / 240), r_hi)
    conv = bad.convergence
    assert not conv.converged and conv.verdict == DISAGREE == r_hi.verdict
    assert conv.why == (
        "triples disagree at A: 240/480/960 diverging (R = 2), 480/960/1920 p = 1.00"
    )
    assert bad.line() == (
        "limit speed (pybullet): 4.50 m/s (tolerance 0.050 m, between 4.48 and 4.52 m/s, "
        f"not step-converged ({conv.why}), 4.20 m/s at the default 240 steps per s)"
    )
    assert bad.speed == agree.speed  # the figures are the finest three levels' still
    d = bad.to_dict()
    assert d["converged"] is False and d["why_not_converged"] == conv.why
    assert [e["agree"] for e in d["four_level"]["ends"]] == [True, False]
    json.dumps(d, allow_nan=False)
    # A coarser run that ended early leaves the check undecided: not step-converged.
    ended = limit(lo, _with_coarser(hi, 0.2, status="wheel_off_ground"))
    assert not ended.convergence.converged and ended.convergence.verdict == DISAGREE
    assert ended.convergence.why == (
        "the coarser 240 steps per s run ended early (wheel_off_ground)"
    )


@pytest.mark.parametrize(
    ("steps", "coarser"),
    [((480, 960, 1920), 240), ((99, 297, 891), 33), ((100, 300, 900), None), ((30, 60, 120), None),
     ((240, 480, 960, 1920), None), ((500, 750, 1125), None)],
)  # fmt: skip
def test_the_coarser_level_is_one_ratio_below_the_steps(steps, coarser):
    assert _coarser_level(steps) == coarser


def test_step_converged_forms_without_a_bracket():
    default = LimitSpeed(True, 4.2, 4.19, 4.23, 0.05, 6.0, "mujoco")
    conv = StepConvergence(STEPS, True, "monotone", None, None, None, None, None, default, 240)
    assert LimitSpeed(False, None, 6.0, None, 0.05, 6.0, "mujoco", conv).line() == (
        "limit speed (mujoco): not reached up to 6.00 m/s (tolerance 0.050 m, step-converged, "
        "480/960/1920 steps per s, 4.20 m/s at the default 240 steps per s)"
    )


@pytest.fixture(scope="module")
def converged_run(tmp_path_factory):
    """The step-converged sweep over 5 m: PyBullet converges from above, so the converged
    crossing lies above the first bracket and the search has to move.

    Measured at 240 steps per s: worst 4.6 mm at 4 m/s and 9.0 mm at 6 m/s, so 6 mm puts
    the default-step limit between them (4.571 m/s, bracket 4.568-4.593). Step-converged,
    4 and 6 m/s extrapolate to 0.55 and 1.29 mm (B) and 8 m/s to 94 mm (A): the limit lies
    between 6 and 8 m/s, 7.355 m/s (bracket 7.333-7.358). There the finest triple converges
    (A: p = 1.83 and 1.86) but 240/480/960 diverges (R = 1.23 and 1.20): the four-level
    check reports the limit not step-converged.
    """
    d = tmp_path_factory.mktemp("converged")
    argv = "sweep --contact engine --speeds 1 4 6 8 --tolerance 0.006 --distance 5 --jobs 2"
    argv += " --models pybullet"
    argv = [*argv.split(), "--no-progress", "--no-settings-spread", "--json", str(d / "s.json")]
    argv += ["--csv", "", "--rrd", ""]
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        code = main(argv)
    return code, json.loads((d / "s.json").read_text()), out.getvalue()


def test_the_converged_limit_moves_out_of_the_first_bracket(converged_run):
    code, res, out = converged_run
    assert code == 0
    lim = res["limits"]["pybullet"]
    assert res["converge_steps"] == [480, 960, 1920] and lim["steps"] == [480, 960, 1920]
    # Measured 4.571 and 7.355 m/s; each within two bracket widths (0.05 m/s) of it.
    assert lim["limit_at_default_step"] == pytest.approx(4.571, abs=2 * BRACKET)
    assert lim["limit"] == pytest.approx(7.355, abs=2 * BRACKET)
    assert lim["lower"] < lim["limit"] < lim["upper"]
    assert lim["upper"] - lim["lower"] <= BRACKET + 1e-12
    parts = lim["uncertainty_parts"]
    assert parts["half_bracket"] == pytest.approx((lim["upper"] - lim["lower"]) / 2, abs=1e-12)
    assert lim["uncertainty"] == pytest.approx(
        math.hypot(parts["half_bracket"], parts["gci"] / parts["slope"]), rel=1e-12
    )
    assert 0.04 < lim["uncertainty"] < 0.2  # measured 0.0886 m/s: in the JSON, not printed
    # The bracket ends' step-converged figures straddle the tolerance.
    ends = {c["speed"]: c for c in res["bracketing_runs"]["pybullet"]}
    assert (
        ends[lim["lower"]]["worst_extrapolated"] <= 0.006 < ends[lim["upper"]]["worst_extrapolated"]
    )
    # The four-level check: 240/480/960 diverges at both ends, so not step-converged.
    assert lim["converged"] is False and lim["verdict"] == DISAGREE
    four = lim["four_level"]
    assert four["steps"] == [240, 480, 960, 1920]
    assert [e["speed"] for e in four["ends"]] == [lim["lower"], lim["upper"]]
    for end in four["ends"]:
        assert end["agree"] is False
        first, second = end["order_stability"]["A"]["triples"]
        assert first["verdict"] == "diverging" and 1.05 < first["ratio"] < 1.6  # 1.23, 1.20
        # measured p = 1.83 and 1.86
        assert second["verdict"] == "monotone" and 1.5 < second["observed_order"] < 2.3
    assert lim["line"] in out
    assert re.search(
        r"limit speed \(pybullet, engine contact, not a tyre\): \d\.\d\d m/s \(tolerance "
        r"0\.006 m, between \d\.\d\d and "
        r"\d\.\d\d m/s, not step-converged \(triples disagree at A: 240/480/960 diverging "
        r"\(R = 1\.\d+\), 480/960/1920 p = 1\.\d\d\), 4\.\d\d m/s at the default 240 steps per "
        r"s, peak a_y \d\.\d{3} mu g, peak slip \d+\.\d\d deg\)$",
        lim["line"],
    )
    assert "+-" not in lim["line"]  # no band on a limit that is not step-converged
    assert 0.0 < lim["peak_ay_mu_g"] < 1.5  # B's peak a_y at the limit, over mu g


def test_only_the_speeds_near_the_limit_get_the_finer_steps(converged_run):
    _, res, out = converged_run
    lim = res["limits"]["pybullet"]
    at_default = {r["speed"] for r in res["grid"] + res["refinement"]}
    assert {r["steps"] for r in res["grid"] + res["refinement"]} == {240}
    fine = [r for r in res["converge_runs"] if r["steps"] != 240]
    converged = {r["speed"] for r in fine}
    assert {r["steps"] for r in fine} == {480, 960, 1920}
    assert 1.0 in at_default and 1.0 not in converged  # far from the limit: one step
    assert {4.0, 6.0, 8.0} <= converged  # the first bracket, then the move to 8 m/s
    assert len(fine) == 3 * len(converged)
    assert len(res["convergence"]) == len(converged)
    # The four-level check ran 240 steps per s at the two bracket ends only: neither is a
    # speed the default step ran.
    coarse = sorted(r["speed"] for r in res["converge_runs"] if r["steps"] == 240)
    assert coarse == [lim["lower"], lim["upper"]] and not set(coarse) & at_default
    assert "near each limit at 480/960/1920 steps per s" in out


def test_the_four_level_check_reuses_the_default_step_runs():
    """Without refinement the converged bracket ends on grid speeds (6 and 8 m/s, over
    5 m), which the default step ran: their rows are the 240 level, nothing is rerun."""
    from campaigns.sweep import run_sweep
    from compare.comparison import default_setup

    scenario, params, driver, settings, build = default_setup(1.0, {"distance": 5.0})
    res = run_sweep(
        (1.0, 4.0, 6.0, 8.0), scenario, params, driver, settings, build, engines=("pybullet",),
        tolerance=0.006, jobs=1, refine=False, progress=False, converge_steps=(480, 960, 1920),
    )  # fmt: skip
    lim = res.limits["pybullet"]
    assert (lim.lo, lim.hi) == (6.0, 8.0)
    assert {r.steps for r in res.converge_rows} == {480, 960, 1920}  # no 240 run added
    four = lim.convergence.four_level
    assert four["steps"] == [240, 480, 960, 1920]
    assert [e["speed"] for e in four["ends"]] == [6.0, 8.0]
    # 8 m/s's finest triple, looked at first: B's 480/960/1920 R = 0.896 (measured)
    assert lim.convergence.verdict == "low_order"
    grid = {r.speed: r for r in res.grid}
    first = four["ends"][0]["order_stability"]["B"]["triples"][0]
    assert first["steps"] == [240, 480, 960]
    # Its 240 level is the grid's row: R = (f480 - f960) / (f240 - f480).
    c6 = res.convergence[("pybullet", 6.0)]
    f480, f960 = (r.max_dev["B"] for r in c6.rows[:2])
    assert first["ratio"] == pytest.approx((f480 - f960) / (grid[6.0].max_dev["B"] - f480))


def test_the_dynamic_model_is_swept_beside_the_engines():
    """With a tyre law the sweep runs the dynamic model too: its limit line, and the peak
    a_y / (mu g) beside every limit (short runs, a stiff law, the grid's bracket without
    its refinement: the trisection is the tests' above, and cost 8 more dynamic runs)."""
    from campaigns.sweep import run_sweep
    from kinematic import HODFDriver, Scenario, VehicleParams, default_gains
    from physics.dynamic import TyreLaw

    scenario = Scenario(speed=1.0, distance=10.0)
    params = VehicleParams()
    driver = HODFDriver.for_scenario(scenario, default_gains(params))
    law = TyreLaw("cornering", 1.1e4, 2.2e4, 1.4e4, source="test")
    res = run_sweep(
        [1.0, 3.0], scenario, params, driver, engines=["pybullet"], tolerance=0.02, jobs=1,
        progress=False, tyre=law, refine=False,
    )  # fmt: skip
    assert set(res.limits) == {"pybullet", "dynamic"}
    dyn = res.limits["dynamic"]
    assert dyn.status == "found" and 1.0 <= dyn.speed <= 3.0
    assert "limit speed (dynamic): " in dyn.line() and "mu g, peak slip " in dyn.line()
    assert 0.0 < dyn.peak_ay_mu_g < 1.0
    assert 0.1 < dyn.peak_slip_deg < 1.0  # the largest axle's, deg (measured 0.37)
