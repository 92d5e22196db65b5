"""The limit as a rule (issue 25): the scaled manoeuvre, the study, the leave-one-out fit.

**The rule's variable.** In the linear range the brush tyre's force is C alpha with
C = k F_z (k the preset's cornering coefficient, 1/rad). An axle carrying the share of the
weight F_z / g of a lateral acceleration a_y slips alpha = m_axle a_y / (k F_z) =
a_y / (k g): with C proportional to load every axle slips the same, whatever the mass
distribution. Each unit then yaws by alpha against its no-slip pose (both together: the
articulation angle is unchanged), so the HODF (Eq. 5) sees a heading error alpha, and in a
steady state, with the steering at its no-slip value, it holds it with an offset of its
guide point B, K1 alpha + K2 e = 0:

    e_B = (K1 / K2) alpha,   K1 / K2 = 3 / |p| - l2  for the triple pole p (Table 2)

(:func:`driver_length`); A and D add their lever arms from B, l1 alpha and (h + l2)
alpha, small beside it. So the deviation is about alpha L with L = K1 / K2, the driver's
length, and the kinematic model holds to the tolerance T while

    Pi = a_y L / (k g T) < Pi*                (one number per manoeuvre, fitted)

with a_y the peak lateral acceleration of B on the *kinematic* plan, V^2 max|kappa_B|
(kappa_B = tan(alpha_steer) / l1 on the exact no-slip model): what a planner has. The
limit speed follows, V = sqrt(Pi* k g T / (L max|kappa_B|)). The other candidate lengths
(:data:`LENGTHS`) are fitted beside it: the lever arm max(l1, h + l2) and ell.

**The scaled manoeuvre.** A fixed H, pole and T cannot collapse vehicles of 3 and 12 m onto
one number. Every length of the manoeuvre is a multiple of the vehicle's length
ell = l1 + h + l2 (front axle A to trailer axle D, straight), and the multiples are those
of the default manoeuvre on the Table 3 vehicle (:data:`REFERENCE_VEHICLE`), so that on it
the scaled manoeuvre *is* the default: lane width H = 6 m, the HODF's triple pole
-0.25 1/m in the distance domain, the tolerance 0.05 m, the run 45 m and its sampling
0.005 m; the steady turn's radius 10 m at B and its settling run 60 m
(:class:`ScaledManoeuvre`; computed from those defaults, not typed again).

**The two manoeuvres and their limits,** both on the project's one metric (the
cross-track deviation of A, B and D from the exact no-slip model, :mod:`compare.metrics`),
found by the sweep's own search (:func:`campaigns.sweep.run_sweep` on the dynamic model):

* ``lane-change``: the worst of the three max deviations over the whole run crosses T.
  ``lane-change-ramp`` is the same with the ramp start (the scaled ramp distance).
* ``steady-turn``: the circle of radius R at B entered on its tangent; its limit is where
  the worst of the three max deviations **over the measured lap** (s >= the settling
  distance: the steady turn, not its entry) crosses T (:class:`LapMeasure`). The HODF has no
  steering-rate limit, and the lap's steering is constant: nothing there is limited by a
  steering rate.

**The fit.** Pi at each limit; Pi* the geometric mean over the fitted vehicles (every tyre),
per manoeuvre; each vehicle left out in turn, its limits predicted from the others' Pi*
(:func:`fit_rule`). The candidates compared: the peak a_y / (k g) at the limit (the slip
demand) and the peak a_y / (mu g) (the friction criterion of Polack et al., "The kinematic
bicycle model: a consistent model for planning feasible trajectories for autonomous
vehicles?", IEEE IV 2017), each by its spread over all limits.

The study runs on any executor through :class:`study.journal.JournaledExecutor`
(:func:`run_rule`): a rerun takes every finished case from the journal.
"""

from __future__ import annotations

import concurrent.futures as cf
import dataclasses
import json
import math
import time
import tomllib
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from compare.provenance import output_path
from compare.runs import measure as whole_run_measure
from kinematic.driver import DEFAULT_POLES, HODFDriver, gains_from_poles
from kinematic.errors import InputError
from kinematic.params import Scenario, VehicleParams
from kinematic.scenarios import SETTLE, STEADY_RADIUS, lane_change, steady_turn
from kinematic.trajectory import Trajectory
from physics.dynamic import BrushTyre, brush_tyre, tyre_preset
from physics.engine import engine_names
from physics.rig import VehicleBuild
from physics.settings import PhysicsSettings
from physics.tyre_presets import canonical_preset, tyre_preset_spec
from physics.vehicle_presets import VEHICLE_NAMES, vehicle_preset

