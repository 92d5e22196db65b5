"""Generate the tractor-trailer URDF from the paper's geometry (Table 3) and a build sheet.

Frames (URDF, all right-handed, x forward, y left, z up)
------------------------------------------------------
* ``tractor`` (root link): origin at B, the rear-axle centre, at the height of the rear
  wheel centres. A, the front-axle centre, is at ``(l1, 0, r_front - r_rear)``.
* ``front_left_knuckle`` / ``front_right_knuckle``: origins at the front wheel centres,
  ``(l1, +-track_front/2, r_front - r_rear)``; joints ``steer_left`` / ``steer_right``
  (revolute about z).
* ``front_left_wheel`` ... ``trailer_right_wheel``: origins at the wheel centres; spin
  joints (continuous about y, positive = rolling forward).
* ``hitch_yoke``: origin at C, ``h`` behind B at ``hitch_height`` (ahead of B when
  h < 0: a fifth wheel ahead of the drive axle, as the Kraz's); joint ``hitch`` (revolute
  about z, the joint angle is beta). A light link (no geometry) between the hitch's two
  joints.
* ``trailer``: origin at C; joint ``hitch_pitch`` (revolute about the yoke's y, free), so
  that the hitch passes no pitch moment and each body stands on its own axles and the
  hitch: the loads are the two bodies' moment balances, not the contacts' choice. D, the
  trailer-axle centre, is at ``(-l2, 0, r_trailer - hitch_height)`` in this frame.

Every inertial frame has no rotation, and wheel and knuckle inertials sit at the link
origin, so the link COM velocity that PyBullet reports is the wheel-centre velocity.
Wheel collisions are spheres (see ``docs/pybullet.md``), visuals cylinders.

Collisions between the vehicle's own links are filtered by both engines, so the trailer's
box may overlap the tractor's box and wheels in plan and in height (it does with h < 0):
PyBullet's ``loadURDF`` is called without ``URDF_USE_SELF_COLLISION``, so no link of the
vehicle collides with another (:mod:`physics.pybullet_world`); MuJoCo's geoms other than
the wheels have ``contype = conaffinity = 0`` and the wheels touch the floor only
(:mod:`physics.mujoco_world`), so only the wheels touch its floor. PyBullet's ground
would also hold up a box that reached it; no build's box does.
"""

from __future__ import annotations

import math
from pathlib import Path

from kinematic.params import VehicleParams
from physics.rig import JOINT_NAMES, LINK_NAMES, WHEELS, VehicleBuild

__all__ = [
    "DEFAULT_URDF_NAME",
    "JOINT_NAMES",
    "LINK_NAMES",
    "WHEELS",
    "VehicleBuild",
    "generate_urdf",
    "write_urdf",
]

DEFAULT_URDF_NAME = "tractor_trailer.urdf"


def _f(x: float) -> str:
    """Deterministic shortest round-trip text of a float (``repr``), no ``-0``."""
    x = float(x)
    if x == 0.0:
        x = 0.0
    return repr(x)


def _v(*xs: float) -> str:
    return " ".join(_f(x) for x in xs)


def _wheel_inertia(m: float, r: float, w: float) -> tuple[float, float, float]:
    """Principal moments of a uniform disc of radius r, width w, axis y, kg m^2."""
    side = m * (3 * r * r + w * w) / 12
    return (side, m * r * r / 2, side)


def _inertial(m: float, xyz: tuple[float, float, float], moments: tuple[float, ...]) -> str:
    ixx, iyy, izz = moments
    return (
        "    <inertial>\n"
        f'      <origin xyz="{_v(*xyz)}" rpy="0 0 0"/>\n'
        f'      <mass value="{_f(m)}"/>\n'
        f'      <inertia ixx="{_f(ixx)}" ixy="0" ixz="0" iyy="{_f(iyy)}" iyz="0"'
        f' izz="{_f(izz)}"/>\n'
        "    </inertial>\n"
    )


def _box_link(
    name: str,
    m: float,
    com: tuple[float, float, float],
    size: tuple[float, ...],
    moments: tuple[float, float, float],
) -> str:
    """A body: its inertial at ``com`` (``moments`` about it), and the box ``size`` centred
    there as its visual and collision shape."""
    geom = f'<box size="{_v(*size)}"/>'
    return (
        f'  <link name="{name}">\n' + _inertial(m, com, moments) + "    <visual>\n"
        f'      <origin xyz="{_v(*com)}" rpy="0 0 0"/>\n'
        f"      <geometry>{geom}</geometry>\n"
        '      <material name="body"/>\n'
        "    </visual>\n"
        "    <collision>\n"
        f'      <origin xyz="{_v(*com)}" rpy="0 0 0"/>\n'
        f"      <geometry>{geom}</geometry>\n"
        "    </collision>\n"
        "  </link>\n"
    )


