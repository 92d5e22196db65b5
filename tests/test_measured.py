"""Measured trajectories (issue 14): ``compare --measured FILE.csv``.

The noise test: the exact model's default lane change, sampled every 1 s (0.22 m apart),
with seeded Gaussian noise of 5 mm on every coordinate, read back as a measured file and
compared with the exact and the linear model re-run from the file's own start pose.
"""

from __future__ import annotations

import csv
import math

import numpy as np
import pytest

from cli.main import main
from compare.comparison import pair_metrics
from compare.measured import measured_pairs, read_measured_csv
from kinematic import HODFDriver, Scenario, VehicleParams, default_gains
from kinematic.exact import simulate_exact
from kinematic.linear import simulate_linear

TABLE3 = VehicleParams()
NOISE = 0.005  # m
COLUMNS = ["t", "x_A", "y_A", "x_B", "y_B", "x_D", "y_D"]


def _write(path, rows, header=COLUMNS) -> None:
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(header)
        w.writerows(rows)


@pytest.fixture(scope="module")
def noisy(tmp_path_factory):
    sc = Scenario()
    tr = simulate_exact(sc, TABLE3, HODFDriver.for_scenario(sc, default_gains(TABLE3)))
    t = tr["t"]
    sel = np.searchsorted(t, np.arange(0.0, t[-1] + 1e-9, 1.0))
    rng = np.random.default_rng(14)
    rows = [
        [repr(float(t[i]))] + [repr(float(tr[c][i] + rng.normal(0.0, NOISE))) for c in COLUMNS[1:]]
        for i in sel
    ]
    path = tmp_path_factory.mktemp("measured") / "noisy.csv"
    _write(path, rows)
    return path, tr


def test_noise_test_rms_near_the_noise_and_the_linear_error(noisy) -> None:
    path, _ = noisy
    m = read_measured_csv(path)
    assert m.points == ("A", "B", "D")
    speed = m.mean_speed(1.0)
    # the distance along noisy points is long by the noise: measured 0.22015 m/s (+0.07 %)
    assert speed == pytest.approx(0.22, rel=0.002)
    # The models from the scenario's start (--measured-start scenario), the pose the
    # recorded run started from.
    sc = Scenario(speed=speed)
    drv = HODFDriver.for_scenario(sc, default_gains(TABLE3))
    exact, linear = simulate_exact(sc, TABLE3, drv), simulate_linear(sc, TABLE3, drv)
    pairs = measured_pairs(m.to_trajectory(TABLE3, 1.0), {"exact": exact, "linear": linear})
    for p in "ABD":
        ct = pairs["measured/exact"].cross_track[p]
        # RMS within 20 % of 5 mm; measured A 4.61, B 5.11, D 4.78 mm
        assert abs(ct.rms - NOISE) < 0.2 * NOISE, (p, ct.rms)
        assert ct.counted > 0.95
    own = pair_metrics(linear, exact)  # the linear model's own error, 0.16 m
    for p in "ABD":
        got, ref = pairs["measured/linear"].cross_track[p].max, own.cross_track[p].max
        # near the linear model's own error (A 0.159, B 0.156, D 0.152 m): measured
        # A 0.165, B 0.165, D 0.163 m, within 3 noise sigmas (15 mm)
        assert abs(got - ref) < 3 * NOISE, (p, got, ref)
        assert ref == pytest.approx(0.16, abs=0.02)


@pytest.mark.parametrize(
    "rows, header, expected",
    [
        ([["0", "0", "0"], ["1", "0.2", "0"]], ["time", "x_B", "y_B"], "row 1, column t: missing"),
        ([["0", "0", "0"], ["1", "0.2", "0"], ["1", "0.4", "0"]], None, "row 4, column t"),
        ([["0", "0", "0"], ["1", "abc", "0"]], None, "row 3, column x_B: 'abc'"),
        ([["0", "0", "0"], ["1", "nan", "0"]], None, "row 3, column x_B: 'nan'"),
        ([["0", "0", "0"]], None, "at least two points"),
    ],
)
def test_corrupt_rows_one_line_and_no_output(tmp_path, capsys, rows, header, expected) -> None:
    f = tmp_path / "bad.csv"
    _write(f, rows, header or ["t", "x_B", "y_B"])
    out = tmp_path / "out"
    code = main(["compare", "--contact", "engine", "--measured", str(f), "--json",
                 str(out / "c.json"), "--rrd", str(out / "c.rrd")])  # fmt: skip
    err = capsys.readouterr().err
    assert code == 2
    assert len(err.strip().splitlines()) == 1, err
    assert expected in err, err
    assert "Traceback" not in err
    assert not out.exists()