__all__ = [
    "DEFAULT_MANOEUVRES",
    "GRAVITY",
    "LENGTHS",
    "MANOEUVRES",
    "REFERENCE_VEHICLE",
    "LapMeasure",
    "RuleFit",
    "RuleLimit",
    "RuleSpec",
    "ScaledManoeuvre",
    "Search",
    "driver_length",
    "fit_rule",
    "lever_arm",
    "load_rule_spec",
    "plot_rule",
    "run_rule",
    "search_inputs",
    "vehicle_length",
]

GRAVITY = 9.81  # m/s^2, physics.rig.GRAVITY
#: The manoeuvres a rule study takes: the two of issue 25, and the lane change with the
#: ramp start (the driver's output scaled from 0 to 1 over the scaled ramp distance), which
#: removes the steering step of the eq6 start (docs/rule.md: why the lane change does not
#: collapse).
MANOEUVRES = ("lane-change", "steady-turn", "lane-change-ramp")
DEFAULT_MANOEUVRES = MANOEUVRES[:2]
REFERENCE_VEHICLE = "table3"
#: The sweep's default tolerance, m (campaigns.sweep.DEFAULT_TOLERANCE), on Table 3.
_REFERENCE_TOLERANCE = 0.05
DEFAULT_SPEEDS = (0.5, 1.0, 1.5, 2.0, 3.0, 4.0, 5.0, 6.0, 8.0, 10.0)  # m/s
JOURNAL = "journal.jsonl"


def vehicle_length(params: VehicleParams) -> float:
    """ell = l1 + h + l2, m: front axle A to trailer axle D when straight."""
    return params.l1 + params.h + params.l2


#: The candidate lengths L of a_y L / (k g T): the driver's K1 / K2, the longer lever arm
#: from B, max(l1, h + l2), and the vehicle's length l1 + h + l2.
LENGTHS = ("driver", "lever", "ell")
#: The rule's length: the driver's, derived from the steady state (module docstring).
RULE_LENGTH = "driver"
LENGTH_TEXT = {"driver": "K1 / K2", "lever": "max(l1, h + l2)", "ell": "l1 + h + l2"}


def lever_arm(params: VehicleParams) -> float:
    """L = max(l1, h + l2), m: the longer lever arm from the guide point B (module docstring)."""
    return max(params.l1, params.h + params.l2)


def driver_length(gains) -> float:
    """K1 / K2, m: the offset of the guide point per radian of heading error that the HODF
    holds in a steady state (Eq. 5 with the steering at its no-slip value:
    K1 dtheta + K2 e = 0). For the triple pole p it is 3 / |p| - l2 (Table 2)."""
    return gains.K1 / gains.K2


@dataclass(frozen=True)
class ScaledManoeuvre:
    """Every length of the two manoeuvres as a multiple of the vehicle length ell.

    Attributes
    ----------
    lane_width : float
        H / ell.
    distance : float
        The lane change's run / ell.
    pole : float
        The HODF's triple pole (distance domain) times ell, dimensionless (negative).
    tolerance : float
        T / ell.
    radius : float
        The steady turn's radius at B / ell.
    settle : float
        The steady turn's settling run / ell (its measured part follows).
    laps : float
        Laps of the steady turn measured after the settling run: a quarter (the steady
        state is constant along it; the scenario's default is one lap).
    sample : float
        The kinematic models' sample spacing / ell.
    ramp : float
        The ramp start's ramp distance / ell (``lane-change-ramp`` only).
    """

    lane_width: float
    distance: float
    pole: float
    tolerance: float
    radius: float
    settle: float
    sample: float
    ramp: float
    laps: float = 0.25

    @classmethod
    def reference(cls) -> ScaledManoeuvre:
        """The multiples of the default manoeuvre on :data:`REFERENCE_VEHICLE`."""
        ell = vehicle_length(vehicle_preset(REFERENCE_VEHICLE).params())
        d = Scenario()
        return cls(
            d.lane_width / ell, d.distance / ell, DEFAULT_POLES[0] * ell,
            _REFERENCE_TOLERANCE / ell, STEADY_RADIUS / ell, SETTLE / ell,
            d.sample_distance / ell, d.ramp_distance / ell,
        )  # fmt: skip

    def to_dict(self) -> dict[str, float]:
        return dataclasses.asdict(self)


@dataclass(frozen=True)
class LapMeasure:
    """The sweep's figures (:func:`compare.runs.measure`) over s >= ``start`` only: the
    steady turn's measured lap. Picklable: it travels to the workers."""

    start: float  # m

    def __call__(self, traj: Trajectory, reference: Trajectory | None) -> dict[str, Any]:
        def lap(t: Trajectory | None) -> Trajectory | None:
            if t is None:
                return None
            keep = np.abs(t["s"]) >= self.start
            return dataclasses.replace(
                t,
                channels={k: v[keep] for k, v in t.channels.items()},
                extra={k: v[keep] for k, v in t.extra.items()},
            )

        # A run that ended before its lap (a jackknife) is measured on what it has: its
        # status decides the search (a run that ends early counts as exceeding).
        if np.max(np.abs(traj["s"])) < self.start:
            return whole_run_measure(traj, reference)
        return whole_run_measure(lap(traj), lap(reference))


