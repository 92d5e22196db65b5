"""The PyBullet adapter, run by the rig's loop, against closed forms and the exact model.

Runs are shared through module-scoped fixtures, and the default 0.22 m/s lane change (at
240 steps per second) with the other modules that check it (conftest.default_run).
Each bound states the figure measured beside it.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from pathlib import Path

import numpy as np
import pytest
from conftest import default_run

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
from physics.dynamic import static_axle_loads
from physics.loop import open_engine, run_on, simulate_rigid
from physics.rig import DIAGNOSTIC_CHANNELS, WHEELS, EndStatus, VehicleBuild, start_state
from physics.settings import PhysicsSettings
from physics.start import place
from physics.urdf_gen import generate_urdf

PARAMS = VehicleParams()
STRAIGHT = OpenLoopSteering(0.0)


def _finite(traj: Trajectory) -> bool:
    return all(np.isfinite(v).all() for v in (*traj.channels.values(), *traj.extra.values()))


def _lane_change(speed: float) -> tuple[Scenario, HODFDriver]:
    scenario = Scenario(speed=speed)  # the default 6 m lane change over 45 m
    return scenario, HODFDriver.for_scenario(scenario, default_gains(PARAMS))


@functools.cache
def _straight(speed: float) -> Trajectory:
    """20 m straight at ``speed``, the default settings; once per module."""
    return simulate_rigid(Scenario(speed=speed, lane_width=0.0, distance=20.0), PARAMS, STRAIGHT)


@pytest.fixture(scope="module", params=[0.22, 4.0], ids=["0.22mps", "4mps"])
def straight(request: pytest.FixtureRequest) -> Trajectory:
    return _straight(request.param)


@pytest.fixture(scope="module")
def lane_change() -> dict[str, Trajectory]:
    scenario, driver = _lane_change(0.22)
    # The default settings (1/240 s): simulate_rigid(scenario, PARAMS, driver), run once per
    # session (conftest.default_run).
    return {"exact": simulate_exact(scenario, PARAMS, driver), "dt": default_run("pybullet")}


# -- closed forms ------------------------------------------------------------------------
def test_straight_run_stays_straight(straight: Trajectory) -> None:
    v = straight.scenario["speed"]
    assert straight.ok, straight.message
    assert straight["s"][-1] >= 20.0
    # Drift over 20 m, measured: -3.34 mm and -0.0212 deg at 0.22 m/s, 0.056 mm and
    # 0.00051 deg at 4 m/s.
    y_bound, theta_bound = {0.22: (0.006, 0.03), 4.0: (0.00015, 0.0015)}[v]  # m, deg
    assert abs(straight["y_B"][-1]) < y_bound
    assert abs(math.degrees(straight["theta"][-1])) < theta_bound
    after = straight["s"] > 1.0
    speed = np.diff(straight["s"]) / np.diff(straight["t"])  # path speed of B, per step
    # measured 0.029 % at 0.22 m/s and 0.042 % at 4 m/s
    assert np.abs(speed[after[1:]] / v - 1.0).max() < 0.001
    assert np.abs(straight["speed_B"][after] / v - 1.0).max() < 0.001
    assert _finite(straight)


def test_released_trailer_follows_the_open_loop_pole() -> None:
    """tan(beta/2) = tan(beta0/2) exp(-s/l2): Eq. (4)'s trailer pole, in the rigid body."""
    beta0 = math.radians(45.0)
    scenario = Scenario(speed=0.22, lane_width=0.0, distance=6.0, beta0=beta0)
    traj = simulate_rigid(scenario, PARAMS, STRAIGHT)
    assert traj.ok, traj.message
    exact = 2.0 * np.arctan(math.tan(beta0 / 2) * np.exp(-traj["s"] / PARAMS.l2))
    assert np.degrees(np.abs(traj["beta"] - exact)).max() < 0.065  # deg (measured 0.022)
    assert abs(traj["beta"][-1]) < math.radians(2.0)  # it really decayed


def test_reverse_with_straight_steering_jackknifes_where_the_exact_model_does() -> None:
    scenario = Scenario(speed=-0.5, lane_width=0.0, distance=30.0, beta0=math.radians(5.0))
    traj = simulate_rigid(scenario, PARAMS, STRAIGHT)
    exact = simulate_exact(scenario, PARAMS, STRAIGHT)
    assert traj.status == EndStatus.JACKKNIFE == "jackknife", traj.message
    assert exact.status == "jackknife", exact.message
    # measured -4.737 m against the exact model's -4.729 m
    assert traj["s"][-1] == pytest.approx(exact["s"][-1], abs=0.025)
    assert "beta" in traj.message
    beta = np.abs(traj["beta"])
    assert beta[-1] > math.radians(80.0)
    assert np.all(np.diff(beta[::240]) > 0)  # grows over every 240 steps (0.5 m)
    assert np.all(np.diff(traj["s"]) <= 1e-12)  # reversing
    assert _finite(traj)


