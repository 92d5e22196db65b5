"""A yaw-plane dynamic model of the tractor-semitrailer on a linear or a brush tyre law.

The middle rung between the paper's kinematic model and the rigid-body engines: two planar
rigid bodies, the tractor and the trailer, pinned at the hitch C, each axle carrying one
lateral tyre force at right angles to its wheels, and B held at the scenario's speed V
along the tractor's axis by the driven rear axle (its longitudinal force is the constraint
force that does so). The front axle's force acts at right angles to the steered wheel.

Coordinates and states
----------------------
Generalised coordinates ``q = (x_B, y_B, theta, psi)`` with ``psi = theta + beta`` the
trailer heading; the no-lateral-constraint velocities are ``z = (v, r, omega)``: the lateral
velocity of B in the tractor frame, the yaw rate and the trailer's yaw rate. The state
integrated is ``(x_B, y_B, theta, beta, v, r, dbeta/dt, s)``. With
``qdot = S(theta) z + s0(theta) V`` (S's columns span the velocities the speed constraint
allows), the equations of motion are Kane's:
``S^T M S z' = S^T (Q - b - M (S' z + s0' V + s0 V'))``, with M the mass matrix of the
two bodies, b their velocity-product terms and Q the tyre forces' generalised forces (V' is
0 at a scenario's constant speed). The hitch force is internal to this form (the pin is built
into the coordinates); :func:`steady_state` solves the two bodies' force and moment balances
with the hitch force explicitly, as an independent check.

Tyre laws (:class:`TyreLaw`): a cornering stiffness per axle, ``F = -C alpha`` with the slip
angle ``alpha = atan2(v_lat, |v_long|)`` of the axle's centre against its wheels (so the
force opposes the lateral motion forwards and in reverse), or a viscous law
``F = -c v_lat``, which is how a creeping soft contact behaves; or (:class:`BrushTyre`) the
brush law of :mod:`physics.tyre` per axle at its static load, plain (sigma = 0) or with one
lateral-deflection state per axle appended to the state.

The model is stiff when C is large: its fastest time constant is about m V / C (0.3 ms for
the default vehicle at 4 m/s with the stiffest law tested). It is integrated with
``solve_ivp``'s Radau method (implicit, L-stable), whose step is not bounded by that time
constant.

Conventions are the package's (x forward, y left; theta the tractor heading, beta the
trailer angle relative to it, alpha the bicycle-equivalent steer angle; s the signed path
length of B). This module imports neither engine nor rerun.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import root

from kinematic.driver import Steering
from kinematic.errors import InputError
from kinematic.params import Scenario, VehicleParams, check_range
from kinematic.simulation import (
    DEFAULT_JACKKNIFE,
    jackknife_event,
    jackknife_message,
    pose_channels,
    pose_command,
    run_trajectory,
)
from kinematic.trajectory import STATUS_OK, Trajectory
from physics.tyre import (
    TyreParams,
    brush_slip,
    force_and_rate,
    steady_lateral_force,
)
from physics.tyre_presets import PRESETS, preset_choices, tyre_preset_spec

__all__ = [
    "AXLES",
    "CORNERING_COEFFICIENTS",
    "FRICTION_COEFFICIENTS",
    "TYRE_LAWS",
    "TYRE_LAW_NAMES",
    "TYRE_PRESETS",
    "BrushTyre",
    "MassProperties",
    "TyreLaw",
    "brush_tyre",
    "critical_speed",
    "dynamic_rhs",
    "eigenvalues",
    "preset_friction",
    "simulate_dynamic",
    "state_size",
    "static_axle_loads",
    "steady_state",
    "tyre_preset",
]

AXLES = ("front", "rear", "trailer")
TYRE_LAWS = ("cornering", "viscous")
#: The dynamic model's two lateral laws: the brush law of physics.tyre (:class:`BrushTyre`),
#: or a linear one (:class:`TyreLaw`, cornering or viscous).
TYRE_LAW_NAMES = ("brush", "linear")
RTOL = 1e-9
ATOL = 1e-11


@dataclass(frozen=True)
class MassProperties:
    """Mass, centre of mass and yaw inertia of the two bodies (wheels included).

    Attributes
    ----------
    tractor_mass : float
        Tractor with its wheels and knuckles, kg.
    tractor_com : float
        Tractor centre of mass ahead of B, m.
    tractor_yaw_inertia : float
        Tractor yaw moment of inertia about its centre of mass, kg m^2.
    trailer_mass : float
        Trailer with its wheels, kg.
    trailer_com : float
        Trailer centre of mass behind C, m (``l2`` minus its distance ahead of D).
    trailer_yaw_inertia : float
        Trailer yaw moment of inertia about its centre of mass, kg m^2.
    """

    tractor_mass: float
    tractor_com: float
    tractor_yaw_inertia: float
    trailer_mass: float
    trailer_com: float
    trailer_yaw_inertia: float

    def __post_init__(self) -> None:
        for name in ("tractor_mass", "trailer_mass", "tractor_yaw_inertia", "trailer_yaw_inertia"):
            check_range(name, getattr(self, name), 0.0, 1e9, lo_open=True)
        for name in ("tractor_com", "trailer_com"):
            check_range(name, getattr(self, name), -100.0, 100.0)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


@dataclass(frozen=True)
class TyreLaw:
    """The lateral law of each axle (both wheels of an axle together).

    Attributes
    ----------
    kind : str
        ``"cornering"``: F = -C alpha, coefficients in N/rad; ``"viscous"``: F = -c v_lat,
        coefficients in N s/m.
    front, rear, trailer : float
        The axle's coefficient.
    max_slip : float or None
        Slip angle, rad, up to which the law was measured or holds (None: not stated).
    source : str
        Where the coefficients come from (a fit file, a reference, an assumption).
    """

    kind: str
    front: float
    rear: float
    trailer: float
    max_slip: float | None = None
    source: str = ""

    def __post_init__(self) -> None:
        if self.kind not in TYRE_LAWS:
            raise InputError(f"kind = {self.kind!r} is not allowed: must be one of {TYRE_LAWS}")
        for name in AXLES:
            check_range(name, getattr(self, name), 0.0, 1e12, lo_open=True)
        if self.max_slip is not None:
            check_range("max_slip", self.max_slip, 0.0, math.pi / 2, lo_open=True)

    def scaled(self, k: float) -> TyreLaw:
        """All three coefficients times ``k``."""
        check_range("k", k, 0.0, 1e9, lo_open=True)
        return TyreLaw(
            self.kind, self.front * k, self.rear * k, self.trailer * k, self.max_slip,
            f"{self.source} x {k:g}",
        )  # fmt: skip

    def coefficients(self) -> tuple[float, float, float]:
        return self.front, self.rear, self.trailer

    #: A linear law has no deflection state.
    has_relaxation = False

    def to_dict(self) -> dict[str, Any]:
        """Every field, with the law's name and the load sensitivity (off: none here)."""
        return {"law": "linear", "load_sensitivity": "off", **asdict(self)}


