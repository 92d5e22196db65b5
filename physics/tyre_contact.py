"""The rigid bodies' tyre contact: the one tyre law of :mod:`physics.tyre` as a force
element on rigid wheels, written once for every engine.

With ``--contact tyre`` an engine's wheel-ground contact carries the normal force only;
the rig computes every wheel's horizontal force here, from what the engine's adapter
samples after each step, and the adapter applies it at the contact point for the next
step (:func:`physics.loop.run_loop` calls :meth:`TyreForces.forces` between the adapter's
``tyre_sample`` and ``tyre_apply``). The adapter only samples and applies.

Per wheel, in :data:`physics.rig.WHEELS` order, the adapter samples five plain floats:

* ``v_x, v_y`` (m/s, fixed frame): the velocity of the wheel's *carrier* at the contact
  point: the knuckle for a front wheel, the tractor or the trailer body for the others.
  The carrier's material point there moves as the wheel centre does; the wheel's own
  material at the contact point is nearly at rest longitudinally, so it shows no slip;
* ``c, s``: the cosine and sine of the wheel's heading, the carrier's x axis in the
  horizontal plane (the wheel body's own axes spin with it);
* ``F_z`` (N): the normal load the engine's contact carries (0 off the ground).

and gets back two floats, the horizontal force on the carrier at the contact point in the
fixed frame.

The lateral force is :func:`physics.tyre.lateral_force` of a deflection state ``u`` per
wheel (relaxation length sigma > 0 is required: a rigid body settles at rest, where the
plain brush law is undefined). ``u`` is advanced by implicit Euler of
:func:`physics.tyre.deflection_rate` (``u' = (u + dt v_y) / (1 + dt |v_x| / sigma)``,
stable at every speed, dividing by nothing that can vanish).

Longitudinal: the two driven (tractor rear) wheels share a force from a PI speed
controller that holds B's speed at V (the rear axle's mean carrier speed along the
heading), in place of the wheel velocity motors, whose torque a frictionless contact
cannot pass to the ground. Free wheels get F_x = 0 (no rolling resistance: the dynamic
model has none either). The friction circle (:func:`physics.tyre.friction_circle`)
scales both components of a driven wheel by one factor when it binds: the brush tyre in
full sliding is isotropic, its force opposes the sliding velocity, so neither the speed
controller nor the steering gets a priority the tyre does not have (lateral priority
would let a turn past mu g recover by starving the drive). While it binds, the
controller's integral is held (anti-windup).

The step's stability limit (:func:`step_limit`): the forces are explicit in the engine's
step. Per wheel, on its load share ``m = F_z / g``, the linearised lateral motion of the
mass and the deflection, stepped as here, is a 2x2 linear map whose spectral radius must
stay below 1 at every speed from 0 to 1.1 |V|; it depends on k, sigma, the damping and the
step only (C / m = k g whatever the load). Without relaxation it is the issue's time
constant m V / C_alpha = V / (k g), which shrinks as V falls; with sigma > 0 the
deflection bounds the stiffness at ``C / sigma`` (frequency ``sqrt(k g / sigma)``).
"""

from __future__ import annotations

import cmath
import functools
import math
from dataclasses import asdict, dataclass
from math import copysign, hypot, sin, sqrt
from typing import Any

from kinematic.errors import InputError
from kinematic.params import check_range
from physics.tyre import (
    CHRONO_LOAD_CLAMP,
    GRAVITY,
    LoadSensitivity,
    TyreParams,
    check_load_sensitivity,
    damping_weight,
    deflection_rate,
)
from physics.tyre_presets import tyre_preset_spec

__all__ = [
    "AXLE_OF_WHEEL",
    "CARRIERS",
    "CONTACTS",
    "DRIVEN",
    "STEP_MARGIN",
    "TyreContact",
    "TyreForces",
    "check_step",
    "step_limit",
    "step_radius",
]