@dataclass(frozen=True)
class Search:
    """One limit search's inputs: a vehicle on a tyre preset on a scaled manoeuvre."""

    vehicle: str
    tyre_name: str
    manoeuvre: str
    scenario: Scenario  # at 1 m/s; the search replaces the speed
    params: VehicleParams
    steering: HODFDriver
    build: Any  # VehicleBuild or physics.vehicle_presets.DynamicBuild
    tyre: BrushTyre
    tolerance: float  # m
    measure: Any
    k: float  # 1/rad
    mu: float

    @property
    def length(self) -> float:
        return vehicle_length(self.params)

    @property
    def lever(self) -> float:
        return lever_arm(self.params)

    @property
    def start(self) -> float:
        """Where the measured part of the run begins, m of travel of B."""
        return self.measure.start if isinstance(self.measure, LapMeasure) else 0.0

    def kappa_peak(self) -> float:
        """max |kappa_B| of the exact no-slip model over the measured part, 1/m (B's path
        curvature tan(alpha) / l1; speed-invariant)."""
        from study.runner import exact_reference

        ref = exact_reference(self.scenario, self.params, self.steering)
        keep = np.abs(ref["s"]) >= self.start
        return float(np.max(np.abs(np.tan(ref["alpha"][keep])))) / self.params.l1


def _dynamic_build(vehicle: str):
    preset = vehicle_preset(vehicle)
    if preset.build is not None:
        return VehicleBuild(**preset.build)
    build = preset.dynamic_build()
    if build is None:
        raise InputError(
            f"vehicle = {vehicle!r} is not allowed in the rule study: it runs on the "
            f"{', '.join(preset.models)} models only (its source lacks "
            f"{'; '.join(preset.missing)}), and the study needs the dynamic model"
        )
    return build


def search_inputs(
    vehicle: str, tyre: str, manoeuvre: str, scaled: ScaledManoeuvre | None = None
) -> Search:
    """The scaled manoeuvre's inputs for ``vehicle`` on ``tyre`` (the brush law, plain:
    sigma = 0, k and mu the preset's, no load sensitivity)."""
    s = scaled or ScaledManoeuvre.reference()
    if manoeuvre not in MANOEUVRES:
        raise InputError(f"manoeuvre = {manoeuvre!r} is not allowed: must be one of {MANOEUVRES}")
    spec = tyre_preset_spec(tyre)
    params = vehicle_preset(vehicle).params()
    build = _dynamic_build(vehicle)
    ell = vehicle_length(params)
    if manoeuvre in ("lane-change", "lane-change-ramp"):
        ramp = (
            {"start": "ramp", "ramp_distance": s.ramp * ell} if manoeuvre.endswith("ramp") else {}
        )
        sc = lane_change(
            speed=1.0, lane_width=s.lane_width * ell, distance=s.distance * ell,
            sample_distance=s.sample * ell, **ramp,
        )  # fmt: skip
        meas: Any = whole_run_measure
    else:
        sc = steady_turn(
            s.radius * ell, settle=s.settle * ell, laps=s.laps, speed=1.0,
            sample_distance=s.sample * ell,
        )  # fmt: skip
        meas = LapMeasure(s.settle * ell)
    gains = gains_from_poles([s.pole / ell] * 3, params)
    steering = HODFDriver.for_scenario(sc, gains, params=params)
    mass = build.mass_properties(params)
    law = brush_tyre(tyre_preset(spec.name, params, mass), params, mass, spec.mu)
    return Search(
        vehicle, spec.name, manoeuvre, sc, params, steering, build, law,
        s.tolerance * ell, meas, spec.k, spec.mu,
    )  # fmt: skip


# -- the study file -----------------------------------------------------------------------


@dataclass(frozen=True)
class SpotPoint:
    vehicle: str
    tyre: str
    manoeuvre: str


@dataclass(frozen=True)
class RuleSpec:
    """A rule study: vehicles x tyres x manoeuvres, the speed grid, the spot checks."""

    vehicles: tuple[str, ...]
    tyres: tuple[str, ...]
    manoeuvres: tuple[str, ...] = DEFAULT_MANOEUVRES
    speeds: tuple[float, ...] = DEFAULT_SPEEDS
    engines: tuple[str, ...] = field(default_factory=engine_names)
    spot: tuple[SpotPoint, ...] = ()
    source: str = "<spec>"
    name: str = "rule"


