"""campaigns/replay.py and ``trailer-xval replay`` (cli/replay.py): issue 26."""

from __future__ import annotations

import itertools
import json
import math
from pathlib import Path

import numpy as np
import pytest

from campaigns.replay import ay_bins, fit_bands, fit_geometry, run_replay
from campaigns.replay_examples import ANTENNA, EFFECTIVE, NOISE, exact_log
from cli.main import main
from compare.drivelog import read_drive_log, write_drive_log
from kinematic.params import VehicleParams
from physics.dynamic import (
    CORNERING_COEFFICIENTS,
    brush_tyre,
    preset_friction,
    steady_state,
    tyre_preset,
)
from physics.rig import VehicleBuild

EXAMPLES = Path(__file__).resolve().parents[1] / "docs" / "examples"
OFFSET = [str(v) for v in ANTENNA]


@pytest.fixture(scope="module")
def short_log(tmp_path_factory) -> Path:
    """30 s of example 1 (noisy), 301 samples."""
    return write_drive_log(tmp_path_factory.mktemp("log") / "short.csv", exact_log(30.0))


@pytest.fixture(scope="module")
def tiny_log(tmp_path_factory) -> Path:
    """10 s of example 1 (noisy), 101 samples: for the dynamic model's replay."""
    return write_drive_log(tmp_path_factory.mktemp("log") / "tiny.csv", exact_log(10.0))


def test_ay_bins_are_1_2_5_from_0_01():
    assert ay_bins(0.3).tolist() == pytest.approx([0.0, 0.01, 0.02, 0.05, 0.1, 0.2, 0.5])
    assert ay_bins(0.005).tolist() == [0.0, 0.01]


def test_binned_table_at_the_true_geometry_is_the_noise(short_log):
    # The exact model at the log's own geometry: its beta error is the log's noise, 0.1 deg,
    # in every bin (measured 0.083 to 0.111 deg in the bins of 40 samples or more); the
    # path and theta are those of the model itself (below 1e-6).
    log = read_drive_log(short_log)
    res = run_replay(log, EFFECTIVE, models=("exact",), offset=ANTENNA)
    e = res.errors["exact"]
    assert sum(b["n"] for b in e.bins) == len(log) == 301
    edges = ay_bins(2.1)
    assert {(b["lo"], b["hi"]) for b in e.bins} <= set(itertools.pairwise(edges))
    for b in e.bins:
        if b["n"] >= 40:
            assert 0.06 < math.degrees(b["beta_rms"]) < 0.14, b
        assert b["path_max"] < 1e-6 and b["theta_max"] < 1e-6
    assert math.degrees(e.beta_rms) == pytest.approx(0.1, rel=0.15)


def test_example_1_fit_recovers_l2_and_h_within_1_percent():
    # Issue 26, done when. Measured: l1 = 1.40033 +- 0.00047, l2 = 1.84962 +- 0.0010,
    # h = -0.24964 +- 0.00081 m (truth 1.40, 1.85, -0.25: 0.02 % and 0.14 %); held-out beta
    # RMS 0.0999 deg with the fitted geometry (the noise is 0.1 deg), 4.61 deg with the
    # nominal.
    log = read_drive_log(EXAMPLES / "replay-exact.csv")
    res = run_replay(log, VehicleParams(), models=("exact",), offset=ANTENNA, fit=True)
    v = res.fit.values
    assert abs(v["l2"].value - EFFECTIVE.l2) < 0.01 * EFFECTIVE.l2
    assert abs(v["h"].value - EFFECTIVE.h) < 0.01 * abs(EFFECTIVE.h)
    assert abs(v["l2"].value - EFFECTIVE.l2) < 1.2e-3 and abs(v["h"].value - EFFECTIVE.h) < 1.1e-3
    assert abs(v["l1"].value - EFFECTIVE.l1) < 1.5e-3
    for name in ("l1", "l2", "h"):  # the truth within 3 standard errors
        assert abs(v[name].value - getattr(EFFECTIVE, name)) < 3.0 * v[name].stderr
    assert 3e-4 < v["l2"].stderr < 3e-3
    fitted, nominal = res.heldout["exact_fitted"], res.heldout["exact_nominal"]
    assert fitted.beta_rms < 2.0 * NOISE["beta"]
    assert fitted.beta_rms == pytest.approx(NOISE["beta"], rel=0.1)
    assert 2.5 < math.degrees(nominal.beta_rms) < 9.0
    assert res.fit.warning == ""


