"""The main job's tyre section (campaigns/tyre_limit.py): each model's limit on a preset's
tyre, its band over the preset's k range, its U, and the safe-side closing line."""

from __future__ import annotations

import csv
import json
import math
import re

import pytest

from campaigns.sweep import LimitSpeed
from campaigns.tyre_limit import ModelLimit, TyreAnswer, _seeded
from cli.main import main
from kinematic.params import Scenario
from physics.tyre_presets import tyre_preset_spec


def _answer(*models: ModelLimit) -> TyreAnswer:
    return TyreAnswer(
        tyre_preset_spec("tractor-bias-mid"), "table3", 0.05, Scenario(speed=1.0),
        {m.model: m for m in models}, {},
    )  # fmt: skip


def _lim(model: str, speed: float, lo: float, hi: float) -> LimitSpeed:
    return LimitSpeed(True, speed, lo, hi, 0.05, 12.0, model)


def test_the_closing_line_takes_the_lowest_band_end_less_its_u():
    dyn = ModelLimit("dynamic", _lim("dynamic", 1.5, 1.48, 1.52), (1.2, 1.7), False, 0.02,
                     (0.016, 0.023), 1e-10)  # fmt: skip
    mj = ModelLimit("mujoco", _lim("mujoco", 1.45, 1.43, 1.47), (1.16, 1.64), True, 0.03,
                    (0.024, 0.033))  # fmt: skip
    ans = _answer(dyn, mj)
    assert ans.safe_speed() == pytest.approx(1.16 - 0.024, rel=1e-12)
    assert ans.agreement() == pytest.approx(0.05 / 1.45, rel=1e-12)
    line = ans.closing_line()
    assert line == (
        "kinematic model within 5 cm on this manoeuvre (lane-change) up to 1.14 m/s on "
        "tractor-bias tyres (band 1.16-1.70 m/s; two models agree within 3 %; the lowest band "
        "end less its U)"
    )


def test_a_model_without_u_vouches_for_its_last_passing_speed_only():
    """Not step-converged (no U): the band's low end scaled by lo / limit, not less a U."""
    dyn = ModelLimit("dynamic", _lim("dynamic", 1.5, 1.48, 1.52), (1.2, 1.7), False, 0.02,
                     (0.016, 0.023), 1e-10)  # fmt: skip
    pb = ModelLimit("pybullet", _lim("pybullet", 1.5, 1.4, 1.55), (1.2, 1.7), True, None,
                    (None, None))  # fmt: skip
    assert pb.safe_lower == pytest.approx(1.2 * 1.4 / 1.5, rel=1e-12)
    assert _answer(dyn, pb).safe_speed() == pytest.approx(1.12, rel=1e-12)


def test_without_a_limit_there_is_no_safe_figure_and_the_line_says_whose():
    dyn = ModelLimit("dynamic", LimitSpeed(False, None, 4.0, None, 0.05, 4.0, "dynamic"),
                     (None, None), False, None, (None, None))  # fmt: skip
    ans = _answer(dyn)
    assert ans.safe_speed() is None
    assert ans.closing_line() == (
        "no safe-side figure on tractor-bias tyres within 5 cm: no limit with its band for "
        "dynamic (its line says why)"
    )
    assert ans.model_line(dyn).startswith(
        "limit speed (dynamic, tyre tractor-bias-mid): not reached up to 4.00 m/s (tolerance "
    )


def _limit_below(limit: float, calls: list):
    """A search whose model exceeds from ``limit`` on: the seeded search's stand-in."""

    def search(speeds):
        calls.append(list(speeds))
        passed = [v for v in speeds if v < limit]
        failed = [v for v in speeds if v >= limit]
        lo = max(passed) if passed else None
        hi = min(failed) if failed else None
        return None, LimitSpeed(hi is not None, limit if lo and hi else None, lo, hi, 0.05,
                                max(speeds), "dynamic")  # fmt: skip

    return search