def _names(where: str, key: str, value: Any, check) -> tuple[str, ...]:
    if not isinstance(value, list) or not value or not all(isinstance(v, str) for v in value):
        raise InputError(f"{where}: {key} = {value!r} is not allowed: must be a list of names")
    out = []
    for i, v in enumerate(value):
        try:
            out.append(check(v))
        except InputError as exc:
            raise InputError(f"{where}: {key}[{i}] = {v!r} is not allowed: {exc}") from None
    return tuple(dict.fromkeys(out))


def _manoeuvre(name: str) -> str:
    if name not in MANOEUVRES:
        raise InputError(f"must be one of {', '.join(MANOEUVRES)}")
    return name


def _vehicle(name: str) -> str:
    vehicle_preset(name)
    _dynamic_build(name)
    return name


def _engine(name: str) -> str:
    from physics.engine import canonical_engine

    return canonical_engine(name)


def load_rule_spec(path: str | Path) -> RuleSpec:
    """Read a rule study file; InputError in one line naming the file, key and value."""
    path = Path(path)
    where = str(path)
    try:
        data = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise InputError(f"study file = {where!r} is not allowed: no such file") from None
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{where}: not valid TOML: {exc}") from None
    rule = data.get("rule")
    if not isinstance(rule, dict):
        raise InputError(f"{where}: [rule] is missing: a rule study needs vehicles and tyres")
    known = {"vehicles", "tyres", "manoeuvres", "speeds", "engines", "spot"}
    for key in rule:
        if key not in known:
            raise InputError(
                f"{where}: [rule] {key} is not allowed: must be one of {sorted(known)}"
            )
    vehicles = _names(where, "vehicles", rule.get("vehicles"), _vehicle)
    tyres = _names(where, "tyres", rule.get("tyres"), canonical_preset)
    manoeuvres = _names(
        where, "manoeuvres", rule.get("manoeuvres", list(DEFAULT_MANOEUVRES)), _manoeuvre
    )
    engines = _names(where, "engines", rule.get("engines", list(engine_names())), _engine)
    speeds = rule.get("speeds", list(DEFAULT_SPEEDS))
    if (
        not isinstance(speeds, list) or len(speeds) < 2
        or not all(isinstance(v, int | float) and not isinstance(v, bool) for v in speeds)
        or any(not 0 < v <= 50 for v in speeds) or sorted(speeds) != speeds
    ):  # fmt: skip
        raise InputError(
            f"{where}: [rule] speeds = {speeds!r} is not allowed: must be at least two "
            "increasing speeds in (0, 50] m/s"
        )
    spot = []
    for i, p in enumerate(rule.get("spot", [])):
        if not isinstance(p, dict) or set(p) != {"vehicle", "tyre", "manoeuvre"}:
            raise InputError(
                f"{where}: [rule] spot[{i}] = {p!r} is not allowed: must be a table of "
                "vehicle, tyre and manoeuvre"
            )
        key = (p["vehicle"], canonical_preset(p["tyre"]), p["manoeuvre"])
        if key[0] not in vehicles or key[1] not in tyres or key[2] not in manoeuvres:
            raise InputError(
                f"{where}: [rule] spot[{i}] = {p!r} is not allowed: must be a combination "
                "of the study's vehicles, tyres and manoeuvres"
            )
        if not _on_engines(key[0]):
            raise InputError(
                f"{where}: [rule] spot[{i}] vehicle = {key[0]!r} is not allowed: the engines "
                f"run only {', '.join(n for n in VEHICLE_NAMES if _on_engines(n))} (a rigid-"
                "body build: docs/presets.md)"
            )
        spot.append(SpotPoint(*key))
    return RuleSpec(
        vehicles, tyres, manoeuvres, tuple(float(v) for v in speeds), engines, tuple(spot),
        where, path.stem,
    )  # fmt: skip


def _on_engines(name: str) -> bool:
    """The engines run the preset: it has a rigid-body build (h < 0 included)."""
    return vehicle_preset(name).build is not None


# -- the limits -------------------------------------------------------------------------