# -- cross-implementation agreement ------------------------------------------------------
@pytest.mark.parametrize("point", ["A", "B", "D"])
def test_slow_lane_change_agrees_with_exact_kinematics(
    lane_change: dict[str, Trajectory], point: str
) -> None:
    phys, exact = lane_change["dt"], lane_change["exact"]
    assert phys.ok, phys.message
    assert cross_track(phys, exact, point).max < 0.002  # m (measured 0.80-0.88 mm)


def test_at_0_22_the_straight_drift_changes_sign_with_the_step() -> None:
    """With the pitch-free hitch, PyBullet's engine contact at 0.22 m/s is not first-order in
    the step: the lane change's worst deviation over A, B, D is 0.88 mm at 1/240 s, 2.02 mm
    at 1/480 s, 0.72 mm at 1/960 s and 0.40 mm at 1/1920 s (the golden file's convergence
    block, made by ``python dev/regression.py``; docs/engines.md). What the suite checks is
    the cause: on a straight run the tractor yaws at a constant rate whose sign changes with
    the step, a drift of the contact and not a lag that shrinks with it. Measured at 10 m:
    -10.585 mdeg at 240 and +27.815 mdeg at 480 steps per s (+5.502 at 960). The 10 m at 480
    cost 1.7 s of CPU; the 45 m lane change at 480 that this test ran before, 10 s.
    With the yaw-only hitch the lane change gave 0.77, 0.45 and 0.19 mm, first-order."""
    straight = _straight(0.22)
    sc = Scenario(speed=0.22, lane_width=0.0, distance=10.0)
    half = simulate_rigid(sc, PARAMS, STRAIGHT, PhysicsSettings.from_options(time_step=1 / 480))
    assert half.ok, half.message
    at_10 = np.argmin(np.abs(straight["s"] - 10.0))
    full_mdeg = 1000 * math.degrees(straight["theta"][at_10])
    half_mdeg = 1000 * math.degrees(half["theta"][-1])
    assert -25.0 < full_mdeg < -4.0 and 10.0 < half_mdeg < 70.0  # measured -10.59, +27.82
    assert -0.8 < full_mdeg / half_mdeg < -0.2  # measured -0.381: halving the step flips it


def test_slow_lane_change_diagnostics(lane_change: dict[str, Trajectory]) -> None:
    phys = lane_change["dt"]
    assert phys.model == "pybullet"
    assert set(phys.extra) == set(DIAGNOSTIC_CHANNELS)
    assert _finite(phys)
    for axle in ("front", "rear", "trailer"):
        assert np.degrees(np.abs(phys[f"slip_{axle}"])).max() < 0.1  # deg, near no-slip
    loads = sum(phys[f"load_{w}"] for w in WHEELS)
    weight = phys.settings["total_mass"] * 9.81
    assert np.abs(loads / weight - 1.0).max() < 7e-5  # measured 2.2e-5
    v = phys.scenario["speed"]
    ay_kin = v**2 * np.tan(phys["alpha_actual"]) / PARAMS.l1  # V^2 kappa of B
    assert np.abs(phys["ay_B"] - ay_kin).max() < 0.002  # m/s^2 (peak about 0.008)
    assert np.abs(phys["alpha_actual"] - phys["alpha"]).max() < math.radians(0.1)
    assert phys["alpha"][0] == pytest.approx(phys.steering["gains"]["K2"] * -6.0)  # Eq. (6)


def test_geometry_of_the_recorded_points_matches_params() -> None:
    params = VehicleParams(l1=1.8, h=0.3, l2=2.2)  # a generated URDF, not the checked-in one
    scenario = Scenario(speed=1.0, lane_width=1.0, distance=3.0)
    driver = HODFDriver.for_scenario(scenario, default_gains(params))
    traj = simulate_rigid(scenario, params, driver)
    assert traj.ok, traj.message
    xy = {p: traj.xy(p) for p in "ABCD"}
    for a, b, length in (("A", "B", params.l1), ("B", "C", params.h), ("C", "D", params.l2)):
        # m: measured 2.4e-4 for A-B, the tractor's pitch on its contacts (1.6e-3 rad: the
        # rear wheels sink 4.2 mm, the front 2.1 mm, with the pitch-free hitch's loads)
        # times A's 0.15 m below B
        assert np.abs(np.linalg.norm(xy[a] - xy[b], axis=1) - length).max() < 6e-4


# -- the physics answers to friction ------------------------------------------------------
def test_friction_matters_with_the_straight_start_at_6_mps() -> None:
    scenario, driver = _lane_change(6.0)
    exact = simulate_exact(scenario, PARAMS, driver)
    dev = {}
    for mu in (0.9, 3.0):
        traj = simulate_rigid(
            scenario, PARAMS, driver, PhysicsSettings.from_options(friction=mu, start="straight")
        )
        assert traj.ok, traj.message
        dev[mu] = max(cross_track(traj, exact, p).max for p in "ABD")
    assert dev[0.9] >= 3.0 * dev[3.0]  # measured 0.124 m against 0.028 m


def test_hard_turn_at_speed_ends_cleanly() -> None:
    scenario = Scenario(speed=8.0, lane_width=0.0, distance=20.0)
    traj = simulate_rigid(
        scenario, PARAMS, OpenLoopSteering(0.6), PhysicsSettings.from_options(friction=3.0)
    )
    assert traj.status in ("wheel_off_ground", "rollover"), traj.status
    assert traj.message
    assert _finite(traj)


