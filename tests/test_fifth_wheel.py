"""A fifth wheel ahead of the drive axle (h < 0) on both engines, the tractor-trailer
collision filtering it needs, and the engines' settings scaled with the vehicle
(physics/urdf_gen.py, physics/scaling.py, the Kraz's build in physics/vehicle_presets.py).

Each bound sits within about 3x of the figure measured beside it (1/240 s, the defaults
scaled by physics.scaling's rule)."""

from __future__ import annotations

import dataclasses
import math

import pytest

from campaigns.options import case_inputs
from compare.metrics import cross_track
from kinematic import Scenario, VehicleParams, simulate_exact
from physics.dynamic import static_axle_loads
from physics.loop import open_engine, simulate_rigid
from physics.pybullet_engine import pb
from physics.rig import WHEELS, VehicleBuild, start_state
from physics.scaling import REFERENCE, engine_settings, mass_ratio, steer_ratio
from physics.settings import MuJoCoSettings, PhysicsSettings, PyBulletSettings
from physics.start import place
from physics.vehicle_presets import vehicle_preset

AHEAD = VehicleParams(h=-0.3)  # Table 3 with its hitch 0.3 m ahead of B
KRAZ = vehicle_preset("chrono-kraz-semitrailer")
KRAZ_BUILD = VehicleBuild(**KRAZ.build)
KRAZ_SETTINGS = PhysicsSettings.from_options(**engine_settings(KRAZ_BUILD))


def _at_rest(params: VehicleParams, build: VehicleBuild):
    start = start_state(Scenario(speed=0.22), params, build, 0.0, "no-slip")
    return dataclasses.replace(
        start, speed=0.0, yaw_rate=0.0, hitch_rate=0.0, wheel_spins=dict.fromkeys(WHEELS, 0.0)
    )


def _axle_errors(params, build, settings, engine: str) -> tuple[dict[str, float], float, object]:
    """Each axle's load at rest minus its moment balance after 1 s unbraked, N, the largest
    left-right difference, N, and the settled engine's contacts (engine-specific)."""
    balances = static_axle_loads(params, build.mass_properties(params))
    with open_engine(engine, params, build, settings) as sim:
        place(sim, _at_rest(params, build), sim.rig.settle_time)
        for _ in range(round(1.0 / sim.rig.time_step)):
            sim.step()
        loads = sim.wheel_loads()
        if engine == "pybullet":
            links = sim.links
            overlap = min(
                c[8]  # contactDistance, m: negative where the shapes interpenetrate
                for other in (-1, links["rear_left_wheel"])
                for c in pb.getClosestPoints(
                    sim.body, sim.body, 0.0, other, links["trailer"], physicsClientId=sim.cid
                )
            )
            contacts = (overlap, pb.getContactPoints(sim.body, sim.body, physicsClientId=sim.cid))
        else:
            m, d = sim.model, sim.data
            contacts = {tuple(sorted(m.geom(int(g)).name for g in pair))
                        for pair in d.contact.geom[: d.ncon]}  # fmt: skip
    errors = {a: loads[f"{a}_left"] + loads[f"{a}_right"] - v for a, v in balances.items()}
    split = max(abs(loads[f"{a}_left"] - loads[f"{a}_right"]) for a in balances)
    return errors, split, contacts


def test_pybullet_h_below_zero_carries_the_moment_balances_through_overlapping_bodies():
    errors, split, (overlap, self_contacts) = _axle_errors(
        AHEAD, VehicleBuild(), PhysicsSettings(), "pybullet"
    )
    # N: measured -1.55 / +2.08 / -0.52 (front / rear / trailer; balances 4639 / 8029 / 5186)
    for axle, error in errors.items():
        assert abs(error) < 6.0, axle
    assert split < 1.0  # N
    # The trailer's box overlaps the tractor's box and its rear wheels by 0.50 m
    # (measured: -0.5007 m), and no link of the vehicle touches another.
    assert overlap < -0.4
    assert self_contacts == ()


def test_mujoco_h_below_zero_carries_the_moment_balances_and_only_wheels_touch_the_floor():
    errors, split, contacts = _axle_errors(AHEAD, VehicleBuild(), PhysicsSettings(), "mujoco")
    # N: measured -0.034 / +0.037 / -0.004
    for axle, error in errors.items():
        assert abs(error) < 0.15, axle
    assert split < 1e-6
    assert contacts == {tuple(sorted(("floor", f"{w}_wheel"))) for w in WHEELS}


def test_the_kraz_stands_on_its_moment_balances_on_both_engines():
    # Balances 68085 / 106003 / 175490 N. PyBullet, measured -5.1 / -6.2 / +11.3 N after
    # 1 s (-14 / +46 / -78 N at the start); MuJoCo -0.009 / -0.45 / +0.44 N.
    pybullet, split, (overlap, self_contacts) = _axle_errors(
        KRAZ.params(), KRAZ_BUILD, KRAZ_SETTINGS, "pybullet"
    )
    assert max(abs(e) for e in pybullet.values()) < 35.0
    assert split < 6.0  # N: measured 1.8
    # the trailer's box over the tandem's wheels by 0.106 m (measured), and no contact
    assert overlap < -0.05 and self_contacts == ()
    mujoco, split, contacts = _axle_errors(KRAZ.params(), KRAZ_BUILD, KRAZ_SETTINGS, "mujoco")
    assert max(abs(e) for e in mujoco.values()) < 1.5
    assert len(contacts) == len(WHEELS)