@dataclass(frozen=True)
class BrushTyre:
    """The brush (Fiala) law of :mod:`physics.tyre` on each axle, at the axle's static load.

    Both wheels of an axle are one tyre of load ``F_z`` (the axle's static load), cornering
    coefficient ``k`` (so a cornering stiffness ``k F_z`` N/rad, the linear law's C) and
    friction ``mu``: the force saturates at ``mu F_z``. With relaxation (``sigma > 0`` on
    every axle) each axle carries a lateral-deflection state (:func:`physics.tyre.
    deflection_rate`); with ``sigma = 0`` on every axle it is the plain law, with the slip
    ``tan(alpha)`` of the axle's centre.

    Attributes
    ----------
    front, rear, trailer : TyreParams
        Each axle's tyre; its ``load_sensitivity`` must be None (static loads would make it
        a constant factor of k).
    loads : tuple of float
        Each axle's static load F_z, N (front, rear, trailer).
    source : str
        Where k, mu and sigma come from.
    """

    front: TyreParams
    rear: TyreParams
    trailer: TyreParams
    loads: tuple[float, float, float]
    source: str = ""

    kind = "brush"

    def __post_init__(self) -> None:
        for name in AXLES:
            tp = getattr(self, name)
            if not isinstance(tp, TyreParams):
                raise ValueError(f"{name} = {tp!r} is not allowed: must be a TyreParams")
            if tp.load_sensitivity is not None:
                raise ValueError(
                    f"{name}.load_sensitivity = {tp.load_sensitivity!r} is not allowed in the "
                    "dynamic model: must be None (its loads are static)"
                )
        loads = tuple(float(f) for f in self.loads)
        if len(loads) != 3:
            raise ValueError(f"loads = {self.loads!r} is not allowed: must be three axle loads")
        for name, f in zip(AXLES, loads, strict=True):
            check_range(f"load_{name}", f, 0.0, 1e9, lo_open=True)
        object.__setattr__(self, "loads", loads)
        relaxed = {tp.has_relaxation for tp in self.axles()}
        if len(relaxed) > 1:
            raise ValueError(
                "relaxation_length = "
                f"{[tp.relaxation_length for tp in self.axles()]} is not allowed: must be "
                "0 on every axle (the plain brush law) or > 0 on every axle"
            )

    def axles(self) -> tuple[TyreParams, TyreParams, TyreParams]:
        return self.front, self.rear, self.trailer

    @property
    def has_relaxation(self) -> bool:
        """Whether each axle carries a deflection state (sigma > 0)."""
        return self.front.has_relaxation

    def coefficients(self) -> tuple[float, float, float]:
        """Each axle's small-slip cornering stiffness ``k F_z``, N/rad."""
        front, rear, trailer = (
            tp.cornering_coefficient * f for tp, f in zip(self.axles(), self.loads, strict=True)
        )
        return front, rear, trailer

    def to_dict(self) -> dict[str, Any]:
        """The law's name, each axle's tyre, load and cornering stiffness, the source."""
        return {
            "law": "brush",
            "load_sensitivity": "off",
            **{name: tp.to_dict() for name, tp in zip(AXLES, self.axles(), strict=True)},
            "loads": dict(zip(AXLES, self.loads, strict=True)),
            "cornering_stiffness": dict(zip(AXLES, self.coefficients(), strict=True)),
            "source": self.source,
        }


#: Cornering coefficients (cornering stiffness over vertical load, 1/rad) of agricultural
#: tractor tyres on a concrete road, the ``tractor-bias-*`` presets: C_2 = 1.75 to 3.53 in
#: Nakao and Tanabe (1972), abstract only (physics/tyre_presets.py, the one catalogue, has
#: the reference). The trailer tyres are assumed to behave like the tractor's, which no
#: source confirms.
CORNERING_COEFFICIENTS = {end: PRESETS[f"tractor-bias-{end}"].k for end in ("low", "mid", "high")}
#: The friction coefficients of the same tyres on concrete: 0.63 to 0.71 in the same
#: abstract. The presets pair the low end with the low end: the abstract does not say which
#: tyre had which.
FRICTION_COEFFICIENTS = {end: PRESETS[f"tractor-bias-{end}"].mu for end in ("low", "mid", "high")}
#: Every name ``--tyre-preset`` takes: the catalogue's, then the old ``tractor-*`` aliases.
TYRE_PRESETS = preset_choices()


