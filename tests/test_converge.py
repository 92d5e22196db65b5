"""`trailer-xval converge` and campaigns.converge: one case at refined steps, through the
study layer, and the predictive check of the GCI."""

from __future__ import annotations

import contextlib
import io
import json
import re
from types import SimpleNamespace

import numpy as np
import pytest

from campaigns.converge import run_convergence, steer_delay
from cli.main import main
from compare.comparison import default_setup
from study.verification import richardson

POINTS = ("A", "B", "D")
# 5 m at 4 m/s: 1.25 s simulated, about 0.3 s for the three steps.
SHORT = [
    "--model",
    "pybullet",
    "--contact",
    "engine",
    "--speed",
    "4",
    "--distance",
    "5",
    "--jobs",
    "1",
]


def run(argv, capsys):
    code = main(argv)
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture(scope="module")
def short_runs(tmp_path_factory):
    """``converge SHORT --json`` on each engine, run once for the module (the JSON test and
    the steering-lag test read the same runs): engine -> (exit code, stdout, JSON path)."""
    runs = {}
    for engine in ("pybullet", "mujoco"):
        path = tmp_path_factory.mktemp(engine) / "new" / "c.json"  # its directory is created
        argv = ["converge", *SHORT, "--json", str(path)]
        argv[argv.index("pybullet")] = engine
        out = io.StringIO()
        with contextlib.redirect_stdout(out):
            code = main(argv)
        runs[engine] = code, out.getvalue(), path
    return runs


def test_converge_json_has_every_figure_per_point(short_runs):
    code, out, path = short_runs["pybullet"]
    assert code == 0
    res = json.loads(path.read_text())
    assert res["steps"] == [480, 960, 1920]
    for key in ("deviation", "ratio", "verdict", "observed_order", "extrapolated", "gci"):
        assert set(res[key]) == set(POINTS), key
    for p in POINTS:
        devs = res["deviation"][p]
        assert len(devs) == 3 and all(d > 0 for d in devs)
        # The stored figures are the formulas applied to the stored deviations.
        rich = richardson(res["steps"], devs, formal_order=res["formal_order"])
        assert res["ratio"][p] == rich.R
        assert res["extrapolated"][p] == rich.extrapolated
        assert res["gci"][p] == rich.gci
        assert res["verdict"][p] == rich.verdict
    # Measured over these 5 m: B 1.496 / 0.726 / 0.625 mm, R = 0.13, p = 2.9 (not within
    # 10 % of the formal order 1, so p = 1 with Fs = 3), f_ext 0.53 +- 0.30 mm.
    assert res["formal_order"] == 1.0  # PyBullet's semi-implicit Euler
    assert res["verdict"]["B"] == "monotone" and res["order_used"]["B"] == 1.0
    assert 0.0 < res["ratio"]["B"] < 0.3
    assert res["safety_factor"]["B"] == 3.0
    assert 0.0003 < res["extrapolated"]["B"] < 0.0008
    assert res["status"] == ["ok", "ok", "ok"]
    assert res["engine"] == "pybullet" and res["versions"]["pybullet"]
    assert res["time_steps"] == pytest.approx([1 / 480, 1 / 960, 1 / 1920], rel=1e-15)
    assert res["diagnostics_every"] == [24, 48, 96]  # 0.05 s at each step
    assert res["physics_settings"]["pybullet"]["contact_stiffness"] == 1e6
    # The printed table carries the same numbers.
    row_b = next(line for line in out.splitlines() if line.startswith("B "))
    assert f"{res['deviation']['B'][0]:.6f}" in row_b
    assert f"{res['extrapolated']['B']:.6f}" in row_b and f"{res['gci']['B']:.6f}" in row_b
    assert f"wrote {path}" in out


def test_four_levels_report_the_order_of_each_triple(capsys):
    code, out, _ = run(["converge", *SHORT, "--steps", "240", "480", "960", "1920"], capsys)
    assert code == 0
    # One line per point: the order of 240/480/960 and of 480/960/1920, and the verdict.
    lines = [line for line in out.splitlines() if "240/480/960: p" in line]
    assert len(lines) == 3
    for line in lines:
        assert "480/960/1920: p" in line
        assert re.search(r"p (stable|not stable)$", line)
    assert "extrapolated from the finest three steps, 480/960/1920" in out


def test_a_run_that_ends_early_is_the_verdict_failed(tmp_path, capsys):
    # Reverse with the steering straight: the trailer jackknifes at every step.
    path = tmp_path / "f.json"
    argv = ["converge", "--model", "pybullet", "--speed", "-0.5", "--open-loop-steer", "0"]
    argv += ["--beta0", "5", "--distance", "20", "--steps", "120", "240", "480", "--jobs", "1"]
    code, out, _ = run([*argv, "--json", str(path)], capsys)
    assert code == 0
    res = json.loads(path.read_text())
    assert res["status"] == ["jackknife"] * 3
    assert res["verdict"] == dict.fromkeys(POINTS, "failed")
    assert res["extrapolated"] is None and res["worst_extrapolated"] is None
    assert res["converged"] is True  # it fails at every step: that does not depend on it
    assert "not extrapolated: a run ended early (120/s jackknife" in out