@dataclass(frozen=True)
class RuleLimit:
    """One search's limit and the candidates' values at it.

    Attributes
    ----------
    vehicle, tyre, manoeuvre : str
    status : str
        The sweep's (``found``, ``not_reached``, ``below_slowest``).
    speed : float or None
        The limit speed, m/s.
    k, mu : float
        The tyre's cornering coefficient (1/rad) and friction.
    length, lever, tolerance : float
        ell, max(l1, h + l2) and T, m.
    kappa_peak : float
        max |kappa_B| of the kinematic plan, 1/m.
    ay_dynamic : float or None
        The dynamic model's peak a_y of B at the limit (interpolated between runs), m/s^2.
    slip_deg : float or None
        The largest axle's peak slip at the limit, deg.
    driver_length : float
        K1 / K2 of the HODF's gains, m (:func:`driver_length`).
    runs : int
        The search's distinct runs.
    """

    vehicle: str
    tyre: str
    manoeuvre: str
    status: str
    speed: float | None
    lower: float | None
    upper: float | None
    k: float
    mu: float
    length: float
    lever: float
    tolerance: float
    kappa_peak: float
    ay_dynamic: float | None
    slip_deg: float | None
    driver_length: float = math.nan
    runs: int = 0

    @property
    def ay_plan(self) -> float | None:
        """V^2 max|kappa_B| at the limit, m/s^2: the kinematic plan's peak a_y of B."""
        return None if self.speed is None else self.speed**2 * self.kappa_peak

    @property
    def lengths(self) -> dict[str, float]:
        """The candidate lengths L, m (:data:`LENGTHS`)."""
        return {"driver": self.driver_length, "lever": self.lever, "ell": self.length}

    def pi_for(self, length: str) -> float | None:
        """a_y L / (k g T) at the limit with the candidate length ``length``."""
        ay = self.ay_plan
        L = self.lengths[length]
        return None if ay is None else ay * L / (self.k * GRAVITY * self.tolerance)

    @property
    def pi(self) -> float | None:
        """The rule's variable at the limit, a_y L / (k g T), L the driver's length."""
        return self.pi_for(RULE_LENGTH)

    @property
    def slip_demand(self) -> float | None:
        """a_y / (k g) at the limit, rad (the plan's a_y)."""
        ay = self.ay_plan
        return None if ay is None else ay / (self.k * GRAVITY)

    @property
    def friction_use(self) -> float | None:
        """a_y / (mu g) at the limit (the plan's a_y; Polack et al. 2017's criterion)."""
        ay = self.ay_plan
        return None if ay is None else ay / (self.mu * GRAVITY)

    def predicted_speed(self, pi_star: float, length: str = "driver") -> float:
        """V = sqrt(Pi* k g T / (L max|kappa_B|)), m/s."""
        num = pi_star * self.k * GRAVITY * self.tolerance
        return math.sqrt(num / (self.lengths[length] * self.kappa_peak))

    def to_dict(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        d |= {"ay_plan": self.ay_plan, "pi": self.pi, "slip_demand": self.slip_demand,
              "friction_use": self.friction_use}  # fmt: skip
        return d


@dataclass(frozen=True)
class SpotCheck:
    """An engine (``--contact tyre``) at a search's limit speed: its worst deviation / T."""

    vehicle: str
    tyre: str
    manoeuvre: str
    model: str
    speed: float
    status: str
    worst: float | None  # m
    tolerance: float  # m

    @property
    def ratio(self) -> float | None:
        return None if self.worst is None else self.worst / self.tolerance

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self) | {"ratio": self.ratio}


def _worst(figures: dict[str, Any]) -> float | None:
    devs = [v for v in figures.get("max_dev", {}).values() if v is not None and math.isfinite(v)]
    return max(devs) if devs else None


@dataclass
class RuleOutcome:
    spec: RuleSpec
    limits: list[RuleLimit]
    spots: list[SpotCheck]
    ran: int
    skipped: int
    wall_time: float
    interrupted: bool = False
    written: list[Path] = field(default_factory=list)