def static_axle_loads(params: VehicleParams, mass: MassProperties) -> dict[str, float]:
    """Static load of each axle, N, from the two bodies' moment balances (the trailer on
    its axle and the hitch, the tractor on its two axles and the hitch load)."""
    g = 9.81
    w2 = mass.trailer_mass * g
    hitch = w2 * (params.l2 - mass.trailer_com) / params.l2
    front = (mass.tractor_mass * g * mass.tractor_com - hitch * params.h) / params.l1
    return {
        "front": front,
        "rear": mass.tractor_mass * g + hitch - front,
        "trailer": w2 - hitch,
    }


def tyre_preset(name: str, params: VehicleParams, mass: MassProperties) -> TyreLaw:
    """A real-tyre law: each axle's static load times a preset's cornering coefficient.

    ``name`` is a preset of :mod:`physics.tyre_presets` or an old alias (``tractor-mid``
    is ``tractor-bias-mid``, the default); the law's source names the canonical preset.
    """
    spec = tyre_preset_spec(name)
    k = spec.k
    loads = static_axle_loads(params, mass)
    return TyreLaw(
        "cornering", k * loads["front"], k * loads["rear"], k * loads["trailer"],
        source=f"{spec.name}: C / F_z = {k:.3g} 1/rad ({spec.source}) times each axle's "
        "static load",
    )  # fmt: skip


def preset_friction(name: str) -> float:
    """The friction coefficient of a tyre preset or alias (:mod:`physics.tyre_presets`)."""
    try:
        return tyre_preset_spec(name).mu
    except InputError as exc:
        raise ValueError(str(exc)) from None


def brush_tyre(
    law: TyreLaw,
    params: VehicleParams,
    mass: MassProperties,
    friction: float,
    relaxation: tuple[float, float, float] = (0.0, 0.0, 0.0),
) -> BrushTyre:
    """The brush law with a cornering law's small-slip stiffness on each axle.

    Each axle's cornering coefficient is ``k = C / F_z``, C the law's N/rad and F_z the
    axle's static load (:func:`static_axle_loads`), so that at small slip the two laws agree;
    ``friction`` is mu and ``relaxation`` each axle's sigma, m (0: the plain law).
    """
    if law.kind != "cornering":
        raise ValueError(
            f"tyre law kind = {law.kind!r} is not allowed for the brush law: must be "
            "'cornering' (a cornering stiffness per axle)"
        )
    loads = static_axle_loads(params, mass)
    fz = tuple(loads[a] for a in AXLES)
    tyres = [
        TyreParams(c / f, friction, sigma)
        for c, f, sigma in zip(law.coefficients(), fz, relaxation, strict=True)
    ]
    sigmas = ", ".join(f"{x:g}" for x in relaxation)
    source = f"{law.source}; brush law (physics.tyre), mu = {friction:g}, sigma = {sigmas} m"
    return BrushTyre(*tyres, loads=fz, source=source)  # type: ignore[arg-type]


def _lateral_force(kind: str, coef: float, v_long: float, v_lat: float) -> tuple[float, float]:
    """(lateral force on the axle, N; slip angle, rad) of one axle on a linear law."""
    slip = math.atan2(v_lat, abs(v_long))
    if kind == "cornering":
        return -coef * slip, slip
    return -coef * v_lat, slip


def _plain_brush(f_z: float, tyre: TyreParams, v_long: float, v_lat: float) -> float:
    """The brush law at the slip ``v_lat / |v_long|``, N, dividing by no speed that can be
    zero: a slip at or beyond the law's saturation ``3 mu / k`` (``v_long = 0`` with any
    ``v_lat``) gives the saturated force without forming the ratio."""
    if v_lat == 0.0:
        return 0.0
    z_sl = 3.0 * tyre.friction / tyre.cornering_coefficient
    if abs(v_lat) >= z_sl * abs(v_long):
        return steady_lateral_force(math.copysign(z_sl, v_lat), f_z, tyre)
    return steady_lateral_force(v_lat / abs(v_long), f_z, tyre)


def _axle_force(
    tyre: TyreLaw | BrushTyre, i: int, v_long: float, v_lat: float, u: float
) -> tuple[float, float, float]:
    """(lateral force N, slip angle rad, deflection rate m/s) of axle ``i`` (0 front, 1
    rear, 2 trailer) whose centre moves at (v_long, v_lat) along and across its wheels, with
    deflection ``u`` (m; used by a brush law with relaxation only)."""
    if isinstance(tyre, TyreLaw):
        force, slip = _lateral_force(tyre.kind, tyre.coefficients()[i], v_long, v_lat)
        return force, slip, 0.0
    tp, f_z = tyre.axles()[i], tyre.loads[i]
    slip = math.atan2(v_lat, abs(v_long))
    if not tp.has_relaxation:
        return _plain_brush(f_z, tp, v_long, v_lat), slip, 0.0
    force, rate = force_and_rate(u, v_long, v_lat, f_z, tp)
    return force, slip, rate