def test_the_kraz_builds_the_same_two_bodies_as_its_parts_sum():
    # One source of truth: the engines' build and the dynamic model's parts give the same
    # masses, centres and yaw inertias (13450.8 kg, 2.4217 m ahead of B, 53655 kg m^2;
    # 22184.0 kg, 6.1205 m behind C, 329066 kg m^2).
    built, parts = KRAZ_BUILD.mass_properties(KRAZ.params()), KRAZ.mass_properties()
    for name, value in dataclasses.asdict(parts).items():
        assert getattr(built, name) == pytest.approx(value, rel=1e-12), name
    assert KRAZ.models == ("linear", "exact", "dynamic", "pybullet", "mujoco")
    assert KRAZ.dynamic_build() is None  # the dynamic model takes the build, as for table3


@pytest.mark.parametrize("engine", ["pybullet", "mujoco"])
@pytest.mark.parametrize("contact", ["tyre", "engine"])
def test_a_short_kraz_lane_change_runs_on_both_engines(engine: str, contact: str):
    # The first 15 m of the default lane change at 2 m/s (chrono-kraz-semitrailer, h = -0.14).
    options = {"vehicle": KRAZ.name, "speed": 2.0, "distance": 15.0, "contact": contact}
    if contact == "tyre":
        options["tyre_preset"] = "truck80-tmeasy"
    scenario, params, steering, settings, build = case_inputs(options, engine)
    assert params.h == -0.14 and build == KRAZ_BUILD
    assert settings.pybullet.contact_stiffness == KRAZ_SETTINGS.pybullet.contact_stiffness
    rigid = simulate_rigid(scenario, params, steering, settings, engine=engine, build=build)
    assert rigid.status == "ok"
    exact = simulate_exact(scenario, params, case_inputs(options, engine)[2])
    worst = max(cross_track(rigid, exact, p).max for p in ("A", "B", "D"))
    assert worst == pytest.approx(MEASURED[engine, contact], rel=0.05)


#: Worst max cross-track deviation of A, B, D from the exact model, m, measured on the runs
#: above (the front axle A, where the 35 deg steering limit and 1 rad/s rate act).
MEASURED = {
    ("pybullet", "tyre"): 0.1488,
    ("mujoco", "tyre"): 0.1509,
    ("pybullet", "engine"): 0.1245,
    ("mujoco", "engine"): 0.1205,
}


def test_the_rule_is_the_identity_for_table3_and_scales_the_kraz():
    assert engine_settings(REFERENCE) == {
        "contact_stiffness": PyBulletSettings().contact_stiffness,
        "contact_damping": PyBulletSettings().contact_damping,
        "steer_kp": MuJoCoSettings().steer_kp,
        "drive_kv": MuJoCoSettings().drive_kv,
    }
    assert engine_settings(VehicleBuild(**vehicle_preset("table3").build)) == engine_settings(
        REFERENCE
    )
    # A mass on the command line varies the one vehicle: the settings stay (case_inputs).
    _, _, _, heavier, _ = case_inputs({"tractor_mass": 2000.0})
    assert heavier.pybullet == PyBulletSettings() and heavier.mujoco == MuJoCoSettings()
    # The Kraz: 35634.9 kg against 1820 kg, a steering inertia of 10.44 against 0.4075.
    assert mass_ratio(KRAZ_BUILD) == pytest.approx(35634.865 / 1820.0, rel=1e-12)
    assert steer_ratio(KRAZ_BUILD) == pytest.approx(10.4379236 / 0.4075, rel=1e-9)


def test_the_scaled_settings_keep_table3_s_sink_and_servo_frequency():
    """The rule's purpose, measured: PyBullet's mean static sink of the six wheels is
    table3's, MuJoCo's sink needs no scaling, and the steering servo's natural frequency
    sqrt(kp / dof_M0) is the same."""
    sinks, omegas = {}, {}
    for name, params, build, settings in (
        ("table3", VehicleParams(), VehicleBuild(), PhysicsSettings()),
        ("kraz", KRAZ.params(), KRAZ_BUILD, KRAZ_SETTINGS),
    ):
        for engine in ("pybullet", "mujoco"):
            with open_engine(engine, params, build, settings) as sim:
                place(sim, _at_rest(params, build), sim.rig.settle_time)
                if engine == "pybullet":
                    points = pb.getContactPoints(sim.body, sim.plane, physicsClientId=sim.cid)
                    sinks[name, engine] = -sum(c[8] for c in points) / len(points)
                else:
                    d, m = sim.data, sim.model
                    sinks[name, engine] = -float(d.contact.dist[: d.ncon].mean())
                    dof = m.jnt_dofadr[m.joint("steer_left").id]
                    omegas[name] = math.sqrt(settings.mujoco.steer_kp / m.dof_M0[dof])
    # m: measured PyBullet 2.9857e-3 (table3) and 2.9847e-3 (Kraz, 19.6 times the weight);
    # MuJoCo 2.148e-4 and 2.267e-4 (its solref does not depend on the mass).
    assert sinks["kraz", "pybullet"] == pytest.approx(sinks["table3", "pybullet"], rel=0.01)
    assert sinks["kraz", "mujoco"] == pytest.approx(sinks["table3", "mujoco"], rel=0.3)
    assert omegas["kraz"] == pytest.approx(omegas["table3"], rel=1e-6)  # 495.4 rad/s
