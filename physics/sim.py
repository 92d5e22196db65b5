"""The PyBullet rigid-body tractor-trailer, steered by the kinematic package's driver.

Conventions are those of ``kinematic`` (x forward, y left, z up; theta tractor heading,
beta trailer angle relative to the tractor, alpha bicycle-equivalent steer angle, positive
left; A front axle, B rear axle, C hitch, D trailer axle; s signed path length of B).

How a run works (see ``shared/notes/pybullet-vehicle.md`` for why each setting is what it is)
--------------------------------------------------------------------------------------------
1. A fresh DIRECT world: an infinite ``GEOM_PLANE`` ground (friction 1.0), gravity, the URDF
   loaded with its own inertias, every default joint motor off, no link damping, sphere
   wheels with soft contacts and ``frictionAnchor=0``. The combined wheel-ground friction
   coefficient is ``friction * 1.0``.
2. Settling: B at the origin with heading theta0, hitch at beta0, the steering at the
   Ackermann angles of the driver's first command (Eq. 6, or 0 with the ramp start); the
   wheels and the hitch braked while the contacts settle for ``settle_time``. Then the body
   is put back to x = y = 0 and heading theta0 exactly (keeping the settled height, roll
   and pitch), and its velocities are reset *once* to the start state: ``"no-slip"`` is the
   rolling state of the kinematic model (speed V at B, yaw rate V tan(alpha0)/l1, the
   matching hitch rate and every wheel's rolling spin); ``"straight"`` has zero yaw rate.
3. The loop, one iteration per physics step: the state is read from the simulation (B and
   theta from the tractor link frame, not the centre of mass; beta from the hitch joint; A
   from the tractor link frame; C and D from the trailer link frame), the driver is called,
   the front wheels get Ackermann position targets (rate-limited by the motor's
   ``maxVelocity``) and the rear wheels velocity targets with an electronic differential
   ``V (1 -+ k b / 2) / r``, ``k = tan(alpha_actual) / l1``. Nothing else acts on the body:
   no reset, no velocity set and no external force inside the loop.
4. The run ends when B has travelled ``scenario.distance`` (path length) or on a failure
   status: ``jackknife``, ``wheel_off_ground``, ``rollover``, ``non_finite`` or
   ``step_limit`` (three times the nominal duration).

Diagnostics (``Trajectory.extra``) are computed from the simulated motion every
``diagnostics_interval`` (0.05 s, rounded to whole steps: 12 at 240 Hz) and linearly
interpolated onto the step grid; ``alpha_actual`` is read at every step.
"""

from __future__ import annotations

import contextlib
import importlib.resources
import math
import tempfile
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from kinematic.driver import Steering
from kinematic.params import Scenario, VehicleParams, check_range
from kinematic.trajectory import CHANNELS, STATUS_OK, Trajectory
from physics._quiet import import_pybullet
from physics.urdf_gen import (
    DEFAULT_URDF_NAME,
    JOINT_NAMES,
    LINK_NAMES,
    WHEELS,
    VehicleBuild,
    generate_urdf,
)

pb = import_pybullet()

__all__ = [
    "DIAGNOSTIC_CHANNELS",
    "START_MODES",
    "PhysicsSettings",
    "PhysicsSimulation",
    "ackermann_angles",
    "bicycle_angle",
    "default_urdf_path",
    "simulate_physics",
]

START_MODES = ("no-slip", "straight")
GRAVITY = 9.81  # m/s^2
MAX_STEPS = 5e6  # nominal physics steps of one run (about 4 minutes of wall time)
GROUND_FRICTION = 1.0  # the plane's coefficient; PyBullet multiplies the two bodies' values
BASE_LINK = "tractor"
#: Diagnostic channels in ``Trajectory.extra`` besides ``load_<wheel>`` for each wheel.
DIAGNOSTIC_CHANNELS = (
    "alpha_actual",
    "slip_front",
    "slip_rear",
    "slip_trailer",
    "ay_B",
    "speed_B",
    *(f"load_{w}" for w in WHEELS),
)