def _wheel_link(name: str, m: float, r: float, w: float) -> str:
    half_pi = _f(math.pi / 2)
    return (
        f'  <link name="{name}">\n'
        + _inertial(m, (0.0, 0.0, 0.0), _wheel_inertia(m, r, w))
        + "    <visual>\n"
        f'      <origin xyz="0 0 0" rpy="{half_pi} 0 0"/>\n'
        f'      <geometry><cylinder radius="{_f(r)}" length="{_f(w)}"/></geometry>\n'
        '      <material name="tyre"/>\n'
        "    </visual>\n"
        "    <collision>\n"
        '      <origin xyz="0 0 0" rpy="0 0 0"/>\n'
        f'      <geometry><sphere radius="{_f(r)}"/></geometry>\n'
        "    </collision>\n"
        "  </link>\n"
    )


def _knuckle_link(name: str, m: float, inertia: float) -> str:
    # No geometry: a knuckle (or the hitch yoke) is a massive frame only (inertia comes
    # from the file).
    return (
        f'  <link name="{name}">\n' + _inertial(m, (0.0, 0.0, 0.0), (inertia,) * 3) + "  </link>\n"
    )


def _joint(
    name: str,
    kind: str,
    parent: str,
    child: str,
    xyz: tuple[float, float, float],
    axis: tuple[float, float, float],
    limit: tuple[float, float, float, float] | None = None,
    effort_velocity: tuple[float, float] | None = None,
) -> str:
    out = (
        f'  <joint name="{name}" type="{kind}">\n'
        f'    <parent link="{parent}"/>\n'
        f'    <child link="{child}"/>\n'
        f'    <origin xyz="{_v(*xyz)}" rpy="0 0 0"/>\n'
        f'    <axis xyz="{_v(*axis)}"/>\n'
    )
    if limit is not None:
        lo, hi, effort, vel = limit
        out += (
            f'    <limit lower="{_f(lo)}" upper="{_f(hi)}" effort="{_f(effort)}"'
            f' velocity="{_f(vel)}"/>\n'
        )
    elif effort_velocity is not None:
        out += (
            f'    <limit effort="{_f(effort_velocity[0])}" velocity="{_f(effort_velocity[1])}"/>\n'
        )
    out += '    <dynamics damping="0" friction="0"/>\n  </joint>\n'
    return out