@pytest.mark.parametrize(
    "limit, seeds",
    [
        (1.02, [[0.95, 1.05]]),  # bracketed at once
        (0.90, [[0.95, 1.05], [0.76, 0.95]]),  # both exceed: the bracket below, twice as wide
        (1.15, [[0.95, 1.05], [1.05, 1.26]]),  # both pass: the bracket above
        (0.50, [[0.95, 1.05], [0.76, 0.95], [0.608, 0.76], "grid"]),  # 3 moves, then the grid
    ],
)
def test_a_seeded_search_moves_to_the_next_bracket_then_falls_back_on_the_grid(limit, seeds):
    calls: list = []
    grid = (0.2, 0.4, 0.6, 0.8, 1.0)
    _, lim = _seeded(1.0, _limit_below(limit, calls), grid)
    assert calls == [list(grid) if c == "grid" else c for c in seeds]
    assert lim.lo < limit <= lim.hi


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    """``sweep --quick`` on the first 3 m of the lane change with MuJoCo, to 1 cm: the
    dynamic model's three searches and its tolerance runs, and MuJoCo at the default step
    from seeds 5 % either side of the dynamic model's limit (their moves: the test above).
    Measured: dynamic 0.97 m/s (0.967-1.000), band 0.79-1.12 m/s, rtol x1/100 moves it
    6.9e-12 m/s; MuJoCo 1.00 m/s (0.985-1.017), +2.9 %; closing line up to 0.78 m/s. (Over
    4 m the same cost 17.9 s of CPU against 10.0 s, both workers' included; over 6 m, where
    MuJoCo's seeds both exceeded, more.)"""
    d = tmp_path_factory.mktemp("quick")
    argv = ["sweep", "--quick", "--models", "mujoco", "--distance", "3", "--tolerance",
            "0.01", "--speeds", "0.9", "1.2", "--jobs", "2", "--no-progress", "--rrd",
            str(d / "s.rrd"), "--json", str(d / "s.json"), "--csv", str(d / "s.csv")]  # fmt: skip
    import contextlib
    import io

    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        code = main(argv)
    assert code == 0
    return out.getvalue(), json.loads((d / "s.json").read_text()), d / "s.csv", d / "s.rrd"


def test_quick_prints_a_line_per_model_and_the_closing_line(quick):
    out, *_ = quick
    num = r"\d\.\d\d"
    assert re.search(
        rf"^limit speed \(dynamic, tyre tractor-bias-mid\): {num} m/s \(tolerance 0\.010 m, "
        rf"between {num} and {num} m/s, \+- 0\.\d{{3}} m/s \(half the bracket and the "
        r"integrator's tolerance: rtol 1e-09 tightened x100 moves it \S+ m/s\), band "
        rf"{num}-{num} m/s over k = 1\.75-3\.53 per rad, peak a_y 0\.\d{{3}} mu g, peak slip "
        rf"{num} deg\)$",
        out,
        re.M,
    ), out
    assert re.search(
        rf"^limit speed \(mujoco, tyre tractor-bias-mid\): {num} m/s \(tolerance 0\.010 m, "
        rf"between {num} and {num} m/s, not step-converged|^limit speed \(mujoco, tyre "
        rf"tractor-bias-mid\): {num} m/s \(tolerance 0\.010 m, between {num} and {num} m/s, "
        rf"band {num}-{num} m/s \(the dynamic model's, scaled\)",
        out,
        re.M,
    ), out
    assert "engine contact, not a tyre" not in out  # --quick: no engine section
    last = [ln for ln in out.splitlines() if ln.startswith("kinematic model within 1 cm")]
    assert len(last) == 1 and "on tractor-bias tyres" in last[0], out


