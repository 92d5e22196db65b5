"""The PyBullet rigid body against closed forms and the exact no-slip kinematic model.

Runs are shared through module-scoped fixtures; the whole file takes about 15 s.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from compare.metrics import cross_track
from kinematic import (
    HODFDriver,
    OpenLoopSteering,
    Scenario,
    VehicleParams,
    default_gains,
    simulate_exact,
)
from kinematic.trajectory import CHANNELS, Trajectory
from physics.sim import (
    DIAGNOSTIC_CHANNELS,
    PhysicsSettings,
    PhysicsSimulation,
    ackermann_angles,
    bicycle_angle,
    simulate_physics,
)
from physics.urdf_gen import WHEELS, VehicleBuild, generate_urdf

PARAMS = VehicleParams()
STRAIGHT = OpenLoopSteering(0.0)


def _finite(traj: Trajectory) -> bool:
    return all(np.isfinite(v).all() for v in (*traj.channels.values(), *traj.extra.values()))


def _lane_change(speed: float) -> tuple[Scenario, HODFDriver]:
    scenario = Scenario(speed=speed)  # the default 6 m lane change over 45 m
    return scenario, HODFDriver.for_scenario(scenario, default_gains(PARAMS))


@pytest.fixture(scope="module", params=[0.22, 4.0], ids=["0.22mps", "4mps"])
def straight(request: pytest.FixtureRequest) -> Trajectory:
    scenario = Scenario(speed=request.param, lane_width=0.0, distance=20.0)
    return simulate_physics(scenario, PARAMS, STRAIGHT)


@pytest.fixture(scope="module")
def lane_change() -> dict[str, Trajectory]:
    scenario, driver = _lane_change(0.22)
    return {
        "exact": simulate_exact(scenario, PARAMS, driver),
        "dt": simulate_physics(scenario, PARAMS, driver),
        "dt/2": simulate_physics(scenario, PARAMS, driver, PhysicsSettings(time_step=1 / 480)),
    }


# -- closed forms ------------------------------------------------------------------------
def test_straight_run_stays_straight(straight: Trajectory) -> None:
    v = straight.scenario["speed"]
    assert straight.ok, straight.message
    assert straight["s"][-1] >= 20.0
    assert abs(straight["y_B"][-1]) < 0.005  # m
    assert abs(math.degrees(straight["theta"][-1])) < 0.05  # deg
    after = straight["s"] > 1.0
    speed = np.diff(straight["s"]) / np.diff(straight["t"])  # path speed of B, per step
    assert np.abs(speed[after[1:]] / v - 1.0).max() < 0.005
    assert np.abs(straight["speed_B"][after] / v - 1.0).max() < 0.005
    assert _finite(straight)


def test_released_trailer_follows_the_open_loop_pole() -> None:
    """tan(beta/2) = tan(beta0/2) exp(-s/l2): Eq. (4)'s trailer pole, in the rigid body."""
    beta0 = math.radians(45.0)
    scenario = Scenario(speed=0.22, lane_width=0.0, distance=6.0, beta0=beta0)
    traj = simulate_physics(scenario, PARAMS, STRAIGHT)
    assert traj.ok, traj.message
    exact = 2.0 * np.arctan(math.tan(beta0 / 2) * np.exp(-traj["s"] / PARAMS.l2))
    assert np.degrees(np.abs(traj["beta"] - exact)).max() < 0.3  # deg
    assert abs(traj["beta"][-1]) < math.radians(2.0)  # it really decayed


def test_reverse_with_straight_steering_jackknifes() -> None:
    scenario = Scenario(speed=-0.5, lane_width=0.0, distance=30.0, beta0=math.radians(5.0))
    traj = simulate_physics(scenario, PARAMS, STRAIGHT)
    assert traj.status == "jackknife", traj.message
    assert "beta" in traj.message
    beta = np.abs(traj["beta"])
    assert beta[-1] > math.radians(80.0)
    assert np.all(np.diff(beta[::240]) > 0)  # grows over every 240 steps (0.5 m)
    assert traj["s"][-1] < -1.0 and np.all(np.diff(traj["s"]) <= 1e-12)  # reversing
    assert _finite(traj)


# -- cross-implementation agreement ------------------------------------------------------
@pytest.mark.parametrize("point", ["A", "B", "D"])
def test_slow_lane_change_agrees_with_exact_kinematics(
    lane_change: dict[str, Trajectory], point: str
) -> None:
    phys, exact = lane_change["dt"], lane_change["exact"]
    assert phys.ok, phys.message
    assert cross_track(phys, exact, point).max < 0.005  # m (measured about 1 mm)


@pytest.mark.parametrize("point", ["A", "B", "D"])
def test_halving_the_time_step_changes_the_deviation_by_under_1_mm(
    lane_change: dict[str, Trajectory], point: str
) -> None:
    exact = lane_change["exact"]
    full = cross_track(lane_change["dt"], exact, point).max
    half = cross_track(lane_change["dt/2"], exact, point).max
    assert abs(full - half) < 0.001  # m


