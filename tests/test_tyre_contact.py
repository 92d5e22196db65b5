"""The rigid bodies' tyre contact (physics/tyre_contact.py), alone and on MuJoCo.

The force element is checked on synthetic samples against the law of physics/tyre.py; on
MuJoCo against the two bodies' moment balances (loads), mj_objectVelocity (the carrier's
velocity), the dynamic model's closed-form steady state and its lane change (issue 22,
"What must hold" 1-4). Each bound is about 2-3x the figure measured at 1/240 s with the
tractor-mid preset and the steering servo's default kp = 1e5, the figure beside it.
"""

from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from campaigns.tyre_check import (
    dynamic_figure,
    largest_move,
    rigid_figure,
    saturation_run,
    steady_turn_check,
)
from cli.main import main
from kinematic import HODFDriver, Scenario, VehicleParams, default_gains
from kinematic.errors import InputError
from kinematic.trajectory import vehicle_state
from physics.dynamic import static_axle_loads
from physics.loop import open_engine, stand
from physics.rig import WHEELS, RigSettings, VehicleBuild, start_state
from physics.settings import PhysicsSettings
from physics.start import place
from physics.tyre import (
    LoadSensitivity,
    damping_weight,
    force_and_rate,
    friction_circle,
    lateral_force,
)
from physics.tyre_contact import (
    DRIVEN,
    TyreContact,
    TyreForces,
    check_step,
    step_limit,
    step_radius,
)
from tests.conftest import property_settings

PARAMS = VehicleParams()
BUILD = VehicleBuild()
MID = TyreContact.from_preset("tractor-mid")
MASS = BUILD.total_mass
G = 9.81


def _sample(vx: float, vy: float, heading: float = 0.0, f_z: float = 3000.0) -> list[float]:
    """Every wheel moving at (vx, vy) with one heading and load."""
    c, s = math.cos(heading), math.sin(heading)
    return [vx, vy, c, s, f_z] * len(WHEELS)


def _settings(tyre: TyreContact = MID, steps: int = 240) -> PhysicsSettings:
    return PhysicsSettings(rig=RigSettings(time_step=1.0 / steps, tyre=tyre))


# -- the force element alone ------------------------------------------------------------
def test_free_wheels_get_no_drive_and_the_driven_ones_the_speed_error() -> None:
    forces = TyreForces(MID, 1 / 240, MASS).forces(_sample(0.9, 0.0), speed=1.0)
    for n in range(len(WHEELS)):
        fx, fy = forces[2 * n], forces[2 * n + 1]
        assert fy == 0.0  # no slip, no deflection yet: no lateral force
        if n in DRIVEN:  # half of m / drive_time times the 0.1 m/s error each, N
            assert fx == pytest.approx(0.5 * MASS / MID.drive_time * 0.1, rel=1e-12)
        else:
            assert fx == 0.0


def test_the_force_is_turned_into_the_fixed_frame_by_the_wheels_heading() -> None:
    heading = math.radians(30.0)
    c, s = math.cos(heading), math.sin(heading)
    # 2 m/s along the heading plus 0.1 m/s to its left, one step after a deflection.
    contact = TyreForces(MID, 1 / 240, MASS)
    sample = [2.0 * c - 0.1 * s, 2.0 * s + 0.1 * c, c, s, 3000.0] * len(WHEELS)
    contact.forces(sample, speed=2.0)
    u = contact.u[0]
    forces = contact.forces(sample, speed=2.0)
    fy = lateral_force(u, 2.0, 0.1, 3000.0, MID.wheels()[0])
    assert fy < 0.0  # opposes the slip to the left
    assert forces[0] == pytest.approx(-fy * s, rel=1e-12)  # front wheel: no drive
    assert forces[1] == pytest.approx(fy * c, rel=1e-12)


