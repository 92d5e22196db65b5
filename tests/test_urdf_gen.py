"""The URDF: generated from VehicleParams + VehicleBuild, checked in, and a sound model."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pybullet as pb
import pytest
import yourdfpy

from kinematic.params import VehicleParams
from physics.loop import default_urdf_path, open_engine
from physics.rig import JOINT_NAMES, LINK_NAMES, WHEELS, VehicleBuild, ackermann_angles
from physics.urdf_gen import generate_urdf, write_urdf

URDF_DIR = Path(__file__).resolve().parent.parent / "urdf"
ALL_URDFS = sorted(URDF_DIR.glob("*.urdf"))
OTHER = VehicleParams(l1=2.05, h=0.0, l2=3.3)


def _joints(text: str) -> dict[str, ET.Element]:
    return {j.get("name"): j for j in ET.fromstring(text).iter("joint")}


def _xyz(joint: ET.Element) -> tuple[float, ...]:
    return tuple(float(v) for v in joint.find("origin").get("xyz").split())


def test_checked_in_file_is_the_generator_output_byte_for_byte() -> None:
    assert default_urdf_path().read_bytes() == generate_urdf().encode()
    assert (URDF_DIR / "tractor_trailer.urdf").read_bytes() == generate_urdf().encode()


def test_generation_is_deterministic_and_follows_params() -> None:
    assert generate_urdf(OTHER) == generate_urdf(OTHER)
    assert generate_urdf(OTHER) != generate_urdf()


def test_the_dev_script_writes_the_same_file(tmp_path: Path) -> None:
    import subprocess
    import sys

    out = tmp_path / "t.urdf"
    root = Path(__file__).resolve().parents[1]
    res = subprocess.run(
        [sys.executable, str(root / "dev" / "urdf_gen.py"), "--output", str(out)],
        capture_output=True, text=True, cwd=root, timeout=120,
    )  # fmt: skip
    assert res.returncode == 0, res.stderr
    assert out.read_text() == generate_urdf()
    assert write_urdf(tmp_path / "u.urdf", OTHER).read_text() == generate_urdf(OTHER)


@pytest.mark.parametrize("params", [VehicleParams(), OTHER], ids=["table3", "other"])
def test_xml_recovers_l1_h_l2_exactly(params: VehicleParams) -> None:
    build = VehicleBuild()
    j = _joints(generate_urdf(params, build))
    for side, sign in (("left", 1), ("right", -1)):
        x, y, _ = _xyz(j[f"steer_{side}"])
        assert x == params.l1  # A = (l1, 0) in the frame of B
        assert y == sign * build.track_front / 2
        x, y, z = _xyz(j[f"rear_{side}_spin"])
        assert (x, y, z) == (0.0, sign * build.track_rear / 2, 0.0)  # chassis frame = B
        x, y, _ = _xyz(j[f"trailer_{side}_spin"])
        assert x == -params.l2  # D = (-l2, 0) in the frame of C
        assert y == sign * build.track_trailer / 2
    assert _xyz(j["hitch"])[0] == -params.h  # C = (-h, 0) in the frame of B
    assert j["hitch"].get("type") == "revolute"
    assert j["hitch"].find("axis").get("xyz") == "0.0 0.0 1.0"
    for side in ("left", "right"):
        assert j[f"steer_{side}"].find("axis").get("xyz") == "0.0 0.0 1.0"


def test_names_and_tree() -> None:
    root = ET.fromstring(generate_urdf())
    links = [lk.get("name") for lk in root.iter("link")]
    assert links == ["tractor", *LINK_NAMES]
    joints = _joints(generate_urdf())
    assert tuple(joints) == JOINT_NAMES
    assert joints["hitch"].find("parent").get("link") == "tractor"
    assert joints["hitch"].find("child").get("link") == "hitch_yoke"
    assert joints["hitch_pitch"].find("parent").get("link") == "hitch_yoke"
    assert joints["hitch_pitch"].find("child").get("link") == "trailer"


def test_inertias_are_physical_and_masses_add_up() -> None:
    build = VehicleBuild()
    total = 0.0
    for link in ET.fromstring(generate_urdf()).iter("link"):
        inertial = link.find("inertial")
        total += float(inertial.find("mass").get("value"))
        i = inertial.find("inertia")
        ixx, iyy, izz = (float(i.get(k)) for k in ("ixx", "iyy", "izz"))
        assert min(ixx, iyy, izz) > 0.0, link.get("name")
        # triangle inequality of principal moments (zero products of inertia)
        assert ixx + iyy >= izz and iyy + izz >= ixx and izz + ixx >= iyy, link.get("name")
        assert all(float(i.get(k)) == 0.0 for k in ("ixy", "ixz", "iyz"))
    assert total == pytest.approx(build.total_mass, rel=1e-12)
    assert 1000.0 <= build.tractor_total_mass <= 1500.0  # a small tractor
    assert 400.0 <= build.trailer_total_mass <= 700.0


def test_wheels_collide_as_spheres_and_look_like_cylinders() -> None:
    build = VehicleBuild()
    links = {lk.get("name"): lk for lk in ET.fromstring(generate_urdf()).iter("link")}
    for w in WHEELS:
        link = links[f"{w}_wheel"]
        sphere = link.find("collision/geometry/sphere")
        assert float(sphere.get("radius")) == build.wheel_radius(w)
        assert link.find("visual/geometry/cylinder") is not None


def test_steering_limit_admits_ackermann_at_the_driver_limit() -> None:
    build, params = VehicleBuild(), VehicleParams()
    inner, outer = ackermann_angles(math.radians(35.0), params.l1, build.track_front)
    assert math.degrees(inner) == pytest.approx(43.6, abs=0.05)  # the notes' figure
    assert inner < build.steer_limit and outer < inner
    limit = _joints(generate_urdf())["steer_left"].find("limit")
    assert float(limit.get("upper")) == build.steer_limit == -float(limit.get("lower"))


def test_yourdfpy_parses_it_cleanly() -> None:
    robot = yourdfpy.URDF.load(str(default_urdf_path()))
    assert robot.validate()
    assert set(robot.joint_names) == set(JOINT_NAMES)
    assert set(robot.link_map) == {"tractor", *LINK_NAMES}


def test_build_validation_names_the_field() -> None:
    with pytest.raises(ValueError, match="rear_wheel_radius"):
        VehicleBuild(rear_wheel_radius=-0.1)
    with pytest.raises(ValueError, match="tractor_size"):
        VehicleBuild(tractor_size=(1.0, 1.0))  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="steer_limit"):
        VehicleBuild(steer_limit=2.0)


def test_there_is_a_urdf_to_check() -> None:
    # Not inside the test below: parametrized over an empty list, it would run zero times.
    assert ALL_URDFS, f"no URDF in {URDF_DIR}"


@pytest.mark.parametrize("path", ALL_URDFS, ids=[p.name for p in ALL_URDFS])
def test_every_urdf_loads_settles_and_steps(path: Path) -> None:
    """DIRECT mode; settled within 1 s: each wheel loaded, loads sum to m g within 1 %; 5 s."""
    with open_engine("pybullet", urdf_path=path) as sim:
        sim.hold_still(1.0)
        loads = sim.wheel_loads()
        mass = sim.total_mass()
        assert mass == pytest.approx(VehicleBuild().total_mass, rel=1e-9)
        assert min(loads.values()) > 0.0, loads
        # measured 5.4e-7 (4.7e-10 with a yaw-only hitch: the trailer's free pitch still
        # rings a little after the 1 s settle)
        assert sum(loads.values()) == pytest.approx(mass * 9.81, rel=1.5e-6)
        start, _ = pb.getBasePositionAndOrientation(sim.body, physicsClientId=sim.cid)
        for j in range(pb.getNumJoints(sim.body, physicsClientId=sim.cid)):
            pb.setJointMotorControl2(
                sim.body, j, pb.VELOCITY_CONTROL, force=0.0, physicsClientId=sim.cid
            )
        for _ in range(round(5.0 / sim.rig.time_step)):
            pb.stepSimulation(physicsClientId=sim.cid)
        pos, orn = pb.getBasePositionAndOrientation(sim.body, physicsClientId=sim.cid)
        joints = pb.getJointStates(sim.body, list(range(len(JOINT_NAMES))), physicsClientId=sim.cid)
        values = [*pos, *orn, *(q for js in joints for q in js[:2])]
        assert np.isfinite(values).all()
        assert math.dist(pos, start) < 0.01  # free wheels, no drive: it stays put (m)


def test_the_hitch_is_free_in_yaw_and_pitch_through_a_light_yoke() -> None:
    build = VehicleBuild()
    j = _joints(generate_urdf())
    assert j["hitch_pitch"].get("type") == "revolute"
    assert j["hitch_pitch"].find("axis").get("xyz") == "0.0 1.0 0.0"
    assert _xyz(j["hitch_pitch"]) == (0.0, 0.0, 0.0)  # at C, the yaw joint's origin
    limit = j["hitch_pitch"].find("limit")
    assert float(limit.get("upper")) == build.hitch_pitch_limit == -float(limit.get("lower"))
    assert j["hitch_pitch"].find("dynamics").get("damping") == "0"  # free, undamped
    links = {lk.get("name"): lk for lk in ET.fromstring(generate_urdf()).iter("link")}
    yoke = links["hitch_yoke"]
    assert float(yoke.find("inertial/mass").get("value")) == build.hitch_yoke_mass == 0.1
    assert yoke.find("collision") is None  # a massive frame only
    # the yoke is taken from the trailer body (569.9 kg in the URDF): the totals stay
    trailer = float(links["trailer"].find("inertial/mass").get("value"))
    assert trailer == pytest.approx(build.trailer_mass - 0.1, abs=1e-12)
    assert build.trailer_total_mass == 600.0 and build.total_mass == 1820.0


def test_a_fifth_wheel_ahead_of_the_rear_axle_puts_c_ahead_of_b() -> None:
    # h < 0: the hitch (yaw and pitch joints through the yoke) at C = (-h, 0) in B's frame,
    # the trailer's axle l2 behind C; everything else as with h > 0.
    from physics.urdf_gen import generate_urdf

    build = VehicleBuild()
    root = ET.fromstring(generate_urdf(VehicleParams(h=-0.3), build))
    joints = {j.get("name"): j for j in root.iter("joint")}
    hitch = [float(v) for v in joints["hitch"].find("origin").get("xyz").split()]
    assert hitch == pytest.approx([0.3, 0.0, build.hitch_height - build.rear_wheel_radius])
    spin = [float(v) for v in joints["trailer_left_spin"].find("origin").get("xyz").split()]
    assert spin[0] == pytest.approx(-1.6)  # D, l2 behind C
    assert joints["hitch_pitch"].find("origin").get("xyz") == "0.0 0.0 0.0"


def test_a_source_s_chassis_inertia_replaces_the_box_s_and_the_box_stays() -> None:
    from physics.urdf_gen import generate_urdf

    build = VehicleBuild(tractor_inertia=(3441.0, 28485.0, 29395.0))
    links = {lk.get("name"): lk for lk in ET.fromstring(generate_urdf(build=build)).iter("link")}
    inertia = links["tractor"].find("inertial/inertia")
    assert [float(inertia.get(k)) for k in ("ixx", "iyy", "izz")] == [3441.0, 28485.0, 29395.0]
    assert links["tractor"].find("collision/geometry/box").get("size") == "2.2 1.0 0.6"
    # the trailer keeps the box's: (570 - 0.1) kg x (1.2^2 + 0.5^2) / 12 about x
    assert build.trailer_moments[0] == pytest.approx(569.9 * (1.44 + 0.25) / 12, rel=1e-12)
    assert build.mass_properties(VehicleParams()).tractor_yaw_inertia > 29395.0
    with pytest.raises(ValueError, match=r"tractor_inertia = \(1.0, 2.0\) is not allowed"):
        VehicleBuild(tractor_inertia=(1.0, 2.0))