def run_rule(
    spec: RuleSpec,
    out_dir: str | Path,
    *,
    jobs: int = 1,
    scheduler: str | None = None,
    executor: cf.Executor | None = None,
    spot: bool = True,
) -> RuleOutcome:
    """Every search of ``spec`` on the dynamic model, then the spot checks on the engines,
    all through one journal in ``out_dir`` (a rerun resumes from it).

    The searches run together (each in a thread of this process that only waits) on
    ``executor`` or on :func:`study.executors.open_executor`'s (``jobs``, ``scheduler``).
    """
    import contextlib

    from campaigns.sweep import run_sweep
    from study.cases import Case
    from study.executors import open_executor
    from study.journal import Journal, JournaledExecutor
    from study.runner import run_cases

    t0 = time.perf_counter()
    out = Path(out_dir)
    scaled = ScaledManoeuvre.reference()
    searches = [
        search_inputs(v, t, m, scaled)
        for m in spec.manoeuvres
        for v in spec.vehicles
        for t in spec.tyres
    ]
    journal = Journal(output_path(out / JOURNAL))
    limits: list[RuleLimit | None] = [None] * len(searches)
    spots: list[SpotCheck] = []
    interrupted = False
    with contextlib.ExitStack() as stack:
        if executor is None:
            executor, _ = stack.enter_context(open_executor(jobs, scheduler))
            if hasattr(executor, "start"):
                executor.start()  # fork the workers before this process starts threads
        jex = JournaledExecutor(executor, journal)
        views = [jex.view() for _ in searches]

        def one(i: int) -> RuleLimit:
            s = searches[i]
            result = run_sweep(
                spec.speeds, s.scenario, s.params, s.steering, PhysicsSettings(), s.build,
                engines=(), tolerance=s.tolerance, executor=views[i], progress=False,
                tyre=s.tyre, measure=s.measure, tag=(("rule", s.manoeuvre),),
            )  # fmt: skip
            lim = result.limits["dynamic"]
            ay = None if lim.peak_ay_mu_g is None else lim.peak_ay_mu_g * s.mu * GRAVITY
            return RuleLimit(
                s.vehicle, s.tyre_name, s.manoeuvre, lim.status, lim.speed, lim.lo, lim.hi,
                s.k, s.mu, s.length, s.lever, s.tolerance, s.kappa_peak(), ay,
                lim.peak_slip_deg, driver_length(s.steering.gains),
                len({k for k, _ in views[i].submitted}),
            )  # fmt: skip

        threads = cf.ThreadPoolExecutor(max_workers=max(1, min(len(searches), 32)))
        try:
            futures = {threads.submit(one, i): i for i in range(len(searches))}
            for fut in cf.as_completed(futures):
                limits[futures[fut]] = fut.result()
            if spot and spec.spot:
                spots = _spot_checks(spec, searches, limits, jex, run_cases, Case)
        except KeyboardInterrupt:
            interrupted = True
            jex.stop()
        finally:
            threads.shutdown(wait=True, cancel_futures=True)
            journal.close()
    return RuleOutcome(
        spec, [x for x in limits if x is not None], spots, len(jex.ran), len(jex.skipped),
        time.perf_counter() - t0, interrupted,
    )  # fmt: skip


def _spot_checks(spec, searches, limits, jex, run_cases, Case) -> list[SpotCheck]:
    """Each spot point at its dynamic limit speed on each engine with ``--contact tyre``
    (the preset's k and mu, sigma = each wheel's radius, the contact's default) and on the
    dynamic model with the same sigma, measured as its search was."""
    from campaigns.options import case_inputs
    from physics.dynamic import brush_tyre as brush

    by = {
        (s.vehicle, s.tyre_name, s.manoeuvre): (s, lim)
        for s, lim in zip(searches, limits, strict=True)
    }
    cases, meta = [], []
    for p in spec.spot:
        s, lim = by[(p.vehicle, p.tyre, p.manoeuvre)]
        if lim is None or lim.speed is None:
            continue
        sc = dataclasses.replace(s.scenario, speed=round(lim.speed, 3))
        for e in spec.engines:
            _, _, _, settings, build = case_inputs(
                {"vehicle": p.vehicle, "contact": "tyre", "tyre_preset": p.tyre}, e
            )
            cases.append(Case(e, sc, s.params, s.steering, settings, build,
                              tag=(("rule", p.manoeuvre), ("kind", "spot"))))  # fmt: skip
            meta.append((p, e, s))
        mass = s.build.mass_properties(s.params)
        radii = tuple(s.build.wheel_radius(a) for a in ("front", "rear", "trailer"))
        law = brush(tyre_preset(p.tyre, s.params, mass), s.params, mass, s.mu, radii)
        cases.append(Case("dynamic", sc, s.params, s.steering, PhysicsSettings(), s.build,
                          tag=(("rule", p.manoeuvre), ("kind", "spot")), tyre=law))  # fmt: skip
        meta.append((p, "dynamic sigma = radius", s))
    out = []
    for m in dict.fromkeys(s.manoeuvre for _, _, s in meta):  # one measure per manoeuvre
        idx = [i for i, (_, _, s) in enumerate(meta) if s.manoeuvre == m]
        results = run_cases([cases[i] for i in idx], jex, measure=meta[idx[0]][2].measure)
        by_case = {r.case.canonical_json(): r for r in results}
        for i in idx:
            p, model, s = meta[i]
            r = by_case[cases[i].canonical_json()]
            out.append(SpotCheck(p.vehicle, p.tyre, p.manoeuvre, model, cases[i].scenario.speed,
                                 r.status, _worst(r.figures), s.tolerance))  # fmt: skip
    return out


# -- the fit ----------------------------------------------------------------------------


@dataclass(frozen=True)
class LeftOut:
    """One vehicle left out: Pi* from the others, and its limits' prediction errors."""

    manoeuvre: str
    vehicle: str
    pi_star: float
    errors: tuple[tuple[str, float, float, float], ...]  # (tyre, measured, predicted, error)

    @property
    def worst(self) -> float:
        return max(abs(e[3]) for e in self.errors)