#: The wheel-ground contacts of the rigid bodies: the engine's own (friction in its
#: constraint solver) or this module's tyre force element.
CONTACTS = ("engine", "tyre")
#: Each wheel's carrier body (WHEELS order): whose velocity and heading the tyre sees.
CARRIERS = (
    "front_left_knuckle",
    "front_right_knuckle",
    "tractor",
    "tractor",
    "trailer",
    "trailer",
)
#: Index of each wheel's axle (front, rear, trailer), WHEELS order.
AXLE_OF_WHEEL = (0, 0, 1, 1, 2, 2)
#: The driven wheels (WHEELS indices): the tractor's rear axle.
DRIVEN = (2, 3)
#: The fraction of the linearised stability limit (:func:`step_limit`) that
#: :func:`check_step` accepts: a margin for what the per-wheel model leaves out (the
#: bodies' rotation makes a contact point's effective mass differ from its load share).
#: Measured on MuJoCo at rest after a push, sigma = 5 mm (predicted limit 1/143.9 s,
#: dev/tyre_step_limit.py --rest): it held within 0.49 mm up to 1/144 s and moved 1.06 mm
#: at 1/130 s, 4.95 mm at 1/110 s: the onset at 1.0-1.1 times the prediction.
STEP_MARGIN = 0.8
TWO_PI = 2.0 * math.pi  # physics.tyre.damping_weight's 2.0 * math.pi, the same float


@dataclass(frozen=True)
class TyreContact:
    """The tyre of the rigid bodies' wheels: one law per axle, k times each wheel's load.

    Attributes
    ----------
    cornering_coefficient : tuple of float
        k = C_alpha / F_z per axle (front, rear, trailer), 1/rad, times each wheel's own
        load from the engine: so an axle's cornering stiffness (the dynamic model's
        ``--cornering-stiffness``, N/rad per axle) is k times the axle's load.
    friction : float
        mu of the brush law and of the friction circle.
    relaxation_length : tuple of float
        sigma per axle, m, > 0 (the rigid bodies stop; the plain law is undefined there).
    load_sensitivity : LoadSensitivity or None
        TMeasy's degressive k(F_z) (:class:`physics.tyre.LoadSensitivity`); None: off.
    preset : str
        Where k and mu come from (a name of :data:`physics.dynamic.TYRE_PRESETS`, or
        ``"given"``), for the record.
    drive_time : float
        Time constant of the speed controller, s: the drive force is ``m / drive_time``
        times the speed error (m the vehicle's mass) plus the integral term, whose time
        is ``4 drive_time``. 0.05 s: ten times the fastest step the engines are run at
        (1/240 s is 0.0042 s) and short against the manoeuvres (seconds).
    """

    cornering_coefficient: tuple[float, float, float]
    friction: float
    relaxation_length: tuple[float, float, float]
    load_sensitivity: LoadSensitivity | None = None
    preset: str = "given"
    drive_time: float = 0.05

    def __post_init__(self) -> None:
        for name in ("cornering_coefficient", "relaxation_length"):
            values = tuple(float(v) for v in getattr(self, name))
            if len(values) != 3:
                raise InputError(
                    f"{name} = {getattr(self, name)!r} is not allowed: must be three "
                    "numbers (front, rear, trailer)"
                )
            object.__setattr__(self, name, values)
        for k in self.cornering_coefficient:
            check_range("cornering_coefficient", k, 0.0, 1e3, lo_open=True)
        for sigma in self.relaxation_length:
            check_range("relaxation_length", sigma, 0.0, 10.0, lo_open=True)
        check_range("tyre_friction", self.friction, 0.0, 3.0, lo_open=True)
        check_range("drive_time", self.drive_time, 0.0, 10.0, lo_open=True)
        check_load_sensitivity(self.load_sensitivity)

    @classmethod
    def from_preset(
        cls,
        name: str = "tractor-mid",
        radii: tuple[float, float, float] = (0.30, 0.45, 0.30),
        **changes: Any,
    ) -> TyreContact:
        """The tyre of a dynamic-model preset (its k on every axle and its mu), sigma the
        wheel radii (front, rear, trailer; Pacejka's rule of thumb, :mod:`physics.tyre`),
        with ``changes`` (field names) applied."""
        spec = tyre_preset_spec(name)  # the catalogue (physics/tyre_presets.py), aliases too
        k = spec.k
        fields = {
            "cornering_coefficient": (k, k, k),
            "friction": spec.mu,
            "relaxation_length": tuple(radii),
            "preset": name,
        }
        return cls(**(fields | changes))

    def wheels(self) -> tuple[TyreParams, ...]:
        """Each wheel's :class:`physics.tyre.TyreParams`, WHEELS order."""
        axles = [
            TyreParams(k, self.friction, sigma, load_sensitivity=self.load_sensitivity)
            for k, sigma in zip(self.cornering_coefficient, self.relaxation_length, strict=True)
        ]
        return tuple(axles[a] for a in AXLE_OF_WHEEL)

    def line(self) -> str:
        """One line for printed output: the contact and the tyre in use."""
        ks = " / ".join(f"{k:.4g}" for k in self.cornering_coefficient)
        sig = " / ".join(f"{s:.3g}" for s in self.relaxation_length)
        ls = self.load_sensitivity
        sens = "off" if ls is None else f"F_zN {ls.nominal_load:g} N, ratio {ls.slope_ratio:.4g}"
        return (
            f"contact tyre ({self.preset}): brush law, k = {ks} 1/rad, mu = "
            f"{self.friction:g}, sigma = {sig} m, load sensitivity {sens}"
        )

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["load_sensitivity"] = d["load_sensitivity"] or "off"
        return d


