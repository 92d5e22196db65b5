"""The vehicle presets (physics/vehicle_presets.py): ``--vehicle NAME`` is the ``[vehicle]``
section it stands for, and a preset without a build runs on the kinematic models only."""

from __future__ import annotations

import argparse
import json

import pytest

from campaigns.options import UserError, case_inputs, defaults, driver_gains, scenario, steering
from cli.main import main
from compare.metrics import cross_track
from kinematic.errors import InputError
from kinematic.exact import simulate_exact
from kinematic.params import VehicleParams
from physics.dynamic import brush_tyre, preset_friction, simulate_dynamic, tyre_preset
from physics.engine import engine_names
from physics.vehicle_presets import (
    KINEMATIC_MODELS,
    VEHICLES,
    vehicle_preset,
)

ENGINES = engine_names()
EXACT = ["simulate", "--model", "exact", "--speed", "1", "--distance", "12"]


def _csv(tmp_path, name, *argv) -> str:
    out = tmp_path / f"{name}.csv"
    assert main([*EXACT, *argv, "--out", str(out)]) == 0
    return out.read_text()


def test_table3_is_the_papers_geometry_and_the_default_run(tmp_path):
    p = vehicle_preset("table3")
    assert p.params() == VehicleParams()  # Table 3: l1 = 1.32, h = 0.42, l2 = 1.60 m
    assert p.build == {} and p.models == (*KINEMATIC_MODELS, "dynamic", "pybullet", "mujoco")
    assert _csv(tmp_path, "default") == _csv(tmp_path, "table3", "--vehicle", "table3")


def test_the_geometry_is_the_sources_arithmetic():
    # CommonRoad parameters_vehicle4: l_wb = a + b = 1.8 + 1.8, on-axle trailer, l_wb 8.1.
    cr = vehicle_preset("commonroad-semitrailer")
    assert (cr.l1, cr.h, cr.l2) == (3.6, 0.0, 8.1)
    # Chrono Kraz: drive tandem at -4.08 / -5.48, fifth wheel at -4.64, king pin at -0.04
    # and the trailer's axles at -6.32 / -7.63 / -8.94 (each group at its centre).
    kz = vehicle_preset("chrono-kraz-semitrailer")
    tandem = (4.08 + 5.48) / 2
    assert kz.l1 == pytest.approx(tandem, abs=1e-12)
    assert kz.h == pytest.approx(4.64 - tandem, abs=1e-12)  # -0.14: ahead of B
    assert kz.l2 == pytest.approx((6.32 + 7.63 + 8.94) / 3 - 0.04, abs=1e-12)
    # Chrono sedan + Ultra-Tow: axles at +-1.388, rear connector at -2.5, trailer 1.66.
    sd = vehicle_preset("chrono-sedan-trailer")
    assert (sd.l1, sd.l2) == (2.776, 1.66)
    assert sd.h == pytest.approx(2.5 - 1.388, abs=1e-12)
    # Chrono Gator + Ultra-Tow: axles at +-0.97, rear connector at -1, trailer 1.66.
    gt = vehicle_preset("chrono-gator-trailer")
    assert gt.l1 == pytest.approx(2 * 0.97, abs=1e-12) and gt.l2 == 1.66
    assert gt.h == pytest.approx(1.0 - 0.97, abs=1e-12)  # 3 cm behind the rear axle


def test_a_preset_is_its_config_section_written_out(tmp_path):
    for name in VEHICLES:
        cfg = tmp_path / f"{name}.toml"
        cfg.write_text(VEHICLES[name].section())
        by_file = _csv(tmp_path, f"{name}-file", "--config", str(cfg))
        assert by_file == _csv(tmp_path, f"{name}-option", "--vehicle", name), name
    assert by_file != _csv(tmp_path, "default")


def test_a_config_that_disagrees_with_its_preset_is_refused(tmp_path, capsys):
    cfg = tmp_path / "bad.toml"
    cfg.write_text('[vehicle]\nname = "commonroad-semitrailer"\nl1 = 3.6\nl2 = 8.0\n')
    assert main([*EXACT, "--config", str(cfg), "--out", str(tmp_path / "x.csv")]) == 2
    err = capsys.readouterr().err
    assert "[vehicle] l2 = 8.0 is not allowed with name = 'commonroad-semitrailer'" in err
    assert "the preset has l2 = 8.1" in err and len(err.splitlines()) == 1


def test_an_option_given_wins_over_the_preset(tmp_path):
    given = _csv(tmp_path, "given", "--vehicle", "commonroad-semitrailer", "--l2", "6.0")
    same = _csv(tmp_path, "same", "--l1", "3.6", "--hitch", "0", "--l2", "6.0")
    assert given == same


