"""The CLI's scenarios (--scenario and its options) and configuration files (--config)."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest

from campaigns.config import SCHEMA, load_config
from cli.main import build_parser, explicit_options, main
from kinematic import Trajectory
from kinematic.driver import default_gains, steady_beta
from kinematic.params import VehicleParams

TABLE3 = VehicleParams()
GAINS = default_gains(TABLE3)


def run(argv, capsys):
    code = main(argv)
    out, err = capsys.readouterr()
    return code, out, err


def simulate(tmp_path, capsys, *options: str) -> Trajectory:
    out = tmp_path / "run.csv"
    code, _, err = run(["simulate", "--model", "exact", "--out", str(out), *options], capsys)
    assert code == 0, err
    return Trajectory.read_csv(out)


# -- --scenario ------------------------------------------------------------------------------
def test_steady_turn_from_the_command_line(tmp_path, capsys) -> None:
    # A 5 m circle to the right, 8 m: the scenario record names it, and the first command
    # is Eq. (6) on the path: atan(l1 kappa) + K3 (0 - beta_G), kappa = -1/5 1/m.
    traj = simulate(
        tmp_path, capsys, "--scenario", "steady-turn", "--radius", "5", "--direction", "right",
        "--distance", "8",
    )  # fmt: skip
    assert traj.scenario["name"] == "steady-turn" and traj.scenario["distance"] == 8.0
    assert traj.scenario["path"]["pieces"][0] | {"angle": 0} == {
        "arc": 5.0, "angle": 0, "turn": "right"
    }  # fmt: skip
    want = math.atan(-1.32 / 5) + GAINS.K3 * (0.0 - steady_beta(-0.2, TABLE3))
    assert traj["alpha"][0] == pytest.approx(want, abs=1e-12)


def test_path_file_of_the_line_is_the_default_lane_change(tmp_path, capsys) -> None:
    f = tmp_path / "lane.csv"
    f.write_text("x,y\n0,6\n30,6\n60,6\n")
    by_file = simulate(tmp_path, capsys, "--scenario", "path", "--path", str(f), "--distance", "45")
    lane = simulate(tmp_path, capsys)
    for p in "ABD":
        assert np.max(np.abs(by_file.xy(p) - lane.xy(p))) <= 1e-6  # measured: identical


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (
            ["simulate", "--model", "linear", "--scenario", "headland-turn"],
            r"its piecewise path is not allowed in the linear model: Table 1 applies",
        ),
        (
            ["simulate", "--model", "exact", "--scenario", "steady-turn", "--lane-width", "3"],
            r"--lane-width 3.0 is not allowed with --scenario steady-turn: it applies to "
            r"--scenario lane-change",
        ),
        (
            ["simulate", "--model", "exact", "--straight", "3"],
            r"--straight 3.0 is not allowed with --scenario lane-change",
        ),
        (["simulate", "--model", "exact", "--scenario", "path"], r"needs --path FILE.csv"),
        (
            ["simulate", "--model", "exact", "--scenario", "steady-turn", "--radius", "1.5"],
            r"radius 1.5 m at guide point B\) is not allowed: the hitch C would turn on",
        ),
        (
            ["simulate", "--model", "exact", "--scenario", "headland-turn", "--speed", "-1"],
            r"speed = -1.0 is not allowed for headland-turn",
        ),
    ],
)
def test_bad_scenarios_exit_2_with_one_line(tmp_path, capsys, argv, message) -> None:
    code, out, err = run([*argv, "--out", str(tmp_path / "x.csv")], capsys)
    assert code == 2 and out == ""
    assert len(err.strip().splitlines()) == 1
    assert re.search(message, err), err
    assert not (tmp_path / "x.csv").exists()


def test_bad_path_file_names_row_and_column(tmp_path, capsys) -> None:
    f = tmp_path / "p.csv"
    f.write_text("x,y\n0,0\n1,abc\n")
    code, _, err = run(
        ["simulate", "--model", "exact", "--scenario", "path", "--path", str(f), "--out", "o.csv"],
        capsys,
    )
    assert code == 2
    assert err.strip() == (
        f"trailer-xval simulate: error: {f}: row 3, column y: 'abc' is not allowed: "
        "must be a number"
    )


def test_compare_on_a_path_runs_exact_and_every_engine(tmp_path, capsys) -> None:
    # The headland turn at 2 m/s: no linear model (the path is curved), exact against each
    # engine, and whether each run completed (B within 5 cm of the path at the end).
    js = tmp_path / "c.json"
    code, out, err = run(
        [
            "compare",
            "--contact",
            "engine",
            "--scenario",
            "headland-turn",
            "--speed",
            "2",
            "--json",
            str(js),
        ],
        capsys,
    )
    assert code == 0, err
    assert "headland-turn R = 6 m left, legs 30 m" in out and "linear" not in out
    res = json.loads(js.read_text())
    from physics.engine import engine_names

    assert set(res["completion"]) == {"exact", *engine_names()}
    assert all(c["complete"] for c in res["completion"].values())
    assert res["response"] == {}  # overshoot past H means nothing on a path
    for name in engine_names():
        assert f"exact/{name}" in res["pairs"] and f"{name} " in out


# -- --config -----------------------------------------------------------------------------------
def write(tmp_path, text: str, name: str = "run.toml"):
    f = tmp_path / name
    f.write_text(text)
    return f


def test_config_file_sets_the_run_and_the_command_line_wins(tmp_path, capsys) -> None:
    (tmp_path / "paths").mkdir()
    (tmp_path / "paths" / "bend.csv").write_text("x,y\n0,0\n10,0\n20,1\n30,3\n")
    f = write(
        tmp_path,
        '[vehicle]\nl1 = 1.5\n[driver]\npreset = "single-unit"\nguide = "A"\n'
        '[scenario]\nname = "path"\npath = "paths/bend.csv"\nsmoothing = 1.0\nspeed = 2.0\n'
        "theta0_deg = 0.0\n",
    )
    # --speed 0.22 is the default value, given explicitly: it still wins over the file.
    traj = simulate(tmp_path, capsys, "--config", str(f), "--speed", "0.22")
    assert traj.scenario["speed"] == 0.22
    assert traj.params.l1 == 1.5 and traj.steering["guide"] == "A"
    assert traj.steering["gains"]["K3"] == 0.0  # the single-unit preset
    assert traj.scenario["path"]["smoothing"] == 1.0
    assert traj.scenario["path"]["source"] == str(tmp_path / "paths" / "bend.csv")
    # explicit --gains replace the file's choice of gains
    traj = simulate(tmp_path, capsys, "--config", str(f), "--gains", "-0.3", "-0.03", "-0.1")
    assert traj.steering["gains"] == {"K1": -0.3, "K2": -0.03, "K3": -0.1}
    assert traj.scenario["speed"] == 2.0


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("[scenery]\nradius = 3\n", r"\[scenery\] is not allowed: the sections are vehicle, "),
        ("[scenario]\nradious = 3\n", r"\[scenario\] radious = 3 is not allowed: the keys of "),
        ("[scenario]\nradius = -3\n", r"\[scenario\] radius = -3 is not allowed: must be > 0"),
        ('[scenario]\nname = "slalom"\n', r"name = 'slalom' is not allowed: must be one of "),
        ("[driver]\ngains = [1, 2]\n", r"gains = \[1, 2\] is not allowed: must be a list of th"),
        (
            '[driver]\ngains = [1, 2, 3]\npreset = "default"\n',
            r"\[driver\] gains and preset is not allowed: give at most one",
        ),
        ("[scenario]\nbeta0_deg = 90\n", r"beta0_deg = 90 is not allowed: must be in \(-90, 90"),
        ("[vehicle]\nl1 = true\n", r"l1 = True is not allowed: must be a number"),
        ("[vehicle\nl1 = 1\n", r"not valid TOML: "),
        ("scenario = 3\n", r"scenario = 3 is not allowed: must be a section \[scenario\]"),
    ],
)
def test_bad_config_files_exit_2_naming_the_key(tmp_path, capsys, text, message) -> None:
    f = write(tmp_path, text)
    code, out, err = run(["compare", "--config", str(f)], capsys)
    assert code == 2 and out == "" and len(err.strip().splitlines()) == 1
    assert str(f) in err and re.search(message, err), err


def test_config_speed_with_sweep_is_refused(tmp_path, capsys) -> None:
    f = write(tmp_path, "[scenario]\nspeed = 1.0\n")
    code, _, err = run(["sweep", "--config", str(f), "--speeds", "1"], capsys)
    assert code == 2
    assert "[scenario] speed = 1.0 is not allowed with sweep: give the speeds with --speeds" in err


def test_every_config_key_is_an_option_of_compare() -> None:
    # The schema maps keys to the command line's options: each must exist.
    args = build_parser().parse_args(["compare"])
    for section, keys in SCHEMA.items():
        for key, (dest, _) in keys.items():
            assert hasattr(args, dest), f"[{section}] {key} -> --{dest}"


def test_explicit_options_see_defaults_given_on_the_command_line() -> None:
    assert explicit_options(["compare", "--speed", "0.22", "--l1=1.32"]) == {"speed", "l1"}
    assert explicit_options(["compare"]) == set()


def test_the_example_config_files_load() -> None:
    examples = sorted((Path(__file__).parent.parent / "docs" / "examples").glob("*.toml"))
    assert examples
    for f in examples:
        cfg = load_config(f)
        assert cfg.values["scenario"]["name"]