def test_example_2_lengths_per_speed_band_do_not_move_as_predicted():
    # Issue 26 asks that the fitted l2 + h per speed band fall by V^2 / (k g). Measured on
    # the dynamic model's log: +0.0082 m from the 0.3-1.5 m/s band (mean V^2 0.68) to the
    # 3-6 m/s band (18.2), standard errors 2.9e-3 and 5.0e-3 m, against a prediction of
    # -0.678 m. Every axle of the tractor-mid preset has the same k, so the tractor's rear
    # axle slips as much as the trailer's and the articulation stays kinematic
    # (the steady turn below).
    log = read_drive_log(EXAMPLES / "replay-dynamic.csv")
    k = CORNERING_COEFFICIENTS["mid"]
    gfit = fit_geometry(log, VehicleParams(), "steer", 0.5, ANTENNA)
    bands = fit_bands(log, gfit.params, "steer", 0.5, [0.3, 1.5, 3.0, 6.0], ANTENNA, k)
    assert len(bands) == 3
    low, high = bands[0], bands[-1]
    shift = high.sum - low.sum
    assert high.predicted_shift == pytest.approx(-0.678, abs=0.005)
    assert abs(shift) < 0.03  # measured +0.0082 m
    se = math.hypot(low.sum_stderr, high.sum_stderr)
    assert 2e-3 < se < 2e-2
    assert abs(shift - high.predicted_shift) > 20.0 * se  # the prediction is far off


def test_one_k_on_every_axle_keeps_the_steady_articulation_kinematic():
    # docs/replay.md: example 2's brush tyres at 5 m/s, steer atan(1.40 x 0.08). Measured:
    # slips -4.92, -4.87, -4.90 deg (front, rear, trailer), a_y 1.98 m/s^2, beta -7.21 deg
    # against -7.29 kinematic at r / V and -2.88 from -kappa (l2 + h - V^2 / (k g)).
    mass = VehicleBuild().mass_properties(EFFECTIVE)
    law = tyre_preset("tractor-mid", EFFECTIVE, mass)
    tyre = brush_tyre(law, EFFECTIVE, mass, preset_friction("tractor-mid"))
    v = 5.0
    ss = steady_state(math.atan(EFFECTIVE.l1 * 0.08), v, EFFECTIVE, mass, tyre)
    slips = [math.degrees(ss[f"slip_{a}"]) for a in ("front", "rear", "trailer")]
    assert slips == pytest.approx([-4.92, -4.87, -4.90], abs=0.03)
    kappa, p = ss["r"] / v, EFFECTIVE
    kinematic = -math.atan(p.h * kappa) - math.asin(
        p.l2 * kappa / math.sqrt(1.0 + (p.h * kappa) ** 2)
    )
    formula = -kappa * (p.l2 + p.h - v * v / (CORNERING_COEFFICIENTS["mid"] * 9.81))
    assert math.degrees(ss["beta"]) == pytest.approx(-7.21, abs=0.02)
    assert math.degrees(kinematic) == pytest.approx(-7.29, abs=0.02)
    assert math.degrees(formula) == pytest.approx(-2.88, abs=0.02)


def _run(argv, capsys):
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse's own errors: one line, exit code 2
        code = exc.code
    out, err = capsys.readouterr()
    return code, out, err


def test_json_report_of_both_models_with_a_tyre_preset(tiny_log, capsys):
    code, out, err = _run(["replay", str(tiny_log), "--position-offset", *OFFSET,
                           "--tyre-preset", "tractor-mid", "--hitch", "-0.25", "--l1", "1.4",
                           "--l2", "1.85", "--json", "-"], capsys)  # fmt: skip
    assert code == 0, err
    d = json.loads(out)
    assert set(d["errors"]) == {"exact", "dynamic"}
    assert d["cornering_coefficient"] == CORNERING_COEFFICIENTS["mid"]
    b = d["errors"]["dynamic"]["bins"][-1]
    assert b["hi_kg"] == pytest.approx(b["hi"] / (CORNERING_COEFFICIENTS["mid"] * 9.81))
    # The dynamic model slips: its beta error (measured 1.36 deg RMS over these 10 s, the
    # exact model 0.124 deg: the noise) is well above the exact's.
    assert d["errors"]["dynamic"]["beta_rms"] > 4.0 * d["errors"]["exact"]["beta_rms"]
    assert 0.5 < math.degrees(d["errors"]["dynamic"]["beta_rms"]) < 4.0