def test_the_lateral_force_relaxes_as_one_minus_exp_of_distance() -> None:
    # A step in slip at v_x = 2 m/s (above the damping's 1 m/s, weight 0): the force after
    # rolling s is (1 - exp(-s / sigma)) of the steady force, to the implicit Euler step.
    v, z, dt = 2.0, 0.01, 1 / 2400
    contact = TyreForces(MID, dt, MASS)
    sample = _sample(v, v * z)
    sigma, tp = MID.relaxation_length[0], MID.wheels()[0]
    for n in range(1, 1201):  # 1 m of travel
        fy = contact.forces(sample, speed=v)[1]
        s = (n - 1) * v * dt  # the force of step n is that of the deflection after n - 1
        if n in (121, 361, 1201):  # 0.1, 0.3, 1.0 m
            u = sigma * z * (1.0 - math.exp(-s / sigma))
            assert fy == pytest.approx(lateral_force(u, v, v * z, 3000.0, tp), rel=2e-3)
            assert contact.u[0] / (sigma * z) == pytest.approx(
                1.0 - math.exp(-(s + v * dt) / sigma), abs=1e-3
            )  # measured 5e-4 (implicit Euler at 0.8 mm a step)


def test_the_friction_circle_scales_both_forces_and_holds_the_integral() -> None:
    contact = TyreForces(MID, 1 / 240, MASS)
    sample = _sample(0.0, 0.0, f_z=500.0)
    forces = contact.forces(sample, speed=5.0)  # asks 0.5 * 1820 / 0.05 * 5 = 91 kN
    rear = forces[2 * DRIVEN[0] : 2 * DRIVEN[0] + 2]
    assert math.hypot(*rear) == pytest.approx(MID.friction * 500.0, rel=1e-12)
    assert contact.saturated[DRIVEN[0]] < 1.0
    assert contact.integral == 0.0  # anti-windup: not integrated while the drive slides


def test_the_load_sensitivity_takes_each_wheels_own_load() -> None:
    # TMeasy's two-point form: k at F_zN, r k at 2 F_zN (r = 0.9256, Chrono's truck tyre).
    sens = LoadSensitivity(nominal_load=2000.0)
    tyre = dataclasses.replace(MID, load_sensitivity=sens)
    v, z = 2.0, 1e-4  # small slip: the force is C z with C = k(F_z) F_z
    slopes = []
    for f_z in (2000.0, 4000.0):
        contact = TyreForces(tyre, 1 / 240, MASS)
        for _ in range(2000):  # 16.7 m of travel: the deflection has relaxed
            f_y = contact.forces(_sample(v, v * z, f_z=f_z), speed=v)[1]
        slopes.append(-f_y / (z * f_z))
    assert slopes[0] == pytest.approx(2.64, rel=1e-3)  # 1/rad at the nominal load
    assert slopes[1] / slopes[0] == pytest.approx(sens.slope_ratio, rel=1e-3)
    assert "F_zN 2000 N, ratio 0.9256" in tyre.line()


def _law_forces(contact: TyreForces, sample: list[float], speed: float) -> list[float]:
    """:meth:`TyreForces.forces` as the law's own functions compose it: per wheel
    physics.tyre.force_and_rate, the implicit Euler step and friction_circle (the loop
    the force element ran before it was written out)."""
    dt, out = contact.dt, []
    i, j = 5 * DRIVEN[0], 5 * DRIVEN[1]
    v_b = 0.5 * (
        sample[i] * sample[i + 2] + sample[i + 1] * sample[i + 3]
        + sample[j] * sample[j + 2] + sample[j + 1] * sample[j + 3]
    )  # fmt: skip
    error = speed - v_b
    drive = 0.5 * contact.gain * (error + contact.integral / contact.integral_time)
    bound = 1.0
    for n, tp in enumerate(contact.wheels):
        vx, vy, c, s, f_z = sample[5 * n : 5 * n + 5]
        v_long, v_lat = vx * c + vy * s, vy * c - vx * s
        un = contact.u[n]
        f_y, rate = force_and_rate(un, v_long, v_lat, f_z, tp)
        contact.u[n] = un + dt * rate / (1.0 + dt * abs(v_long) / tp.relaxation_length)
        f_x = drive if n in DRIVEN else 0.0
        f_x, f_y, scale = friction_circle(f_x, f_y, f_z, tp.friction)
        contact.saturated[n] = scale
        if n in DRIVEN and scale < bound:
            bound = scale
        out += (f_x * c - f_y * s, f_x * s + f_y * c)
    if bound >= 1.0:
        contact.integral += error * dt
    return out