def test_a_preset_without_a_build_runs_on_the_kinematic_models_only(tmp_path, capsys):
    cr = vehicle_preset("commonroad-semitrailer")
    assert cr.build is None and cr.dynamic_build() is None and cr.models == KINEMATIC_MODELS
    _csv(tmp_path, "cr", "--vehicle", cr.name)
    assert json.loads((tmp_path / "cr.json").read_text())["status"] == "ok"
    for model in ("dynamic", "pybullet"):
        argv = ["simulate", "--model", model, "--vehicle", cr.name, "--out", "x.csv"]
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert "runs on the linear and exact models only" in err and len(err.splitlines()) == 1
    with pytest.raises(UserError, match="no rigid-body build"):
        case_inputs({"vehicle": "chrono-sedan-trailer"})  # a study runs the engines
    _, params, *_ = case_inputs({"vehicle": "table3", "l2": 2.0})
    assert params == VehicleParams(l2=2.0)


def test_the_kraz_runs_on_every_model_from_the_cli(tmp_path):
    kz = vehicle_preset("chrono-kraz-semitrailer")
    assert kz.build is not None and kz.models == (*KINEMATIC_MODELS, "dynamic", *ENGINES)
    out = tmp_path / "kz.csv"
    argv = ["simulate", "--vehicle", kz.name, "--speed", "2", "--distance", "5"]
    for model in ("dynamic", *ENGINES):
        assert main([*argv, "--model", model, "--tyre-preset", "truck80-tmeasy",
                     *(["--contact", "tyre"] if model != "dynamic" else []),
                     "--out", str(out)]) == 0  # fmt: skip
        meta = json.loads(out.with_suffix(".json").read_text())
        assert meta["status"] == "ok" and meta["params"]["h"] == -0.14, model  # ahead of B


def test_a_preset_built_from_parts_alone_runs_on_the_dynamic_model_only(tmp_path, capsys):
    sd = vehicle_preset("chrono-sedan-trailer")
    assert sd.build is None and sd.models == (*KINEMATIC_MODELS, "dynamic")
    out = tmp_path / "sd.csv"
    argv = ["simulate", "--model", "dynamic", "--vehicle", sd.name, "--speed", "2"]
    assert main([*argv, "--distance", "5", "--out", str(out)]) == 0
    assert json.loads(out.with_suffix(".json").read_text())["status"] == "ok"
    assert main([*argv, "--l2", "7", "--out", str(out)]) == 2
    assert "its masses are its source's parts, placed for" in capsys.readouterr().err
    assert main([*argv, "--tractor-mass", "900", "--out", str(out)]) == 2
    assert "--tractor-mass is not allowed" in capsys.readouterr().err
    mujoco = ["simulate", "--model", "mujoco", "--out", str(out)]
    for command in (mujoco, ["compare"], ["sweep", "--json", ""]):
        assert main([*command, "--vehicle", sd.name]) == 2
        err = capsys.readouterr().err
        assert "runs on the linear, exact and dynamic models only" in err
        assert len(err.splitlines()) == 1