def _law_slip(tyre: TyreLaw | BrushTyre, i: int, force: float) -> float:
    """The inverse of axle ``i``'s law: the steady slip angle (rad; for a viscous law the
    lateral velocity, m/s) at which it carries ``force`` (N).

    For the brush law, a force at or beyond mu F_z has no inverse; there (only met while
    :func:`steady_state` iterates) the slip continues the inverse linearly from the
    saturation slip, so that the root finder is led back, and :func:`steady_state` refuses
    a turn whose solution lies there.
    """
    if isinstance(tyre, TyreLaw):
        return -force / tyre.coefficients()[i]
    tp, f_z = tyre.axles()[i], tyre.loads[i]
    ratio = abs(force) / (tp.friction * f_z)
    if ratio < 1.0:
        return math.atan(brush_slip(f_z, tp.cornering_coefficient, tp.friction, force))
    return -math.atan(math.copysign(3.0 * tp.friction / tp.cornering_coefficient * ratio, force))


def _axle_states(
    x: np.ndarray, alpha: float, speed: float, params: VehicleParams, mass: MassProperties
):
    """Everything the equations need at one state, as plain floats: the generalised
    velocity ``qd = (x_B', y_B', theta', psi')``, each axle's Jacobian entries (the 2 x 4
    Jacobian of a point ``P`` is ``[[1, 0, p02, p03], [0, 1, p12, p13]]``: front A, rear B,
    trailer D, then the two centres of mass), the axles' headings and the trigonometry."""
    _, _, th, beta, v, r, dbeta, _ = (float(c) for c in x[:8])
    psi = th + beta
    om = r + dbeta
    ct, st, cp, sp = math.cos(th), math.sin(th), math.cos(psi), math.sin(psi)
    qd = (speed * ct - v * st, speed * st + v * ct, r, om)
    l1, h, l2 = params.l1, params.h, params.l2
    a1, c2 = mass.tractor_com, mass.trailer_com
    j_a = (-l1 * st, 0.0, l1 * ct, 0.0)
    j_b = (0.0, 0.0, 0.0, 0.0)
    j_d = (h * st, l2 * sp, -h * ct, -l2 * cp)
    j_1 = (-a1 * st, 0.0, a1 * ct, 0.0)
    j_2 = (h * st, c2 * sp, -h * ct, -c2 * cp)
    headings = (th + alpha, th, psi)
    return qd, (j_a, j_b, j_d), j_1, j_2, headings, (ct, st, cp, sp, r, om)


def state_size(tyre: TyreLaw | BrushTyre) -> int:
    """The state's length: 8, plus one deflection per axle with a relaxing brush law."""
    return 8 + (len(AXLES) if tyre.has_relaxation else 0)


def _axle_forces(qd, jac, headings, tyre: TyreLaw | BrushTyre, x: np.ndarray):
    """Per axle: (its Jacobian entries, its lateral unit vector, lateral force N, slip angle
    rad, deflection rate m/s)."""
    out = []
    relax = tyre.has_relaxation
    q0, q1, q2, q3 = qd
    for i, (j, heading) in enumerate(zip(jac, headings, strict=True)):
        p02, p03, p12, p13 = j
        vx, vy = q0 + p02 * q2 + p03 * q3, q1 + p12 * q2 + p13 * q3
        ex, ey = math.cos(heading), math.sin(heading)
        u = float(x[8 + i]) if relax else 0.0
        force, slip, rate = _axle_force(tyre, i, vx * ex + vy * ey, -vx * ey + vy * ex, u)
        out.append((j, (-ey, ex), force, slip, rate))
    return out


def dynamic_rhs(
    x: np.ndarray,
    alpha: float,
    speed: float,
    params: VehicleParams,
    mass: MassProperties,
    tyre: TyreLaw | BrushTyre,
    accel: float = 0.0,
) -> np.ndarray:
    """Pure time derivative of the state ``(x_B, y_B, theta, beta, v, r, dbeta/dt, s)``,
    followed by each axle's deflection (m; front, rear, trailer) with a relaxing brush law.

    ``alpha`` is the bicycle-equivalent steer angle, rad; ``speed`` the speed V of B along
    the tractor's axis, m/s (negative in reverse); ``accel`` its rate dV/dt, m/s^2 (0: the
    constant speed of a scenario; a replayed log's speed varies, :mod:`physics.replay`).
    """
    return _rhs_and_axles(x, alpha, speed, params, mass, tyre, accel)[0]


def _solve_symmetric3(a, b, c, d, e, f, r0, r1, r2) -> tuple[float, float, float]:
    """x of ``[[a, b, c], [b, d, e], [c, e, f]] x = (r0, r1, r2)``, by the adjugate in plain
    floats (the mass matrix is symmetric positive definite and well conditioned; a numpy
    solve per call cost a third of the equations' time)."""
    c00, c01, c02 = d * f - e * e, c * e - b * f, b * e - c * d
    c11, c12, c22 = a * f - c * c, b * c - a * e, a * d - b * b
    inv = 1.0 / (a * c00 + b * c01 + c * c02)
    return (
        (c00 * r0 + c01 * r1 + c02 * r2) * inv,
        (c01 * r0 + c11 * r1 + c12 * r2) * inv,
        (c02 * r0 + c12 * r1 + c22 * r2) * inv,
    )