def test_plots_of_beta_are_written(short_log, tmp_path, capsys):
    pytest.importorskip("matplotlib", reason="--out-dir needs matplotlib (the plot extra)")
    out = tmp_path / "plots"
    code, stdout, err = _run(["replay", str(short_log), "--position-offset", *OFFSET,
                              "--models", "exact", "--fit-geometry", "--out-dir", str(out),
                              "--rrd", str(out / "r.rrd")], capsys)  # fmt: skip
    assert code == 0, err
    assert "columns not used" not in stdout
    for name in ("beta.png", "heldout-beta.png"):
        png = (out / name).read_bytes()
        assert png[:8] == b"\x89PNG\r\n\x1a\n"
        # 9 x 6 in at 110 dpi (compare/plot.py): 990 x 660 pixels in the IHDR chunk.
        assert int.from_bytes(png[16:20], "big") == 990
        assert int.from_bytes(png[20:24], "big") == 660
    assert "held-out samples 150-300" in stdout
    from rerun.chunk import RrdReader  # the recording of the same run (test_rerun_log.py)

    ents = set(RrdReader(out / "r.rrd").store().schema().entity_paths())
    assert {"/plots/beta/log", "/plots/beta/exact", "/plots/deviation/exact_vs_log/B"} <= ents


def _bad(tmp_path, text: str) -> str:
    path = tmp_path / "bad.csv"
    path.write_text(text)
    return str(path)


GOOD_ROWS = "".join(f"{0.1 * i:.1f},1,0.1,0.07,0.01\n" for i in range(40))
HEADER = "t,speed,steer,yaw_rate,beta\n"


@pytest.mark.parametrize(
    ("text", "extra", "expected"),
    [
        ("t,steer\n0,0\n1,0\n", [], "column speed: missing"),
        ("t,speed,steer\n0,1,0\n1,1,0\n", ["--input", "yaw-rate"], "column yaw_rate: missing"),
        (HEADER + "0,1,0,0,0\n0,1,0,0,0\n", [], "row 3, column t: '0' is not allowed"),
        (HEADER + "0,1,0,0,0\n1,1,NaN,0,0\n", [], "row 3, column steer: 'NaN' is not allowed"),
        (HEADER + "0,1,0,0,0\n", [], "1 data row(s); at least two are needed"),
        (HEADER + "0,1,0,0,0\n1,1,0,0,30\n", [], "column beta: '30' is not allowed: it looks like"),
        (HEADER + GOOD_ROWS, ["--fit-fraction", "0"], "--fit-fraction: '0' is not allowed: must"),
        (HEADER + GOOD_ROWS, ["--fit-fraction", "1"], "--fit-fraction: '1' is not allowed: must"),
        (HEADER + GOOD_ROWS, ["--fit-fraction", "1.5"], "'1.5' is not allowed: must be in (0, 1)"),
        (HEADER + GOOD_ROWS, ["--fit-geometry", "--fit-fraction", "0.1"], "the fitting part has 4"),
        (HEADER + GOOD_ROWS, ["--input", "yaw-rate", "--models", "dynamic"],
         "--input yaw-rate is not allowed with the dynamic model"),
        (HEADER + GOOD_ROWS, ["--hitch", "-2"], "h = -2.0 is not allowed: must be in (-1.32, 100]"),
        ("t,speed,steer\n0,1,0\n1,1,0\n", ["--fit-geometry"], "column beta: missing"),
        (HEADER + GOOD_ROWS, ["--fit-geometry", "--fit-max-ay", "0.01"],
         "--fit-max-ay 0.01 is not allowed for this log: it leaves 0 samples"),
        (HEADER + GOOD_ROWS, ["--input", "yaw-rate", "--fit-steer"],
         "--fit-steer is not allowed with --input yaw-rate"),
        (HEADER + GOOD_ROWS, ["--models", "exact", "--tyre-friction", "0.5"],
         "--tyre-friction applies to the dynamic model only, not --models exact"),
        (HEADER + GOOD_ROWS, ["--input", "yaw-rate", "--trailer-mass", "400"],
         "--trailer-mass applies to the dynamic model only, not --models exact"),
    ],
)  # fmt: skip
def test_bad_input_is_one_line_exit_2_nothing_written(tmp_path, capsys, text, extra, expected):
    out = tmp_path / "out"
    argv = ["replay", _bad(tmp_path, text), *extra, "--out-dir", str(out),
            "--json", str(out / "r.json"), "--rrd", str(out / "r.rrd")]  # fmt: skip
    code, _, err = _run(argv, capsys)
    assert code == 2
    assert expected in err
    assert err.count("\n") == 1
    assert not out.exists()


def test_unused_columns_are_named_in_the_report(tmp_path, capsys):
    text = "t,speed,steer,yawrate\n" + "".join(f"{i},1,0.1,0\n" for i in range(5))
    code, stdout, err = _run(["replay", _bad(tmp_path, text), "--models", "exact"], capsys)
    assert code == 0, err
    assert "columns not used: yawrate" in stdout
    assert "the log has no x, y: no path error" in stdout