@dataclass(frozen=True)
class RuleFit:
    """The rule per manoeuvre: Pi* over every vehicle, the leave-one-out, the candidates'
    spreads (the ratio of the largest to the smallest value over the found limits)."""

    manoeuvre: str
    pi_star: float
    left_out: tuple[LeftOut, ...]
    spread: dict[str, float]
    n: int
    length: str = RULE_LENGTH

    @property
    def worst(self) -> float:
        return max(lo.worst for lo in self.left_out)

    def to_dict(self) -> dict[str, Any]:
        return {
            "manoeuvre": self.manoeuvre,
            "length": self.length,
            "pi_star": self.pi_star,
            "limits": self.n,
            "spread_max_over_min": self.spread,
            "worst_leave_one_out_error": self.worst,
            "leave_one_out": [
                {"vehicle": lo.vehicle, "pi_star": lo.pi_star,
                 "errors": [{"tyre": t, "measured": m, "predicted": p, "error": e}
                            for t, m, p, e in lo.errors]}
                for lo in self.left_out
            ],
        }  # fmt: skip


def _geomean(xs: Sequence[float]) -> float:
    return float(math.exp(np.mean(np.log(xs))))


def fit_rule(limits: Sequence[RuleLimit], length: str = RULE_LENGTH) -> list[RuleFit]:
    """Pi* (geometric mean of Pi over the fitted limits) per manoeuvre, and each vehicle
    left out in turn (needs two vehicles with found limits), with the candidate length
    ``length`` (:data:`LENGTHS`)."""
    if length not in LENGTHS:
        raise InputError(f"length = {length!r} is not allowed: must be one of {LENGTHS}")
    fits = []
    for m in dict.fromkeys(x.manoeuvre for x in limits):
        found = [x for x in limits if x.manoeuvre == m and x.status == "found"]
        vehicles = list(dict.fromkeys(x.vehicle for x in found))
        if len(vehicles) < 2:
            continue
        left = []
        for v in vehicles:
            star = _geomean([x.pi_for(length) for x in found if x.vehicle != v])
            errs = []
            for x in found:
                if x.vehicle == v:
                    pred = x.predicted_speed(star, length)
                    errs.append((x.tyre, x.speed, pred, pred / x.speed - 1))
            left.append(LeftOut(m, v, star, tuple(errs)))
        spread = {}
        for name in ("pi", "slip_demand", "friction_use"):
            vals = [x.pi_for(length) if name == "pi" else getattr(x, name) for x in found]
            spread[name] = max(vals) / min(vals)
        star = _geomean([x.pi_for(length) for x in found])
        fits.append(RuleFit(m, star, tuple(left), spread, len(found), length))
    return fits


# -- the report -------------------------------------------------------------------------


def _f(x: float | None, fmt: str) -> str:
    return "-" if x is None else format(x, fmt)


def report_lines(outcome: RuleOutcome, fits: Sequence[RuleFit]) -> list[str]:
    """The scaled manoeuvre, the limits table, the rule per manoeuvre with its
    leave-one-out errors and the candidates' spreads, and the spot checks."""
    s = ScaledManoeuvre.reference()
    out = [
        "The scaled manoeuvre (multiples of ell = l1 + h + l2, from the default on "
        f"{REFERENCE_VEHICLE}): H = {s.lane_width:.4f} ell, pole {s.pole:.4f} / ell, "
        f"T = {s.tolerance:.5f} ell, lane change {s.distance:.3f} ell; steady turn "
        f"R = {s.radius:.4f} ell, measured lap after {s.settle:.3f} ell",
        f"{'manoeuvre':<12} {'vehicle':<24} {'tyre':<17} {'k':>6} {'mu':>5} {'T (m)':>6} "
        f"{'L (m)':>6} {'V lim':>7} {'a_y plan':>8} {'Pi':>6} {'ay/kg':>7} {'ay/mug':>7} "
        f"{'slip':>5}  status",
    ]
    for x in outcome.limits:
        out.append(
            f"{x.manoeuvre:<12} {x.vehicle:<24} {x.tyre:<17} {x.k:6.3f} {x.mu:5.3f} "
            f"{x.tolerance:6.4f} {x.lever:6.3f} {_f(x.speed, '7.3f')} {_f(x.ay_plan, '8.4f')} "
            f"{_f(x.pi, '6.3f')} {_f(x.slip_demand, '7.5f')} {_f(x.friction_use, '7.4f')} "
            f"{_f(x.slip_deg, '5.2f')}  {x.status}"
        )
    for fit in fits:
        out.append(
            f"rule ({fit.manoeuvre}): the kinematic model holds to T while a_y L / (k g T) < "
            f"{fit.pi_star:.3f}, L = {LENGTH_TEXT[fit.length]}, a_y the plan's peak lateral "
            f"acceleration of B; V_limit = sqrt({fit.pi_star:.3f} k g T / (L max|kappa_B|)) "
            f"({fit.n} limits)"
        )
        for lo in fit.left_out:
            errs = ", ".join(f"{t} {e * 100:+.1f} %" for t, _, _, e in lo.errors)
            out.append(
                f"  leave out {lo.vehicle}: Pi* = {lo.pi_star:.3f} from the others; "
                f"its limit speeds predicted {errs} (worst {lo.worst * 100:.1f} %)"
            )
        sp = fit.spread
        out.append(
            f"  spread (largest / smallest at the limits): a_y L / (k g T) {sp['pi']:.3f}, "
            f"a_y / (k g) {sp['slip_demand']:.3f}, a_y / (mu g) {sp['friction_use']:.3f}; "
            f"worst leave-one-out error {fit.worst * 100:.1f} % (target 10 %)"
        )
    for name in LENGTHS:
        alt = fit_rule(outcome.limits, name)
        out.append(
            f"with L = {LENGTH_TEXT[name]}: "
            + "; ".join(
                f"{f.manoeuvre} Pi* = {f.pi_star:.3f}, spread {f.spread['pi']:.3f}, worst "
                f"leave-one-out {f.worst * 100:.1f} %"
                for f in alt
            )
        )
    for c in outcome.spots:
        out.append(
            f"spot check {c.manoeuvre}, {c.vehicle}, {c.tyre}, {c.model} at {c.speed:.3f} m/s: "
            f"worst deviation {_f(c.worst, '.4f')} m = {_f(c.ratio, '.3f')} T ({c.status})"
        )
    return out