class TyreForces:
    """The running tyre contact of one run: a deflection per wheel and the speed
    controller's integral. Plain floats and lists: :meth:`forces` runs every step.

    Parameters
    ----------
    tyre : TyreContact
    time_step : float
        The engine's step, s.
    mass : float
        The vehicle's mass, kg (the speed controller's gain is ``mass / drive_time``).
    """

    def __init__(self, tyre: TyreContact, time_step: float, mass: float) -> None:
        self.tyre = tyre
        self.dt = time_step
        self.wheels = tyre.wheels()
        self.gain = mass / tyre.drive_time  # N per m/s
        self.integral_time = 4.0 * tyre.drive_time
        self.u = [0.0] * len(self.wheels)  # lateral deflection per wheel, m
        self.integral = 0.0  # of the speed error, m
        self.saturated = [1.0] * len(self.wheels)  # last friction-circle factor per wheel
        # Per wheel: its index, whether it is driven and its law's constants (_law_constants).
        self._laws = [(n, n in DRIVEN, *_law_constants(tp)) for n, tp in enumerate(self.wheels)]
        self._driven_at = (5 * DRIVEN[0], 5 * DRIVEN[1])  # in the sample: each v_x

    def forces(self, sample: list[float], speed: float) -> list[float]:
        """The horizontal force on each wheel's carrier at its contact point, fixed frame.

        Per wheel :func:`physics.tyre.force_and_rate`, the implicit Euler step of the
        deflection and :func:`physics.tyre.friction_circle`, written out here on the
        constants of :func:`_law_constants` (the same operations in the same order, so the
        same floats: tests/test_tyre_contact.py compares them with the law's functions).
        This runs at every step of a tyre run, where the law's ten function calls per
        wheel cost more than MuJoCo's whole step (docs/performance.md).

        Parameters
        ----------
        sample : list of float
            Per wheel ``(v_x, v_y, c, s, F_z)`` (module docstring), WHEELS order.
        speed : float
            The speed B is held at, m/s (negative in reverse).

        Returns
        -------
        list of float
            Per wheel ``(F_x, F_y)`` in the fixed frame, N. The deflections advance one
            step.
        """
        dt, u, saturated = self.dt, self.u, self.saturated
        # The speed controller: the rear axle's mean carrier speed along the heading.
        i, j = self._driven_at
        v_b = 0.5 * (
            sample[i] * sample[i + 2] + sample[i + 1] * sample[i + 3]
            + sample[j] * sample[j + 2] + sample[j + 1] * sample[j + 3]
        )  # fmt: skip
        error = speed - v_b
        drive = 0.5 * self.gain * (error + self.integral / self.integral_time)
        bound = 1.0
        out: list[float] = []
        per_wheel = zip(*[iter(sample)] * 5, strict=True)  # (v_x, v_y, c, s, F_z) per wheel
        for law, (vx, vy, c, s, f_z), un in zip(self._laws, per_wheel, u, strict=True):
            n, driven, sigma, k, nominal, slope, zeta2, root, v_low, weight_1, mu, mu3 = law
            v_long = vx * c + vy * s
            v_lat = vy * c - vx * s
            a_long = abs(v_long)
            # physics.tyre.force_and_rate(un, v_long, v_lat, f_z, tp): deflection_rate
            rate = v_lat - a_long * un / sigma
            if f_z <= 0.0:  # brush_force: no load, no force
                f_y = 0.0
            else:
                if nominal is not None:  # cornering_coefficient: LoadSensitivity.factor
                    q = min(max(f_z / nominal, 0.0), CHRONO_LOAD_CLAMP)
                    k = k * (1.0 + slope * (q - 1.0))
                    root = sqrt(GRAVITY * k * sigma)
                # damping_weight: x = min(|v_x| / v_low, 1), w(1) once (a NaN goes on)
                x = a_long / v_low
                w = weight_1 if x >= 1.0 else 1.0 - (x - sin(TWO_PI * x) / TWO_PI)
                z = un / sigma + zeta2 * w / root * rate
                x = k * abs(z) / mu3  # brush_force: from x = 1 on, mu F_z (times 1.0)
                if x >= 1.0:
                    f_y = -copysign(mu * f_z, z)
                else:
                    f_y = -copysign(mu * f_z * (1.0 - (1.0 - x) ** 3), z)
            u[n] = un + dt * rate / (1.0 + dt * a_long / sigma)  # in place: read above
            # friction_circle(f_x, f_y, f_z, mu): on a free wheel (f_x = 0) it never binds,
            # as the brush law's |F_y| is at most mu F_z, computed as this limit is
            if driven:
                f_x = drive
                limit = mu * f_z if f_z > 0.0 else 0.0
                size = hypot(f_x, f_y)
                if not size <= limit:  # it binds (or NaN: as friction_circle)
                    scale = limit / size
                    f_x, f_y = f_x * scale, f_y * scale
                    if scale < bound:
                        bound = scale
                else:
                    scale = 1.0
                saturated[n] = scale
                out += (f_x * c - f_y * s, f_x * s + f_y * c)
            else:  # f_x = 0.0; a free wheel's factor stays 1.0
                out += (0.0 * c - f_y * s, 0.0 * s + f_y * c)
        if bound >= 1.0:  # anti-windup: no integral while a driven wheel slides
            self.integral += error * dt
        return out