_velocity = st.one_of(st.floats(-1.5, 1.5), st.floats(-20.0, 20.0))  # m/s; the damping < 1
_wheel = st.tuples(
    _velocity,  # v_x, m/s
    _velocity,  # v_y
    st.floats(-math.pi, math.pi),  # heading
    st.one_of(st.just(0.0), st.floats(-1e3, 5e4)),  # F_z, N
)


@property_settings(150)
@given(
    wheels=st.lists(st.lists(_wheel, min_size=6, max_size=6), min_size=1, max_size=4),
    speed=st.floats(-10.0, 10.0),
    sensitive=st.booleans(),
    dt=st.sampled_from([1 / 240, 1 / 1000]),
)
def test_the_written_out_force_element_is_the_laws_own_bit_for_bit(
    wheels, speed, sensitive, dt
) -> None:
    # forces() inlines physics.tyre's functions for speed; every float must be the same
    # (the figures and the golden file rest on it), over steps, so the states too.
    tyre = dataclasses.replace(MID, load_sensitivity=LoadSensitivity(2000.0) if sensitive else None)
    fast, law = TyreForces(tyre, dt, MASS), TyreForces(tyre, dt, MASS)
    for step in wheels:
        sample = []
        for vx, vy, h, f_z in step:
            sample += (vx, vy, math.cos(h), math.sin(h), f_z)
        assert fast.forces(sample, speed) == _law_forces(law, sample, speed)
        assert (fast.u, fast.integral, fast.saturated) == (law.u, law.integral, law.saturated)


def test_at_standstill_every_force_is_finite() -> None:
    contact = TyreForces(MID, 1 / 240, MASS)
    for vy in (0.0, 1e-3, -5.0, 50.0):
        forces = contact.forces(_sample(0.0, vy), speed=0.0)
        assert all(math.isfinite(f) for f in forces)
        assert all(abs(f) <= MID.friction * 3000.0 * (1 + 1e-12) for f in forces)


def test_the_step_limit_is_where_the_linear_map_diverges() -> None:
    tyre = dataclasses.replace(MID, relaxation_length=(0.005, 0.005, 0.005)).wheels()[0]
    limit, at = step_limit(tyre, 1.0)
    assert 0.004 < limit < 0.012  # s (measured 0.00695 s at 0 m/s, k = 2.64, sigma 5 mm;
    # MuJoCo at rest after a push began to drift between 1/140 and 1/130 s)
    assert step_radius(tyre, 0.99 * limit, at) <= 1.0
    assert step_radius(tyre, 1.01 * limit, at) > 1.0
    # Without relaxation the limit would be 2 m V / C = 2 V / (k g): the time constant
    # m V / C_alpha; with sigma = 0.3 m it is bounded below at every speed.
    sigma = MID.wheels()[0]
    assert step_limit(sigma, 0.01)[0] > 0.03  # s (measured 0.044 s)
    short = dataclasses.replace(MID, relaxation_length=(0.005,) * 3)
    with pytest.raises(InputError, match=r"time_step = 0\.006 s is not allowed with this tyre"):
        check_step(short, 0.006, 1.0)  # beyond 0.8 x 0.00695 s
    check_step(short, 0.005, 1.0)
    check_step(MID, 1 / 240, 8.0)  # the default passes at every speed


def test_the_damping_fades_with_speed() -> None:
    tp = MID.wheels()[0]
    assert damping_weight(0.0, tp) == 1.0 and damping_weight(1.0, tp) == 0.0