def test_slow_lane_change_diagnostics(lane_change: dict[str, Trajectory]) -> None:
    phys = lane_change["dt"]
    assert phys.model == "physics"
    assert set(phys.extra) == set(DIAGNOSTIC_CHANNELS)
    assert _finite(phys)
    for axle in ("front", "rear", "trailer"):
        assert np.degrees(np.abs(phys[f"slip_{axle}"])).max() < 0.1  # deg, near no-slip
    loads = sum(phys[f"load_{w}"] for w in WHEELS)
    weight = phys.settings["total_mass"] * 9.81
    assert np.abs(loads / weight - 1.0).max() < 0.01
    v = phys.scenario["speed"]
    ay_kin = v**2 * np.tan(phys["alpha_actual"]) / PARAMS.l1  # V^2 kappa of B
    assert np.abs(phys["ay_B"] - ay_kin).max() < 0.002  # m/s^2 (peak about 0.008)
    assert np.abs(phys["alpha_actual"] - phys["alpha"]).max() < math.radians(0.1)
    assert phys["alpha"][0] == pytest.approx(phys.steering["gains"]["K2"] * -6.0)  # Eq. (6)


def test_geometry_of_the_recorded_points_matches_params() -> None:
    params = VehicleParams(l1=1.8, h=0.3, l2=2.2)  # a generated URDF, not the checked-in one
    scenario = Scenario(speed=1.0, lane_width=1.0, distance=3.0)
    driver = HODFDriver.for_scenario(scenario, default_gains(params))
    traj = simulate_physics(scenario, params, driver)
    assert traj.ok, traj.message
    xy = {p: traj.xy(p) for p in "ABCD"}
    for a, b, length in (("A", "B", params.l1), ("B", "C", params.h), ("C", "D", params.l2)):
        assert np.abs(np.linalg.norm(xy[a] - xy[b], axis=1) - length).max() < 1e-4  # m


# -- the physics answers to friction ------------------------------------------------------
def test_friction_matters_with_the_straight_start_at_6_mps() -> None:
    scenario, driver = _lane_change(6.0)
    exact = simulate_exact(scenario, PARAMS, driver)
    dev = {}
    for mu in (0.9, 3.0):
        traj = simulate_physics(
            scenario, PARAMS, driver, PhysicsSettings(friction=mu, start="straight")
        )
        assert traj.ok, traj.message
        dev[mu] = max(cross_track(traj, exact, p).max for p in "ABD")
    assert dev[0.9] >= 3.0 * dev[3.0]  # measured 0.124 m against 0.028 m


def test_hard_turn_at_speed_ends_cleanly() -> None:
    scenario = Scenario(speed=8.0, lane_width=0.0, distance=20.0)
    traj = simulate_physics(scenario, PARAMS, OpenLoopSteering(0.6), PhysicsSettings(friction=3.0))
    assert traj.status in ("wheel_off_ground", "rollover"), traj.status
    assert traj.message
    assert _finite(traj)


# -- determinism, settings and names -----------------------------------------------------
def test_repeat_runs_are_bit_identical() -> None:
    scenario = Scenario(speed=1.0, distance=4.0)
    driver = HODFDriver.for_scenario(scenario, default_gains(PARAMS))
    first = simulate_physics(scenario, PARAMS, driver)
    with PhysicsSimulation() as sim:
        second = sim.run(scenario, driver)
        third = sim.run(scenario, driver)  # the same client, world rebuilt
    for other in (second, third):
        assert len(other) == len(first)
        for name in (*CHANNELS, *first.extra):
            assert np.array_equal(first[name], other[name]), name


def test_missing_joint_raises_listing_expected_and_found(tmp_path: Path) -> None:
    path = tmp_path / "broken.urdf"
    path.write_text(generate_urdf().replace('joint name="hitch"', 'joint name="coupling"'))
    with pytest.raises(ValueError, match=r"'hitch'.*coupling"):
        with PhysicsSimulation(urdf_path=path):
            pass
    path.write_text(generate_urdf().replace('"trailer_left_wheel"', '"wheel_tl"'))
    with pytest.raises(ValueError, match=r"'trailer_left_wheel'.*wheel_tl"):
        with PhysicsSimulation(urdf_path=path):
            pass


def test_settings_validate_and_serialise() -> None:
    with pytest.raises(ValueError, match="time_step"):
        PhysicsSettings(time_step=0.5)
    with pytest.raises(ValueError, match="friction"):
        PhysicsSettings(friction=0.0)
    with pytest.raises(ValueError, match="start"):
        PhysicsSettings(start="rolling")
    with pytest.raises(ValueError, match="solver_iterations"):
        PhysicsSettings(solver_iterations=0)
    d = PhysicsSettings().to_dict()
    assert d["diagnostics_every"] == 12 and d["time_step"] == 1 / 240


@pytest.mark.parametrize("alpha", [-0.6, -0.1, 0.0, 0.2, math.radians(35)])
def test_ackermann_round_trip(alpha: float) -> None:
    build = VehicleBuild()
    left, right = ackermann_angles(alpha, PARAMS.l1, build.track_front)
    assert bicycle_angle(left, right, PARAMS.l1, build.track_front) == pytest.approx(
        alpha, abs=1e-12
    )
    # Both wheels aim perpendicular to the radius to one turn centre on the rear axle line.
    if alpha:
        radius = PARAMS.l1 / math.tan(alpha)
        assert PARAMS.l1 / math.tan(left) == pytest.approx(radius - build.track_front / 2)
        assert PARAMS.l1 / math.tan(right) == pytest.approx(radius + build.track_front / 2)