def _law_constants(tp: TyreParams) -> tuple:
    """What :meth:`TyreForces.forces` needs of one wheel's law, computed once: ``(sigma,
    k, F_zN or None, r - 1, 2 zeta, sqrt(g k sigma), v_low, w(v_low), mu, 3 mu)``, each
    as :mod:`physics.tyre` computes it (with a load sensitivity, k and the root are
    recomputed at the wheel's load every step)."""
    ls = tp.load_sensitivity
    k, sigma = tp.cornering_coefficient, tp.relaxation_length
    if not tp.has_relaxation:  # the deflection_rate's own refusal (_require_state)
        deflection_rate(0.0, 0.0, 0.0, tp)
    return (
        sigma,
        k,
        None if ls is None else ls.nominal_load,
        None if ls is None else ls.slope_ratio - 1.0,
        2.0 * tp.damping_ratio,
        math.sqrt(GRAVITY * k * sigma),
        tp.damping_speed,
        damping_weight(tp.damping_speed, tp),
        tp.friction,
        3.0 * tp.friction,
    )


def step_radius(tyre: TyreParams, time_step: float, speed: float) -> float:
    """The spectral radius of one wheel's linearised explicit step at ``speed`` (m/s).

    On the wheel's load share ``m = F_z / g``, with the lateral velocity ``v`` and the
    deflection ``u``: ``v' = v + dt F / m``, ``F = -C (u / sigma + tau w(V) (v - |V| u /
    sigma))`` (:func:`physics.tyre.lateral_force` at small slip, ``tau = 2 zeta /
    sqrt(g k sigma)``), and ``u' = (u + dt v) / (1 + dt |V| / sigma)`` (:class:`TyreForces`).
    C / m = k g: the load drops out. Above 1 the step diverges.
    """
    k, sigma, dt, v = tyre.cornering_coefficient, tyre.relaxation_length, time_step, abs(speed)
    kg = k * GRAVITY
    tau = 2.0 * tyre.damping_ratio * damping_weight(v, tyre) / math.sqrt(GRAVITY * k * sigma)
    a = 1.0 + dt * v / sigma
    m11 = 1.0 - dt * kg * tau
    m12 = -dt * kg * (1.0 / sigma - tau * v / sigma)
    m21, m22 = dt / a, 1.0 / a
    tr, det = m11 + m22, m11 * m22 - m12 * m21
    root = cmath.sqrt(tr * tr / 4.0 - det)
    return max(abs(tr / 2.0 + root), abs(tr / 2.0 - root))


