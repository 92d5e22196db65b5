"""The vehicle presets: a preset IS a ``[vehicle]`` section of a configuration file.

``--vehicle NAME`` (or ``[vehicle] name = "NAME"`` in a ``--config`` file) fills the
vehicle's geometry, l1, h and l2 (:class:`kinematic.params.VehicleParams`), and, where the
source gives every figure the rigid bodies need, its build (:class:`physics.rig.
VehicleBuild`). :meth:`VehiclePreset.section` writes the preset out as that section; the
two never disagree because the file's section is checked against the preset it names.

Every number comes from the source named beside it; a figure the source does not give is
not filled in. A preset whose source lacks the masses, centres of mass, wheel or track
sizes has no build: it runs on the kinematic models (linear, exact) only, and
:attr:`VehiclePreset.missing` names what is missing for the dynamic model and the engines.

**A multi-axle group is one equivalent axle at the group's centre.** The rule is McHenry
Software's m-smac manual ("Truck/Trailer Tire Properties",
mchenrysoftware.com/medit32/readme/msmac/truck.trailertireproperties.htm): "The track width
and wheelbase used for dual and/or tandem axles should be the location of the center of
the dual/tandem combination." With equal tyres on the group's axles that is also where
their lateral forces balance at equal slip; a tandem's own yaw resistance (its spread) is
not carried by one axle, which the models cannot represent until they carry more axles.

Sources:

* ``table3``: Torisu et al., "Analysis of the lateral motion of a tractor-trailer
  combination (I)", Table 3 (l1 = 1.32, h = 0.42, l2 = 1.60 m). Its build is the
  project's build sheet (:class:`physics.rig.VehicleBuild`'s defaults: the paper gives no
  masses), unchanged.
* ``commonroad-semitrailer``: CommonRoad vehicle models, ``parameters_vehicle4``
  ("semi-trailer truck", Gerald Würsching, 2020), read in the fork dawsonc/commonroad-
  vehicle-models at commit 4be876ab854c22d33533d8394145f8f10b7b9e42, file
  ``PYTHON/vehiclemodels/parameters_vehicle4.py``, and its model
  ``vehicle_dynamics_kst.py`` (the "kinematic single-track with one on-axle trailer"):
  l1 = a + b = 1.8 + 1.8 m (``l_wb = p.a + p.b``), the hitch on the rear axle (h = 0: the
  model's trailer is "on-axle"), l2 = ``trailer.l_wb`` = 8.1 m. The file gives no masses.
* ``chrono-kraz-semitrailer``: Project Chrono 10.0.0 (commit
  7689fbc02d12c5419fa6acad8791100fd89979dd), ``src/chrono_models/vehicle/kraz/``: the
  Kraz 64431 6x4 tractor (``Kraz_tractor.cpp``: front axle at x = 0, drive axles at
  -4.08 and -5.48 m; ``Kraz_tractor_Chassis.cpp``: the fifth wheel, ``m_connector_loc``,
  at -4.64 m) and its semitrailer (``Kraz_trailer.cpp``: axles at -6.32, -7.63 and
  -8.94 m; ``Kraz_trailer_Chassis.cpp``: its king pin at -0.04 m). With each group at its
  centre: l1 = 4.78 m, h = -0.14 m (the fifth wheel 0.14 m ahead of the tandem's centre)
  and l2 = 7.59 m.
* ``chrono-sedan-trailer``: Project Chrono 10.0.0 (same commit), the car and one-axle
  trailer of ``src/demos/python/vehicle/demo_VEH_TrailerJSON.py``:
  ``data/vehicle/sedan/vehicle/Sedan_Vehicle.json`` (axles at +-1.388 m, "Wheelbase":
  2.776), ``sedan/chassis/Sedan_Chassis.json`` ("Rear Connector Location" x = -2.5 m) and
  ``ultra_tow/UT_Chassis.json`` with ``UT_Trailer.json`` (the Ultra-Tow 40x48 trailer: its
  axle at x = 0, "Front Connector Location" x = 1.66 m): l1 = 2.776, h = 1.112, l2 = 1.66 m.
* ``chrono-gator-trailer``: Project Chrono 10.0.0 (same commit), the Gator of
  ``data/vehicle/gator/json/`` ("a modified John Deere E-Gator Utility Vehicle, model
  TE 4x2", ``data/vehicle/gator/README.md``) towing the same Ultra-Tow trailer. The
  pairing is the project's choice: Chrono pairs the trailer with the sedan
  (``demo_VEH_TrailerJSON.py``), and any Chrono vehicle with a "Rear Connector Location"
  can tow it the same way. ``Gator_Vehicle.json``: axles at +-0.97 m ("Suspension
  Location"); ``Gator_Chassis.json``: "Rear Connector Location" x = -1 m. So l1 = 1.94,
  h = 0.03 (the hitch 3 cm behind the rear axle), l2 = 1.66 m. The file's "Wheelbase"
  field (2.776, also ``Gator_Vehicle.h``'s ``GetWheelbase``) is the sedan's; the axles
  are placed 1.94 m apart in both the JSON and ``Gator_Vehicle.cpp``, and l1 is that.

The Chrono presets list every rigid part their files give (chassis, axle tubes,
knuckles or uprights, control arms, spindles, links, wheels and tyres:
:attr:`VehiclePreset.tractor_parts`), and :meth:`VehiclePreset.mass_properties` sums them
into the two bodies' masses, centres of mass and yaw inertias. The Kraz's parts also
give its :class:`physics.rig.VehicleBuild` (:func:`_kraz_build`: the heights, chassis
inertias and collision boxes are Chrono's too), the same two bodies, so it runs on every
model, its fifth wheel ahead of B included. The sedan's and the Gator's heights are not
taken from their sources yet: :meth:`VehiclePreset.dynamic_build` hands each sum to the
dynamic model alone, as a :class:`DynamicBuild`.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any, NamedTuple

from kinematic.errors import InputError
from kinematic.params import VehicleParams
from physics.dynamic import MassProperties
from physics.engine import engine_names

__all__ = [
    "DEFAULT_VEHICLE",
    "KINEMATIC_MODELS",
    "VEHICLES",
    "VEHICLE_NAMES",
    "DynamicBuild",
    "Part",
    "VehiclePreset",
    "vehicle_preset",
]

#: The models a preset without a build runs on.
KINEMATIC_MODELS = ("linear", "exact")
#: What CommonRoad's parameters_vehicle4 lacks for the dynamic model and the engines.
COMMONROAD_MISSING = (
    "masses, centres of mass and yaw inertias of the two units",
    "wheel radii, widths and masses",
    "track widths",
    "the hitch height",
)
CHRONO_10 = "Project Chrono 10.0.0 (commit 7689fbc0)"


class Part(NamedTuple):
    """One rigid part of a unit, from its source: mass (kg), position (m) in the source's
    frame of that unit (x forward, y left) and yaw inertia about its own centre (kg m^2)."""

    mass: float
    x: float
    y: float
    izz: float
    where: str


def _composite(parts: tuple[Part, ...]) -> tuple[float, float, float]:
    """Total mass, x of the centre of mass (y is 0 by symmetry) and the yaw inertia about
    it (each part's own plus the parallel axes)."""
    m = sum(p.mass for p in parts)
    x = sum(p.mass * p.x for p in parts) / m
    izz = sum(p.izz + p.mass * ((p.x - x) ** 2 + p.y**2) for p in parts)
    return m, x, izz


def _sum_parts(
    tractor: tuple[Part, ...], trailer: tuple[Part, ...], frames: tuple[float, float]
) -> MassProperties:
    """The two bodies of the parts: B at ``frames[0]`` in the tractor's frame, C at
    ``frames[1]`` in the trailer's."""
    b, c = frames
    m1, x1, i1 = _composite(tractor)
    m2, x2, i2 = _composite(trailer)
    return MassProperties(m1, x1 - b, i1, m2, c - x2, i2)


@dataclass(frozen=True)
class DynamicBuild:
    """What the dynamic model takes of a preset whose source lists its parts but no chassis
    box: the two bodies' mass properties and the wheel radii. The engines need a
    :class:`physics.rig.VehicleBuild`; ``campaigns.options.vehicle_build`` gives them none.

    Attributes
    ----------
    name : str
        The preset's name.
    geometry : VehicleParams
        The preset's l1, h, l2: the parts' positions hold for this geometry only.
    mass : MassProperties
        :meth:`VehiclePreset.mass_properties`.
    wheel_radii : dict
        Axle (front, rear, trailer) -> the tyre's radius, m, from the source.
    """

    name: str
    geometry: VehicleParams
    mass: MassProperties
    wheel_radii: dict[str, float]

    def mass_properties(self, params: VehicleParams) -> MassProperties:
        """The parts' sum; InputError if ``params`` is not the preset's geometry."""
        if params != self.geometry:
            g = self.geometry
            raise InputError(
                f"l1, h, l2 = {params.l1!r}, {params.h!r}, {params.l2!r} m is not allowed "
                f"with --vehicle {self.name} on the dynamic model: its masses are its "
                f"source's parts, placed for l1, h, l2 = {g.l1!r}, {g.h!r}, {g.l2!r} m"
            )
        return self.mass

    def wheel_radius(self, wheel: str) -> float:
        """Radius of a wheel (``front_left``, ... or an axle name), m."""
        return self.wheel_radii[wheel.split("_")[0]]

    @property
    def tractor_total_mass(self) -> float:
        return self.mass.tractor_mass

    @property
    def trailer_total_mass(self) -> float:
        return self.mass.trailer_mass

    def to_dict(self) -> dict[str, Any]:
        return {"preset": self.name, "mass_properties": asdict(self.mass),
                "wheel_radii": dict(self.wheel_radii)}  # fmt: skip


@dataclass(frozen=True)
class VehiclePreset:
    """One vehicle preset: the ``[vehicle]`` section it stands for, with its sources.

    Attributes
    ----------
    name : str
        ``--vehicle NAME``.
    l1, h, l2 : float
        The geometry, m: tractor wheelbase, hitch behind B (negative: ahead of it), trailer
        length C-D (:class:`kinematic.params.VehicleParams`).
    source : str
        Where l1, h and l2 come from (file and version).
    build : dict or None
        The :class:`physics.rig.VehicleBuild` fields the source gives, ``{}`` for the build
        sheet's defaults; None when the source lacks figures the build needs.
    missing : tuple of str
        The figures the source does not give (empty when the preset has a build).
    recorded : dict
        Figures the source gives that the preset does not use yet: name -> (value, where).
    description : str
        One line on the vehicle.
    wheel_radii : dict
        Axle -> tyre radius, m, from the source (for the dynamic model's sigma = radius);
        empty when it gives none.
    tractor_parts, trailer_parts : tuple of Part
        Every rigid part of each unit the source lists, in the source's frame of the unit;
        empty when it lists none.
    frames : tuple of float
        (x of B in the tractor's frame, x of C in the trailer's frame), m: where the
        parts' frames put the model's reference points.
    """

    name: str
    l1: float
    h: float
    l2: float
    source: str
    description: str
    build: dict[str, float] | None = None
    missing: tuple[str, ...] = ()
    recorded: dict[str, tuple[float, str]] = field(default_factory=dict)
    tractor_parts: tuple[Part, ...] = ()
    trailer_parts: tuple[Part, ...] = ()
    frames: tuple[float, float] = (0.0, 0.0)
    wheel_radii: dict[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.params()  # the kinematic models' own checks (h > -l1, ...)

    def params(self) -> VehicleParams:
        """The geometry as the kinematic models take it."""
        return VehicleParams(l1=self.l1, h=self.h, l2=self.l2)

    @property
    def models(self) -> tuple[str, ...]:
        """The models the preset runs on: every model with a build (h < 0 included), else
        the kinematic ones and, with parts, the dynamic model."""
        if self.build is None:
            if self.dynamic_build() is not None:
                return (*KINEMATIC_MODELS, "dynamic")
            return KINEMATIC_MODELS
        return (*KINEMATIC_MODELS, "dynamic", *engine_names())

    def mass_properties(self) -> MassProperties | None:
        """The two bodies' masses, centres of mass and yaw inertias summed from the source's
        parts (:attr:`tractor_parts`, :attr:`trailer_parts`), for the dynamic model; None
        when the source lists no parts. Each part is a point mass with its own yaw inertia
        at its position (Chrono itself lumps a wheel's mass at its spindle)."""
        if not (self.tractor_parts and self.trailer_parts):
            return None
        return _sum_parts(self.tractor_parts, self.trailer_parts, self.frames)

    def dynamic_build(self) -> DynamicBuild | None:
        """The dynamic model's build from the source's parts (None without parts)."""
        mass = self.mass_properties()
        if mass is None or self.build is not None:
            return None
        return DynamicBuild(self.name, self.params(), mass, dict(self.wheel_radii))

    def section(self) -> str:
        """The preset written out as a configuration file's ``[vehicle]`` section."""
        lines = [
            ("[vehicle]", ""),
            (f'name = "{self.name}"', ""),
            (f"l1 = {self.l1!r}", "m, tractor wheelbase"),
            (f"h = {self.h!r}", "m, hitch behind B (negative: ahead of it)"),
            (f"l2 = {self.l2!r}", "m, hitch to trailer axle"),
        ]
        return "".join(f"{k:<16}# {c}\n" if c else f"{k}\n" for k, c in lines)

    def values(self) -> dict[str, float]:
        """The section's geometry keys and values (the config file's key names)."""
        return {"l1": self.l1, "h": self.h, "l2": self.l2}

    def to_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "l1": self.l1,
            "h": self.h,
            "l2": self.l2,
            "source": self.source,
            "description": self.description,
            "build": self.build,
            "missing": list(self.missing),
            "models": list(self.models),
            "recorded": {k: {"value": v, "source": s} for k, (v, s) in self.recorded.items()},
        }


_KRAZ = f"{CHRONO_10} src/chrono_models/vehicle/kraz/"
_SEDAN = f"{CHRONO_10} data/vehicle/"
#: What a preset built from Chrono's JSON parts lacks (the sedan's, the Gator's).
_NO_CHASSIS_BOX = (
    "for the engines: a chassis box, from which VehicleBuild derives the yaw inertia, the "
    "centres' heights and the hitch height (not taken from the source; the dynamic model "
    "takes the parts' sum)",
)


def _pair(mass: float, x: float, y: float, izz: float, where: str) -> tuple[Part, Part]:
    """A part on each side, at +-y."""
    return Part(mass, x, y, izz, where), Part(mass, x, -y, izz, where)


def _kraz_tractor() -> tuple[Part, ...]:
    """The Kraz 64431 tractor's parts in its chassis frame (front axle at x = 0): chassis,
    the front toe-bar leaf-spring axle and rotary-arm steering, the two rear axles with
    twin wheels, each wheel with its tyre. Files under src/chrono_models/vehicle/kraz/."""
    front_susp = "Kraz_tractor_FrontSuspension.cpp"
    rear_susp = "Kraz_tractor_RearSuspension.cpp"
    wheel = (30.0, 0.6)  # Kraz_tractor_Wheel.cpp: m_mass, m_inertia z
    tyre = (90.0, 11.5173)  # Kraz_tractor_Tire.cpp: m_mass, m_inertia z
    ofs = 0.081  # FrontSuspension getLocation's ofs
    y_front = 1.00 - ofs  # SPINDLE
    twin = 12.0 * 0.0254 * 1.1  # RearSuspension m_twin_tire_dist (Kraz_tractor.cpp: 0.33528)
    y_rear = 1.00 - twin / 2.0  # RearSuspension SPINDLE
    parts = [
        Part(10000.0, -2.0, 0.0, 29395.0, "Kraz_tractor_Chassis.cpp: m_body_*"),
        Part(581.0, 0.0, 0.0, 160.3141845, f"{front_susp}: axle tube"),
        *_pair(68.0, 0.0, 0.908341392 - ofs, 0.1, f"{front_susp}: knuckle at KNUCKLE_CM"),
        *_pair(14.705, 0.0, y_front, 0.04117, f"{front_susp}: spindle"),
        # The tie rod between the two TIEROD_K points, the drag link from KNUCKLE_DRL to
        # DRAGLINK_C, the pitman arm between ARM_L and ARM_C: each at its mid-point.
        Part(5.0, -0.2, 0.0, 1.0, f"{front_susp}: tie rod"),
        Part(5.0, 0.5, 0.708341392 - ofs, 0.1, f"{front_susp}: drag link"),
        Part(1.605, 1.0, 0.708341392 - ofs, 0.0015, "Kraz_tractor_Steering.cpp: pitman arm"),
        *_pair(wheel[0] + tyre[0], 0.0, y_front, wheel[1] + tyre[1], "front wheel + tyre"),
    ]
    for x in (-4.08, -5.48):  # Kraz_tractor.cpp: the rear axles
        parts += [
            Part(717.0, x, 0.0, 240.8417938, f"{rear_susp}: axle tube"),
            *_pair(14.705, x, y_rear, 0.04117, f"{rear_susp}: spindle"),
        ]
        for y in (y_rear - twin / 2.0, y_rear + twin / 2.0):  # ChAxle: inner, outer wheel
            parts += _pair(wheel[0] + tyre[0], x, y, wheel[1] + tyre[1], "rear wheel + tyre")
    return tuple(parts)


def _sedan() -> tuple[Part, ...]:
    """Chrono's sedan in its chassis frame (axles at x = +-1.388): chassis, rack-pinion
    steering link, and at each corner the double wishbone's spindle, upright and two
    control arms (its tie rod is a massless link) with the wheel and tyre at the spindle.
    Files under data/vehicle/sedan/."""
    susp = "suspension/Sedan_DoubleWishbone.json"
    wheel = (13.2 + 11.5, 0.24 + 0.156)  # wheel/Sedan_Wheel.json + tire/Sedan_TMeasyTire.json
    parts = [
        Part(1550.0, 0.0, 0.0, 1053.5, "chassis/Sedan_Chassis.json"),
        Part(1.889, 1.2, 0.0, 0.138, "steering/Sedan_RackPinion.json at x = 1.2"),
    ]
    for x in (1.388, -1.388):  # vehicle/Sedan_Vehicle.json: the suspension locations
        parts += [
            *_pair(1.103, x, 0.7979, 0.000478, f"{susp}: spindle"),
            *_pair(1.397, x - 0.0224, 0.7470, 0.00283, f"{susp}: upright"),
            *_pair(1.032, x - 0.1083, 0.5972, 0.00769, f"{susp}: upper control arm"),
            *_pair(1.611, x + 0.0048, 0.6112, 0.0355, f"{susp}: lower control arm"),
            *_pair(wheel[0], x, 0.7979, wheel[1], "wheel + tyre at the spindle"),
        ]
    return tuple(parts)


def _gator() -> tuple[Part, ...]:
    """Chrono's Gator in its chassis frame (axles at x = +-0.97): chassis, rack-pinion
    steering link, the front single wishbone's spindle, upright and control arm at each
    side (its tie rod is a massless link: no "Mass" in its "Tierod"), the rear rigid
    suspension's spindles, with the wheel (11 kg) and the tyre (9.3 kg) at each spindle.
    Each part's COM is its file's, from the suspension location; the yaw inertia is the
    third moment, as for the sedan. Files under data/vehicle/gator/json/."""
    front = "Gator_SingleWishboneFront.json"
    wheel = (11.0 + 9.3, 0.24 + 0.258)  # Gator_Wheel.json + Gator_TMeasyTire{Front,Rear}.json
    parts = [
        Part(800.0, -0.184, 0.0, 457.7, "Gator_Chassis.json"),
        Part(2.0, 0.92, 0.0, 0.138, "Gator_RackPinion.json at x = 0.92 (Gator_Vehicle.json)"),
        *_pair(3.0, 0.97, 0.56, 0.001, f"{front}: spindle"),
        *_pair(1.5, 0.97, 0.5, 0.00283, f"{front}: upright"),
        *_pair(4.0, 0.97, 0.21, 0.06276, f"{front}: control arm"),
        *_pair(wheel[0], 0.97, 0.56, wheel[1], "front wheel + tyre at the spindle"),
        *_pair(3.0, -0.97, 0.62, 0.000478, "Gator_RigidSuspensionRear.json: spindle"),
        *_pair(wheel[0], -0.97, 0.62, wheel[1], "rear wheel + tyre at the spindle"),
    ]
    return tuple(parts)


def _ultra_tow() -> tuple[Part, ...]:
    """The Ultra-Tow 40x48 trailer in its chassis frame (the axle at x = 0): chassis, the
    leaf-spring axle's tube and spindles, wheels and tyres. Files under
    data/vehicle/ultra_tow/."""
    wheel = (6.0 + 2.0, 0.24 + 0.1)  # UT_Wheel.json + UT_TMeasyTire.json
    return (
        Part(50.0, 0.0, 0.0, 10.0, "UT_Chassis.json"),
        Part(2.0, 0.0, 0.0, 1.0, "UT_LeafspringAxle.json: axle tube"),
        *_pair(1.0, 0.0, 0.67, 0.2, "UT_LeafspringAxle.json: spindle"),
        *_pair(wheel[0], 0.0, 0.67, wheel[1], "wheel + tyre at the spindle"),
    )


def _kraz_trailer() -> tuple[Part, ...]:
    """The Kraz semitrailer's parts in its chassis frame (king pin at x = -0.04): chassis
    and three axles, single wheels. Files under src/chrono_models/vehicle/kraz/."""
    susp = "Kraz_trailer_Suspension.cpp"
    wheel = (30.0, 0.6)  # Kraz_trailer_Wheel.cpp
    tyre = (69.3, 9.41035)  # Kraz_trailer_Tire.cpp
    parts = [Part(20000.0, -6.0, 0.0, 320011.0, "Kraz_trailer_Chassis.cpp: m_body_*")]
    for x in (-6.32, -7.63, -8.94):  # Kraz_trailer.cpp
        parts += [
            Part(500.0, x, 0.0, 178.4760417, f"{susp}: axle tube"),
            *_pair(14.705, x, 1.0325, 0.04117, f"{susp}: spindle"),
            *_pair(wheel[0] + tyre[0], x, 1.0325, wheel[1] + tyre[1], "wheel + tyre"),
        ]
    return tuple(parts)


def _split(parts: tuple[Part, ...], *kinds: str) -> tuple[tuple[Part, ...], ...]:
    """The parts whose ``where`` ends with each of ``kinds`` in turn, then the rest."""
    out, rest = [], list(parts)
    for kind in kinds:
        out.append(tuple(p for p in rest if p.where.endswith(kind)))
        rest = [p for p in rest if not p.where.endswith(kind)]
    return (*out, tuple(rest))


def _body(
    parts: tuple[Part, ...], z_chassis: float, chassis: Part, moments: tuple[float, float]
) -> tuple[float, float, float, float, float]:
    """Mass, centre (x, z) and roll and pitch moments about it of a rig body made of
    ``parts``: the chassis ``chassis`` at height ``z_chassis`` with its own roll and pitch
    ``moments`` (the source's), every other part at the wheel centres' height (z = 0 in
    the source's frames, where the axles are placed), with parallel axes."""
    m = sum(p.mass for p in parts)
    z_of = {id(p): (z_chassis if p is chassis else 0.0) for p in parts}
    x = sum(p.mass * p.x for p in parts) / m
    z = sum(p.mass * z_of[id(p)] for p in parts) / m
    ixx = moments[0] + sum(p.mass * (p.y**2 + (z_of[id(p)] - z) ** 2) for p in parts)
    iyy = moments[1] + sum(p.mass * ((p.x - x) ** 2 + (z_of[id(p)] - z) ** 2) for p in parts)
    return m, x, z, ixx, iyy


def _kraz_build() -> dict[str, Any]:
    """The Kraz's rigid-body build (:class:`physics.rig.VehicleBuild`'s fields) from its
    parts (Chrono 10.0.0, src/chrono_models/vehicle/kraz/), with each axle group one
    equivalent axle at its centre:

    * each rig wheel carries its side's wheels and tyres (the tandem's four on a side at
      B, the trailer's three at D); each knuckle the source's knuckle and spindle;
    * the chassis link (and the trailer's body) carries every other part: the chassis,
      axle tubes, the rear spindles, the steering links. Its centre of mass and roll and
      pitch moments are theirs (:func:`_body`: the chassis at its ``m_body_COM_loc``
      height, the rest at the wheel centres, the source's frames having the axles at
      z = 0); its yaw moment is what makes the two bodies' yaw inertias the parts' sum
      (:meth:`VehiclePreset.mass_properties`), so the dynamic model and the engines have
      the same two bodies;
    * the boxes are the sources' collision boxes (``Kraz_tractor_Chassis.cpp``'s
      primitive box1 2.0 x 1.0 x 0.2 m, ``Kraz_trailer_Chassis.cpp``'s 13.62 x 2.55 x
      2.8 m), centred on each body's centre of mass (the rig's convention; the source
      centres the trailer's 1 m ahead of its chassis COM). Neither reaches the ground;
    * the hitch is at the connectors' height, ``m_connector_loc`` z = 0.82 m above the
      wheel centres in both chassis frames (``Kraz_tractor_Chassis.cpp``,
      ``Kraz_trailer_Chassis.cpp``);
    * the torque limits follow :func:`physics.scaling.build_limits`; the joint limits are
      the build sheet's.
    """
    from physics.rig import VehicleBuild
    from physics.scaling import build_limits

    r_tractor = 12.0 * 0.0254 * 1.0 + 20.0 * 0.0254 / 2  # GuessTruck80Par, 12.00 R 20
    r_trailer = 0.385 * 0.65 + 22.5 * 0.0254 / 2  # Kraz_trailer_Tire.cpp
    hitch_z = 0.82  # m_connector_loc z, both chassis frames
    b_x, c_x = -4.78, -0.04  # B: the drive tandem's centre; C: the king pin
    front, rear, knuckle, spindle, rest = _split(
        _kraz_tractor(),
        "front wheel + tyre",
        "rear wheel + tyre",
        "knuckle at KNUCKLE_CM",
        "FrontSuspension.cpp: spindle",
    )
    chassis = rest[0]  # Kraz_tractor_Chassis.cpp: m_body_*, COM at z = 0.8
    m1, x1, z1, ixx1, iyy1 = _body(rest, 0.8, chassis, (3441.0, 28485.0))
    wheels, body = _split(_kraz_trailer(), "wheel + tyre")
    m2, x2, z2, ixx2, iyy2 = _body(body, 2.0, body[0], (23904.0, 322240.0))  # COM z = 2
    yoke = VehicleBuild().hitch_yoke_mass  # at C, taken from the trailer body
    link2 = m2 - yoke  # the URDF's trailer link, placed so that it and the yoke are at x2
    x_link2 = (m2 * x2 - yoke * c_x) / link2
    z_link2 = (m2 * z2 - yoke * hitch_z) / link2
    fields: dict[str, Any] = {
        "tractor_mass": m1,
        "tractor_com_x": x1 - b_x,
        "tractor_com_z": z1,  # B is at the rear wheel centres, z = 0 in the source
        "tractor_size": (2.0, 1.0, 0.2),
        "tractor_inertia": (ixx1, iyy1, 1.0),  # yaw: set below
        "trailer_mass": m2,
        "trailer_com_x": x_link2 - (c_x - 7.59),  # ahead of D, the tri-axle's centre
        "trailer_com_z": z_link2 - hitch_z,
        "trailer_size": (13.62, 2.55, 2.8),
        "trailer_inertia": (ixx2, iyy2, 1.0),
        "rear_wheel_radius": r_tractor,
        "front_wheel_radius": r_tractor,
        "trailer_wheel_radius": r_trailer,
        "rear_wheel_width": 12.0 * 0.0254,  # the 12.00 R 20's section width
        "front_wheel_width": 12.0 * 0.0254,
        "trailer_wheel_width": 0.385,  # Kraz_trailer_Tire.cpp
        "rear_wheel_mass": sum(p.mass for p in rear) / 2,
        "front_wheel_mass": front[0].mass,
        "trailer_wheel_mass": sum(p.mass for p in wheels) / 2,
        "knuckle_mass": knuckle[0].mass + spindle[0].mass,
        "knuckle_inertia": knuckle[0].izz + spindle[0].izz,  # about the steering axis
        "track_front": 2 * front[0].y,
        "track_rear": 2 * sum(p.mass * abs(p.y) for p in rear) / sum(p.mass for p in rear),
        "track_trailer": 2 * wheels[0].y,
        "hitch_height": r_tractor + hitch_z,
    }
    params = VehicleParams(4.78, -0.14, 7.59)
    target = _sum_parts(_kraz_tractor(), _kraz_trailer(), (b_x, c_x))
    trial = VehicleBuild(**fields).mass_properties(params)
    fields["tractor_inertia"] = (ixx1, iyy1, 1.0 + target.tractor_yaw_inertia
                                 - trial.tractor_yaw_inertia)  # fmt: skip
    fields["trailer_inertia"] = (ixx2, iyy2, 1.0 + target.trailer_yaw_inertia
                                 - trial.trailer_yaw_inertia)  # fmt: skip
    return fields | build_limits(VehicleBuild(**fields))


VEHICLES: dict[str, VehiclePreset] = {
    p.name: p
    for p in (
        VehiclePreset(
            "table3",
            1.32,
            0.42,
            1.60,
            "Torisu et al., Analysis of the lateral motion of a tractor-trailer "
            "combination (I), Table 3",
            "the paper's small farm tractor and trailer (the default)",
            build={},  # the build sheet's defaults: the paper gives no masses
        ),
        VehiclePreset(
            "commonroad-semitrailer",
            1.8 + 1.8,  # l_wb = p.a + p.b (vehicle_dynamics_kst.py)
            0.0,  # "on-axle trailer": the hitch on the rear axle
            8.1,  # p.trailer.l_wb
            "CommonRoad vehicle models parameters_vehicle4 (dawsonc/commonroad-vehicle-"
            "models @ 4be876ab, PYTHON/vehiclemodels/parameters_vehicle4.py and "
            "vehicle_dynamics_kst.py)",
            "CommonRoad's semi-trailer truck, kinematic single track with an on-axle trailer",
            missing=COMMONROAD_MISSING,
        ),
        VehiclePreset(
            "chrono-kraz-semitrailer",
            4.78,  # front axle 0 to the drive tandem's centre, (4.08 + 5.48) / 2
            -0.14,  # fifth wheel at -4.64: 0.14 m ahead of the tandem's centre at -4.78
            7.59,  # king pin at -0.04 to the tri-axle group's centre at -7.63
            f"{_KRAZ}Kraz_tractor.cpp, Kraz_tractor_Chassis.cpp, Kraz_trailer.cpp, "
            "Kraz_trailer_Chassis.cpp; each axle group at its centre (McHenry m-smac)",
            "Kraz 64431 6x4 tractor with a three-axle semitrailer, fifth wheel ahead of "
            "the drive tandem's centre",
            tractor_parts=_kraz_tractor(),
            trailer_parts=_kraz_trailer(),
            frames=(-4.78, -0.04),  # B: the drive tandem's centre; C: the king pin
            # GuessTruck80Par: m_unloaded_radius = secth + rimDia / 2, secth = width * ratio
            wheel_radii={
                "front": 12.0 * 0.0254 * 1.0 + 20.0 * 0.0254 / 2,  # Kraz_tractor_Tire.cpp
                "rear": 12.0 * 0.0254 * 1.0 + 20.0 * 0.0254 / 2,
                "trailer": 0.385 * 0.65 + 22.5 * 0.0254 / 2,  # Kraz_trailer_Tire.cpp
            },
            build=_kraz_build(),
            recorded={
                "tractor chassis mass, kg": (10000.0, f"{_KRAZ}Kraz_tractor_Chassis.cpp"),
                "tractor chassis COM ahead of B, m": (
                    2.78, f"{_KRAZ}Kraz_tractor_Chassis.cpp: m_body_COM_loc x = -2.0"
                ),
                "tractor chassis Izz, kg m^2": (29395.0, f"{_KRAZ}Kraz_tractor_Chassis.cpp"),
                "trailer chassis mass, kg": (20000.0, f"{_KRAZ}Kraz_trailer_Chassis.cpp"),
                "trailer chassis COM ahead of D, m": (
                    1.63, f"{_KRAZ}Kraz_trailer_Chassis.cpp: m_body_COM_loc x = -6"
                ),
                "trailer chassis Izz, kg m^2": (320011.0, f"{_KRAZ}Kraz_trailer_Chassis.cpp"),
                "tractor tyre radius, m": (
                    0.5588, f"{_KRAZ}Kraz_tractor_Tire.cpp: 12.00 R 20, ratio 1.0 (GuessTruck80Par)"
                ),
                "trailer tyre radius, m": (
                    0.53600, f"{_KRAZ}Kraz_trailer_Tire.cpp: 0.385 m, ratio 0.65, 22.5 in rim"
                ),
            },
        ),
        VehiclePreset(
            "chrono-sedan-trailer",
            2.776,  # Sedan_Vehicle.json: axles at +-1.388, "Wheelbase": 2.776
            1.112,  # Sedan_Chassis.json: rear connector at x = -2.5, rear axle at -1.388
            1.66,  # UT_Chassis.json: front connector at x = 1.66, the axle at x = 0
            f"{_SEDAN}sedan/vehicle/Sedan_Vehicle.json, sedan/chassis/Sedan_Chassis.json, "
            "ultra_tow/UT_Trailer.json, ultra_tow/UT_Chassis.json (demo_VEH_TrailerJSON.py)",
            "Chrono's sedan towing the Ultra-Tow 40x48 one-axle trailer",
            tractor_parts=_sedan(),
            trailer_parts=_ultra_tow(),
            frames=(-1.388, 1.66),  # B: the rear axle; C: the trailer's front connector
            wheel_radii={"front": 0.3266, "rear": 0.3266, "trailer": 0.16},  # TMeasyTire.json
            missing=_NO_CHASSIS_BOX,
            recorded={
                "car chassis mass, kg": (1550.0, f"{_SEDAN}sedan/chassis/Sedan_Chassis.json"),
                "car chassis COM ahead of B, m": (
                    1.388, f"{_SEDAN}sedan/chassis/Sedan_Chassis.json: centroid x = 0"
                ),
                "car chassis Izz, kg m^2": (1053.5, f"{_SEDAN}sedan/chassis/Sedan_Chassis.json"),
                "trailer chassis mass, kg": (50.0, f"{_SEDAN}ultra_tow/UT_Chassis.json"),
                "trailer chassis COM ahead of D, m": (
                    0.0, f"{_SEDAN}ultra_tow/UT_Chassis.json: centroid at the axle"
                ),
                "trailer chassis Izz, kg m^2": (10.0, f"{_SEDAN}ultra_tow/UT_Chassis.json"),
                "car tyre radius, m": (0.3266, f"{_SEDAN}sedan/tire/Sedan_TMeasyTire.json"),
                "trailer tyre radius, m": (0.16, f"{_SEDAN}ultra_tow/UT_TMeasyTire.json"),
            },
        ),
        VehiclePreset(
            "chrono-gator-trailer",
            1.94,  # Gator_Vehicle.json: axles at +-0.97 (its "Wheelbase" 2.776 is the sedan's)
            0.03,  # Gator_Chassis.json: rear connector at x = -1, rear axle at -0.97
            1.66,  # UT_Chassis.json: front connector at x = 1.66, the axle at x = 0
            f"{_SEDAN}gator/json/Gator_Vehicle.json, gator/json/Gator_Chassis.json, "
            "ultra_tow/UT_Trailer.json, ultra_tow/UT_Chassis.json (the pairing is the "
            "project's; demo_VEH_TrailerJSON.py pairs the trailer with the sedan)",
            "Chrono's Gator (a John Deere E-Gator TE 4x2) towing the Ultra-Tow 40x48 one-axle "
            "trailer, the hitch 3 cm behind the rear axle",
            tractor_parts=_gator(),
            trailer_parts=_ultra_tow(),
            frames=(-0.97, 1.66),  # B: the rear axle; C: the trailer's front connector
            # Gator_TMeasyTireFront.json, Gator_TMeasyTireRear.json, UT_TMeasyTire.json
            wheel_radii={"front": 0.28575, "rear": 0.3175, "trailer": 0.16},
            missing=_NO_CHASSIS_BOX,
            recorded={
                "Gator chassis mass, kg": (800.0, f"{_SEDAN}gator/json/Gator_Chassis.json"),
                "Gator chassis COM ahead of B, m": (
                    0.786, f"{_SEDAN}gator/json/Gator_Chassis.json: centroid x = -0.184"
                ),
                "Gator chassis Izz, kg m^2": (457.7, f"{_SEDAN}gator/json/Gator_Chassis.json"),
                "Gator front tyre radius, m": (
                    0.28575, f"{_SEDAN}gator/json/Gator_TMeasyTireFront.json"
                ),
                "Gator rear tyre radius, m": (
                    0.3175, f"{_SEDAN}gator/json/Gator_TMeasyTireRear.json"
                ),
                "trailer tyre radius, m": (0.16, f"{_SEDAN}ultra_tow/UT_TMeasyTire.json"),
            },
        ),
    )
}  # fmt: skip
VEHICLE_NAMES = tuple(VEHICLES)
DEFAULT_VEHICLE = "table3"


def vehicle_preset(name: str) -> VehiclePreset:
    """The preset of that name; InputError naming the allowed names."""
    if name not in VEHICLES:
        raise InputError(
            f"vehicle = {name!r} is not allowed: must be one of {', '.join(VEHICLE_NAMES)}"
        )
    return VEHICLES[name]