def _rhs_and_axles(
    x: np.ndarray,
    alpha: float,
    speed: float,
    params: VehicleParams,
    mass: MassProperties,
    tyre: TyreLaw | BrushTyre,
    accel: float = 0.0,
):
    """:func:`dynamic_rhs` and the per-axle tuples of :func:`_axle_forces` it was made of,
    so that the diagnostics evaluate each sample once. Plain floats throughout: the
    equations are Lagrange's for the two bodies' centres of mass, in the generalised
    coordinates ``(x_B, y_B, theta, psi)``, with B's velocity along the tractor held at V
    (the constraint ``s0 . qd = V``, ``s0 = (cos theta, sin theta, 0, 0)``), solved
    for ``z = (v', r', psi'')`` in ``qd = S z + s0 V``."""
    qd, jac, j_1, j_2, headings, (ct, st, cp, sp, r, om) = _axle_states(
        x, alpha, speed, params, mass
    )
    v = float(x[4])
    m1, m2 = mass.tractor_mass, mass.trailer_mass
    a1, c2, h = mass.tractor_com, mass.trailer_com, params.h
    # M = m1 J1' J1 + m2 J2' J2 + diag(0, 0, I1, I2), symmetric 4 x 4, from the entries.
    a02, a12 = j_1[0], j_1[2]
    b02, b03, b12, b13 = j_2
    mt = m1 + m2
    m02, m12 = m1 * a02 + m2 * b02, m1 * a12 + m2 * b12
    m03, m13 = m2 * b03, m2 * b13
    m22 = m1 * (a02 * a02 + a12 * a12) + m2 * (b02 * b02 + b12 * b12) + mass.tractor_yaw_inertia
    m23 = m2 * (b02 * b03 + b12 * b13)
    m33 = m2 * (b03 * b03 + b13 * b13) + mass.trailer_yaw_inertia
    # Velocity-product terms: J' qdot of each centre of mass, then b = sum m J' (J' qdot).
    c1x, c1y = -a1 * ct * r * r, -a1 * st * r * r
    c2x, c2y = h * ct * r * r + c2 * cp * om * om, h * st * r * r + c2 * sp * om * om
    bq = [
        m1 * c1x + m2 * c2x,
        m1 * c1y + m2 * c2y,
        m1 * (a02 * c1x + a12 * c1y) + m2 * (b02 * c2x + b12 * c2y),
        m2 * (b03 * c2x + b13 * c2y),
    ]
    # Generalised tyre forces minus b.
    rates = []
    axles = _axle_forces(qd, jac, headings, tyre, x)
    for (p02, p03, p12, p13), (nx, ny), force, _, rate in axles:
        fx, fy = force * nx, force * ny
        bq[0] -= fx
        bq[1] -= fy
        bq[2] -= p02 * fx + p12 * fy
        bq[3] -= p03 * fx + p13 * fy
        rates.append(rate)
    # S' z + s0' V + s0 V': the constraint's acceleration w = (w0, w1, 0, 0).
    w0 = r * (-ct * v - st * speed) + ct * accel
    w1 = r * (-st * v + ct * speed) + st * accel
    g = [-bq[k] - (mw) for k, mw in enumerate((mt * w0, mt * w1, m02 * w0 + m12 * w1,
                                                m03 * w0 + m13 * w1))]  # fmt: skip
    # S = [[-st, 0, 0], [ct, 0, 0], [0, 1, 0], [0, 0, 1]]: A = S' M S and S' g.
    a00 = mt * (st * st + ct * ct)
    a01 = -st * m02 + ct * m12
    a02_ = -st * m03 + ct * m13
    zdot = _solve_symmetric3(a00, a01, a02_, m22, m23, m33, -st * g[0] + ct * g[1], g[2], g[3])
    ds = math.copysign(math.hypot(speed, v), speed)
    out = [qd[0], qd[1], r, om - r, zdot[0], zdot[1], zdot[2] - zdot[1], ds]
    return np.array(out + rates if tyre.has_relaxation else out), axles


def _start_state(scenario: Scenario, params: VehicleParams, alpha0: float, mode: str, n: int):
    v = scenario.speed
    beta0 = scenario.beta0
    r0 = v * math.tan(alpha0) / params.l1 if mode == "no-slip" else 0.0
    # The trailer rolling without slip behind C (the kinematic model's hitch rate).
    dbeta0 = (-v * math.sin(beta0) - params.h * r0 * math.cos(beta0)) / params.l2 - r0
    x0 = np.zeros(n)  # the deflections start at 0: every axle rolls without slip
    x0[:8] = (0.0, 0.0, scenario.theta0, beta0, 0.0, r0, dbeta0, 0.0)
    return x0


def _integrate(
    rhs: Callable[[float, np.ndarray], np.ndarray],
    x0: np.ndarray,
    scenario: Scenario,
    jackknife_limit: float,
    rtol: float,
) -> tuple[Any, tuple[str, str]]:
    """Integrate ``rhs`` in time until B has travelled the distance, or a jackknife.

    Returns the ``solve_ivp`` solution (with its dense output) and the end (status,
    message); the time span, three times the scenario's duration, is only a guard.
    """

    def arrived(t: float, x: np.ndarray) -> float:
        return abs(x[7]) - scenario.distance

    arrived.terminal = True  # type: ignore[attr-defined]
    t_end = 3.0 * scenario.duration  # the run ends at the distance; this is a guard
    sol = solve_ivp(
        rhs, (0.0, t_end), x0, method="Radau", rtol=rtol, atol=ATOL,
        events=(arrived, jackknife_event(jackknife_limit)), dense_output=True,
    )  # fmt: skip
    if sol.status < 0:
        raise RuntimeError(f"dynamic model integration failed: {sol.message}")
    end = (STATUS_OK, "")
    if sol.status == 1 and len(sol.t_events[1]):
        end = ("jackknife", jackknife_message(jackknife_limit, f"t = {float(sol.t[-1]):.3f} s"))
    elif sol.status == 0:
        end = ("step_limit", f"B travelled {abs(sol.y[7, -1]):.3f} m of {scenario.distance} m")
    return sol, end


def _time_samples(sol: Any, scenario: Scenario) -> tuple[np.ndarray, np.ndarray]:
    """Times and states (one column per sample) every ``sample_distance / |V|``, with the
    integrator's own last state at the run's end."""
    t_stop = float(sol.t[-1])
    dt = scenario.sample_distance / abs(scenario.speed)
    t = np.append(np.arange(0.0, t_stop, dt), t_stop)
    y = sol.sol(t)
    y[:, -1] = sol.y[:, -1]
    return t, y