def generate_urdf(
    params: VehicleParams = VehicleParams(),  # noqa: B008 (frozen dataclass)
    build: VehicleBuild = VehicleBuild(),  # noqa: B008 (frozen dataclass)
) -> str:
    """The URDF text of the tractor-trailer for ``params`` (Table 3 geometry) and ``build``.

    The text is a deterministic function of its arguments (floats written with ``repr``).
    This is the URDF template: declarative, one part per link and joint in the file's own
    order, and kept whole on purpose so that it reads as the URDF does (the one function of
    the module over 80 lines).

    Parameters
    ----------
    params : VehicleParams
        l1 (A to B), h (B to C) and l2 (C to D), m.
    build : VehicleBuild
        Masses, inertias, wheel sizes, tracks and joint limits.

    Returns
    -------
    str
        URDF XML.
    """
    b = build
    l1, h, l2 = params.l1, params.h, params.l2  # Table 3
    rr, rf, rt = b.rear_wheel_radius, b.front_wheel_radius, b.trailer_wheel_radius
    z_front = rf - rr  # front wheel centres relative to B
    z_hitch = b.hitch_height - rr  # C relative to B
    z_trailer = rt - b.hitch_height  # trailer wheel centres relative to C
    drive_limit = (b.drive_effort, 1000.0)
    free_spin = (1000.0, 1000.0)
    header = (
        '<?xml version="1.0"?>\n'
        "<!-- Generated by physics/urdf_gen.py (python dev/urdf_gen.py): do not edit. -->\n"
        f"<!-- VehicleParams: l1 = {_f(l1)} m, h = {_f(h)} m, l2 = {_f(l2)} m -->\n"
        f"<!-- total mass {_f(b.total_mass)} kg; see urdf/README.md -->\n"
        '<robot name="tractor_trailer">\n'
        '  <material name="body"><color rgba="0.8 0.3 0.1 1"/></material>\n'
        '  <material name="tyre"><color rgba="0.1 0.1 0.1 1"/></material>\n'
    )
    parts = [header]
    parts.append(
        _box_link(
            "tractor",
            b.tractor_mass,
            (b.tractor_com_x, 0.0, b.tractor_com_z),
            b.tractor_size,
            b.tractor_moments,
        )
    )
    steer = (-b.steer_limit, b.steer_limit, b.steer_effort, b.steer_velocity)
    for side, sign in (("left", 1.0), ("right", -1.0)):
        knuckle = f"front_{side}_knuckle"
        wheel = f"front_{side}_wheel"
        parts.append(_knuckle_link(knuckle, b.knuckle_mass, b.knuckle_inertia))
        parts.append(_wheel_link(wheel, b.front_wheel_mass, rf, b.front_wheel_width))
        parts.append(
            _joint(
                f"steer_{side}",
                "revolute",
                "tractor",
                knuckle,
                (l1, sign * b.track_front / 2, z_front),  # A = (l1, 0): Table 3 l1
                (0.0, 0.0, 1.0),
                limit=steer,
            )
        )
        parts.append(
            _joint(
                f"front_{side}_spin",
                "continuous",
                knuckle,
                wheel,
                (0.0, 0.0, 0.0),
                (0.0, 1.0, 0.0),
                effort_velocity=free_spin,
            )
        )
    for side, sign in (("left", 1.0), ("right", -1.0)):
        wheel = f"rear_{side}_wheel"
        parts.append(_wheel_link(wheel, b.rear_wheel_mass, rr, b.rear_wheel_width))
        parts.append(
            _joint(
                f"rear_{side}_spin",
                "continuous",
                "tractor",
                wheel,
                (0.0, sign * b.track_rear / 2, 0.0),  # B = link origin
                (0.0, 1.0, 0.0),
                effort_velocity=drive_limit,
            )
        )
    parts.append(_knuckle_link("hitch_yoke", b.hitch_yoke_mass, b.hitch_yoke_inertia))
    parts.append(
        _joint(
            "hitch",
            "revolute",
            "tractor",
            "hitch_yoke",
            (-h, 0.0, z_hitch),  # C = (-h, 0): Table 3 h
            (0.0, 0.0, 1.0),
            limit=(-b.hitch_limit, b.hitch_limit, 0.0, 1000.0),
        )
    )
    parts.append(
        _box_link(
            "trailer",
            b.trailer_mass - b.hitch_yoke_mass,  # the yoke is part of the trailer's mass
            (-l2 + b.trailer_com_x, 0.0, b.trailer_com_z),
            b.trailer_size,
            b.trailer_moments,
        )
    )
    parts.append(
        _joint(
            "hitch_pitch",
            "revolute",
            "hitch_yoke",
            "trailer",
            (0.0, 0.0, 0.0),  # also at C: the hitch is free in yaw and pitch about C
            (0.0, 1.0, 0.0),
            limit=(-b.hitch_pitch_limit, b.hitch_pitch_limit, 0.0, 1000.0),
        )
    )
    for side, sign in (("left", 1.0), ("right", -1.0)):
        wheel = f"trailer_{side}_wheel"
        parts.append(_wheel_link(wheel, b.trailer_wheel_mass, rt, b.trailer_wheel_width))
        parts.append(
            _joint(
                f"trailer_{side}_spin",
                "continuous",
                "trailer",
                wheel,
                (-l2, sign * b.track_trailer / 2, z_trailer),  # D = (-l2, 0): Table 3 l2
                (0.0, 1.0, 0.0),
                effort_velocity=free_spin,
            )
        )
    parts.append("</robot>\n")
    return "".join(parts)


def write_urdf(
    path: str | Path,
    params: VehicleParams = VehicleParams(),  # noqa: B008 (frozen dataclass)
    build: VehicleBuild = VehicleBuild(),  # noqa: B008 (frozen dataclass)
) -> Path:
    """Write :func:`generate_urdf` ``(params, build)`` to ``path``; returns the path."""
    path = Path(path)
    path.write_text(generate_urdf(params, build))
    return path


def default_urdf_source_path() -> Path:
    """The checked-in Table 3 URDF in the source tree (``urdf/tractor_trailer.urdf``)."""
    return Path(__file__).resolve().parent.parent / "urdf" / DEFAULT_URDF_NAME
