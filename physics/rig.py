"""The engine-neutral rig: what every rigid-body engine of this suite shares.

Nothing here imports an engine. It holds

* the vehicle build (masses and sizes Table 3 does not give) and the URDF's names, with
  the one check that a loaded URDF has them (:func:`check_urdf_names`);
* the engine-neutral settings of a run (:class:`RigSettings`: step, friction, steering
  rate, start mode, end conditions);
* the wheel targets: Ackermann road-wheel angles of the bicycle-equivalent steer angle and
  the electronic differential of the driven rear wheels (the very functions the tests check
  are the ones the run loop calls);
* the no-slip start state as pure kinematics (:func:`start_state`);
* the end conditions of a run as one enumeration (:class:`EndStatus`);
* the named per-step state an engine reports (:class:`Pose`) and the named diagnostic
  sample layout (:data:`SAMPLE_FIELDS`) from which :func:`diagnostics` derives slip angles,
  the lateral acceleration of B, the speed of B and the wheel loads.

Conventions are those of ``kinematic`` (x forward, y left, z up; theta tractor heading,
beta trailer angle relative to the tractor, alpha bicycle-equivalent steer angle, positive
left; A front axle, B rear axle, C hitch, D trailer axle; s signed path length of B).
"""

from __future__ import annotations

import enum
import math
from collections.abc import Iterable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from kinematic.errors import InputError
from kinematic.params import Scenario, VehicleParams, check_range
from physics.dynamic import MassProperties
from physics.tyre_contact import TyreContact

__all__ = [
    "DIAGNOSTIC_CHANNELS",
    "GRAVITY",
    "JOINT_NAMES",
    "LINK_NAMES",
    "ROOT_LINK",
    "SAMPLE_FIELDS",
    "START_MODES",
    "WHEELS",
    "EndStatus",
    "Pose",
    "RigSettings",
    "StartState",
    "VehicleBuild",
    "ackermann_angles",
    "check_urdf_names",
    "diagnostics",
    "differential_speeds",
    "start_state",
    "steer_curvature",
    "wrap_angle",
]

GRAVITY = 9.81  # m/s^2
START_MODES = ("no-slip", "straight")

#: Wheel names, in the order the simulation reports per-wheel channels.
WHEELS = (
    "front_left",
    "front_right",
    "rear_left",
    "rear_right",
    "trailer_left",
    "trailer_right",
)
#: Links other than the root link ``tractor``, in URDF order.
LINK_NAMES = (
    "front_left_knuckle",
    "front_left_wheel",
    "front_right_knuckle",
    "front_right_wheel",
    "rear_left_wheel",
    "rear_right_wheel",
    "hitch_yoke",
    "trailer",
    "trailer_left_wheel",
    "trailer_right_wheel",
)
#: Joints, in URDF order (the child link of each is the entry of LINK_NAMES at its index).
JOINT_NAMES = (
    "steer_left",
    "front_left_spin",
    "steer_right",
    "front_right_spin",
    "rear_left_spin",
    "rear_right_spin",
    "hitch",
    "hitch_pitch",
    "trailer_left_spin",
    "trailer_right_spin",
)
#: The URDF's root link (the tractor; its frame is B).
ROOT_LINK = "tractor"


def check_urdf_names(
    urdf: Path | str, root: str, links: Iterable[str], joints: Iterable[str]
) -> None:
    """ValueError unless an engine found the rig's names in a URDF it loaded.

    Parameters
    ----------
    urdf : path
        The URDF (named in the message).
    root : str
        Name of the root link the engine found; must be :data:`ROOT_LINK`.
    links, joints : iterable of str
        Names of the other links and of the joints the engine found; each of
        :data:`LINK_NAMES` and :data:`JOINT_NAMES` must be among them. The message names
        the first missing one and every name found.
    """
    links, joints = set(links), set(joints)
    if root != ROOT_LINK:
        raise ValueError(f"URDF {urdf}: expected root link {ROOT_LINK!r}, found {root!r}")
    for kind, wanted, found in (
        ("joint", JOINT_NAMES, joints),
        ("link", LINK_NAMES, links | {root}),
    ):
        for name in wanted:
            if name not in found:
                raise ValueError(
                    f"URDF {urdf}: no {kind} named {name!r}; {kind}s found: {sorted(found)}"
                )