@functools.lru_cache(maxsize=64)
def step_limit(tyre: TyreParams, speed: float, samples: int = 60) -> tuple[float, float]:
    """The longest stable step of one wheel's linearised explicit tyre, s, for every speed
    from 0 to 1.1 |speed| (:func:`step_radius` <= 1), and the speed that sets it, m/s.

    Bisection in the step at each of ``samples + 1`` speeds (the radius rises through 1
    once as the step grows).
    """
    worst, at = math.inf, 0.0
    for n in range(samples + 1):
        v = 1.1 * abs(speed) * n / samples
        lo, hi = 0.0, 1.0
        if step_radius(tyre, hi, v) <= 1.0 + 1e-12:
            continue
        for _ in range(50):
            mid = 0.5 * (lo + hi)
            if step_radius(tyre, mid, v) <= 1.0 + 1e-12:
                lo = mid
            else:
                hi = mid
        if lo < worst:
            worst, at = lo, v
    return worst, at


def check_step(tyre: TyreContact, time_step: float, speed: float) -> None:
    """Refuse (one line, InputError) a step longer than :data:`STEP_MARGIN` times the
    explicit tyre force's stability limit (:func:`step_limit`) of any axle at any speed up
    to |speed|, or than the speed controller's ``drive_time`` / 2."""
    for axle, tp in zip(("front", "rear", "trailer"), tyre.wheels()[::2], strict=True):
        limit, at = step_limit(tp, speed)
        if time_step > STEP_MARGIN * limit:
            raise InputError(
                f"time_step = {time_step:.6g} s is not allowed with this tyre: the {axle} "
                f"axle's explicit force (k = {tp.cornering_coefficient:g} 1/rad, sigma = "
                f"{tp.relaxation_length:g} m) is stable up to {limit:.4g} s (at "
                f"{at:.3g} m/s); allowed {STEP_MARGIN} x that = {STEP_MARGIN * limit:.4g} s "
                "(shorten the step or lengthen the relaxation)"
            )
    if time_step > 0.5 * tyre.drive_time:
        raise InputError(
            f"time_step = {time_step:.6g} s is not allowed with this tyre: the speed "
            f"controller (drive_time = {tyre.drive_time:g} s) needs at most drive_time / 2"
        )