def test_reports_are_the_same_samples(short_log):
    # The held-out part starts at the split from its own logged state, and lines up in s.
    log = read_drive_log(short_log)
    res = run_replay(log, VehicleParams(), models=("exact",), offset=ANTENNA, fit=True)
    split = res.fit.split
    assert split == 150
    tr = res.heldout_trajectories["exact_fitted"]
    assert tr["s"][0] == pytest.approx(res.logged["s"][split])
    assert tr["beta"][0] == log["beta"][split]
    assert np.array_equal(tr["t"], log.t[split:])


def test_a_fifth_wheel_ahead_runs_on_the_engines_too(capsys):
    # h < 0 runs on every model: compare also runs both engines (C ahead of B in the URDF).
    code, out, err = _run(["compare", "--hitch", "-0.2", "--distance", "2", "--speed", "1"], capsys)
    assert code == 0, err
    assert "pybullet" in out and "mujoco" in out


def test_a_steady_turn_cannot_separate_l2_and_h(tmp_path):
    # 60 s at 1 m/s and a constant steer of 0.2 rad, starting at the steady trailer angle,
    # with example 1's noise: the fit's l2 and h correlate at -0.9999997 (measured; their
    # standard errors 0.91 and 0.93 m), and the report says l2 + h only is identified.
    p = EFFECTIVE
    t = np.arange(0.0, 60.0 + 1e-9, 0.1)
    kappa = math.tan(0.2) / p.l1
    beta = -math.atan(p.h * kappa) - math.asin(p.l2 * kappa / math.hypot(1.0, p.h * kappa))
    rng = np.random.default_rng(1)
    cols = {
        "t": t, "speed": np.ones_like(t), "steer": np.full_like(t, 0.2),
        "yaw_rate": kappa + rng.normal(0.0, NOISE["yaw_rate"], len(t)),
        "beta": beta + rng.normal(0.0, NOISE["beta"], len(t)),
    }  # fmt: skip
    log = read_drive_log(write_drive_log(tmp_path / "steady.csv", cols))
    fit = fit_geometry(log, VehicleParams(), "steer", 0.5)
    assert fit.correlation < -0.999
    assert "cannot separate l2 and h" in fit.warning
    assert fit.values["l2"].stderr > 0.1 and fit.values["h"].stderr > 0.1
    assert fit.values["l1"].value == pytest.approx(p.l1, abs=0.006)  # measured 1.4035


def test_fit_steer_recovers_a_steering_ratio_and_offset(tmp_path, capsys):
    # 60 s of example 1 whose logged steer is (true - 0.01 rad) / 1.1. Measured with
    # --fit-steer: ratio 1.10727 +- 0.012, offset 0.01002 +- 0.00018 rad, l1 1.40822 +- 0.016,
    # l2 1.8537, h -0.25705 m; held-out beta RMS 0.098 deg, against 0.743 deg when only
    # l1, l2 and h are fitted (l1 then 1.2648 m).
    c = exact_log(60.0)
    c["steer"] = (c["steer"] - 0.01) / 1.1
    path = write_drive_log(tmp_path / "ratio.csv", c)
    code, out, err = _run(["replay", str(path), "--models", "exact", "--position-offset",
                           *OFFSET, "--fit-steer", "--json", "-"], capsys)  # fmt: skip
    assert code == 0, err
    d = json.loads(out)
    v = d["fit"]["values"]
    assert v["steer_ratio"]["value"] == pytest.approx(1.1, abs=0.025)
    assert v["steer_offset"]["value"] == pytest.approx(0.01, abs=5e-4)
    assert v["steer_offset"]["unit"] == "rad"
    assert v["l1"]["value"] == pytest.approx(EFFECTIVE.l1, abs=0.03)
    assert v["l2"]["value"] == pytest.approx(EFFECTIVE.l2, abs=0.01)
    assert math.degrees(d["heldout"]["exact_fitted"]["beta_rms"]) < 0.2
    assert math.degrees(d["heldout"]["exact_nominal"]["beta_rms"]) > 1.0


def test_example_1_is_what_its_script_writes():
    # dev/replay_examples.py writes exact_log() to 10 significant digits; the issue's
    # example: speed 0.5 to 5 m/s, articulation past 30 deg (measured 33.7 deg, noise-free).
    log = read_drive_log(EXAMPLES / "replay-exact.csv")
    cols = exact_log()
    for name in ("speed", "steer", "yaw_rate", "theta", "beta", "x", "y"):
        assert np.allclose(log[name], cols[name], rtol=1e-9, atol=1e-12), name
    assert (log.speed.min(), log.speed.max()) == (0.5, 5.0)
    assert np.degrees(np.max(np.abs(log["beta"]))) > 30.0