def test_quick_json_fills_every_field_for_every_model(quick):
    _, js, *_ = quick
    tyre = js["tyre"]
    assert set(tyre["models"]) == {"dynamic", "mujoco"}
    for name, m in tyre["models"].items():
        for key in ("limit", "lower", "upper", "tolerance", "status", "uncertainty", "band",
                    "tyre", "vehicle", "contact"):  # fmt: skip
            assert key in m, (name, key)
        assert m["status"] == "found" and m["vehicle"] == "table3"
        assert m["lower"] < m["limit"] < m["upper"]
        assert m["band"]["lo"] < m["limit"] < m["band"]["hi"]
        assert set(m["band"]["parameters"]) == {"lo", "hi"}
        assert m["tyre"]["preset"] == "tractor-bias-mid" and m["tyre"]["source"]
        for key in ("k", "mu", "sigma", "load_sensitivity"):
            assert key in m["tyre"]
    dyn, mj = tyre["models"]["dynamic"], tyre["models"]["mujoco"]
    # The band follows V^2 / C: lo / mid = sqrt(1.75 / 2.64) = 0.8142 (measured 0.8149,
    # +0.1 %), hi / mid = sqrt(3.53 / 2.64) = 1.1563 (measured 1.1557, -0.05 %).
    assert dyn["band"]["lo"] / dyn["limit"] == pytest.approx(math.sqrt(1.75 / 2.64), rel=0.005)
    assert dyn["band"]["hi"] / dyn["limit"] == pytest.approx(math.sqrt(3.53 / 2.64), rel=0.005)
    assert dyn["uncertainty"] >= 0.5 * (dyn["upper"] - dyn["lower"])
    assert dyn["tolerance_effect"] < 1e-9  # measured 6.9e-12 m/s
    assert mj["uncertainty"] is None  # the default step only: no U
    assert mj["band"]["scaled_from_dynamic"] is True
    assert abs(mj["limit"] / dyn["limit"] - 1.0) < 0.09  # measured +2.9 % over 3 m
    assert tyre["safe_speed"] < min(dyn["band"]["lo"], mj["band"]["lo"])
    assert tyre["closing_line"].startswith("kinematic model within 1 cm")


def test_quick_csv_names_the_section_of_each_row(quick):
    path = quick[2]
    with path.open() as f:
        kinds = {(r["engine"], r["kind"]) for r in csv.DictReader(f)}
    assert ("dynamic", "tyre tolerance") in kinds and ("mujoco", "tyre grid") in kinds


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["--quick", "--contact", "engine"], "--quick is not allowed with --contact engine"),
        (["--cornering-stiffness", "3e4", "6e4", "3e4"], "--cornering-stiffness is not allowed"),
        (["--quick", "--plot", "p.png"], "--plot p.png needs the engine-contact section"),
        (["--tyre-law", "linear"], "--tyre-law linear is not allowed"),
    ],
)
def test_the_tyre_section_refuses_what_has_no_place_in_it(argv, needle, capsys, tmp_path):
    code = main(["sweep", *argv, "--json", "", "--csv", "", "--rrd", ""])
    err = capsys.readouterr().err
    assert code == 2 and needle in err and len(err.strip().splitlines()) == 1, err


def test_the_recording_shows_each_models_run_at_its_tyre_limit(quick):
    from rerun.chunk import RrdReader

    _, js, _, rrd = quick
    paths = set(RrdReader(rrd).store().schema().entity_paths())
    for model, m in js["tyre"]["models"].items():
        assert f"/world/{model}_tyre_limit_v{m['limit']:.2f}" in {
            "/".join(p.split("/")[:3]) for p in paths
        }, sorted(paths)[:20]


def test_a_reverse_limit_says_so():
    lim = LimitSpeed(True, None, None, -0.5, 0.02, 2.0, "dynamic")
    m = ModelLimit("dynamic", lim, (None, None), False, None, (None, None))
    assert _answer(m).model_line(m) == (
        "limit speed (dynamic, tyre tractor-bias-mid): below 0.50 m/s in reverse (tolerance "
        "0.050 m, band not found over k = 1.75-3.53 per rad, exceeded at the slowest speed)"
    )