def _axle_diagnostics(
    y: np.ndarray,
    alpha: np.ndarray,
    speed: float,
    params: VehicleParams,
    mass: MassProperties,
    tyre: TyreLaw | BrushTyre,
) -> dict[str, np.ndarray]:
    """Per sample: each axle's slip angle and lateral force, B's lateral acceleration and
    lateral velocity (the trajectory's ``extra`` channels)."""
    n = y.shape[1]
    slips = np.empty((3, n))
    forces = np.empty((3, n))
    ay = np.empty(n)
    for i in range(n):
        d, axles = _rhs_and_axles(y[:, i], alpha[i], speed, params, mass, tyre)
        slips[:, i] = [a[3] for a in axles]
        forces[:, i] = [a[2] for a in axles]
        ay[i] = d[4] + y[5, i] * speed  # lateral acceleration of B: v' + r V
    extra = {f"slip_{a}": slips[k] for k, a in enumerate(AXLES)}
    extra.update({f"lateral_force_{a}": forces[k] for k, a in enumerate(AXLES)})
    extra["ay_B"] = ay
    extra["v_lateral_B"] = y[4]
    return extra


def simulate_dynamic(
    scenario: Scenario,
    params: VehicleParams,
    steering: Steering,
    mass: MassProperties,
    tyre: TyreLaw | BrushTyre,
    *,
    start: str = "no-slip",
    jackknife_limit: float = DEFAULT_JACKKNIFE,
    rtol: float = RTOL,
) -> Trajectory:
    """Run ``scenario`` on the dynamic model, steered by ``steering`` (model ``dynamic``).

    Parameters
    ----------
    scenario, params, steering
        As for the other models; the driver is called on the model's continuous state.
    mass : MassProperties
        From the same vehicle build as the URDF (``physics.rig.VehicleBuild.mass_properties``).
    tyre : TyreLaw or BrushTyre
        Each axle's lateral law.
    start : str
        ``"no-slip"`` (the kinematic model's yaw and hitch rates at s = 0, as the rigid
        bodies start) or ``"straight"`` (zero yaw rate).
    jackknife_limit : float
        The run ends with status ``jackknife`` when |beta| reaches this, rad.
    rtol : float
        Relative tolerance of the Radau integrator.

    Returns
    -------
    Trajectory
        Sampled every ``scenario.sample_distance / |V|`` in time; ``extra`` holds the slip
        angle and lateral force of each axle, the lateral acceleration of B and v.
    """
    if start not in ("no-slip", "straight"):
        raise InputError(
            f"start = {start!r} is not allowed: must be one of ('no-slip', 'straight')"
        )
    speed = scenario.speed
    command = pose_command(steering, params)
    pose0 = np.array([0.0, 0.0, scenario.theta0, scenario.beta0, 0.0, 0.0, 0.0, 0.0])
    alpha0 = command(0.0, pose0)
    x0 = _start_state(scenario, params, alpha0, start, state_size(tyre))  # Eq. (6) or 0 (ramp)

    def rhs(t: float, x: np.ndarray) -> np.ndarray:
        return dynamic_rhs(x, command(x[7], x), speed, params, mass, tyre)

    sol, end = _integrate(rhs, x0, scenario, jackknife_limit, rtol)
    t, y = _time_samples(sol, scenario)
    alpha = np.array([command(y[7, i], y[:, i]) for i in range(len(t))])
    channels = pose_channels(t, y[7], (y[0], y[1], y[2], y[3]), alpha, params)
    settings = {
        "method": "solve_ivp Radau",
        "rtol": rtol,
        "atol": ATOL,
        "start": start,
        "mass": mass.to_dict(),
        "tyre": tyre.to_dict(),
        "jackknife_limit": jackknife_limit,
    }
    extra = _axle_diagnostics(y, alpha, speed, params, mass, tyre)
    return run_trajectory(
        "dynamic", channels, scenario, params, steering, settings, end=end, extra=extra
    )


def _cross(a: tuple[float, float], b: tuple[float, float]) -> float:
    return a[0] * b[1] - a[1] * b[0]


def _force_scale(params: VehicleParams, mass: MassProperties) -> tuple[float, float]:
    """(f0, m0): the weight, N, and the weight times l1, N m, that scale the balances."""
    f0 = (mass.tractor_mass + mass.trailer_mass) * 9.81  # N: forces in units of the weight
    return f0, f0 * params.l1


def _turn_points(
    beta: float, params: VehicleParams, mass: MassProperties
) -> dict[str, tuple[float, float]]:
    """Positions in the tractor frame (origin B, x forward) of the axles A, B, D, the hitch
    C and the centres of mass G1, G2, at trailer angle ``beta``, m."""
    l1, h, l2 = params.l1, params.h, params.l2
    a1, c2 = mass.tractor_com, mass.trailer_com
    eb = (math.cos(beta), math.sin(beta))
    return {
        "A": (l1, 0.0),
        "B": (0.0, 0.0),
        "G1": (a1, 0.0),
        "C": (-h, 0.0),
        "G2": (-h - c2 * eb[0], -c2 * eb[1]),
        "D": (-h - l2 * eb[0], -l2 * eb[1]),
    }