def test_the_contact_and_tyre_go_into_the_run_record() -> None:
    record = _settings().run_record("mujoco")
    assert record["contact"] == "tyre"
    assert record["tyre"]["cornering_coefficient"] == pytest.approx((2.64, 2.64, 2.64))
    assert record["tyre"]["relaxation_length"] == (0.30, 0.45, 0.30)
    assert record["tyre"]["load_sensitivity"] == "off"
    assert PhysicsSettings().run_record("mujoco")["contact"] == "engine"
    assert "load sensitivity off" in MID.line()


# -- on MuJoCo ---------------------------------------------------------------------------
@pytest.fixture(scope="module")
def settled():
    """The tyre-contact MuJoCo engine, settled at rest in the lane change's start pose."""
    sc = Scenario(speed=1.0)
    driver = HODFDriver.for_scenario(sc, default_gains(PARAMS))
    alpha0 = driver.command(vehicle_state(0.0, 0.0, 0.0, 0.0, 0.0, PARAMS))
    start = start_state(sc, PARAMS, BUILD, alpha0, "no-slip")
    start = dataclasses.replace(
        start, speed=0.0, yaw_rate=0.0, hitch_rate=0.0, wheel_spins=dict.fromkeys(WHEELS, 0.0)
    )
    with open_engine("mujoco", PARAMS, BUILD, _settings()) as engine:
        place(engine, start, engine.rig.settle_time)
        yield engine


def test_the_contacts_carry_the_moment_balances_loads_and_no_friction(settled) -> None:
    m, d = settled.model, settled.data
    assert d.ncon == 6 and set(d.contact.dim[:6].tolist()) == {1}  # normal force only
    assert settled.settings_in_use()["contact"] == "tyre"
    loads = settled.wheel_loads()
    axles = static_axle_loads(PARAMS, BUILD.mass_properties(PARAMS))
    for axle, f in axles.items():  # 4257 / 8411 / 5186 N
        left, right = loads[f"{axle}_left"], loads[f"{axle}_right"]
        assert left + right == pytest.approx(f, rel=1e-4)  # measured 1.1e-5 (0.05 N, front)
        assert left == pytest.approx(right, rel=1e-6)  # the split is even (measured 1e-12)
    assert sum(loads.values()) == pytest.approx(MASS * G, rel=1e-6)  # measured 1e-10
    assert float(np.sum(m.geom_condim[m.geom_condim > 0] != 1)) == 0.0


def test_the_carrier_velocity_at_the_contact_point_is_mujocos(settled) -> None:
    d, m = settled.data, settled.model
    saved = d.qvel.copy()
    try:
        rng = np.random.default_rng(1)
        d.qvel[:] = rng.normal(0.0, 0.5, m.nv)
        mujoco.mj_forward(m, d)
        sample = settled.tyre_sample()
        v6 = np.zeros(6)
        for n, body in enumerate(settled.layout.carriers):
            mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_XBODY, body, v6, 0)
            p = np.asarray(settled._points[n]) - d.xpos[body]
            v = v6[3:] + np.cross(v6[:3], p)
            assert sample[5 * n : 5 * n + 2] == pytest.approx(v[:2].tolist(), abs=1e-12)
            heading = d.xmat[body].reshape(3, 3)[:2, 0]
            assert sample[5 * n + 2 : 5 * n + 4] == pytest.approx(
                (heading / np.linalg.norm(heading)).tolist(), abs=1e-12
            )
    finally:
        d.qvel[:] = saved
        mujoco.mj_forward(m, d)


def test_the_loads_read_on_the_sampled_contact_list_are_a_fresh_reads(settled) -> None:
    # tyre_sample keeps each contact's wheel and row for the step's load read; on the
    # ground, with every wheel off it and back, they must give what reading the list gives.
    d, m = settled.data, settled.model
    saved = d.qpos.copy()
    z = settled._root_q + 2
    try:
        for lift in (0.0, 1.0, 0.0):  # m
            d.qpos[z] = saved[z] + lift
            mujoco.mj_forward(m, d)  # the list and its solve
            settled.tyre_sample()
            settled._cache_loads()
            kept = settled._loads
            settled._load_rows = None  # read the list itself
            settled._cache_loads()
            assert kept == settled._loads
            assert sum(kept) == (pytest.approx(MASS * G, rel=1e-3) if lift == 0.0 else 0.0)
    finally:
        d.qpos[:] = saved
        mujoco.mj_forward(m, d)
        settled.tyre_sample()
        settled._cache_loads()


