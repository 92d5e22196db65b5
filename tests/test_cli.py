"""The trailer-xval CLI through main(argv): every subcommand, and bad input."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from cli.main import build_parser, main
from kinematic import HODFDriver, Scenario, Trajectory, VehicleParams, default_gains
from kinematic.exact import simulate_exact


def _key(z: complex):
    return (z.real, z.imag)


def run(argv, capsys):
    code = main(argv)
    out, err = capsys.readouterr()
    return code, out, err


def test_analyze_json_has_the_documented_keys_and_values(capsys):
    code, out, _ = run(["analyze", "--json", "-"], capsys)
    assert code == 0
    res = json.loads(out)
    for key in ("char_poly", "roots", "stable", "open_loop_poles", "gains", "versions"):
        assert key in res
    # Table 2 at V = 0.22 with the default design: l1 l2 = 2.112 leading coefficient.
    assert res["char_poly"][0] == pytest.approx(1.32 * 1.60, rel=1e-12)
    # Triple pole at -0.25 1/m: every root is -0.25 V = -0.055 1/s, to the 1e-4 relative
    # accuracy a triple root allows (cube root of machine precision).
    for re, im in res["roots"]:
        assert re == pytest.approx(-0.055, abs=1e-5)
        assert abs(im) < 1e-5
    assert res["stable"] is True
    assert res["gains"]["K2"] == pytest.approx(-0.033, abs=1e-12)
    assert [p[0] for p in res["open_loop_poles"]] == pytest.approx([0, 0, -0.22 / 1.6])


def test_analyze_reverse_reports_unstable_not_an_error(capsys):
    code, out, _ = run(["analyze", "--speed", "-0.22"], capsys)
    assert code == 0
    assert "closed loop: UNSTABLE" in out
    assert "UNSTABLE (jackknife)" in out


def test_analyze_poles_accepts_a_complex_pair(tmp_path, capsys):
    path = tmp_path / "a.json"
    code, _, _ = run(
        [
            "analyze",
            "--speed",
            "1",
            "--poles",
            "-0.2+0.1j",
            "-0.2-0.1j",
            "-0.3",
            "--json",
            str(path),
        ],
        capsys,
    )
    assert code == 0
    roots = sorted((complex(*r) for r in json.loads(path.read_text())["roots"]), key=_key)
    want = sorted([-0.3 + 0j, -0.2 + 0.1j, -0.2 - 0.1j], key=_key)
    # At V = 1 m/s the time-domain roots equal the distance-domain poles (1e-12: round-off).
    assert np.allclose(roots, want, atol=1e-12)


@pytest.mark.parametrize("model", ["linear", "exact"])
def test_simulate_writes_csv_and_json_that_read_back(model, tmp_path, capsys):
    out = tmp_path / f"{model}.csv"
    code, _stdout, _ = run(
        ["simulate", "--model", model, "--distance", "20", "--out", str(out)], capsys
    )
    assert code == 0
    traj = Trajectory.read_csv(out)
    assert traj.model == model
    meta = json.loads(out.with_suffix(".json").read_text())
    for key in ("params", "scenario", "steering", "settings"):
        assert key in meta
    for dist in ("tractor-trailer-xval", "pybullet", "numpy", "scipy"):
        assert meta["versions"][dist]  # every JSON the tool writes names what produced it
    assert traj["s"][-1] == pytest.approx(20.0, abs=1e-12)
    assert traj.scenario["distance"] == 20.0
    # Eq. (6): alpha(0) = K2 (y_B(0) - H) = -0.033 * -6 = 0.198 rad.
    assert traj["alpha"][0] == pytest.approx(0.198, abs=1e-12)
    if model == "exact":
        ref = simulate_exact(
            Scenario(distance=20.0),
            VehicleParams(),
            HODFDriver.for_scenario(Scenario(), default_gains(VehicleParams())),
        )
        assert np.array_equal(traj["y_B"], ref["y_B"])  # CSV written at repr precision


def test_simulate_angles_are_degrees_on_the_command_line(tmp_path, capsys):
    out = tmp_path / "o.csv"
    code, _, _ = run(
        [
            "simulate",
            "--model",
            "exact",
            "--open-loop-steer",
            "10",
            "--distance",
            "1",
            "--beta0",
            "20",
            "--out",
            str(out),
        ],
        capsys,
    )
    assert code == 0
    traj = Trajectory.read_csv(out)
    assert traj["alpha"][0] == pytest.approx(math.radians(10), abs=1e-15)
    assert traj["beta"][0] == pytest.approx(math.radians(20), abs=1e-15)


def test_simulate_unstable_gains_warn_and_still_write(tmp_path, capsys):
    out = tmp_path / "u.csv"
    code, _, err = run(
        ["simulate", "--model", "linear", "--gains", "1", "1", "1", "--out", str(out)], capsys
    )
    assert code == 0
    assert "unstable" in err
    traj = Trajectory.read_csv(out)
    assert traj.status == "diverged"
    assert np.all(np.isfinite(traj["y_B"]))


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["simulate", "--model", "linear", "--l1", "-1", "--out", "x.csv"], "--l1"),
        (["simulate", "--model", "exact", "--speed", "0", "--out", "x.csv"], "--speed"),
        (["simulate", "--model", "exact", "--speed", "abc", "--out", "x.csv"], "abc"),
        (["simulate", "--model", "bogus", "--out", "x.csv"], "bogus"),
        (["simulate", "--model", "exact", "--speed", "99", "--out", "x.csv"], "speed = 99"),
        (["simulate", "--model", "exact", "--beta0", "95", "--out", "x.csv"], "beta0"),
        (["simulate", "--model", "exact", "--friction", "2", "--out", "x.csv"], "--friction"),
        (["analyze", "--poles", "-0.2+0.1j", "-0.2-0.3j", "-0.3"], "conjugate pair"),
        (["analyze", "--poles", "-0.2", "x", "-0.3"], "'x'"),
        (["analyze", "--steer"], "--steer"),
        (["sweep", "--speeds", "1", "nan"], "nan"),
        (["sweep", "--jobs", "0"], "--jobs"),
        (["compare", "--distance", "-5"], "--distance"),
        (["frobnicate"], "frobnicate"),
        # Angle options are checked, and reported, in degrees.
        (["simulate", "--model", "exact", "--steer-limit", "90", "--out", "x.csv"], "'90' deg"),
        (["simulate", "--model", "exact", "--theta0", "200", "--out", "x.csv"], "'200' deg"),
        (
            ["simulate", "--model", "exact", "--open-loop-steer", "-90", "--out", "x.csv"],
            "(-90, 90) deg",
        ),
        (["simulate", "--model", "physics", "--steer-rate", "1e9", "--out", "x.csv"], "'1e9' deg"),
        (["sweep", "--jobs", "1000"], "[1, 64]"),
        (["analyze", "--speed", "1e308"], "speed = 1e+308"),
        # A screenshot is a PNG: any other name is refused before the run.
        (["compare", "--screenshot", "x.jpg"], "--screenshot: 'x.jpg' is not allowed"),
        (["compare", "--screenshot", "x"], "'x' is not allowed: the name must end in .png"),
        (["simulate", "--model", "exact", "--speed", "1e-6", "--out", "x.csv"], "[0.001, 50]"),
        # 45 m at 1 mm/s is 10.8 million physics steps: refused, not a MemoryError.
        (["simulate", "--model", "physics", "--speed", "0.001", "--out", "x.csv"], "steps"),
    ],
)
def test_bad_input_is_one_line_and_exit_code_2(argv, needle, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as exc:
        code = main(argv)
        raise SystemExit(code)
    assert exc.value.code == 2
    _out, err = capsys.readouterr()
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert needle in lines[0]
    assert "Traceback" not in err
    assert not list(tmp_path.iterdir())  # nothing written on bad input


@pytest.mark.parametrize(
    ("argv", "written"),
    [
        ("analyze --json new/a/an.json", ["new/a/an.json"]),
        ("simulate --model exact --distance 1 --out new/b/x.csv", ["new/b/x.csv", "new/b/x.json"]),
        (
            "compare --speed 4 --distance 2 --json new/c/c.json --rrd new/d/c.rrd",
            ["new/c/c.json", "new/d/c.rrd"],
        ),
        (  # --quick: the tyre section alone writes the same three files (0.5 s, not 1.8 s)
            "sweep --quick --speeds 4 --distance 2 --jobs 1 --no-progress --json new/e/s.json "
            "--csv new/f/s.csv --rrd new/g/s.rrd",
            ["new/e/s.json", "new/f/s.csv", "new/g/s.rrd"],
        ),
    ],
    ids=["analyze", "simulate", "compare", "sweep"],
)
def test_every_output_file_gets_its_missing_directories(argv, written, tmp_path, monkeypatch):
    # The one rule for every command (README, "The CLI"): parent directories are created.
    monkeypatch.chdir(tmp_path)
    assert main(argv.split()) == 0
    for rel in written:
        assert (tmp_path / rel).stat().st_size > 0, rel


@pytest.mark.parametrize(
    ("argv", "option"),
    [
        (["analyze", "--json", "f/a.json"], "--json 'f/a.json'"),
        (["simulate", "--model", "exact", "--out", "f/g/x.csv"], "--out 'f/g/x.csv'"),
        (["compare", "--json", "f/c.json"], "--json 'f/c.json'"),
        (["compare", "--rrd", "f/c.rrd"], "--rrd 'f/c.rrd'"),
        (["sweep", "--json", "", "--rrd", "", "--csv", "f/s.csv"], "--csv 'f/s.csv'"),
    ],
    ids=["analyze", "simulate", "compare-json", "compare-rrd", "sweep"],
)
def test_an_output_directory_that_cannot_be_made_is_one_line(
    argv, option, tmp_path, monkeypatch, capsys
):
    # A file stands where the directory would go: refused before any run, exit code 2.
    monkeypatch.chdir(tmp_path)
    (tmp_path / "f").write_text("")
    code = main(argv)
    _, err = capsys.readouterr()
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert option in lines[0] and "cannot be created" in lines[0]
    assert [p.name for p in tmp_path.iterdir()] == ["f"]  # nothing else written


def test_compare_screenshot_keeps_the_rrd_only_if_asked(tmp_path, monkeypatch, capsys):
    import compare.rerun_log as rerun_log

    rendered = []

    def fake_render(rrd_path, png_path, **kwargs):  # no Vulkan needed for this test
        rrd_path = Path(rrd_path)
        assert rrd_path.stat().st_size > 0  # the recording is complete when it is rendered
        rendered.append(rrd_path)
        Path(png_path).write_bytes(b"\x89PNG\r\n\x1a\n")
        return Path(png_path)

    monkeypatch.setattr(rerun_log, "render_screenshot", fake_render)
    monkeypatch.chdir(tmp_path)
    run_args = ["compare", "--speed", "4", "--distance", "2"]

    def files():
        return sorted(str(p.relative_to(tmp_path)) for p in tmp_path.rglob("*") if p.is_file())

    assert main([*run_args, "--screenshot", "pics/a.png"]) == 0
    assert files() == ["pics/a.png"]  # no .rrd beside it
    assert not rendered[0].exists()  # the temporary recording is gone
    assert "rrd" not in capsys.readouterr().out
    assert main([*run_args, "--screenshot", "pics/b.PNG", "--rrd", "rec/b.rrd"]) == 0
    assert rendered[1] == Path("rec/b.rrd")  # the asked-for recording is the one rendered
    assert files() == ["pics/a.png", "pics/b.PNG", "rec/b.rrd"]
    assert "wrote rec/b.rrd" in capsys.readouterr().out


def test_simulate_physics_csv_adds_the_diagnostics(tmp_path, capsys):
    out = tmp_path / "p.csv"
    code, _, err = run(
        [
            "simulate",
            "--model",
            "physics",
            "--contact",
            "engine",
            "--speed",
            "2",
            "--distance",
            "5",
            "--friction",
            "1.2",
            "--steer-rate",
            "90",
            "--time-step",
            "0.002",
            "--physics-start",
            "straight",
            "--trailer-mass",
            "400",
            "--out",
            str(out),
        ],
        capsys,
    )
    assert code == 0, err
    assert err == ""  # nothing on stderr for a good run (PyBullet's banner is silenced)
    traj = Trajectory.read_csv(out)
    for name in (
        "alpha_actual",
        "slip_front",
        "slip_rear",
        "slip_trailer",
        "ay_B",
        "load_rear_left",
    ):
        assert name in traj.extra and np.all(np.isfinite(traj.extra[name]))
    st = traj.settings
    assert st["friction"] == 1.2
    assert st["time_step"] == 0.002
    assert st["steer_rate"] == pytest.approx(math.radians(90), rel=1e-12)  # deg/s on the CLI
    assert st["start"] == "straight"
    # 5 m at 2 m/s in 2 ms steps: about 1250 samples, one per physics step.
    assert 1200 < len(traj) < 1300
    # The trailer mass reached the rigid body: the trailer wheels carry less than by default
    # (2 x 15 kg wheels + 400 kg body instead of 570 kg).
    loads = traj.extra["load_trailer_left"] + traj.extra["load_trailer_right"]
    assert float(np.median(loads)) < 0.9 * (570 + 30) * 9.81


def test_the_dynamic_model_from_the_cli(tmp_path, capsys):
    out = tmp_path / "d.csv"
    argv = ["simulate", "--model", "dynamic", "--speed", "2", "--distance", "5"]
    assert main([*argv, "--tyre-preset", "tractor-low", "--out", str(out)]) == 0
    meta = json.loads(out.with_suffix(".json").read_text())
    assert meta["model"] == "dynamic" and meta["status"] == "ok"
    assert "Nakao and Tanabe 1972" in meta["settings"]["tyre"]["source"]
    capsys.readouterr()
    assert main(["analyze", "--cornering-stiffness", "3e4", "6e4", "3e4", "--json", "-"]) == 0
    dyn = json.loads(capsys.readouterr().out)["dynamic"]
    assert len(dyn["closed_loop"]) == 6 and len(dyn["open_loop"]) == 4
    assert set(dyn["critical_speeds"]) == {
        "open_loop_oscillatory", "open_loop_unstable", "closed_loop_unstable",
    }  # fmt: skip
    code = main(["simulate", "--model", "exact", "--tyre-preset", "tractor-mid", "--out", "x.csv"])
    assert code == 2
    assert "--tyre-preset applies to --model dynamic only" in capsys.readouterr().err


MJ = ["simulate", "--model", "mujoco", "--out", "x.csv"]
PB = ["simulate", "--model", "pybullet", "--out", "x.csv"]


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        # What MuJoCo would replace or clamp (physics/settings.py cites each rule).
        ([*MJ, "--solref", "0", "1"], "solref = (0, 1) is not allowed: must be (timeconst > 0"),
        ([*MJ, "--solimp", "2", "0.95", "0.001", "0.5", "2"], "solimp[0] (dmin) = 2.0 is not"),
        ([*MJ, "--solimp", "0.9", "0.95", "0.001", "0.5", "0.5"], "solimp[4] (power) = 0.5"),
        ([*MJ, "--solref", "0.005", "1"], "solref[0] (timeconst) = 0.005 is not allowed with"),
        ([*MJ, "--time-step", "0.02"], "must be >= 2 * time_step = 0.04 s"),
        (["converge", "--model", "mujoco", "--steps", "60", "120", "240"], "time_step = 0.0166667"),
        (["compare", "--solref", "0", "1"], "solref = (0, 1) is not allowed"),
        # An option the chosen engine does not take.
        ([*PB, "--solref", "0", "1"], "--solref is a MuJoCo setting; the pybullet model does not"),
        ([*PB[:2], "physics", *PB[3:], "--cone", "elliptic"], "--cone is a MuJoCo setting"),
        ([*MJ, "--contact-stiffness", "1e7"], "--contact-stiffness is a PyBullet setting; the mu"),
        (["sweep", "--models", "pybullet", "--iterations", "5"], "--iterations is a MuJoCo"),
        (["tyre", "--models", "mujoco", "--contact-damping", "1e3"], "--contact-damping is a Py"),
        (["converge", "--model", "pybullet", "--integrator", "euler"], "--integrator is a MuJoCo"),
    ],
)
def test_an_engine_setting_it_would_not_use_is_one_line_and_exit_code_2(
    argv, needle, capsys, tmp_path, monkeypatch
):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    _out, err = capsys.readouterr()
    lines = err.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], err
    assert not list(tmp_path.iterdir())  # refused before anything ran or was written


@pytest.mark.parametrize("command", ["sweep", "tyre"])
def test_engines_is_a_deprecated_alias_of_models_with_one_warning_line(
    command, capsys, tmp_path, monkeypatch
):
    """--engines still chooses the models (here pybullet alone, so a MuJoCo setting is
    refused) and says once, on stderr, that it is deprecated."""
    monkeypatch.chdir(tmp_path)
    assert main([command, "--engines", "pybullet", "--iterations", "5"]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert lines == [
        f"trailer-xval {command}: warning: --engines is deprecated, use --models",
        f"trailer-xval {command}: error: --iterations is a MuJoCo setting; the pybullet model "
        "does not take it",
    ]
    assert build_parser().parse_args([command, "--engines", "mujoco"]).models == ["mujoco"]


def test_a_config_files_engine_setting_is_named_by_its_file_and_key(capsys, tmp_path):
    config = tmp_path / "c.toml"
    config.write_text("[physics]\nsolref = [0.01, 1.0]\n")
    assert main([*PB, "--config", str(config)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.endswith(f"{config}: [physics] solref is a MuJoCo setting; the pybullet model "
                        "does not take it")  # fmt: skip


@pytest.mark.parametrize(
    "argv",
    [
        "compare --solref 0.01 1 --contact-stiffness 2e6",
        "sweep --solref 0.01 1 --contact-stiffness 2e6",
        "tyre --models mujoco pybullet --iterations 50 --contact-damping 1e3",
        "simulate --model mujoco --solref -1e5 -100 --out x.csv",  # the direct format
        "simulate --model pybullet --time-step 0.02 --out x.csv",  # MuJoCo's solref not run
    ],
)
def test_a_command_takes_every_setting_of_the_engines_it_runs(argv):
    from cli.common import check_engine_options
    from cli.main import build_parser

    check_engine_options(build_parser().parse_args(argv.split()))  # no error


def test_simulate_writes_its_csv_with_csv_or_the_kept_out(tmp_path, monkeypatch, capsys):
    """--csv FILE.csv is the trajectory file; --out, its old spelling, still works; both at
    once is one line and exit 2 (study's --out is a directory: --out-dir)."""
    monkeypatch.chdir(tmp_path)
    base = ["simulate", "--model", "exact", "--distance", "5"]
    assert main([*base, "--csv", "a.csv"]) == 0
    assert main([*base, "--out", "b.csv"]) == 0
    assert (tmp_path / "a.csv").read_text() == (tmp_path / "b.csv").read_text()
    capsys.readouterr()
    with pytest.raises(SystemExit) as exit_:
        main([*base, "--csv", "c.csv", "--out", "d.csv"])
    assert exit_.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "not allowed with argument" in err[0], err


@pytest.mark.parametrize("error", [RuntimeError, ValueError])
def test_an_internal_error_is_not_turned_into_a_usage_error(error, monkeypatch, capsys):
    """Only InputError is bad input (one line, exit 2); a plain ValueError or any other
    exception from inside a campaign is a bug and leaves main with its traceback."""
    import campaigns.analysis

    def broken(*args, **kwargs):
        raise error("an injected internal error")

    monkeypatch.setattr(campaigns.analysis, "analysis", broken)
    with pytest.raises(error, match="an injected internal error"):
        main(["analyze"])
    assert "error:" not in capsys.readouterr().err


def test_an_internal_error_exits_1_with_the_traceback(tmp_path):
    """The installed command's view of the same: exit code 1 and a traceback on stderr."""
    import subprocess
    import sys

    script = (
        "import sys, campaigns.analysis as m\n"
        "def broken(*a, **k):\n"
        "    raise ValueError('an injected internal error')\n"
        "m.analysis = broken\n"
        "from cli.main import main\n"
        "sys.exit(main(['analyze']))\n"
    )
    run = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, cwd=tmp_path,
        env={**__import__("os").environ, "PYTHONPATH": str(Path(__file__).parents[1])},
    )  # fmt: skip
    assert run.returncode == 1
    assert "Traceback (most recent call last)" in run.stderr
    assert run.stderr.strip().endswith("ValueError: an injected internal error")