def test_file_start_pose_noise_adds_a_transient(noisy) -> None:
    # From the file's first pose (the default, --measured-start file) the 5 mm noise of
    # one sample tilts theta0 and beta0 by a few mrad, and the driver's transient adds to
    # the deviation: measured theta0 7.3 mrad, beta0 -22.3 mrad and RMS A 13.7, B 13.1,
    # D 13.2 mm, bounded here by 20 mm.
    path, _ = noisy
    m = read_measured_csv(path)
    pose = m.start_pose(TABLE3)
    assert abs(pose["theta0"]) < 0.03 and abs(pose["beta0"]) < 0.03, pose
    sc = Scenario(speed=m.mean_speed(1.0), theta0=pose["theta0"], beta0=pose["beta0"])
    exact = simulate_exact(sc, TABLE3, HODFDriver.for_scenario(sc, default_gains(TABLE3)))
    pairs = measured_pairs(m.to_trajectory(TABLE3, 1.0), {"exact": exact})
    for p in "ABD":
        rms = pairs["measured/exact"].cross_track[p].rms
        assert NOISE * 0.8 < rms < 0.02, (p, rms)


def test_start_pose_from_the_first_sample(tmp_path) -> None:
    f = tmp_path / "pose.csv"
    th, be = math.radians(10.0), math.radians(-5.0)
    l1, h, l2 = TABLE3.l1, TABLE3.h, TABLE3.l2
    xc, yc = -h * math.cos(th), -h * math.sin(th)
    xd, yd = xc - l2 * math.cos(th + be), yc - l2 * math.sin(th + be)
    row = [0.0, l1 * math.cos(th), l1 * math.sin(th), 0.0, 0.0, xd, yd]
    _write(f, [row, [1.0] + [v + 0.2 for v in row[1:]]])
    pose = read_measured_csv(f).start_pose(TABLE3)
    assert pose["theta0"] == pytest.approx(th, abs=1e-12)
    assert pose["beta0"] == pytest.approx(be, abs=1e-12)


def test_cli_compare_measured_table_json_and_recording(tmp_path, capsys) -> None:
    from pathlib import Path

    from rerun.chunk import RrdReader

    example = Path(__file__).parents[1] / "docs" / "examples" / "measured-lane-change.csv"
    j, r = tmp_path / "c.json", tmp_path / "c.rrd"
    # MuJoCo alone of the engines, at 1/120 s, half the default steps (CPU 7.3 s against
    # 13.6 s with both engines at 1/240 s; PyBullet's run at 1/120 s cost 1.9 s of the 2.8):
    # what is checked is the measured file's route through the command (a pair for every
    # model run, the JSON, the recording), which is the same for every engine, not the rigid
    # bodies' own figures (tests/test_comparison.py). The engine still has to finish its run
    # (at 1/100 s MuJoCo lifts a wheel).
    argv = [
        "compare",
        "--contact",
        "engine",
        "--models",
        "mujoco",
        "--measured",
        str(example),
        "--time-step",
        repr(1 / 120),
    ]
    assert main([*argv, "--json", str(j), "--rrd", str(r)]) == 0
    out = capsys.readouterr().out
    assert "models at 0.22 m/s (the file's mean)" in out
    import json

    doc = json.loads(j.read_text())
    pairs = doc["pairs"]
    assert {m: st["status"] for m, st in doc["status"].items() if m != "measured"} == dict.fromkeys(
        ("linear", "exact", "mujoco"), "ok"
    )
    for model in ("linear", "exact", "mujoco"):
        assert f"measured/{model}" in out
        ct = pairs[f"measured/{model}"]["cross_track"]
        assert set(ct) == {"A", "B", "D"}
    # 2 s sampling (0.44 m) adds chord error to the 5 mm noise: measured exact B 12.9 mm
    assert pairs["measured/exact"]["cross_track"]["B"]["rms"] < 0.02
    entities = set(RrdReader(r).store().schema().entity_paths())
    assert {"/top/measured/path/B", "/plots/deviation/measured_vs_exact/B"} <= entities


def test_measured_reverse_trailer_axle_only(tmp_path) -> None:
    # The reverse lane change recorded at D alone (a receiver on the trailer), 1 s apart
    # with 5 mm noise: its s runs along D's own points, negative in reverse.
    from kinematic.driver import reverse_gains
    from kinematic.scenarios import make_scenario

    sc = make_scenario("reverse-lane-change")
    drv = HODFDriver.for_scenario(sc, reverse_gains(TABLE3), guide="D", params=TABLE3)
    tr = simulate_exact(sc, TABLE3, drv)
    sel = np.searchsorted(tr["t"], np.arange(0.0, tr["t"][-1] + 1e-9, 1.0))
    rng = np.random.default_rng(3)
    rows = [[tr["t"][i], *(tr[c][i] + rng.normal(0.0, NOISE) for c in ("x_D", "y_D"))] for i in sel]
    f = tmp_path / "rev.csv"
    _write(f, rows, ["t", "x_D", "y_D"])
    m = read_measured_csv(f)
    assert m.points == ("D",) and m.start_pose(TABLE3) == {}
    mtraj = m.to_trajectory(TABLE3, -1.0)
    assert mtraj["s"][-1] < -29.0  # D travels about 30 m back; measured -29.92 m
    ct = measured_pairs(mtraj, {"exact": tr})["measured/exact"].cross_track
    assert set(ct) == {"D"}
    # measured RMS 4.8 mm
    assert abs(ct["D"].rms - NOISE) < 0.2 * NOISE, ct["D"].rms