def test_standstill_the_vehicle_stays_within_a_millimetre() -> None:
    # After the settle, a push (0.05 m/s forward and to the left, 0.02 rad/s of yaw) and
    # 10 s held by nothing but the tyres: the deflection springs and their low-speed
    # damping and the speed controller at V = 0 hold it. Unpushed it moves 5e-12 m.
    sc = Scenario(speed=1.0)
    driver = HODFDriver.for_scenario(sc, default_gains(PARAMS))
    alpha0 = driver.command(vehicle_state(0.0, 0.0, 0.0, 0.0, 0.0, PARAMS))
    start = dataclasses.replace(
        start_state(sc, PARAMS, BUILD, alpha0, "no-slip"),
        speed=0.0, yaw_rate=0.0, hitch_rate=0.0, wheel_spins=dict.fromkeys(WHEELS, 0.0),
    )  # fmt: skip
    with open_engine("mujoco", PARAMS, BUILD, _settings()) as engine:
        before = place(engine, start, engine.rig.settle_time)
        rv = engine.layout.root_v
        engine.data.qvel[rv : rv + 2] = (0.05, 0.05)
        engine.data.qvel[rv + 5] = 0.02
        mujoco.mj_forward(engine.model, engine.data)
        stand(engine, 10.0)
        after = engine.read()
    moved = largest_move(before, after)
    assert moved < 1e-3  # m (measured 0.35 mm, at A)


@pytest.mark.parametrize("speed", [1.0, 2.0])
def test_steady_turn_each_axles_slip_is_the_closed_forms(speed: float) -> None:
    run = steady_turn_check("mujoco", PARAMS, BUILD, _settings(), MID, speed)
    assert run["status"] == "ok"
    for axle, ratio in run["ratio"].items():  # slips about -0.89 deg each at 2 m/s
        # measured -0.26 / +0.63 / +0.34 % (front / rear / trailer) at 2 m/s, -0.51 /
        # +0.42 / +0.05 % at 1 m/s (the issue allows 5 %)
        assert ratio == pytest.approx(1.0, abs=0.02), axle
    # measured 8e-8, 1e-8 (issue: 0.1 %)
    assert run["load_sum"] == pytest.approx(MASS * G, rel=1e-6)


def test_lane_change_is_the_dynamic_models_on_the_same_tyre() -> None:
    # The first 15 m at 1.5 m/s (the worst deviation comes before them), 1/240 s, kp 1e5:
    # the ratio of the whole run's figures (docs/tyre.md, 52.35 / 51.04 mm) to 1e-4.
    sc = Scenario(speed=1.5, distance=15.0)
    driver = HODFDriver.for_scenario(sc, default_gains(PARAMS))
    rigid = rigid_figure(sc, PARAMS, driver, BUILD, MID, 240, 1e5)
    assert rigid["status"] == "ok"
    ratio = rigid["figure"] / dynamic_figure(sc, PARAMS, driver, BUILD, MID, rtol=1e-7)
    assert ratio == pytest.approx(1.0, abs=0.08)  # measured 1.026 (52.3 / 51.0 mm)


def test_past_mu_g_the_turn_slides_and_the_peak_stays_under_mu_g() -> None:
    # 7.5 m/s on 10 m asks 5.6 m/s^2: the first speed of 7, 7.5, 8 that does not hold the
    # circle (the steering limit binds first); its peak lateral acceleration of the
    # tractor's centre of mass stays under mu g.
    run = saturation_run("mujoco", PARAMS, BUILD, _settings())
    assert run["status"] == "ok"  # it ends, with its status, on distance: no garbage
    assert run["peak_ay"] <= 1.05 * MID.friction * G  # measured 5.10 m/s^2 (0.776 mu g)
    assert run["peak_ay"] < 7.5**2 / 10.0  # it does not hold the circle
    assert run["offset"] > 1.0  # m off the circle at the end: slid out (measured 3.03 m)


