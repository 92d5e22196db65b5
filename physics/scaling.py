"""The engines' settings and limits scaled with the vehicle: one rule, from table3's build.

Every engine setting of this suite was measured on table3's build sheet
(:class:`physics.rig.VehicleBuild`'s defaults, 1820 kg): PyBullet's contact stiffness and
damping, MuJoCo's steering stiffness and drive gain, the URDF's torque limits. A heavier
vehicle on the same numbers sinks deeper into its contacts, steers more slowly and is
held back by the torque limits. The rule keeps what was measured the same:

* **contact** (PyBullet, ``contact_stiffness`` N/m and ``contact_damping`` N s/m): both in
  proportion to the vehicle's weight, :func:`mass_ratio`. The mean static sink of a
  wheel, ``m g / (6 k)``, is then table3's (2.98 mm, measured on both), and so are the
  contact's natural frequency ``sqrt(k / m)`` and its damping ratio
  ``c / (2 sqrt(k m))``. MuJoCo's contact needs no scaling: its ``solref`` is a time
  constant and a damping ratio, which set a reference acceleration (``a_ref = -b v - k r``;
  MuJoCo documentation, the Modeling chapter's "Solver parameters", as
  :mod:`physics.settings` cites it) that MuJoCo turns into a force through the contact's
  effective mass, so the sink does not depend on the mass (measured: 0.215 mm for table3,
  0.227 mm for the Kraz at 19.6 times the weight).
* **steering** (MuJoCo's ``steer_kp`` N m/rad, and the URDF's ``steer_effort`` N m): in
  proportion to the inertia about a steering axis, :func:`steer_ratio` (the knuckle's and
  its wheel's, :attr:`physics.rig.VehicleBuild.steer_inertia`). The servo's natural
  frequency ``sqrt(kp / I)`` is then table3's, so is the longest stable step
  (:func:`physics.settings.servo_step_limit`), and the damping ``steer_dampratio`` is a
  ratio already. PyBullet's ``steer_gain`` is dimensionless (the error closed per step)
  and its motor is capped by ``steer_effort``: only the effort scales.
* **drive** (MuJoCo's ``drive_kv`` N m s/rad): in proportion to the vehicle's mass
  reflected at the driven wheels, ``m r^2`` (:func:`drive_ratio`), so the speed loop's
  time constant is table3's; the URDF's ``drive_effort`` N m in proportion to ``m r``, the
  torque of the same acceleration.

The rule applies to a vehicle preset's build (:func:`engine_settings`,
:func:`build_limits`). A mass given on the command line (``--tractor-mass``) is a variation
of one vehicle, not another vehicle: it leaves the engines' settings as they were, so a
sensitivity study still changes one thing at a time. For table3 every ratio is exactly 1
and every figure stays as it was.
"""

from __future__ import annotations

from physics.rig import VehicleBuild
from physics.settings import MuJoCoSettings, PyBulletSettings

__all__ = [
    "REFERENCE",
    "build_limits",
    "drive_ratio",
    "engine_settings",
    "mass_ratio",
    "steer_ratio",
]

#: The build every engine setting was measured on: table3's build sheet.
REFERENCE = VehicleBuild()


def mass_ratio(build: VehicleBuild) -> float:
    """The vehicle's mass over the reference's (1820 kg)."""
    return build.total_mass / REFERENCE.total_mass


def steer_ratio(build: VehicleBuild) -> float:
    """The inertia about a steering axis over the reference's (0.4075 kg m^2)."""
    return build.steer_inertia / REFERENCE.steer_inertia


def drive_ratio(build: VehicleBuild) -> float:
    """The mass reflected at the driven wheels, ``m r^2``, over the reference's."""
    ref = REFERENCE.total_mass * REFERENCE.rear_wheel_radius**2
    return build.total_mass * build.rear_wheel_radius**2 / ref


def engine_settings(build: VehicleBuild) -> dict[str, float]:
    """The engine settings the rule scales, for ``build``, as
    :meth:`physics.settings.PhysicsSettings.from_options` takes them: the defaults times
    each ratio (exactly the defaults for the reference)."""
    pybullet, mujoco = PyBulletSettings(), MuJoCoSettings()
    mass = mass_ratio(build)
    return {
        "contact_stiffness": pybullet.contact_stiffness * mass,
        "contact_damping": pybullet.contact_damping * mass,
        "steer_kp": mujoco.steer_kp * steer_ratio(build),
        "drive_kv": mujoco.drive_kv * drive_ratio(build),
    }


def build_limits(build: VehicleBuild) -> dict[str, float]:
    """The URDF's torque limits the rule scales, for ``build`` (a VehicleBuild's fields):
    the steering's with :func:`steer_ratio`, the drive's with ``m r``."""
    ref = REFERENCE.total_mass * REFERENCE.rear_wheel_radius
    return {
        "steer_effort": REFERENCE.steer_effort * steer_ratio(build),
        "drive_effort": REFERENCE.drive_effort * build.total_mass * build.rear_wheel_radius / ref,
    }