def _turn_balances(
    w: np.ndarray,
    forces: np.ndarray,
    alpha: float,
    speed: float,
    params: VehicleParams,
    mass: MassProperties,
) -> tuple[np.ndarray, list[tuple[float, float]]]:
    """The six scaled balances of the steady turn ``w = (v, r, beta)`` carrying ``forces``,
    and each axle's velocity (along, across its wheels, m/s).

    ``forces = (F_A, F_B, F_D, F_x, H_x, H_y) / f0``: the three axles' lateral forces, the
    drive force at B and the hitch force on the trailer. The residuals are each body's two
    force balances over f0 and its moment balance over m0 (:func:`_force_scale`); they are
    affine in ``forces``, which :func:`_turn_forces` uses.
    """
    m1, m2 = mass.tractor_mass, mass.trailer_mass
    f0, m0 = _force_scale(params, mass)
    v, r, beta = w
    f_axle = forces[:3] * f0
    fx, hx, hy = forces[3:] * f0
    pts = _turn_points(beta, params, mass)

    def vel(p):
        return (speed - r * pts[p][1], v + r * pts[p][0])

    def acc(p):
        vx, vy = vel(p)
        return (-r * vy, r * vx)

    axle_forces = {}
    velocities = []
    axles = (("A", alpha), ("B", 0.0), ("D", beta))
    for (p, heading), f in zip(axles, f_axle, strict=True):
        e = (math.cos(heading), math.sin(heading))
        n = (-e[1], e[0])
        vx, vy = vel(p)
        axle_forces[p] = (f * n[0], f * n[1])
        velocities.append((vx * e[0] + vy * e[1], vx * n[0] + vy * n[1]))
    g1, g2 = pts["G1"], pts["G2"]

    def rel(p, g):
        return (pts[p][0] - g[0], pts[p][1] - g[1])

    fa, fb, fd = axle_forces["A"], axle_forces["B"], axle_forces["D"]
    tractor_f = (fa[0] + fb[0] + fx - hx, fa[1] + fb[1] - hy)
    trailer_f = (fd[0] + hx, fd[1] + hy)
    a_1, a_2 = acc("G1"), acc("G2")
    tractor_m = (
        _cross(rel("A", g1), fa)
        + _cross(rel("B", g1), (fb[0] + fx, fb[1]))
        + _cross(rel("C", g1), (-hx, -hy))
    )
    trailer_m = _cross(rel("D", g2), fd) + _cross(rel("C", g2), (hx, hy))
    return np.array([
        (m1 * a_1[0] - tractor_f[0]) / f0, (m1 * a_1[1] - tractor_f[1]) / f0, tractor_m / m0,
        (m2 * a_2[0] - trailer_f[0]) / f0, (m2 * a_2[1] - trailer_f[1]) / f0, trailer_m / m0,
    ]), velocities  # fmt: skip


def _turn_forces(
    w: np.ndarray,
    alpha: float,
    speed: float,
    params: VehicleParams,
    mass: MassProperties,
) -> tuple[np.ndarray, np.ndarray, list[tuple[float, float]]]:
    """The forces (scaled, as :func:`_turn_balances` takes them) that balance the steady
    turn ``w``, whatever the tyre law: the balances are linear in the forces, solved
    column by column. Returns (forces, the balances left, each axle's velocity)."""
    zero, velocities = _turn_balances(w, np.zeros(6), alpha, speed, params, mass)
    cols = np.column_stack([
        _turn_balances(w, e, alpha, speed, params, mass)[0] - zero for e in np.eye(6)
    ])  # fmt: skip
    forces = np.linalg.solve(cols, -zero)
    return forces, _turn_balances(w, forces, alpha, speed, params, mass)[0], velocities


def _turn_slips(
    w: np.ndarray,
    alpha: float,
    speed: float,
    params: VehicleParams,
    mass: MassProperties,
    tyre: TyreLaw | BrushTyre,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[float]]:
    """The steady turn ``w``'s three slip residuals: each axle's slip from the velocities
    less the law's inverse at the balancing force (rad; for a viscous law the lateral
    velocity over |V|). Returns (residuals, forces, balances, the law's slips)."""
    forces, balances, velocities = _turn_forces(w, alpha, speed, params, mass)
    f0 = _force_scale(params, mass)[0]
    res, law_slips = np.empty(3), []
    for i, (v_long, v_lat) in enumerate(velocities):
        law = _law_slip(tyre, i, float(forces[i]) * f0)
        if tyre.kind == "viscous":
            res[i] = (v_lat - law) / abs(speed)
            law_slips.append(math.atan2(v_lat, abs(v_long)))
        else:
            res[i] = math.atan2(v_lat, abs(v_long)) - law
            law_slips.append(law)
    return res, forces, balances, law_slips


def _kinematic_turn(alpha: float, speed: float, params: VehicleParams) -> list[float]:
    """The no-slip steady turn at ``alpha`` as a first guess of :func:`steady_state`'s
    (v, r, beta), followed by three zeros: no lateral velocity, the kinematic yaw rate and
    trailer angle."""
    h, l2 = params.h, params.l2
    k = math.tan(alpha) / params.l1
    r0 = speed * k
    beta0 = -math.atan(h * k) - math.asin(
        max(-1.0, min(1.0, l2 * k / math.sqrt(1.0 + h * h * k * k)))
    )
    return [0.0, r0, beta0, 0.0, 0.0, 0.0]