# -- the command line -------------------------------------------------------------------
@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--contact", "tyre", "--friction", "0.8"], "--friction 0.8 is not allowed with"),
        (["--cornering-coefficient", "2", "2", "2"], "applies to --contact tyre only"),
        (["--contact", "tyre", "--relaxation-length", "0"], "--relaxation-length 0 is not"),
        (["--contact", "tyre", "--relaxation-length", "0.0005"], "is not allowed with this tyre"),
    ],
)
def test_simulate_refuses_in_one_line(argv, message, tmp_path, capsys) -> None:
    code = main(["simulate", "--model", "mujoco", "--speed", "1", "--csv",
                 str(tmp_path / "a.csv"), *argv])  # fmt: skip
    err = capsys.readouterr().err.strip()
    assert code == 2 and message in err and "\n" not in err


def test_converge_refuses_tyre_options_without_the_tyre_in_one_line(capsys) -> None:
    code = main(["converge", "--model", "mujoco", "--tyre-preset", "tractor-low"])
    assert code == 2 and "--tyre-preset applies to --contact tyre only" in capsys.readouterr().err


def test_simulate_states_the_contact(tmp_path, capsys) -> None:
    code = main(["simulate", "--model", "mujoco", "--contact", "tyre", "--speed", "2",
                 "--distance", "2", "--csv", str(tmp_path / "a.csv")])  # fmt: skip
    out = capsys.readouterr().out
    assert code == 0 and "contact tyre (tractor-mid): brush law, k = 2.64" in out
    meta = (tmp_path / "a.json").read_text()
    assert '"contact": "tyre"' in meta


def test_the_tyre_runs_converge_in_the_step_with_a_small_gci() -> None:
    # `converge --model mujoco --contact tyre --speed 1` (the whole 45 m at 480/960/1920
    # steps per second, 33 s) gives p = 0.999 at every point and, at the worst point D,
    # 24.050 +- 0.148 mm: a GCI of 0.6 % of the figure. Here the first 10 m at 240/480/960:
    # p = 0.9998, 21.187 +- 0.226 mm at the worst point, a GCI of 1.1 %.
    from campaigns.converge import run_convergence

    sc = Scenario(speed=1.0, distance=10.0)
    driver = HODFDriver.for_scenario(sc, default_gains(PARAMS))
    conv = run_convergence([("mujoco", 1.0)], sc, PARAMS, driver, _settings(), BUILD,
                           (240, 480, 960))[("mujoco", 1.0)]  # fmt: skip
    assert conv.converged
    worst = conv.worst
    assert 0.7 < worst.observed_order < 1.3
    assert conv.gci < 0.03 * conv.figure


def test_converge_refuses_a_servo_its_coarsest_step_cannot_integrate(capsys) -> None:
    # kp = 1e6 diverges at 1/240 s (w dt = 6.5 > 4.83): refused before any run, not
    # reported as one failed run of three.
    code = main(["converge", "--model", "mujoco", "--steer-kp", "1e6", "--steps", "240",
                 "480", "960"])  # fmt: skip
    err = capsys.readouterr().err
    assert code == 2 and "steer_kp = 1e+06 N m/rad is not allowed with time_step" in err


def test_compare_runs_mujoco_and_the_dynamic_model_on_one_tyre(tmp_path, capsys) -> None:
    code = main(["compare", "--models", "mujoco", "--contact", "tyre", "--speed", "1.5",
                 "--distance", "3", "--json", str(tmp_path / "c.json")])  # fmt: skip
    out = capsys.readouterr().out
    assert code == 0
    assert "rigid bodies: contact tyre (tractor-mid): brush law, k = 2.64" in out
    assert "MuJoCo steering servo kp 100000 N m/rad" in out
    assert "dynamic model: " in out and "sigma = 0.3, 0.45, 0.3 m" in out  # the same sigma
    assert "mujoco/dynamic" in out and "pybullet" not in out