@pytest.mark.parametrize(
    ("extra", "needle"),
    [
        (["--steps", "480", "960", "1500"], "--steps 480 960 1500 is not allowed: the refinement"),
        (["--steps", "480", "960"], "--steps 480 960 is not allowed: give three or more"),
        (["--steps", "1920", "960", "480"], "strictly ascending"),
        (["--steps", "10", "20", "40"], "in [20, 100000]"),
        (["--time-step", "0.001"], "--time-step 0.001 is not allowed with converge"),
        (["--steps", "480", "x", "1920"], "'x' is not an integer"),
    ],
)
def test_bad_converge_input_is_one_line_and_exit_code_2(
    extra, needle, tmp_path, monkeypatch, capsys
):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as exc:
        raise SystemExit(main(["converge", *SHORT, *extra, "--json", "c.json"]))
    assert exc.value.code == 2
    _, err = capsys.readouterr()
    lines = err.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], err
    assert "Traceback" not in err
    assert not list(tmp_path.iterdir())  # nothing written on bad input


def test_the_sweep_refuses_steps_with_single_step(capsys):
    code, _, err = run(["sweep", "--single-step", "--steps", "480", "960", "1920"], capsys)
    assert code == 2
    assert "--steps 480 960 1920 is not allowed with --single-step" in err


class _Run(SimpleNamespace):
    def __getitem__(self, name):
        return self.channels[name]


@pytest.mark.parametrize("tau", [0.0, 1.0, 1.5, 2.0, 3.25])
def test_steer_delay_recovers_a_known_lag(tau):
    # A smooth command and the same command tau steps late (linear between steps).
    i = np.arange(400.0)
    alpha = 0.3 * np.sin(i / 25.0) + 0.001 * i
    late = np.interp(i - tau, i, alpha)
    got = steer_delay(_Run(channels={"alpha": alpha}, extra={"alpha_actual": late}))
    assert got["steps"] == pytest.approx(tau, abs=1e-9)
    assert got["rms_rad"] < 1e-6  # the interpolation of a sine between steps: 1e-7 rad


def test_each_engines_steer_joints_lag_the_command(short_runs):
    """PyBullet's position motor closes the error in one step, at every step: its lag is
    one step, a time that shrinks with the step. MuJoCo's position servo (kp 1e5, critical
    damping) lags a fixed time, whatever the step: measured 4.05 ms, 0.97 steps at 240,
    1.94 at 480, 3.89 at 960 and 7.77 at 1920 steps per second."""
    lags = {}
    for engine, (code, _, path) in short_runs.items():
        assert code == 0
        res = json.loads(path.read_text())
        lags[engine] = np.array(res["steer_delay_steps"]) / np.array(res["steps"])  # s
        assert max(res["steer_delay_rms_rad"]) < 2e-5, res["steer_delay_rms_rad"]
    out = short_runs["pybullet"][1]
    assert "steer joints behind the command, steps: 480/s 1.00, 960/s 1.00, 1920/s 1.00" in out
    assert lags["pybullet"] * np.array([480, 960, 1920]) == pytest.approx([1, 1, 1], abs=0.01)
    assert lags["mujoco"] == pytest.approx([4.05e-3] * 3, rel=0.01)


@pytest.mark.slow
def test_the_gci_predicts_a_finer_run():
    """PyBullet at 4 m/s, the default lane change: f_ext and GCI from 480/960/1920; a
    separate run at 3840 steps per second lies within f_ext +- GCI at every point.

    Measured: A 6.296 / 3.243 / 1.751 mm, R 0.488, p 1.03 (within 10 % of the formal
    order 1: p = 1, Fs = 1.25), f_ext 0.26 +- 1.86 mm, and 1.078 mm at 3840; B 1.144 mm
    within 0.31 +- 1.87 mm; D 1.120 mm within 0.25 +- 1.90 mm. A GCI below 0.44-0.46 times
    this one would miss the finer run.

    The runs stop at 20 m, past every maximum (at s = 10.2-13.9 m): the figures are those
    of the whole 45 m lane change to the last digit, at 45 % of its CPU (4.2 s against
    9.5 s), in this process.
    """
    scenario, params, driver, settings, build = default_setup(4.0, {"distance": 20.0})
    conv = run_convergence(
        [("pybullet", 4.0)], scenario, params, driver, settings, build, (480, 960, 1920, 3840)
    )[("pybullet", 4.0)]
    assert [r.status for r in conv.rows] == ["ok"] * 4
    for p in POINTS:
        devs = [r.max_dev[p] for r in conv.rows]
        rich = richardson((480, 960, 1920), devs[:3], formal_order=conv.formal_order)
        assert rich.verdict == "monotone", (p, rich)
        assert 0.9 < rich.observed_order < 1.2, (p, rich)  # measured 1.02-1.03
        assert rich.low <= devs[3] <= rich.high, (p, devs, rich.extrapolated, rich.gci)
        # And it keeps converging from above, towards f_ext: between f_ext and f3.
        assert rich.extrapolated < devs[3] < devs[2], (p, devs, rich.extrapolated)