def steady_state(
    alpha: float,
    speed: float,
    params: VehicleParams,
    mass: MassProperties,
    tyre: TyreLaw | BrushTyre,
) -> dict[str, float]:
    """The steady turn at constant steer ``alpha`` and speed V, from the two bodies' force
    and moment balances with the hitch force (an independent form of the same model).

    In the tractor frame: B moves at (V, v), both bodies yaw at r, the trailer sits at a
    constant beta, and every point accelerates as ``r z x v_P``. For a trial (v, r, beta)
    the balances (each body's two force balances and its moment balance about its centre of
    mass) give the three axle forces, the drive force F_x at B and the hitch force H on the
    trailer, whatever the law; the law enters through its inverse only: each axle's slip
    from the velocities must equal the slip at which the law carries that force
    (:func:`physics.tyre.brush_slip` for the brush law). A relaxing brush law has its
    plain law's steady state.

    Returns
    -------
    dict
        ``v``, ``r``, ``beta``, ``radius_B`` (V / r), ``drive_force``, ``hitch_force_x``,
        ``hitch_force_y``, ``residual`` (the largest scaled balance or slip residual left),
        each axle's slip angle from the law's inverse (``slip_front``, ``slip_rear``,
        ``slip_trailer``; from the velocities for a viscous law) and lateral force
        (``lateral_force_front``, ...).

    Raises
    ------
    ValueError
        When an axle of a brush law would need mu F_z or more: there is no steady turn,
        that axle slides.
    """

    def residuals(w: np.ndarray) -> np.ndarray:
        return _turn_slips(w, alpha, speed, params, mass, tyre)[0]

    guess = _kinematic_turn(alpha, speed, params)[:3]
    sol = root(residuals, guess, method="hybr", tol=1e-13)
    res, forces, balances, slips = _turn_slips(sol.x, alpha, speed, params, mass, tyre)
    residual = float(max(np.max(np.abs(balances)), np.max(np.abs(res))))
    f0 = _force_scale(params, mass)[0]
    if isinstance(tyre, BrushTyre):
        for name, tp, f_z, f in zip(AXLES, tyre.axles(), tyre.loads, forces[:3], strict=True):
            if abs(f) * f0 >= tp.friction * f_z:
                raise ValueError(
                    f"alpha = {alpha:g} rad at speed = {speed:g} m/s is not allowed for the "
                    f"steady state: the {name} axle would need {abs(f) * f0:.1f} N, at or "
                    f"beyond mu F_z = {tp.friction * f_z:.1f} N (it slides)"
                )
    if not sol.success and residual > 1e-12:
        raise RuntimeError(f"steady state not found: {sol.message} (residual {residual:.2e})")
    v, r, beta = (float(u) for u in sol.x)
    fx, hx, hy = (float(u) * f0 for u in forces[3:])
    out = {
        "v": v, "r": r, "beta": beta, "radius_B": speed / r if r else math.inf,
        "drive_force": fx, "hitch_force_x": hx, "hitch_force_y": hy,
        "residual": residual,
    }  # fmt: skip
    for i, name in enumerate(AXLES):
        out[f"slip_{name}"] = float(slips[i])
        out[f"lateral_force_{name}"] = float(forces[i]) * f0
    return out


def eigenvalues(
    speed: float,
    params: VehicleParams,
    mass: MassProperties,
    tyre: TyreLaw | BrushTyre,
    gains: tuple[float, float, float] | None = None,
) -> np.ndarray:
    """Eigenvalues (1/s) of the model linearised about straight running at ``speed``.

    Open loop (``gains`` None, steering held at 0): the states v, r, beta, dbeta/dt. Closed
    with the HODF of guide point B, ``alpha = K1 theta + K2 y_B + K3 beta`` (Eq. 5): the
    states y_B, theta, v, r, beta, dbeta/dt. A relaxing brush law adds its three
    deflections. Central differences of :func:`dynamic_rhs`.
    """
    idx = [4, 5, 3, 6] if gains is None else [1, 2, 4, 5, 3, 6]
    size = state_size(tyre)
    idx += list(range(8, size))  # a relaxing brush law's deflections
    n = len(idx)
    jac = np.empty((n, n))

    def f(dx: np.ndarray) -> np.ndarray:
        x = np.zeros(size)
        x[idx] = dx
        alpha = 0.0 if gains is None else gains[0] * x[2] + gains[1] * x[1] + gains[2] * x[3]
        return dynamic_rhs(x, alpha, speed, params, mass, tyre)[idx]

    eps = 1e-7
    for k in range(n):
        d = np.zeros(n)
        d[k] = eps
        jac[:, k] = (f(d) - f(-d)) / (2 * eps)
    return np.linalg.eigvals(jac)


def critical_speed(
    params: VehicleParams,
    mass: MassProperties,
    tyre: TyreLaw | BrushTyre,
    gains: tuple[float, float, float] | None = None,
    *,
    v_max: float = 20.0,
    oscillatory: bool = False,
) -> float | None:
    """The lowest speed up to ``v_max`` at which a mode becomes unstable (any eigenvalue
    with a positive real part), or, with ``oscillatory``, at which the first complex pair
    appears; None if none does. Open loop without ``gains``, else closed with the HODF.

    Found on a 0.05 m/s grid from 0.1 m/s, then bisected to 1e-4 m/s.
    """

    def crosses(v: float) -> bool:
        ev = eigenvalues(v, params, mass, tyre, gains)
        if oscillatory:
            return bool(np.any(np.abs(ev.imag) > 1e-6 * np.maximum(1.0, np.abs(ev.real))))
        return bool(np.max(ev.real) > 0.0)

    grid = np.arange(0.1, v_max + 1e-9, 0.05)
    if crosses(grid[0]):
        return float(grid[0])
    lo = grid[0]
    for hi in grid[1:]:
        if crosses(hi):
            while hi - lo > 1e-4:
                mid = 0.5 * (lo + hi)
                lo, hi = (lo, mid) if crosses(mid) else (mid, hi)
            return float(hi)
        lo = hi
    return None