@dataclass(frozen=True)
class PhysicsSettings:
    """Engine, contact, actuator and run-termination settings of the rigid-body model.

    Attributes
    ----------
    time_step : float
        Physics (and driver) step, s.
    friction : float
        Wheel lateral friction coefficient (combined with the ground's 1.0), dimensionless.
    contact_stiffness : float
        Wheel contact stiffness, N/m.
    contact_damping : float
        Wheel contact damping, N s/m.
    steer_rate : float
        Steering-rate limit of each front wheel (the motor's ``maxVelocity``), rad/s.
    steer_gain : float
        ``positionGain`` of the steering position motors, dimensionless. 1.0 (the error
        closed in one step): 0.5 lagged about two steps and made the 0.22 m/s lane change
        deviate 1.2 mm at 240 Hz against 0.44 mm at 480 Hz; 1.0 gives 0.77 mm.
    start : str
        ``"no-slip"`` (rolling in the kinematic model's state) or ``"straight"`` (zero yaw
        rate).
    solver_iterations : int
        ``numSolverIterations`` of the constraint solver.
    jackknife_limit : float
        The run ends with status ``jackknife`` when |beta| exceeds this, rad.
    wheel_off_ground_time : float
        The run ends with status ``wheel_off_ground`` when a wheel carries no load for
        longer than this, s.
    rollover_limit : float
        The run ends with status ``rollover`` when the tractor or trailer z axis tilts
        more than this from vertical, rad.
    diagnostics_interval : float
        Diagnostics (slip, loads, lateral acceleration, speed) are sampled about this often,
        s: every :attr:`diagnostics_every` steps. Sampling them at every step would cost
        more than the rest of the control loop.
    settle_time : float
        Time the braked vehicle settles on its contacts before the start, s.
    step_limit_factor : float
        The run ends with status ``step_limit`` after this many times the nominal duration.
    """

    time_step: float = 1.0 / 240.0
    friction: float = 0.9
    contact_stiffness: float = 1e6
    contact_damping: float = 1e4
    steer_rate: float = 1.0
    steer_gain: float = 1.0
    start: str = "no-slip"
    solver_iterations: int = 10
    jackknife_limit: float = math.radians(80.0)
    wheel_off_ground_time: float = 0.25
    rollover_limit: float = math.radians(30.0)
    diagnostics_interval: float = 0.05
    settle_time: float = 0.5
    step_limit_factor: float = 3.0

    def __post_init__(self) -> None:
        check_range("time_step", self.time_step, 1e-5, 0.05)
        check_range("friction", self.friction, 0.0, 100.0, lo_open=True)
        check_range("contact_stiffness", self.contact_stiffness, 1e2, 1e12)
        check_range("contact_damping", self.contact_damping, 0.0, 1e10)
        check_range("steer_rate", self.steer_rate, 0.0, 100.0, lo_open=True)
        check_range("steer_gain", self.steer_gain, 0.0, 1.0, lo_open=True)
        if self.start not in START_MODES:
            raise ValueError(f"start = {self.start!r} is not allowed: must be one of {START_MODES}")
        value = self.solver_iterations
        if not isinstance(value, int) or isinstance(value, bool) or not 1 <= value <= 1000:
            raise ValueError(
                f"solver_iterations = {value!r} is not allowed: must be an integer in [1, 1000]"
            )
        check_range("jackknife_limit", self.jackknife_limit, 0.0, math.pi, lo_open=True)
        check_range("wheel_off_ground_time", self.wheel_off_ground_time, 0.0, 1e3, lo_open=True)
        check_range("rollover_limit", self.rollover_limit, 0.0, math.pi / 2, lo_open=True)
        check_range("settle_time", self.settle_time, 0.0, 10.0)
        check_range("step_limit_factor", self.step_limit_factor, 1.0, 100.0, lo_open=True)

    @property
    def diagnostics_every(self) -> int:
        """Steps between diagnostic samples (at least 1)."""
        return max(1, round(self.diagnostics_interval / self.time_step))

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["diagnostics_every"] = self.diagnostics_every
        d["ground_friction"] = GROUND_FRICTION
        return d


def ackermann_angles(alpha: float, l1: float, track: float) -> tuple[float, float]:
    """Left and right road-wheel angles of Ackermann steering for bicycle angle ``alpha``.

    Both wheels point perpendicular to the radius from the turn centre on the rear axle
    line, ``tan(delta) = l1 / (R -+ track / 2)`` with ``R = l1 / tan(alpha)``.
    """
    t = math.tan(alpha)
    w = 0.5 * track * t
    return math.atan2(l1 * t, l1 - w), math.atan2(l1 * t, l1 + w)


def bicycle_angle(delta_left: float, delta_right: float, l1: float, track: float) -> float:
    """Bicycle-equivalent angle of two road-wheel angles: the mean of their curvatures.

    Each wheel implies ``k = tan(delta) / (l1 -+ ... )``; exact inverse of
    :func:`ackermann_angles` when the two agree.
    """
    half = 0.5 * track
    tl, tr = math.tan(delta_left), math.tan(delta_right)
    k = 0.5 * (tl / (l1 + half * tl) + tr / (l1 - half * tr))
    return math.atan(l1 * k)


def default_urdf_path() -> Path:
    """The checked-in Table 3 URDF (``urdf/tractor_trailer.urdf``, package ``physics.urdf``)."""
    return Path(str(importlib.resources.files("physics.urdf") / DEFAULT_URDF_NAME))