def wrap_angle(a: float) -> float:
    """Angle ``a`` wrapped to [-pi, pi), rad."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@dataclass(frozen=True)
class VehicleBuild:
    """Masses and sizes of the rigid-body vehicle (everything Table 3 does not give).

    Defaults: a small tractor of about 1.22 t with a rear-heavy chassis and a trailer of
    0.6 t whose centre of mass is ahead of its axle, so the hitch carries a down load.

    Attributes
    ----------
    tractor_mass : float
        Tractor chassis (without wheels and knuckles), kg.
    tractor_com_x : float
        Chassis COM ahead of B, m (0.5 m: about 38 % of the chassis weight on the front
        axle).
    tractor_com_z : float
        Chassis COM above B, m.
    tractor_size : tuple of float
        Chassis box, length x width x height, m; its inertia about the COM is that of a
        uniform box of this size. The box is also the chassis collision shape, centred on
        the COM.
    trailer_mass : float
        Trailer body (without wheels), kg; the hitch yoke's mass is part of it.
    trailer_com_x : float
        Trailer COM ahead of D, m (> 0: positive hitch load).
    trailer_com_z : float
        Trailer COM above the hitch height, m.
    trailer_size : tuple of float
        Trailer box, length x width x height, m (inertia and collision, as for the tractor).
    tractor_inertia, trailer_inertia : tuple of float or None
        Principal moments of inertia of the chassis (tractor) and of the trailer body about
        their centres of mass, (roll, pitch, yaw), kg m^2, where a source gives them; None
        (the default): the uniform box's of :attr:`tractor_size` / :attr:`trailer_size`.
        The box stays the collision and visual shape either way
        (:attr:`tractor_moments`, :attr:`trailer_moments`).
    rear_wheel_radius, front_wheel_radius, trailer_wheel_radius : float
        Wheel radii, m.
    rear_wheel_width, front_wheel_width, trailer_wheel_width : float
        Wheel widths, m (visual and inertia only: the collision is a sphere).
    rear_wheel_mass, front_wheel_mass, trailer_wheel_mass : float
        Mass of one wheel, kg.
    knuckle_mass : float
        Mass of one steering knuckle, kg.
    knuckle_inertia : float
        Principal moment of inertia of a knuckle about each axis, kg m^2.
    track_front, track_rear, track_trailer : float
        Distance between the wheel centres of an axle, m.
    hitch_height : float
        Height of the hitch C above the ground, m.
    steer_limit : float
        Steering joint limit, +-rad: wide enough for the inner wheel at the driver's 35 deg
        bicycle limit (43.6 deg for Table 3 with a 1.0 m track).
    steer_effort : float
        Steering joint torque limit, N m.
    steer_velocity : float
        Steering joint velocity limit written in the URDF, rad/s (the simulation applies
        its own steering-rate limit).
    drive_effort : float
        Torque limit of a driven rear wheel, N m.
    hitch_limit : float
        Hitch joint limit, +-rad (mechanical stop; the simulation's jackknife limit is lower).
    hitch_yoke_mass : float
        Mass of the hitch yoke, the link between the hitch's yaw joint ``hitch`` and its
        pitch joint ``hitch_pitch``, kg. Its centre of mass is at C. 0.1 kg (a pin of 5 cm
        radius), taken from the trailer body, so every total is unchanged: the URDF's
        ``trailer`` link has ``trailer_mass - hitch_yoke_mass``. It counts with the trailer
        (:attr:`trailer_total_mass`): it yaws with the trailer about C, and its weight at C
        goes into the hitch load. Light enough that the trailer's centre of mass moves by
        0.2 mm, heavy enough that both engines take it as a body.
    hitch_yoke_inertia : float
        Principal moment of inertia of the yoke about each axis, kg m^2 (1e-4: a uniform
        sphere of 0.1 kg and radius 0.05 m, 2 m r^2 / 5).
    hitch_pitch_limit : float
        Limit of the hitch's pitch joint, +-rad (a mechanical stop, never reached on flat
        ground: the joint is free, so each body stands on its own axles and the hitch).
    """

    tractor_mass: float = 1100.0
    tractor_com_x: float = 0.5
    tractor_com_z: float = 0.1
    tractor_size: tuple[float, float, float] = (2.2, 1.0, 0.6)
    trailer_mass: float = 570.0
    trailer_com_x: float = 0.2
    trailer_com_z: float = 0.1
    trailer_size: tuple[float, float, float] = (2.0, 1.2, 0.5)
    tractor_inertia: tuple[float, float, float] | None = None
    trailer_inertia: tuple[float, float, float] | None = None
    rear_wheel_radius: float = 0.45
    front_wheel_radius: float = 0.30
    trailer_wheel_radius: float = 0.30
    rear_wheel_width: float = 0.30
    front_wheel_width: float = 0.20
    trailer_wheel_width: float = 0.20
    rear_wheel_mass: float = 40.0
    front_wheel_mass: float = 15.0
    trailer_wheel_mass: float = 15.0
    knuckle_mass: float = 5.0
    knuckle_inertia: float = 0.02
    track_front: float = 1.0
    track_rear: float = 1.0
    track_trailer: float = 1.2
    hitch_height: float = 0.45
    steer_limit: float = 1.0
    steer_effort: float = 2000.0
    steer_velocity: float = 10.0
    drive_effort: float = 5000.0
    hitch_limit: float = 1.5
    hitch_yoke_mass: float = 0.1
    hitch_yoke_inertia: float = 1e-4
    hitch_pitch_limit: float = 0.5

    def __post_init__(self) -> None:
        for name in (
            "tractor_mass",
            "trailer_mass",
            "rear_wheel_mass",
            "front_wheel_mass",
            "trailer_wheel_mass",
            "knuckle_mass",
            "hitch_yoke_mass",
        ):
            check_range(name, getattr(self, name), 0.0, 1e6, lo_open=True)
        for name in (
            "rear_wheel_radius",
            "front_wheel_radius",
            "trailer_wheel_radius",
            "rear_wheel_width",
            "front_wheel_width",
            "trailer_wheel_width",
            "track_front",
            "track_rear",
            "track_trailer",
            "hitch_height",
            "knuckle_inertia",
            "hitch_yoke_inertia",
            "steer_effort",
            "steer_velocity",
            "drive_effort",
        ):
            check_range(name, getattr(self, name), 0.0, 1e6, lo_open=True)
        for name in ("tractor_com_x", "tractor_com_z", "trailer_com_x", "trailer_com_z"):
            check_range(name, getattr(self, name), -100.0, 100.0)
        for name in ("tractor_size", "trailer_size"):
            size = getattr(self, name)
            if len(size) != 3:
                raise InputError(
                    f"{name} = {size!r} is not allowed: must be (length, width, height)"
                )
            for i, v in enumerate(size):
                check_range(f"{name}[{i}]", v, 0.0, 100.0, lo_open=True)
        for name in ("tractor_inertia", "trailer_inertia"):
            moments = getattr(self, name)
            if moments is None:
                continue
            if len(moments) != 3:
                raise InputError(f"{name} = {moments!r} is not allowed: must be (roll, pitch, yaw)")
            for i, v in enumerate(moments):
                check_range(f"{name}[{i}]", v, 0.0, 1e9, lo_open=True)
        check_range("steer_limit", self.steer_limit, 0.0, math.pi / 2, lo_open=True, hi_open=True)
        check_range("hitch_limit", self.hitch_limit, 0.0, math.pi, lo_open=True)
        m_t = self.trailer_mass  # the yoke's mass is taken from the trailer body's
        check_range("hitch_yoke_mass", self.hitch_yoke_mass, 0.0, m_t, lo_open=True, hi_open=True)
        check_range("hitch_pitch_limit", self.hitch_pitch_limit, 0.0, math.pi / 2, lo_open=True)

    @property
    def tractor_total_mass(self) -> float:
        """Chassis, four wheels and two knuckles, kg."""
        return self.tractor_mass + 2 * (
            self.rear_wheel_mass + self.front_wheel_mass + self.knuckle_mass
        )

    @property
    def trailer_total_mass(self) -> float:
        """Trailer body (the hitch yoke included) and two wheels, kg."""
        return self.trailer_mass + 2 * self.trailer_wheel_mass

    @property
    def steer_inertia(self) -> float:
        """Moment of inertia about a steering axis, kg m^2: the knuckle's and its wheel's
        (a disc about its vertical diameter; the axis passes through the wheel's centre).
        MuJoCo's compiled ``dof_M0`` of each steering joint equals it (0.4075 kg m^2)."""
        return self.knuckle_inertia + _disc_yaw(
            self.front_wheel_mass, self.front_wheel_radius, self.front_wheel_width
        )

    @property
    def tractor_moments(self) -> tuple[float, float, float]:
        """Principal moments of the chassis about its centre of mass, kg m^2:
        :attr:`tractor_inertia`, else the uniform box's."""
        if self.tractor_inertia is not None:
            return tuple(self.tractor_inertia)
        return _box_moments(self.tractor_mass, *self.tractor_size)

    @property
    def trailer_moments(self) -> tuple[float, float, float]:
        """Principal moments of the URDF's trailer link (the body without the hitch yoke)
        about its centre of mass, kg m^2: :attr:`trailer_inertia`, else the uniform box's."""
        if self.trailer_inertia is not None:
            return tuple(self.trailer_inertia)
        return _box_moments(self.trailer_mass - self.hitch_yoke_mass, *self.trailer_size)

    @property
    def total_mass(self) -> float:
        """Whole combination, kg."""
        return self.tractor_total_mass + self.trailer_total_mass

    def wheel_radius(self, wheel: str) -> float:
        """Radius of one of :data:`WHEELS`, m."""
        axle = wheel.split("_")[0]
        return {
            "front": self.front_wheel_radius,
            "rear": self.rear_wheel_radius,
            "trailer": self.trailer_wheel_radius,
        }[axle]

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    def mass_properties(self, params: VehicleParams) -> MassProperties:
        """Masses, centres of mass and yaw inertias of the URDF's two bodies (wheels and
        knuckles included), for the dynamic model: the same build as the URDF.

        Yaw inertias are about each body's centre of mass: the chassis's
        (:attr:`tractor_moments`: the box's ``m (L^2 + W^2) / 12`` unless the source gives
        it), each wheel's ``m (3 r^2 + w^2) / 12`` about its vertical
        axis, each knuckle's inertia and the hitch yoke's (at C, with the trailer), moved to
        the centre of mass by parallel axes.
        """
        l1, l2 = params.l1, params.l2
        # Tractor parts in its frame (origin B): (mass, x, y, own yaw inertia).
        parts = [(self.tractor_mass, self.tractor_com_x, 0.0, self.tractor_moments[2])]
        for sign in (1.0, -1.0):
            fw = self.front_wheel_mass
            rw = self.rear_wheel_mass
            parts.append(
                (
                    fw,
                    l1,
                    sign * self.track_front / 2,
                    _disc_yaw(fw, self.front_wheel_radius, self.front_wheel_width),
                )
            )
            parts.append((self.knuckle_mass, l1, sign * self.track_front / 2, self.knuckle_inertia))
            parts.append(
                (
                    rw,
                    0.0,
                    sign * self.track_rear / 2,
                    _disc_yaw(rw, self.rear_wheel_radius, self.rear_wheel_width),
                )
            )
        m1, x1, i1 = _composite(parts)
        # Trailer parts in its frame (origin C).
        body = self.trailer_mass - self.hitch_yoke_mass  # the URDF's trailer link
        parts = [(body, -l2 + self.trailer_com_x, 0.0, self.trailer_moments[2]),
                 (self.hitch_yoke_mass, 0.0, 0.0, self.hitch_yoke_inertia)]  # fmt: skip
        for sign in (1.0, -1.0):
            m = self.trailer_wheel_mass
            parts.append(
                (
                    m,
                    -l2,
                    sign * self.track_trailer / 2,
                    _disc_yaw(m, self.trailer_wheel_radius, self.trailer_wheel_width),
                )
            )
        m2, x2, i2 = _composite(parts)
        return MassProperties(m1, x1, i1, m2, -x2, i2)


def _box_moments(m: float, a: float, b: float, c: float) -> tuple[float, float, float]:
    """Principal moments of a uniform box a x b x c (along x, y, z) of mass m, kg m^2."""
    return (m * (b * b + c * c) / 12, m * (a * a + c * c) / 12, m * (a * a + b * b) / 12)


def _disc_yaw(m: float, r: float, w: float) -> float:
    """Yaw inertia of a wheel (a uniform disc, spin axis horizontal), kg m^2."""
    return m * (3 * r * r + w * w) / 12


def _composite(parts: list[tuple[float, float, float, float]]) -> tuple[float, float, float]:
    """Total mass, x of the centre of mass (its y is 0 by symmetry) and yaw inertia about it."""
    m = sum(p[0] for p in parts)
    x = sum(p[0] * p[1] for p in parts) / m
    inertia = sum(p[3] + p[0] * ((p[1] - x) ** 2 + p[2] ** 2) for p in parts)
    return m, x, inertia


class EndStatus(enum.StrEnum):
    """How a rigid-body run ended. A ``str``: it compares and serialises as its value."""

    OK = "ok"  #: B travelled the scenario's distance
    JACKKNIFE = "jackknife"  #: |beta| passed ``RigSettings.jackknife_limit``
    WHEEL_OFF_GROUND = "wheel_off_ground"  #: a wheel carried no load for too long
    ROLLOVER = "rollover"  #: the tractor or trailer tilted past ``rollover_limit``
    NON_FINITE = "non_finite"  #: the engine returned NaN or inf
    STEP_LIMIT = "step_limit"  #: ``step_limit_factor`` times the nominal duration passed


@dataclass(frozen=True)
class RigSettings:
    """Engine-neutral settings of a rigid-body run (each engine's own knobs are elsewhere).

    Attributes
    ----------
    time_step : float
        Physics (and driver) step, s.
    friction : float
        The wheel-ground friction coefficient, dimensionless: each engine sets its bodies
        so that the effective coefficient of a wheel on the ground is this one.
    steer_rate : float
        Steering-rate limit of each front wheel, rad/s.
    start : str
        ``"no-slip"`` (rolling in the kinematic model's state) or ``"straight"`` (zero yaw
        rate).
    jackknife_limit : float
        The run ends with status ``jackknife`` when |beta| exceeds this, rad.
    wheel_off_ground_time : float
        The run ends with status ``wheel_off_ground`` when a wheel carries no load for
        longer than this, s (checked at the diagnostic samples).
    rollover_limit : float
        The run ends with status ``rollover`` when the tractor or trailer z axis tilts
        more than this from vertical, rad (checked at the diagnostic samples).
    diagnostics_interval : float
        Diagnostics (contacts, velocities) are sampled about this often, s: every
        :attr:`diagnostics_every` steps. Sampling them at every step would cost more than
        the rest of the control loop.
    settle_time : float
        Time the braked vehicle settles on its contacts before the start, s.
    step_limit_factor : float
        The run ends with status ``step_limit`` after this many times the nominal duration.
    tyre : TyreContact or None
        None (the default): the wheel-ground contact is the engine's own, with
        :attr:`friction`. A :class:`physics.tyre_contact.TyreContact`: the contact carries
        the normal force only and the rig's tyre force element the rest (``--contact
        tyre``); :attr:`friction` is then unused.
    """

    time_step: float = 1.0 / 240.0
    friction: float = 0.9
    steer_rate: float = 1.0
    start: str = "no-slip"
    jackknife_limit: float = math.radians(80.0)
    wheel_off_ground_time: float = 0.25
    rollover_limit: float = math.radians(30.0)
    diagnostics_interval: float = 0.05
    settle_time: float = 0.5
    step_limit_factor: float = 3.0
    tyre: TyreContact | None = None

    def __post_init__(self) -> None:
        check_range("time_step", self.time_step, 1e-5, 0.05)
        check_range("friction", self.friction, 0.0, 100.0, lo_open=True)
        check_range("steer_rate", self.steer_rate, 0.0, 100.0, lo_open=True)
        if self.start not in START_MODES:
            raise InputError(f"start = {self.start!r} is not allowed: must be one of {START_MODES}")
        check_range("jackknife_limit", self.jackknife_limit, 0.0, math.pi, lo_open=True)
        check_range("wheel_off_ground_time", self.wheel_off_ground_time, 0.0, 1e3, lo_open=True)
        check_range("rollover_limit", self.rollover_limit, 0.0, math.pi / 2, lo_open=True)
        check_range("diagnostics_interval", self.diagnostics_interval, 0.0, 10.0, lo_open=True)
        check_range("settle_time", self.settle_time, 0.0, 10.0)
        check_range("step_limit_factor", self.step_limit_factor, 1.0, 100.0, lo_open=True)
        if self.tyre is not None and not isinstance(self.tyre, TyreContact):
            raise InputError(f"tyre = {self.tyre!r} is not allowed: must be a TyreContact or None")

    @property
    def contact(self) -> str:
        """``"tyre"`` (the rig's tyre force element) or ``"engine"`` (the engine's own)."""
        return "engine" if self.tyre is None else "tyre"

    @property
    def diagnostics_every(self) -> int:
        """Steps between diagnostic samples (at least 1)."""
        return max(1, round(self.diagnostics_interval / self.time_step))

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["diagnostics_every"] = self.diagnostics_every
        d["contact"] = self.contact
        d["tyre"] = None if self.tyre is None else self.tyre.to_dict()
        return d


# -- wheel targets ----------------------------------------------------------------------
def ackermann_angles(alpha: float, l1: float, track: float) -> tuple[float, float]:
    """Left and right road-wheel angles of Ackermann steering for bicycle angle ``alpha``.

    Both wheels point perpendicular to the radius from the turn centre on the rear axle
    line, ``tan(delta) = l1 / (R -+ track / 2)`` with ``R = l1 / tan(alpha)``.
    """
    t = math.tan(alpha)
    w = 0.5 * track * t
    lt = l1 * t
    return math.atan2(lt, l1 - w), math.atan2(lt, l1 + w)


def steer_curvature(delta_left: float, delta_right: float, l1: float, track: float) -> float:
    """Path curvature of B implied by two road-wheel angles: the mean of the two, 1/m.

    Each wheel alone implies ``k = tan(delta) / (l1 -+ track/2 tan(delta))``; for angles
    from :func:`ackermann_angles` both agree and ``k = tan(alpha) / l1``.
    """
    half = 0.5 * track
    tl, tr = math.tan(delta_left), math.tan(delta_right)
    return 0.5 * (tl / (l1 + half * tl) + tr / (l1 - half * tr))


def differential_speeds(
    speed: float, curvature: float, track: float, radius: float
) -> tuple[float, float]:
    """Spin rates of the driven left and right rear wheels, rad/s (electronic differential).

    ``V (1 -+ k b / 2) / r``: each wheel rolls at the speed of its own contact point when B
    moves at ``speed`` on a path of curvature ``k`` (b the track, r the wheel radius).
    A locked axle instead made the sphere wheels fight every turn (8 cm off at 0.22 m/s,
    docs/pybullet.md).
    """
    v_r = speed / radius
    kr = 0.5 * track * curvature
    return v_r * (1.0 - kr), v_r * (1.0 + kr)


# -- the start --------------------------------------------------------------------------
@dataclass(frozen=True)
class StartState:
    """The state an engine puts the vehicle in before the first step (pure kinematics).

    Attributes
    ----------
    theta0, beta0 : float
        Heading and trailer angle, rad; B is at the origin.
    alpha0 : float
        The driver's first command (Eq. 6, or 0 with the ramp start), rad.
    steer_left, steer_right : float
        Road-wheel angles of ``alpha0`` (Ackermann), rad.
    speed : float
        Speed of B along the heading, m/s (negative in reverse).
    yaw_rate : float
        Tractor yaw rate, rad/s: ``V tan(alpha0) / l1`` for ``"no-slip"``, 0 for
        ``"straight"``.
    hitch_rate : float
        d beta / dt of a trailer that follows C without slip, rad/s.
    wheel_spins : dict
        Spin rate of each of :data:`WHEELS`, rad/s: each rolls at its contact point's speed.
    """

    theta0: float
    beta0: float
    alpha0: float
    steer_left: float
    steer_right: float
    speed: float
    yaw_rate: float
    hitch_rate: float
    wheel_spins: dict[str, float]


def start_state(
    scenario: Scenario,
    params: VehicleParams,
    build: VehicleBuild,
    alpha0: float,
    mode: str,
) -> StartState:
    """The start of a run: B at the origin, heading theta0, hitch beta0, steer ``alpha0``.

    With ``mode == "no-slip"`` every body moves as the kinematic model assumes at s = 0; with
    ``"straight"`` the tractor has no yaw rate (the trailer and wheels still roll without
    slip for that motion).
    """
    if mode not in START_MODES:
        raise InputError(f"start = {mode!r} is not allowed: must be one of {START_MODES}")
    v = scenario.speed
    l1, h, l2 = params.l1, params.h, params.l2
    tf, tr_, tt = build.track_front, build.track_rear, build.track_trailer
    rr, rf, rt = build.rear_wheel_radius, build.front_wheel_radius, build.trailer_wheel_radius
    beta0 = scenario.beta0
    dl0, dr0 = ackermann_angles(alpha0, l1, tf)
    wz = v * math.tan(alpha0) / l1 if mode == "no-slip" else 0.0
    # Hitch rate of the no-slip trailer behind C moving with the tractor.
    beta_dot = (-v * math.sin(beta0) - h * wz * math.cos(beta0)) / l2 - wz
    psi_dot = wz + beta_dot
    v_d = v * math.cos(beta0) - h * wz * math.sin(beta0)  # speed of D along the trailer
    spins = {
        "front_left": math.copysign(math.hypot(v - wz * tf / 2, wz * l1), v) / rf,
        "front_right": math.copysign(math.hypot(v + wz * tf / 2, wz * l1), v) / rf,
        "rear_left": (v - wz * tr_ / 2) / rr,
        "rear_right": (v + wz * tr_ / 2) / rr,
        "trailer_left": (v_d - psi_dot * tt / 2) / rt,
        "trailer_right": (v_d + psi_dot * tt / 2) / rt,
    }
    return StartState(scenario.theta0, beta0, alpha0, dl0, dr0, v, wz, beta_dot, spins)


# -- what an engine reports ---------------------------------------------------------------
class Pose(NamedTuple):
    """The vehicle's state after the last step, as an engine reads it (fixed frame, m, rad).

    ``yaw`` is the tractor's heading wrapped to (-pi, pi]; the run loop unwraps it into
    theta. ``cos_tilt_*`` is the z component of each body's z axis (1 when level).
    """

    x_A: float
    y_A: float
    x_B: float
    y_B: float
    x_C: float
    y_C: float
    x_D: float
    y_D: float
    yaw: float
    beta: float
    steer_left: float
    steer_right: float
    cos_tilt_tractor: float
    cos_tilt_trailer: float


#: Per-wheel fields of a diagnostic sample: the contact point, the normal load on the wheel
#: and the friction force on the wheel (fixed frame). A wheel without contact reports NaN
#: for the point, 0 load and 0 force.
WHEEL_FIELDS = ("p_x", "p_y", "p_z", "load", "f_x", "f_y", "f_z")
#: A diagnostic sample, as :meth:`physics.engine.Engine.sample` returns it (fixed frame): the
#: tractor's centre of mass, its velocity and angular velocity; the hitch C, its velocity
#: and the trailer's angular velocity; B; then :data:`WHEEL_FIELDS` for each wheel.
SAMPLE_FIELDS = (
    *(f"com_{c}" for c in "xyz"),
    *(f"v_com_{c}" for c in "xyz"),
    *(f"w_tractor_{c}" for c in "xyz"),
    *(f"c_{c}" for c in "xyz"),
    *(f"v_c_{c}" for c in "xyz"),
    *(f"w_trailer_{c}" for c in "xyz"),
    *(f"b_{c}" for c in "xyz"),
    *(f"{w}_{f}" for w in WHEELS for f in WHEEL_FIELDS),
)
#: Diagnostic channels in ``Trajectory.extra`` (besides ``alpha_actual``, read every step).
DIAGNOSTIC_CHANNELS = (
    "alpha_actual",
    "slip_front",
    "slip_rear",
    "slip_trailer",
    "ay_B",
    "speed_B",
    *(f"load_{w}" for w in WHEELS),
)
AXLES = {"front": (0, 1), "rear": (2, 3), "trailer": (4, 5)}


def _vec(samples: dict[str, np.ndarray], prefix: str) -> np.ndarray:
    return np.column_stack([samples[f"{prefix}_{c}"] for c in "xyz"])


def diagnostics(
    samples: dict[str, np.ndarray],
    t_sample: np.ndarray,
    theta: np.ndarray,
    steer_left: np.ndarray,
    steer_right: np.ndarray,
    beta: np.ndarray,
    t: np.ndarray,
    direction: float,
) -> dict[str, np.ndarray]:
    """Slip angles, lateral acceleration and speed of B, and wheel loads on the step grid.

    Parameters
    ----------
    samples : dict of arrays
        One array per :data:`SAMPLE_FIELDS` name, one value per diagnostic sample.
    t_sample : array
        Time of each sample, s.
    theta, steer_left, steer_right, beta : array
        Heading, road-wheel angles and trailer angle at each sample, rad.
    t : array
        The step grid the channels are interpolated onto, s.
    direction : float
        +1 forward, -1 in reverse (a slip angle is measured from the direction of travel).

    Velocities are those of the carrier's material point at each wheel's contact point
    (rigid-body kinematics of the tractor, and of the trailer about C), not the spinning
    wheel's. A wheel without contact gives no slip sample; an axle with neither wheel in
    contact gives slip 0 for that sample. The lateral acceleration of B is the difference
    of B's velocity between samples, projected on the tractor's y axis at the midpoint and
    placed at the midpoint time.
    """
    names = DIAGNOSTIC_CHANNELS[1:]
    n = len(t_sample)
    if n == 0:
        return {name: np.zeros_like(t) for name in names}
    com, v_com, w = _vec(samples, "com"), _vec(samples, "v_com"), _vec(samples, "w_tractor")
    c, v_c, w_t = _vec(samples, "c"), _vec(samples, "v_c"), _vec(samples, "w_trailer")
    heading = np.column_stack(
        [theta + steer_left, theta + steer_right, theta, theta, theta + beta, theta + beta]
    )
    slip = np.full((n, len(WHEELS)), np.nan)
    for k, wheel in enumerate(WHEELS):
        p = _vec(samples, f"{wheel}_p")
        if wheel.startswith("trailer"):
            v = v_c + np.cross(w_t, p - c)
        else:
            v = v_com + np.cross(w, p - com)
        vx, vy = direction * v[:, 0], direction * v[:, 1]
        ok = np.isfinite(vx) & (np.hypot(vx, vy) > 1e-9)
        a = np.arctan2(vy[ok], vx[ok]) - heading[ok, k]
        slip[ok, k] = (a + np.pi) % (2 * np.pi) - np.pi
    raw: dict[str, np.ndarray] = {}
    for axle, cols in AXLES.items():
        pair = slip[:, cols]
        count = np.isfinite(pair).sum(axis=1)
        total = np.where(np.isfinite(pair), pair, 0.0).sum(axis=1)
        raw[f"slip_{axle}"] = total / np.maximum(count, 1)
    v_b = v_com + np.cross(w, _vec(samples, "b") - com)
    raw["speed_B"] = v_b[:, 0] * np.cos(theta) + v_b[:, 1] * np.sin(theta)
    for wheel in WHEELS:
        raw[f"load_{wheel}"] = samples[f"{wheel}_load"]
    out = {name: np.interp(t, t_sample, values) for name, values in raw.items()}
    if n >= 2:
        th_m = 0.5 * (theta[1:] + theta[:-1])
        dv = np.diff(v_b[:, :2], axis=0)
        ay = (-np.sin(th_m) * dv[:, 0] + np.cos(th_m) * dv[:, 1]) / np.diff(t_sample)
        out["ay_B"] = np.interp(t, 0.5 * (t_sample[1:] + t_sample[:-1]), ay)
    else:
        out["ay_B"] = np.zeros_like(t)
    return {name: out[name] for name in names}
