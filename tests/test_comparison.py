"""The comparison (compare.comparison): kinematic models and both engines, the function the
CLI and the README use."""

from __future__ import annotations

import json
import math

import conftest
import numpy as np
import pytest

from cli.main import main
from compare.comparison import PAIRS


@pytest.fixture(scope="module")
def default_comparison():
    """The paper's 6 m lane change at 0.22 m/s, eq6 start, 45 m, default driver, settings
    and build: ``compare_models(*default_setup(0.22))``, shared with the golden regression
    test (conftest.default_comparison)."""
    return conftest.default_comparison(0.22)


def test_the_pairs_come_from_the_engine_registry():
    assert PAIRS == (
        ("linear", "exact"), ("exact", "pybullet"), ("exact", "mujoco"), ("pybullet", "mujoco"),
    )  # fmt: skip


# Worst max over A, B, D, measured: exact/pybullet 0.77 mm (A; B 0.73, D 0.58), exact/mujoco
# 1.00 mm (D; A 0.88, B 0.93), pybullet/mujoco 1.19 mm (D; A 1.16, B 1.14); the bounds
# are about 2.5x. Counted: above 0.9997 for every pair and point.
AGREEMENT = {"exact/pybullet": 0.002, "exact/mujoco": 0.0025, "pybullet/mujoco": 0.003}  # m


@pytest.mark.parametrize("pair", list(AGREEMENT))
def test_each_engine_and_the_engines_agree_at_0_22(default_comparison, pair):
    pm = default_comparison.pairs[pair]
    for p in "ABD":
        assert pm.cross_track[p].max < AGREEMENT[pair], (p, pm.cross_track[p])
        assert pm.cross_track[p].counted > 0.95  # the paths overlap over the whole run


def test_linear_vs_exact_is_above_5_cm(default_comparison):
    pm = default_comparison.pairs["linear/exact"]
    for p in "ABD":
        # The small-angle error of Table 1 on a 6 m lane change (docs/errata.md, item 7).
        assert pm.cross_track[p].max > 0.05, (p, pm.cross_track[p])


def test_linear_vs_a_rigid_body_is_dominated_by_the_small_angle_error(default_comparison):
    from compare.comparison import pair_metrics

    trajs = default_comparison.trajectories
    lp = pair_metrics(trajs["linear"], trajs["pybullet"]).cross_track["B"].max
    le = default_comparison.pairs["linear/exact"].cross_track["B"].max
    ep = default_comparison.pairs["exact/pybullet"].cross_track["B"].max
    # Triangle inequality of the metric, up to the polyline discretisation (1e-4 m): why
    # linear/pybullet is no longer one of the pairs.
    assert abs(lp - le) <= ep + 1e-4


def test_response_metrics(default_comparison):
    resp = default_comparison.response()
    for name in ("linear", "exact", "pybullet", "mujoco"):
        settle = resp[name]["settling_distance"]
        # With a triple pole at -0.25 1/m the lane change settles to 1 % of H in about
        # 30-33 m of travel (measured 31.7 m linear, 32.2 m exact).
        assert settle is not None and 28.0 < settle < 36.0, (name, settle)
        assert 0.0 <= resp[name]["overshoot"] < 0.01  # a triple real pole does not overshoot


def test_json_records_everything_that_produced_it(default_comparison, tmp_path):
    d = default_comparison.to_dict()
    for key in ("params", "scenario", "steering", "physics_settings", "pairs", "versions"):
        assert key in d
    assert d["steering"]["gains"]["K2"] == pytest.approx(-0.033, abs=1e-12)
    assert d["physics_settings"]["pybullet"]["friction"] == 0.9
    assert d["physics_settings"]["mujoco"]["friction"] == 0.9
    assert d["physics_settings"]["mujoco"]["cone"] == "elliptic"
    for key in ("tractor-trailer-xval", "pybullet", "numpy", "scipy"):
        assert d["versions"][key]
    json.dumps(d, allow_nan=False)  # strict JSON: raises ValueError on any NaN or infinity


def test_angle_differences_are_small_but_measured(default_comparison):
    pm = default_comparison.pairs["exact/pybullet"]
    # At 0.22 m/s the rigid body's heading and trailer angle follow the no-slip model to
    # well under a degree; the figures are measured, not zero.
    assert 0.0 < pm.max_dtheta < math.radians(0.5)
    assert 0.0 < pm.max_dbeta < math.radians(0.5)
    assert abs(pm.final_dy_B) < 0.005


def test_compare_cli_prints_the_table_and_writes_json(tmp_path, capsys):
    out = tmp_path / "c.json"
    code = main(
        ["compare", "--contact", "engine", "--speed", "2", "--distance", "15", "--json", str(out)]
    )
    assert code == 0
    stdout = capsys.readouterr().out
    for label in ("linear/exact", "exact/pybullet", "exact/mujoco", "pybullet/mujoco"):
        assert label in stdout
    d = json.loads(out.read_text())
    assert set(d["pairs"]) == {"linear/exact", "exact/pybullet", "exact/mujoco", "pybullet/mujoco"}
    ep = d["pairs"]["exact/mujoco"]["cross_track"]
    assert set(ep) == {"A", "B", "D"}
    assert all(np.isfinite(ep[p]["max"]) for p in ep)
    assert d["scenario"]["speed"] == 2.0