# -- determinism, settings and names -----------------------------------------------------
def test_repeat_runs_are_bit_identical() -> None:
    scenario = Scenario(speed=1.0, distance=4.0)
    driver = HODFDriver.for_scenario(scenario, default_gains(PARAMS))
    first = simulate_rigid(scenario, PARAMS, driver)
    with open_engine() as engine:
        second = run_on(engine, scenario, driver)
        third = run_on(engine, scenario, driver)  # same client, world rebuilt
    for other in (second, third):
        assert len(other) == len(first)
        for name in (*CHANNELS, *first.extra):
            assert np.array_equal(first[name], other[name]), name


def test_missing_joint_raises_listing_expected_and_found(tmp_path: Path) -> None:
    path = tmp_path / "broken.urdf"
    path.write_text(generate_urdf().replace('joint name="hitch"', 'joint name="coupling"'))
    with pytest.raises(ValueError, match=r"'hitch'.*coupling"):
        with open_engine(urdf_path=path):
            pass
    path.write_text(generate_urdf().replace('"trailer_left_wheel"', '"wheel_tl"'))
    with pytest.raises(ValueError, match=r"'trailer_left_wheel'.*wheel_tl"):
        with open_engine(urdf_path=path):
            pass


def test_the_read_pose_is_the_state_after_the_step() -> None:
    """C and D (trailer link, forward kinematics) agree with B, theta and beta of the same
    step. Read one step late they would lag by V dt = 17 mm at 4 m/s."""
    scenario = Scenario(speed=4.0, lane_width=2.0, distance=6.0)
    driver = HODFDriver.for_scenario(scenario, default_gains(PARAMS))
    traj = simulate_rigid(scenario, PARAMS, driver)
    assert traj.ok, traj.message
    theta, beta = traj["theta"], traj["beta"]
    x_c = traj["x_B"] - PARAMS.h * np.cos(theta)
    y_c = traj["y_B"] - PARAMS.h * np.sin(theta)
    x_d = traj["x_C"] - PARAMS.l2 * np.cos(theta + beta)
    y_d = traj["y_C"] - PARAMS.l2 * np.sin(theta + beta)
    # measured 4.3e-7 m for C and 2.1e-4 m for D (the trailer's pitch on its soft
    # contacts, its own since the hitch is free in pitch; 6.0e-5 m before); the same check
    # against the previous step's B gives 16.7 mm
    assert np.hypot(traj["x_C"] - x_c, traj["y_C"] - y_c).max() < 1.5e-6
    assert np.hypot(traj["x_D"] - x_d, traj["y_D"] - y_d).max() < 5e-4


def test_the_recorded_settings_are_the_ones_pybullet_holds() -> None:
    settings = PhysicsSettings.from_options(
        contact_stiffness=2e6, contact_damping=3e4, solver_iterations=7, friction=0.7
    )
    scenario = Scenario(speed=1.0, lane_width=0.0, distance=1.0)
    traj = simulate_rigid(scenario, PARAMS, STRAIGHT, settings)
    with open_engine("pybullet", settings=settings) as eng:
        held = eng.settings_in_use()
    assert {k: traj.settings[k] for k in held} == held
    assert held == {
        "time_step": 1 / 240,
        "solver_iterations": 7,
        "ground_friction": 1.0,
        "friction": 0.7,
        "contact_damping": 3e4,
        "contact_stiffness": 2e6,
        "contact": "engine",  # the wheels' friction is not 0 (the tyre's contact would be)
    }


def test_loads_at_rest_are_the_two_bodies_moment_balances() -> None:
    """The pitch-free hitch: at rest each axle carries the two bodies' moment balances
    (4257 / 8411 / 5186 N; the yaw-only hitch gave 5761 / 5923 / 6170 N), left and right
    alike (the prototype note's check), at the start and 1 s later, unbraked."""
    build = VehicleBuild()
    balances = static_axle_loads(PARAMS, build.mass_properties(PARAMS))
    start = start_state(Scenario(speed=0.22), PARAMS, build, 0.0, "no-slip")
    start = dataclasses.replace(
        start, speed=0.0, yaw_rate=0.0, hitch_rate=0.0, wheel_spins=dict.fromkeys(WHEELS, 0.0)
    )
    with open_engine("pybullet") as sim:
        place(sim, start, sim.rig.settle_time)
        for extra in (0.0, 1.0):
            for _ in range(round(extra / sim.rig.time_step)):
                sim.step()
            loads = sim.wheel_loads()
            for axle, expected in balances.items():
                left, right = loads[f"{axle}_left"], loads[f"{axle}_right"]
                # N: measured -1.6 / +2.0 / -0.7 at the start, -2.3 / +3.5 / -1.1 after 1 s
                # (the sinking of the soft contacts tilts the bodies a little)
                assert left + right == pytest.approx(expected, abs=8.0), (axle, extra)
                assert abs(left - right) < 1.0, (axle, extra)  # N: measured 0.26 at most