def write_outputs(outcome: RuleOutcome, fits: Sequence[RuleFit], out_dir: str | Path) -> list[Path]:
    """rule.json (the limits, the fit, the spot checks) and limits.csv in ``out_dir``."""
    import csv

    out = Path(out_dir)
    path = output_path(out / "rule.json")
    path.write_text(json.dumps({
        "scaled_manoeuvre": ScaledManoeuvre.reference().to_dict(),
        "limits": [x.to_dict() for x in outcome.limits],
        "fits": [f.to_dict() for f in fits],
        "spot_checks": [c.to_dict() for c in outcome.spots],
    }, indent=1))  # fmt: skip
    written = [path]
    rows = [x.to_dict() for x in outcome.limits]
    if rows:
        cpath = output_path(out / "limits.csv")
        with cpath.open("w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows({k: "" if v is None else v for k, v in r.items()} for r in rows)
        written.append(cpath)
    return written


def plot_rule(limits: Sequence[RuleLimit], fits: Sequence[RuleFit], path: str | Path) -> Path:
    """The limit speed against a_y L / (k g T) and, beside it, against a_y / (mu g): one
    marker per vehicle (shape) and tyre (colour), one row per manoeuvre."""
    from compare.plot import pyplot

    plt = pyplot()
    found = [x for x in limits if x.status == "found"]
    manoeuvres = list(dict.fromkeys(x.manoeuvre for x in found))
    vehicles = list(dict.fromkeys(x.vehicle for x in found))
    tyres = list(dict.fromkeys(x.tyre for x in found))
    markers = "osD^v<>p"
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    fig, axes = plt.subplots(len(manoeuvres), 2, figsize=(10, 3.8 * len(manoeuvres)),
                             squeeze=False)  # fmt: skip
    stars = {f.manoeuvre: f.pi_star for f in fits}
    for row, m in enumerate(manoeuvres):
        for col, (attr, label) in enumerate(
            (("pi", "a_y L / (k g T) at the limit"), ("friction_use", "a_y / (mu g) at the limit"))
        ):
            ax = axes[row][col]
            for x in found:
                if x.manoeuvre != m:
                    continue
                ax.plot(getattr(x, attr), x.speed, markers[vehicles.index(x.vehicle) % 8],
                        color=colours[tyres.index(x.tyre) % len(colours)], ms=7)  # fmt: skip
            if col == 0 and m in stars:
                ax.axvline(stars[m], color="0.5", ls="--", lw=1)
            ax.set_xlim(left=0.0)  # a collapse is a vertical line, a spread is a cloud
            ax.set_ylim(bottom=0.0)
            ax.set_xlabel(label)
            ax.set_ylabel("limit speed (m/s)")
            ax.set_title(m)
            ax.grid(alpha=0.3)
    handles = [plt.Line2D([], [], ls="", marker=markers[i % 8], color="k", label=v)
               for i, v in enumerate(vehicles)]  # fmt: skip
    handles += [plt.Line2D([], [], ls="", marker="s", color=colours[i % len(colours)], label=t)
                for i, t in enumerate(tyres)]  # fmt: skip
    fig.legend(handles=handles, loc="lower center", ncol=4, fontsize=8, frameon=False)
    fig.tight_layout(rect=(0, 0.08 if len(manoeuvres) > 1 else 0.15, 1, 1))
    path = output_path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