def test_analyze_gives_the_kinematic_analysis_of_a_preset_without_a_build(capsys):
    assert main(["analyze", "--vehicle", "commonroad-semitrailer", "--json", "-"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["params"]["l1"] == 3.6 and "dynamic" not in res
    argv = ["analyze", "--tyre-preset", "tractor-mid", "--json", "-"]
    assert main([*argv, "--vehicle", "commonroad-semitrailer"]) == 2
    assert "no rigid-body build" in capsys.readouterr().err
    assert main([*argv, "--vehicle", "table3"]) == 0
    assert "dynamic" in json.loads(capsys.readouterr().out)


def test_an_unknown_preset_is_one_line():
    with pytest.raises(InputError, match="'truck' is not allowed: must be one of table3"):
        vehicle_preset("truck")
    with pytest.raises(SystemExit) as exit_:  # argparse's choices: one line, exit code 2
        main(["simulate", "--model", "exact", "--vehicle", "truck"])
    assert exit_.value.code == 2


def test_the_kraz_parts_sum_to_the_two_bodies_the_dynamic_model_takes():
    kz = vehicle_preset("chrono-kraz-semitrailer")
    m = kz.mass_properties()
    # Chrono 10.0.0: chassis 10000, front axle 581 + 2 x 68 + 2 x 14.705 + 5 + 5, pitman
    # arm 1.605, 10 wheels of 30 + 90, two rear axles of 717 + 2 x 14.705; the trailer
    # 20000 and three axles of 500 + 2 x 14.705 + 2 x (30 + 69.3).
    assert m.tractor_mass == pytest.approx(13450.835, abs=1e-9)
    assert m.trailer_mass == pytest.approx(22184.03, abs=1e-9)
    # Measured: COM 2.4217 m ahead of B, 6.1205 m behind C; Izz 53655 and 329066 kg m^2.
    assert m.tractor_com == pytest.approx(2.4217, abs=1e-4)
    assert m.trailer_com == pytest.approx(6.1205, abs=1e-4)
    assert m.tractor_yaw_inertia == pytest.approx(53654.6, abs=0.1)
    assert m.trailer_yaw_inertia == pytest.approx(329066.1, abs=0.1)
    assert vehicle_preset("commonroad-semitrailer").mass_properties() is None


def test_the_sedan_and_trailer_parts_sum_to_the_two_bodies():
    m = vehicle_preset("chrono-sedan-trailer").mass_properties()
    # Chrono 10.0.0: chassis 1550, steering link 1.889, four corners of spindle 1.103,
    # upright 1.397, arms 1.032 + 1.611, wheel 13.2 and tyre 11.5; the trailer 50, axle
    # tube 2, two spindles of 1 and two wheels of 6 + 2.
    assert m.tractor_mass == pytest.approx(1550 + 1.889 + 4 * (1.103 + 1.397 + 2.643 + 24.7))
    assert m.trailer_mass == pytest.approx(70.0, abs=1e-12)
    # Measured: COM 1.3890 m ahead of B (the chassis midway, the steering link ahead);
    # the trailer's at its axle, 1.66 m behind C; Izz 1360.9 and 20.16 kg m^2.
    assert m.tractor_com == pytest.approx(1.3890, abs=1e-4)
    assert m.trailer_com == pytest.approx(1.66, abs=1e-12)
    assert m.tractor_yaw_inertia == pytest.approx(1360.86, abs=0.01)
    assert m.trailer_yaw_inertia == pytest.approx(20.1602, abs=1e-4)


def test_the_gator_and_trailer_parts_sum_to_the_two_bodies():
    gt = vehicle_preset("chrono-gator-trailer")
    m = gt.mass_properties()
    # Chrono 10.0.0 gator/json: chassis 800, steering link 2, the front's spindle 3,
    # upright 1.5 and control arm 4 a side, the rear's spindle 3 a side, four wheels of
    # 11 + 9.3; the trailer is the sedan's Ultra-Tow.
    assert m.tractor_mass == pytest.approx(800 + 2 + 2 * (3 + 1.5 + 4) + 2 * 3 + 4 * 20.3)
    assert m.trailer_mass == pytest.approx(70.0, abs=1e-12)
    # Measured: COM 0.82137 m ahead of B (the chassis at 0.786, the front's parts ahead);
    # the trailer's at its axle, 1.66 m behind C; Izz 600.39 and 20.16 kg m^2.
    assert m.tractor_com == pytest.approx(0.82137, abs=1e-5)
    assert m.trailer_com == pytest.approx(1.66, abs=1e-12)
    assert m.tractor_yaw_inertia == pytest.approx(600.394, abs=1e-3)
    assert m.trailer_yaw_inertia == pytest.approx(20.1602, abs=1e-4)
    # TMeasy "Unloaded Radius": the Gator's front and rear, the Ultra-Tow's.
    assert gt.dynamic_build().wheel_radii == {"front": 0.28575, "rear": 0.3175, "trailer": 0.16}


def test_the_gator_runs_on_the_dynamic_model_and_not_on_the_engines(tmp_path, capsys):
    gt = vehicle_preset("chrono-gator-trailer")
    assert gt.build is None and gt.models == (*KINEMATIC_MODELS, "dynamic")
    out = tmp_path / "gt.csv"
    argv = ["simulate", "--model", "dynamic", "--vehicle", gt.name, "--speed", "2"]
    assert main([*argv, "--distance", "5", "--out", str(out)]) == 0
    meta = json.loads(out.with_suffix(".json").read_text())
    assert meta["status"] == "ok" and meta["params"]["h"] == 0.03
    assert main(["simulate", "--model", "pybullet", "--vehicle", gt.name, "--out", str(out)]) == 2
    assert "runs on the linear, exact and dynamic models only" in capsys.readouterr().err


def test_the_kraz_runs_on_the_dynamic_model_with_its_fifth_wheel_ahead_of_b():
    kz = vehicle_preset("chrono-kraz-semitrailer")
    params, mass = kz.params(), kz.mass_properties()
    geometry = {"l1": kz.l1, "hitch": kz.h, "l2": kz.l2, "speed": 2.0}
    a = argparse.Namespace(**(defaults() | geometry))
    sc = scenario(a)
    law = tyre_preset("truck80-tmeasy", params, mass)
    tyre = brush_tyre(law, params, mass, preset_friction("truck80-tmeasy"))
    dyn = simulate_dynamic(sc, params, steering(a, sc, driver_gains(a, params)), mass, tyre)
    exact = simulate_exact(sc, params, steering(a, sc, driver_gains(a, params)))
    assert dyn.status == "ok"
    worst = max(cross_track(dyn, exact, p).max for p in ("A", "B", "D"))
    assert worst == pytest.approx(0.0561, abs=2e-3)  # measured 0.0561 m (B), 2 m/s


def test_a_study_names_a_preset_as_a_config_file_does(tmp_path):
    from campaigns.studyfile import StudyFileError, load_study

    grid = '[[grid]]\nengine = ["pybullet"]\nspeed = [1.0]\n'
    bad = tmp_path / "bad.toml"
    bad.write_text('[vehicle]\nname = "commonroad-semitrailer"\nl2 = 8.0\n' + grid)
    with pytest.raises(StudyFileError, match=r"l2 = 8.0 is not allowed .* the preset has l2"):
        load_study(bad)
    good = tmp_path / "good.toml"
    good.write_text('[[grid]]\nengine = ["pybullet"]\n"vehicle.name" = ["table3"]\n')
    (point,) = load_study(good).points
    _, params, *_ = case_inputs(point.options, point.engine)
    assert params == VehicleParams()