def _wrap(a: float) -> float:
    """Angle wrapped to [-pi, pi)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


class PhysicsSimulation:
    """A DIRECT PyBullet world with one tractor-trailer, as a context manager.

    Each :meth:`run` builds the world afresh (so repeated runs are bit-identical) and the
    client is disconnected on exit.

    Parameters
    ----------
    params : VehicleParams
        Geometry; must match the URDF (it is used for the Ackermann and no-slip formulas).
    settings : PhysicsSettings
    build : VehicleBuild
        Masses and sizes; must match the URDF (track widths and wheel radii are used).
    urdf_path : path, optional
        The URDF to load; by default the checked-in file for the default params and build,
        otherwise a temporary file generated for ``params`` and ``build``.
    """

    def __init__(
        self,
        params: VehicleParams = VehicleParams(),  # noqa: B008 (frozen dataclass)
        settings: PhysicsSettings = PhysicsSettings(),
        build: VehicleBuild = VehicleBuild(),  # noqa: B008 (frozen dataclass)
        urdf_path: str | Path | None = None,
    ) -> None:
        self.params = params
        self.settings = settings
        self.build = build
        self._urdf_arg = urdf_path
        self._tmpdir: tempfile.TemporaryDirectory[str] | None = None
        self.urdf_path: Path | None = None
        self.cid: int | None = None
        self.body = -1
        self.plane = -1
        self.joints: dict[str, int] = {}
        self.links: dict[str, int] = {}
        self._fresh = False  # the world is as built: nothing stepped or reset yet

    # -- lifetime ---------------------------------------------------------------------
    def __enter__(self) -> PhysicsSimulation:
        if self._urdf_arg is not None:
            self.urdf_path = Path(self._urdf_arg)
        elif self.params == VehicleParams() and self.build == VehicleBuild():
            self.urdf_path = default_urdf_path()
        else:
            self._tmpdir = tempfile.TemporaryDirectory(prefix="tractor_trailer_")
            self.urdf_path = Path(self._tmpdir.name) / DEFAULT_URDF_NAME
            self.urdf_path.write_text(generate_urdf(self.params, self.build))
        self.cid = pb.connect(pb.DIRECT)
        try:
            self._build_world()
        except BaseException:
            self.close()
            raise
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Disconnect the client and remove any generated URDF."""
        if self.cid is not None:
            with contextlib.suppress(pb.error):
                pb.disconnect(physicsClientId=self.cid)
            self.cid = None
        if self._tmpdir is not None:
            self._tmpdir.cleanup()
            self._tmpdir = None

    # -- world ------------------------------------------------------------------------
    def _build_world(self) -> None:
        cid = self._client()
        st = self.settings
        pb.resetSimulation(physicsClientId=cid)
        pb.setGravity(0.0, 0.0, -GRAVITY, physicsClientId=cid)
        pb.setPhysicsEngineParameter(
            fixedTimeStep=st.time_step,
            numSolverIterations=st.solver_iterations,
            numSubSteps=0,
            deterministicOverlappingPairs=1,
            physicsClientId=cid,
        )
        shape = pb.createCollisionShape(pb.GEOM_PLANE, physicsClientId=cid)
        self.plane = pb.createMultiBody(0.0, shape, physicsClientId=cid)
        pb.changeDynamics(
            self.plane, -1, lateralFriction=GROUND_FRICTION, frictionAnchor=0, physicsClientId=cid
        )
        self.body = pb.loadURDF(
            str(self.urdf_path),
            basePosition=(0.0, 0.0, self.build.rear_wheel_radius),
            flags=pb.URDF_USE_INERTIA_FROM_FILE,
            physicsClientId=cid,
        )
        self._lookup_names()
        self._fresh = True
        body = self.body
        for j in range(pb.getNumJoints(body, physicsClientId=cid)):
            # Default motors are velocity motors with torque 1/dt: they brake and damp.
            pb.setJointMotorControl2(
                body, j, pb.VELOCITY_CONTROL, targetVelocity=0.0, force=0.0, physicsClientId=cid
            )
        for link in (-1, *self.links.values()):
            pb.changeDynamics(
                body, link, linearDamping=0.0, angularDamping=0.0, jointDamping=0.0,
                physicsClientId=cid,
            )  # fmt: skip
        for w in WHEELS:
            pb.changeDynamics(
                body,
                self.links[f"{w}_wheel"],
                lateralFriction=st.friction,
                rollingFriction=0.0,
                spinningFriction=0.0,
                frictionAnchor=0,
                contactStiffness=st.contact_stiffness,
                contactDamping=st.contact_damping,
                physicsClientId=cid,
            )

    def _client(self) -> int:
        if self.cid is None:
            raise RuntimeError("PhysicsSimulation is not open: use it in a `with` block")
        return self.cid

    def _lookup_names(self) -> None:
        cid = self._client()
        joints: dict[str, int] = {}
        links: dict[str, int] = {}
        for j in range(pb.getNumJoints(self.body, physicsClientId=cid)):
            info = pb.getJointInfo(self.body, j, physicsClientId=cid)
            joints[info[1].decode()] = j
            links[info[12].decode()] = j
        base = pb.getBodyInfo(self.body, physicsClientId=cid)[0].decode()
        if base != BASE_LINK:
            raise ValueError(
                f"URDF {self.urdf_path}: expected root link {BASE_LINK!r}, found {base!r}"
            )
        for name in JOINT_NAMES:
            if name not in joints:
                raise ValueError(
                    f"URDF {self.urdf_path}: no joint named {name!r}; "
                    f"joints found: {sorted(joints)}"
                )
        for name in LINK_NAMES:
            if name not in links:
                raise ValueError(
                    f"URDF {self.urdf_path}: no link named {name!r}; "
                    f"links found: {sorted([base, *links])}"
                )
        self.joints, self.links = joints, links

    def total_mass(self) -> float:
        """Mass of the loaded body, kg (from PyBullet's dynamics info)."""
        cid = self._client()
        return sum(
            pb.getDynamicsInfo(self.body, link, physicsClientId=cid)[0]
            for link in (-1, *self.links.values())
        )

    def _base_com_offset(self) -> tuple[float, float, float]:
        """Position of the tractor's COM frame (what PyBullet reports) in the link frame B, m."""
        dyn = pb.getDynamicsInfo(self.body, -1, physicsClientId=self._client())
        if max(abs(q) for q in dyn[4][:3]) > 1e-12:
            raise ValueError(f"URDF {self.urdf_path}: the tractor inertial frame is rotated")
        return dyn[3]

    def wheel_loads(self) -> dict[str, float]:
        """Normal contact force of each wheel on the ground at the last step, N."""
        cid = self._client()
        link_to_wheel = {self.links[f"{w}_wheel"]: w for w in WHEELS}
        loads = dict.fromkeys(WHEELS, 0.0)
        for c in pb.getContactPoints(self.body, self.plane, physicsClientId=cid):
            w = link_to_wheel.get(c[3])
            if w is not None:
                loads[w] += c[9]
        return loads

    def settle(self, duration: float) -> dict[str, float]:
        """Brake the wheels and hitch, step for ``duration`` s and return the wheel loads, N."""
        cid = self._client()
        self._fresh = False
        self._brake(True)
        for _ in range(round(duration / self.settings.time_step)):
            pb.stepSimulation(physicsClientId=cid)
        return self.wheel_loads()

    def _brake(self, on: bool) -> None:
        """Lock (or free) every wheel spin and the hitch with velocity motors."""
        cid = self._client()
        force = 1e5 if on else 0.0
        names = [f"{w}_spin" for w in WHEELS] + ["hitch"]
        idx = [self.joints[n] for n in names]
        pb.setJointMotorControlArray(
            self.body,
            idx,
            pb.VELOCITY_CONTROL,
            targetVelocities=[0.0] * len(idx),
            forces=[force] * len(idx),
            physicsClientId=cid,
        )

    # -- the run ----------------------------------------------------------------------
    def start(self, scenario: Scenario, steering: Steering) -> float:
        """Build the world afresh, settle the vehicle and set the start state (before a loop).

        Returns
        -------
        float
            The driver's first command alpha0 (Eq. 6, or 0 with the ramp start), rad.
        """
        if not self._fresh:
            self._build_world()
        self._fresh = False
        cid = self._client()
        body = self.body
        st, par, bld = self.settings, self.params, self.build
        v = scenario.speed
        l1, h, l2 = par.l1, par.h, par.l2
        tf, tr_, tt = bld.track_front, bld.track_rear, bld.track_trailer
        rr, rf, rt = bld.rear_wheel_radius, bld.front_wheel_radius, bld.trailer_wheel_radius
        j_sl, j_sr = self.joints["steer_left"], self.joints["steer_right"]
        j_rl, j_rr = self.joints["rear_left_spin"], self.joints["rear_right_spin"]
        j_hitch = self.joints["hitch"]
        l_trailer = self.links["trailer"]
        cx, cy, cz = self._base_com_offset()

        # -- start pose and settling ---------------------------------------------------
        theta0, beta0 = scenario.theta0, scenario.beta0
        c0, s0 = math.cos(theta0), math.sin(theta0)
        ya0 = l1 * s0
        yd0 = -h * s0 - l2 * math.sin(theta0 + beta0)
        alpha0 = steering.command(0.0, theta0, beta0, ya0, 0.0, yd0)  # Eq. (6) or 0 (ramp)
        dl0, dr0 = ackermann_angles(alpha0, l1, tf)
        q0 = pb.getQuaternionFromEuler((0.0, 0.0, theta0))
        com0 = (c0 * cx - s0 * cy, s0 * cx + c0 * cy, rr + cz)
        pb.resetBasePositionAndOrientation(body, com0, q0, physicsClientId=cid)
        pb.resetJointState(body, j_hitch, beta0, 0.0, physicsClientId=cid)
        pb.resetJointState(body, j_sl, dl0, 0.0, physicsClientId=cid)
        pb.resetJointState(body, j_sr, dr0, 0.0, physicsClientId=cid)
        kp = st.steer_gain
        fs, fd = bld.steer_effort, bld.drive_effort
        for j, target in ((j_sl, dl0), (j_sr, dr0)):
            # maxVelocity persists across the array calls in the loop: the steering-rate limit.
            pb.setJointMotorControl2(
                body, j, pb.POSITION_CONTROL, targetPosition=target, positionGain=kp,
                velocityGain=1.0, force=fs, maxVelocity=st.steer_rate, physicsClientId=cid,
            )  # fmt: skip
        for j in (j_rl, j_rr):
            pb.setJointMotorControl2(
                body, j, pb.POSITION_CONTROL, targetPosition=0.0, targetVelocity=0.0,
                positionGain=0.0, velocityGain=1.0, force=fd, maxVelocity=1e4,
                physicsClientId=cid,
            )  # fmt: skip
        self.settle(st.settle_time)
        # Put B back at the origin with heading theta0, keeping the settled height/roll/pitch.
        pos, orn = pb.getBasePositionAndOrientation(body, physicsClientId=cid)
        rot = pb.getMatrixFromQuaternion(orn)
        xb = pos[0] - (rot[0] * cx + rot[1] * cy + rot[2] * cz)
        yb = pos[1] - (rot[3] * cx + rot[4] * cy + rot[5] * cz)
        dyaw = _wrap(theta0 - math.atan2(rot[3], rot[0]))
        _, orn = pb.multiplyTransforms(
            (0, 0, 0), pb.getQuaternionFromEuler((0, 0, dyaw)), (0, 0, 0), orn
        )
        cd, sd = math.cos(dyaw), math.sin(dyaw)
        ox, oy = pos[0] - xb, pos[1] - yb
        com = (cd * ox - sd * oy, sd * ox + cd * oy, pos[2])
        pb.resetBasePositionAndOrientation(body, com, orn, physicsClientId=cid)

        # -- start velocities (once, before the loop) ------------------------------------
        rot = pb.getMatrixFromQuaternion(orn)
        theta_s = math.atan2(rot[3], rot[0])
        wz = v * math.tan(alpha0) / l1 if st.start == "no-slip" else 0.0
        # Hitch rate of the no-slip trailer behind C moving with the tractor.
        beta_dot = (-v * math.sin(beta0) - h * wz * math.cos(beta0)) / l2 - wz
        psi_dot = wz + beta_dot
        v_d = v * math.cos(beta0) - h * wz * math.sin(beta0)  # speed of D along the trailer
        rx = rot[0] * cx + rot[1] * cy + rot[2] * cz
        ry = rot[3] * cx + rot[4] * cy + rot[5] * cz
        cth, sth = math.cos(theta_s), math.sin(theta_s)
        v_com = (v * cth - wz * ry, v * sth + wz * rx, 0.0)
        pb.resetBaseVelocity(body, v_com, (0.0, 0.0, wz), physicsClientId=cid)
        spins = {
            "front_left": math.copysign(math.hypot(v - wz * tf / 2, wz * l1), v) / rf,
            "front_right": math.copysign(math.hypot(v + wz * tf / 2, wz * l1), v) / rf,
            "rear_left": (v - wz * tr_ / 2) / rr,
            "rear_right": (v + wz * tr_ / 2) / rr,
            "trailer_left": (v_d - psi_dot * tt / 2) / rt,
            "trailer_right": (v_d + psi_dot * tt / 2) / rt,
        }
        for w, spin in spins.items():
            j = self.joints[f"{w}_spin"]
            q = pb.getJointState(body, j, physicsClientId=cid)[0]
            pb.resetJointState(body, j, q, spin, physicsClientId=cid)
        pb.resetJointState(body, j_hitch, beta0, beta_dot, physicsClientId=cid)
        pb.resetJointState(body, j_sl, dl0, 0.0, physicsClientId=cid)
        pb.resetJointState(body, j_sr, dr0, 0.0, physicsClientId=cid)
        self._brake(False)  # hitch and free wheels: motors off again
        # Make the link states current after the resets.
        pb.getLinkState(body, l_trailer, computeForwardKinematics=1, physicsClientId=cid)
        return alpha0

    def run(self, scenario: Scenario, steering: Steering) -> Trajectory:
        """Simulate ``scenario`` with ``steering`` in a freshly built world.

        Returns
        -------
        Trajectory
            Model ``"physics"``; one sample per physics step; ``alpha`` is the commanded
            bicycle angle; diagnostics in ``extra`` (see the module docstring).
        """
        self.start(scenario, steering)
        cid = self._client()
        body = self.body
        st, par, bld = self.settings, self.params, self.build
        dt = st.time_step
        v = scenario.speed
        direction = scenario.direction
        l1, l2 = par.l1, par.l2
        tf, tr_ = bld.track_front, bld.track_rear
        rr, rf, rt = bld.rear_wheel_radius, bld.front_wheel_radius, bld.trailer_wheel_radius
        z_front = rf - rr  # A relative to B, tractor frame
        z_d = rt - bld.hitch_height  # D relative to C, trailer frame
        j_sl, j_sr = self.joints["steer_left"], self.joints["steer_right"]
        j_rl, j_rr = self.joints["rear_left_spin"], self.joints["rear_right_spin"]
        j_hitch = self.joints["hitch"]
        l_trailer = self.links["trailer"]
        wheel_links = [self.links[f"{w}_wheel"] for w in WHEELS]
        cx, cy, cz = self._base_com_offset()
        kp = st.steer_gain
        fs, fd = bld.steer_effort, bld.drive_effort
        drive_joints = [j_sl, j_sr, j_rl, j_rr]
        gains_p = [kp, kp, 0.0, 0.0]
        gains_v = [1.0, 1.0, 1.0, 1.0]
        forces = [fs, fs, fd, fd]

        # -- the loop -------------------------------------------------------------------
        # Hot path: plain floats, positional PyBullet arguments (cheaper to parse), one
        # batched read per kind of state and one batched motor command per step.
        max_steps = math.ceil(st.step_limit_factor * scenario.duration / dt)
        every = st.diagnostics_every
        if scenario.duration / dt > MAX_STEPS:
            raise ValueError(
                f"distance / |speed| / time_step = {scenario.duration / dt:.3g} steps is not "
                f"allowed: at most {MAX_STEPS:.0e} (shorten the distance, raise the speed or "
                "the time step)"
            )
        rows: list[tuple[float, ...]] = []  # grows with the run, not with the step limit
        diag: list[tuple[float, ...]] = []
        add_row, add_diag = rows.append, diag.append
        get_base = pb.getBasePositionAndOrientation
        get_base_velocity = pb.getBaseVelocity
        get_link = pb.getLinkState
        get_joints = pb.getJointStates
        get_contacts = pb.getContactPoints
        set_motors = pb.setJointMotorControlArray
        step = pb.stepSimulation
        command = steering.command
        position_control = pb.POSITION_CONTROL
        atan2, tan, sqrt = math.atan2, math.tan, math.sqrt
        pi, two_pi = math.pi, 2.0 * math.pi
        hj = [j_hitch, j_sl, j_sr]
        half_f, half_r = 0.5 * tf, 0.5 * tr_
        v_rr = v / rr
        cos_roll = math.cos(st.rollover_limit)
        jk = st.jackknife_limit
        s_goal = scenario.distance
        n_wheels = len(WHEELS)
        off_steps = [0] * n_wheels
        off_limit = st.wheel_off_ground_time / dt
        wheel_of_link = {lk: n for n, lk in enumerate(wheel_links)}
        no_contact = (math.nan, math.nan, math.nan, 0.0)
        plane = self.plane
        status, message = STATUS_OK, ""
        s = 0.0
        pos, orn = pb.getBasePositionAndOrientation(body, physicsClientId=cid)
        rot = pb.getMatrixFromQuaternion(orn)
        x_prev = pos[0] - (rot[0] * cx + rot[1] * cy + rot[2] * cz)
        y_prev = pos[1] - (rot[3] * cx + rot[4] * cy + rot[5] * cz)
        theta_prev = scenario.theta0
        turns = 0.0
        i = 0
        while True:
            # -- read the state (B from the tractor link frame, beta from the hitch) -----
            pos, orn = get_base(body, cid)  # centre of mass frame
            qx, qy, qz, qw = orn
            r00 = 1.0 - 2.0 * (qy * qy + qz * qz)
            r01 = 2.0 * (qx * qy - qz * qw)
            r02 = 2.0 * (qx * qz + qy * qw)
            r10 = 2.0 * (qx * qy + qz * qw)
            r11 = 1.0 - 2.0 * (qx * qx + qz * qz)
            r12 = 2.0 * (qy * qz - qx * qw)
            x_b = pos[0] - r00 * cx - r01 * cy - r02 * cz  # link frame = COM - R c
            y_b = pos[1] - r10 * cx - r11 * cy - r12 * cz
            x_a = x_b + r00 * l1 + r02 * z_front  # A: point (l1, 0, z_front) of the tractor
            y_a = y_b + r10 * l1 + r12 * z_front
            trl = get_link(body, l_trailer, 0, 1, cid)  # forward kinematics: current, not lagging
            c_pos = trl[4]  # C: trailer link frame origin
            tx, ty, tz, tw = trl[5]
            x_c = c_pos[0]
            y_c = c_pos[1]
            x_d = x_c - (1.0 - 2.0 * (ty * ty + tz * tz)) * l2 + 2.0 * (tx * tz + ty * tw) * z_d
            y_d = y_c - 2.0 * (tx * ty + tz * tw) * l2 + 2.0 * (ty * tz - tx * tw) * z_d
            js = get_joints(body, hj, cid)
            beta = js[0][0]
            theta = atan2(r10, r00) + turns  # continuous heading
            if theta - theta_prev > pi:
                turns -= two_pi
                theta -= two_pi
            elif theta - theta_prev < -pi:
                turns += two_pi
                theta += two_pi
            theta_prev = theta
            dx = x_b - x_prev  # s: signed path length of B
            dy = y_b - y_prev
            if dx * r00 + dy * r10 >= 0.0:
                s += sqrt(dx * dx + dy * dy)
            else:
                s -= sqrt(dx * dx + dy * dy)
            x_prev = x_b
            y_prev = y_b
            if (x_a + y_a + x_d + y_d + beta) * 0.0 != 0.0:  # NaN or inf
                status = "non_finite"
                message = f"non-finite state at t = {i * dt:.4f} s (step {i})"
                break
            # -- the driver: the same object the kinematic models use ---------------------
            alpha = command(s, theta, beta, y_a, y_b, y_d)
            tl, trr = tan(js[1][0]), tan(js[2][0])
            k = 0.5 * (tl / (l1 + half_f * tl) + trr / (l1 - half_f * trr))  # actual curvature
            add_row((
                i * dt, s, x_a, y_a, x_b, y_b, x_c, y_c, x_d, y_d, theta, beta, alpha, k,
            ))  # fmt: skip
            # -- diagnostics, every `every` steps ------------------------------------------
            if i % every == 0:
                contact = [no_contact] * n_wheels
                for c in get_contacts(bodyA=body, bodyB=plane, physicsClientId=cid):
                    n = wheel_of_link.get(c[3])
                    if n is not None:
                        p_on, load = c[5], c[9]
                        contact[n] = (*p_on, contact[n][3] + load) if load > 0.0 else contact[n]
                lin, ang = get_base_velocity(body, cid)
                r22 = 1.0 - 2.0 * (qx * qx + qy * qy)
                r20, r21 = 2.0 * (qx * qz - qy * qw), 2.0 * (qy * qz + qx * qw)
                add_diag((
                    i, *lin, *ang, *pos, *c_pos, r02, r12, r22,
                    x_b - pos[0], y_b - pos[1], -(r20 * cx + r21 * cy + r22 * cz),
                    js[0][1], theta, js[1][0], js[2][0], beta,
                    *contact[0], *contact[1], *contact[2], *contact[3], *contact[4], *contact[5],
                ))  # fmt: skip
                if i > 0:
                    for n in range(n_wheels):
                        off_steps[n] = off_steps[n] + every if contact[n][3] <= 0.0 else 0
                    worst = max(off_steps)
                    if worst > off_limit:
                        status = "wheel_off_ground"
                        w = WHEELS[off_steps.index(worst)]
                        message = (
                            f"wheel {w} off the ground for {worst * dt:.3f} s "
                            f"(limit {st.wheel_off_ground_time} s) at t = {i * dt:.3f} s, "
                            f"s = {s:.3f} m"
                        )
                        i += 1
                        break
                if r22 < cos_roll or (1.0 - 2.0 * (tx * tx + ty * ty) < cos_roll):
                    status = "rollover"
                    message = (
                        f"tractor or trailer tilted past {math.degrees(st.rollover_limit):.0f} deg "
                        f"at t = {i * dt:.3f} s, s = {s:.3f} m"
                    )
                    i += 1
                    break
            if beta > jk or beta < -jk:
                status = "jackknife"
                message = (
                    f"|beta| = {math.degrees(abs(beta)):.1f} deg passed the limit "
                    f"{math.degrees(jk):.0f} deg at t = {i * dt:.3f} s, s = {s:.3f} m"
                )
                i += 1
                break
            if s * direction >= s_goal:
                i += 1
                break
            if i >= max_steps:
                status = "step_limit"
                message = (
                    f"B travelled {abs(s):.3f} m of {s_goal} m in {i * dt:.1f} s "
                    f"({st.step_limit_factor}x the nominal duration)"
                )
                i += 1
                break
            # -- command: Ackermann steering targets and the electronic differential -------
            t = tan(alpha)
            lt, wt, kr = l1 * t, half_f * t, half_r * k
            set_motors(
                body,
                drive_joints,
                position_control,
                [atan2(lt, l1 - wt), atan2(lt, l1 + wt), 0.0, 0.0],  # targetPositions
                [0.0, 0.0, v_rr * (1.0 - kr), v_rr * (1.0 + kr)],  # targetVelocities
                forces,
                gains_p,
                gains_v,
                cid,
            )
            step(cid)
            i += 1
        return self._trajectory(scenario, steering, rows, diag, status, message)

    def _trajectory(
        self,
        scenario: Scenario,
        steering: Steering,
        rows: list[tuple[float, ...]],
        diag: list[tuple[float, ...]],
        status: str,
        message: str,
    ) -> Trajectory:
        st, par, bld = self.settings, self.params, self.build
        data = np.array(rows, dtype=float).reshape(len(rows), 14)
        names = (*CHANNELS, "k")
        columns = {name: data[:, n] for n, name in enumerate(names)}
        k = columns.pop("k")
        extra = {"alpha_actual": np.arctan(par.l1 * k)}
        extra.update(self._diagnostics(np.array(diag, dtype=float), columns["t"], scenario))
        settings = st.to_dict()
        settings.update(
            {
                "urdf": str(self.urdf_path),
                "build": bld.to_dict(),
                "total_mass": self.total_mass(),
                "diagnostics": (
                    f"slip, ay_B, speed_B and loads sampled every {st.diagnostics_every} steps "
                    f"({st.diagnostics_every * st.time_step:.4g} s), linearly interpolated onto "
                    "the steps; alpha_actual every step"
                ),
            }
        )
        return Trajectory(
            channels=columns,
            model="physics",
            params=par,
            scenario=scenario.to_dict(),
            steering=steering.to_dict(),
            status=status,
            message=message,
            flags={"diagnostics_interpolated": st.diagnostics_every > 1},
            settings=settings,
            extra=extra,
        )

    def _diagnostics(
        self, d: np.ndarray, t: np.ndarray, scenario: Scenario
    ) -> dict[str, np.ndarray]:
        """Slip angles, lateral acceleration, speed and loads on the step grid.

        Velocities are those of the carrier's material point at each wheel's contact point
        (rigid-body kinematics of the tractor, and of the trailer through the hitch rate),
        not the spinning wheel's. A wheel without contact gives no slip sample; an axle
        with neither wheel in contact gives slip 0 for that sample.
        """
        names = DIAGNOSTIC_CHANNELS[1:]
        if len(d) == 0:
            return {name: np.zeros_like(t) for name in names}
        direction = scenario.direction
        td = d[:, 0] * self.settings.time_step
        lin, ang, com, c_pos, z_t = d[:, 1:4], d[:, 4:7], d[:, 7:10], d[:, 10:13], d[:, 13:16]
        r_b = d[:, 16:19]  # B relative to the COM
        beta_dot, theta, dl, dr, beta = d[:, 19], d[:, 20], d[:, 21], d[:, 22], d[:, 23]
        wheel = d[:, 24:].reshape(len(d), len(WHEELS), 4)  # contact x, y, z, load
        ang_t = ang + beta_dot[:, None] * z_t  # trailer angular velocity
        v_c = lin + np.cross(ang, c_pos - com)
        heading = np.column_stack(
            [theta + dl, theta + dr, theta, theta, theta + beta, theta + beta]
        )
        slip = np.full((len(d), len(WHEELS)), np.nan)
        for n, w in enumerate(WHEELS):
            p = wheel[:, n, :3]
            if w.startswith("trailer"):
                v = v_c + np.cross(ang_t, p - c_pos)
            else:
                v = lin + np.cross(ang, p - com)
            vx, vy = direction * v[:, 0], direction * v[:, 1]
            ok = np.isfinite(vx) & (np.hypot(vx, vy) > 1e-9)
            a = np.arctan2(vy[ok], vx[ok]) - heading[ok, n]
            slip[ok, n] = (a + np.pi) % (2 * np.pi) - np.pi
        raw: dict[str, np.ndarray] = {}
        for axle, cols in (("front", [0, 1]), ("rear", [2, 3]), ("trailer", [4, 5])):
            pair = slip[:, cols]
            count = np.isfinite(pair).sum(axis=1)
            total = np.where(np.isfinite(pair), pair, 0.0).sum(axis=1)
            raw[f"slip_{axle}"] = total / np.maximum(count, 1)
        v_b = lin + np.cross(ang, r_b)
        ct, sn = np.cos(theta), np.sin(theta)
        raw["speed_B"] = v_b[:, 0] * ct + v_b[:, 1] * sn
        for n, w in enumerate(WHEELS):
            raw[f"load_{w}"] = wheel[:, n, 3]
        out = {name: np.interp(t, td, values) for name, values in raw.items()}
        # Lateral acceleration of B: difference of B's velocity between samples, projected
        # on the tractor's y axis at the midpoint, placed at the midpoint time.
        if len(d) >= 2:
            th_m = 0.5 * (theta[1:] + theta[:-1])
            dv = np.diff(v_b[:, :2], axis=0)
            ay = (-np.sin(th_m) * dv[:, 0] + np.cos(th_m) * dv[:, 1]) / np.diff(td)
            out["ay_B"] = np.interp(t, 0.5 * (td[1:] + td[:-1]), ay)
        else:
            out["ay_B"] = np.zeros_like(t)
        return {name: out[name] for name in names}


def simulate_physics(
    scenario: Scenario,
    params: VehicleParams,
    steering: Steering,
    settings: PhysicsSettings = PhysicsSettings(),
    build: VehicleBuild = VehicleBuild(),  # noqa: B008 (frozen dataclass)
    urdf_path: str | Path | None = None,
) -> Trajectory:
    """Run ``scenario`` on the PyBullet rigid body, steered by ``steering`` (model ``physics``).

    Parameters
    ----------
    scenario : Scenario
        Speed (forward or reverse), target, distance, start mode, initial angles.
    params : VehicleParams
        Geometry (Table 3 by default).
    steering : Steering
        The HODF driver or an open-loop input: the same object the kinematic models use.
    settings : PhysicsSettings
    build : VehicleBuild
    urdf_path : path, optional
        URDF to load instead of the checked-in / generated one (must match params and build).

    Returns
    -------
    Trajectory
        One sample per physics step; status ``"ok"`` or the failure that ended the run.
    """
    with PhysicsSimulation(params, settings, build, urdf_path) as sim:
        return sim.run(scenario, steering)
