"""Speed sweep: where each rigid-body engine leaves the exact no-slip kinematic model.

Every run goes through the study layer (:mod:`study`): one :class:`study.cases.Case` per
engine and speed, run by :func:`study.runner.run_cases` on a process pool (or in this
process with one job). The exact kinematic model is speed-invariant in s (docs/errata.md,
item 4; no steering-rate limit is used in it): each worker computes it once per direction
of travel and rescales its time axis per speed. Each run is measured against it by the
cross-track deviation of A, B and D (:func:`measure`, the figures a result carries).

The limit speed of an engine is where the worst of the three first exceeds the tolerance:
found on the grid of speeds, then refined by trisection (two speeds per round and engine,
all engines' speeds of a round run in parallel; the schedule does not depend on the number
of processes) between the last passing and the first failing grid speed until the bracket
is at most 0.05 m/s wide. A run that ends early (jackknife, rollover, ...) counts as
exceeding. If the deviation is not monotonic in speed, the limit is the first crossing on
the grid, refined inside that grid interval only.

The step-converged limit (``converge_steps``, the default of ``trailer-xval sweep``) is
found again on the step-converged figure (:mod:`campaigns.converge`): the worst over A, B
and D of each point's Richardson extrapolation from runs at the converge steps where the
verdict is monotone, and of its finest run where it is not. Near the limit only: the
search starts from the grid's bracket at the default step, runs its two speeds at the
converge steps, moves along the grid while both pass or both fail, and refines by
trisection like the default step's; those rounds run in the same batches as the default
step's refinement. Far from the limit one step is enough. Its uncertainty U combines half
the final bracket and the GCI turned into speed through the slope of the converged figure
against speed at the crossing, by root sum of squares (:func:`_converged_limit`).

Three levels can look converged by chance, right at an engine's slide onset. So each end
of the final bracket gets a fourth, coarser level (``steps[0] / r``: the default 240 steps
per s for 480/960/1920, costing about an eighth of the 1920 level; the default step's row
at that speed is reused where the sweep ran one). The observed orders of its two triples
must agree (:func:`study.verification.order_stability`, spread 0.25), or the limit is
reported not step-converged, with the triples and their orders, and without a +- U.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import csv
import dataclasses
import math
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from campaigns.converge import Convergence, convergence_cases, formal_order
from compare.metrics import AXLES
from compare.provenance import output_path
from compare.runs import SweepRow, measure
from kinematic.driver import Steering
from kinematic.errors import InputError
from kinematic.params import Scenario, VehicleParams
from kinematic.trajectory import Trajectory
from physics.engine import canonical_engine, engine_names
from physics.rig import VehicleBuild
from physics.settings import PhysicsSettings
from study.cases import Case, CaseResult
from study.executors import MAX_JOBS, open_executor
from study.runner import exact_reference, run_cases
from study.verification import P_STABLE_SPREAD

__all__ = [
    "DEFAULT_SPEEDS",
    "LimitSpeed",
    "SettingVariant",
    "SettingsSpread",
    "SweepResult",
    "SweepRow",
    "SweepSetup",
    "crossing",
    "default_sweep",
    "find_limit",
    "measure",
    "run_sweep",
    "settings_variants",
]

#: Far enough that each engine's limit is found with the defaults (PyBullet's near 6.6 m/s,
#: MuJoCo's above 8 m/s).
DEFAULT_SPEEDS = (0.22, 0.5, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0, 11.0, 12.0)
DEFAULT_TOLERANCE = 0.05  # m
BRACKET = 0.05  # m/s, width to which the limit is refined
#: Speeds tried per refinement round (a trisection). Fixed, so that the limit speed and its
#: bracket do not depend on --jobs or on the machine's CPU count; the runs of one round
#: go in parallel.
SECTION_POINTS = 2
#: Where a step-converged search starts (:func:`run_sweep`'s ``converge_from``).
CONVERGE_FROM = ("grid", "refined")
#: Moves of one bracket width each way that a search from a refined bracket takes before
#: it continues along the grid (:func:`_fine_ladder`).
FINE_MOVES = 4
DYNAMIC = "dynamic"  # the linear-tyre dynamic model, swept beside the engines on request
#: m/s: the slope of the step-converged figure at the crossing (which turns the GCI into
#: speed) is fitted through the converged speeds this close to it: the last rounds of the
#: trisection, wide enough that the 0.1-mm noise of the figure does not decide it.
SLOPE_WINDOW = 0.25


@dataclass(frozen=True)
class StepConvergence:
    """How a limit speed was step-converged, and its numerical uncertainty.

    Attributes
    ----------
    steps : tuple of int
        Steps per second of the converged search (for example 480/960/1920).
    converged : bool
        Both ends of the final bracket are step-converged (monotone or unchanged at every
        point, or a run that ended early at every step).
    verdict : str
        ``monotone`` (or ``unchanged``) when converged, else the verdict of the first end
        that is not: ``oscillating``, ``diverging``, ``stalled`` or ``failed``.
    uncertainty : float or None
        U, m/s: half the bracket and the GCI turned into speed, root sum of squares (None
        for the forms without a bracket).
    half_bracket : float or None
        m/s.
    gci_speed : float or None
        The GCI at the crossing divided by the slope of the figure against speed there,
        m/s (None where the slope is not defined: an end that failed, or no rise).
    gci : float or None
        The GCI used, m: the larger of the two ends' (worst point's) GCI.
    slope : float or None
        d(figure)/dV across the final bracket, m per m/s.
    default_step : LimitSpeed
        The limit found at the default step, for comparison.
    default_steps : int
        Steps per second of the default step.
    why : str
        Why the limit is not step-converged ("" when it is): the first bad end's verdict,
        or which of its triples disagree (:attr:`campaigns.converge.Convergence.why`).
    four_level : dict or None
        The four-level check of the bracket ends: the steps of the four levels and, per
        end, whether its triples agree and :func:`study.verification.order_stability`
        per point (None where no end has four levels).
    """

    steps: tuple[int, ...]
    converged: bool
    verdict: str
    uncertainty: float | None
    half_bracket: float | None
    gci_speed: float | None
    gci: float | None
    slope: float | None
    default_step: LimitSpeed
    default_steps: int
    why: str = ""
    four_level: dict[str, Any] | None = None

    def fields(self, with_u: bool) -> str:
        """What the limit line appends inside its parentheses: ``+- U`` only when
        step-converged (a limit that is not has no band), the verdict, the four-level
        check, and the limit at the default step."""
        out = []
        if with_u and self.converged and self.uncertainty is not None:
            out.append(f"+- {self.uncertainty:.3f} m/s")
        if self.converged:
            out.append(f"step-converged, {'/'.join(map(str, self.steps))} steps per s")
            if self.four_level is not None:
                out.append(f"triples agree from {self.four_level['steps'][0]} steps per s")
        else:
            out.append(f"not step-converged ({self.why or self.verdict})")
        d = self.default_step
        at = f"at the default {self.default_steps} steps per s"
        if d.status == "found":
            out.append(f"{abs(d.speed):.2f} m/s {at}")
        elif d.status == "not_reached":
            out.append(f"not reached up to {d.max_speed:.2f} m/s {at}")
        else:
            out.append(f"below {abs(d.hi):.2f} m/s {at}")
        return ", ".join(out)

    def to_dict(self) -> dict[str, Any]:
        return {
            "uncertainty": self.uncertainty,
            "converged": self.converged,
            "verdict": self.verdict,
            "why_not_converged": self.why or None,
            "four_level": self.four_level,
            "steps": list(self.steps),
            "limit_at_default_step": self.default_step.speed,
            "default_step": {
                "steps_per_s": self.default_steps,
                "status": self.default_step.status,
                "limit": self.default_step.speed,
                "lower": self.default_step.lo,
                "upper": self.default_step.hi,
            },
            "uncertainty_parts": {
                "half_bracket": self.half_bracket,
                "gci_speed": self.gci_speed,
                "gci": self.gci,
                "slope": self.slope,
            },
        }


@dataclass(frozen=True)
class LimitSpeed:
    """The limit speed of one engine and how it was bracketed (and step-converged)."""

    reached: bool
    speed: float | None  # m/s, interpolated inside the final bracket
    lo: float | None  # last passing speed
    hi: float | None  # first failing speed
    tolerance: float
    max_speed: float
    engine: str = "pybullet"
    convergence: StepConvergence | None = None  # None: found at one step only
    #: Peak lateral acceleration of B at the limit over mu g (mu the friction setting),
    #: interpolated in speed between the default-step runs: comparable across vehicles.
    peak_ay_mu_g: float | None = None
    #: The largest axle's peak slip angle at the limit, deg, interpolated as
    #: :attr:`peak_ay_mu_g` (None where no run reports slips).
    peak_slip_deg: float | None = None
    #: The limit's spread over the engine's own contact settings (None: not searched).
    settings_spread: SettingsSpread | None = None
    #: What the line's head says of the contact after the engine ("" for nothing): the
    #: main job's ``engine contact, not a tyre``.
    contact: str = ""

    @property
    def status(self) -> str:
        if not self.reached:
            return "not_reached"
        return "below_slowest" if self.lo is None else "found"

    def line(self) -> str:
        """The limit line of ``trailer-xval sweep`` (speeds as |V|; reverse said).

        One of ``limit speed (ENGINE): X m/s (tolerance T m, between a and b m/s)``,
        ``... not reached up to V m/s (tolerance T m)`` and ``... below V m/s (tolerance
        T m, exceeded at the slowest speed)``. A step-converged limit appends, inside the
        parentheses, ``+- U m/s`` (the first form only), ``step-converged, N1/N2/N3 steps
        per s`` or ``not step-converged (VERDICT)``, and the limit at the default step.
        With a settings spread, ``settings a-b m/s (one at a time, default step)`` follows
        (:meth:`SettingsSpread.fields`).
        """
        rev = " in reverse" if any(v is not None and v < 0 for v in (self.lo, self.hi)) else ""
        label = f", {self.contact}" if self.contact else ""
        head = f"limit speed ({self.engine}{label}):"
        tol = f"tolerance {self.tolerance:.3f} m"
        conv = self.convergence

        ay = "" if self.peak_ay_mu_g is None else f", peak a_y {self.peak_ay_mu_g:.3f} mu g"
        if self.peak_slip_deg is not None:
            ay += f", peak slip {self.peak_slip_deg:.2f} deg"

        spread = "" if self.settings_spread is None else f", {self.settings_spread.fields()}"

        def more(with_u: bool) -> str:
            return ("" if conv is None else f", {conv.fields(with_u)}") + spread + ay

        if self.status == "not_reached":
            return f"{head} not reached up to {self.max_speed:.2f} m/s{rev} ({tol}{more(False)})"
        if self.status == "below_slowest":
            return (
                f"{head} below {abs(self.hi):.2f} m/s{rev} ({tol}, exceeded at the slowest "
                f"speed{more(False)})"
            )
        return (
            f"{head} {abs(self.speed):.2f} m/s{rev} ({tol}, "
            f"between {abs(self.lo):.2f} and {abs(self.hi):.2f} m/s{more(True)})"
        )

    def to_dict(self) -> dict[str, Any]:
        d = {
            "engine": self.engine,
            "status": self.status,
            "limit": self.speed,
            "lower": self.lo,
            "upper": self.hi,
            "tolerance": self.tolerance,
            "max_speed": self.max_speed,
            "peak_ay_mu_g": self.peak_ay_mu_g,
            "peak_slip_deg": self.peak_slip_deg,
            "line": self.line(),
        }
        if self.convergence is not None:
            d.update(self.convergence.to_dict())
        if self.settings_spread is not None:
            d["settings_spread"] = self.settings_spread.to_dict()
        return d


@dataclass
class SweepResult:
    rows: list[SweepRow]
    limits: dict[str, LimitSpeed]  # per engine
    exact: dict[float, Trajectory]  # per direction of travel (+1.0 / -1.0)
    runs: dict[tuple[str, float], Trajectory] = field(default_factory=dict)  # decimated
    #: Per (engine, speed): the runs at the converge steps and their extrapolation.
    convergence: dict[tuple[str, float], Any] = field(default_factory=dict)
    #: The runs of the settings spread (kind ``spread``), in completion order.
    spread_rows: list[SweepRow] = field(default_factory=list)

    @property
    def engines(self) -> tuple[str, ...]:
        return tuple(self.limits)

    @property
    def grid(self) -> list[SweepRow]:
        return sorted((r for r in self.rows if r.kind == "grid"), key=lambda r: (r.engine, r.speed))

    @property
    def refinement(self) -> list[SweepRow]:
        """The runs of the limits' refinement (two speeds per round), in completion order."""
        return [r for r in self.rows if r.kind == "refinement"]

    @property
    def at_default_step(self) -> list[SweepRow]:
        """The grid and refinement runs, at the default step."""
        return [r for r in self.rows if r.kind in ("grid", "refinement")]

    @property
    def converge_rows(self) -> list[SweepRow]:
        """The runs of the step-converged search (kind ``converge``), in completion order."""
        return [r for r in self.rows if r.kind == "converge"]

    def lines(self) -> list[str]:
        return [lim.line() for lim in self.limits.values()]

    def report_lines(self, tolerance: float, converged: bool) -> list[str]:
        """The runs at the default step, the step convergence (if ``converged``) and the
        limit lines: what ``trailer-xval sweep`` prints after :meth:`SweepSetup.lines`."""
        tables = [table(self.at_default_step)]
        if converged:
            tables.append(convergence_table(self, tolerance))
        return [*tables, *self.lines()]

    def bracketing_runs(self, converged: bool) -> dict[str, list[dict[str, Any]]]:
        """Per engine, the runs whose speed lies inside its final bracket, by speed: the
        step-converged points if ``converged``, else the default step's rows."""
        out = {}
        for e, lim in self.limits.items():
            lo, hi = lim.lo, lim.hi

            def inside(v, lo=lo, hi=hi):
                return lo is not None and hi is not None and min(lo, hi) <= v <= max(lo, hi)

            if converged:
                out[e] = [
                    c.to_dict()
                    for (ce, v), c in sorted(self.convergence.items(), key=lambda kv: abs(kv[0][1]))
                    if ce == e and inside(v)
                ]
            else:
                out[e] = [
                    r.to_dict()
                    for r in sorted(self.rows, key=lambda r: abs(r.speed))
                    if r.engine == e and inside(r.speed)
                ]
        return out

    def to_json(self, header: dict[str, Any]) -> dict[str, Any]:
        """The complete sweep's JSON: ``header`` (:meth:`SweepSetup.header`) and the runs,
        the step convergence, the bracketing runs and the limits."""
        return header | {
            "complete": True,
            "grid": [r.to_dict() for r in self.grid],
            "refinement": [r.to_dict() for r in self.refinement],
            "converge_runs": [r.to_dict() for r in self.converge_rows],
            "convergence": [
                c.to_dict()
                for _, c in sorted(
                    self.convergence.items(), key=lambda kv: (kv[0][0], abs(kv[0][1]))
                )
            ],
            "bracketing_runs": self.bracketing_runs(bool(header["converge_steps"])),
            "limits": {e: lim.to_dict() for e, lim in self.limits.items()},
        }


@dataclass(frozen=True)
class SweepSetup:
    """What a sweep is run on, for its JSON header and the first lines of its report."""

    params: VehicleParams
    gains: Any  # kinematic.driver.Gains
    guide: str  # the driver's guide point
    steering: Steering
    scenario: Scenario  # at the first speed; the JSON leaves the speed out
    speeds: tuple[float, ...]
    settings: Any  # physics.settings.PhysicsSettings
    build: VehicleBuild
    engines: tuple[str, ...]
    tolerance: float
    converge_steps: tuple[int, ...] | None  # None: the default step only

    @property
    def default_steps(self) -> int:
        """Steps per second of the default time step."""
        return round(1.0 / self.settings.rig.time_step)

    def header(self) -> dict[str, Any]:
        """The JSON's inputs, written before the first run and again with the results."""
        from compare.provenance import versions

        build = self.build
        return {
            "params": self.params.to_dict(),
            "gains": self.gains.to_dict(),
            "steering": self.steering.to_dict(),
            "scenario": {k: v for k, v in self.scenario.to_dict().items() if k != "speed"},
            "speeds": list(self.speeds),
            "engines": list(self.engines),
            "tolerance": self.tolerance,
            "default_steps_per_s": self.default_steps,
            "converge_steps": list(self.converge_steps) if self.converge_steps else None,
            "physics_settings": self.settings.to_record(),
            "build": build.to_dict(),
            "masses_kg": {
                "tractor": build.tractor_total_mass,
                "trailer": build.trailer_total_mass,
            },
            "reference": "exact no-slip kinematic model (speed-invariant in s, computed once "
            "per direction)",
            "metric": "max cross-track deviation of A, B, D from the exact model (m)",
            "versions": versions(),
        }

    def lines(self) -> list[str]:
        """The report's first lines: the driver, the scenario, each engine's settings, the
        masses and the steps."""
        from campaigns.report import engine_line, gains_line, scenario_line

        sc, build = self.scenario, self.build
        out = [
            "Rigid bodies vs the exact no-slip kinematic model, max cross-track deviation",
            f"  driver: {gains_line(self.gains)}, guide {self.guide}; "
            f"{scenario_line(sc)}, {sc.distance} m, start {sc.start}",
            *(f"  {e}: {engine_line(self.settings, e)}" for e in self.engines),
            f"  masses: tractor {build.tractor_total_mass:g} kg, "
            f"trailer {build.trailer_total_mass:g} kg",
        ]
        if self.converge_steps:
            near = "/".join(map(str, self.converge_steps))
            out.append(
                f"  runs at {self.default_steps} steps per s, and near each limit at {near} "
                "steps per s"
            )
        return out


def find_limit(
    rows: Sequence[SweepRow], tolerance: float
) -> tuple[SweepRow | None, SweepRow | None]:
    """Last passing and first failing row, in order of |speed|, of one direction of travel
    (and one engine: pass that engine's rows).

    The forward speeds are used if there are any, else the reverse ones.
    """
    fwd = [r for r in rows if r.speed > 0]
    use = sorted(fwd or list(rows), key=lambda r: abs(r.speed))
    last_pass = None
    for r in use:
        if r.exceeds(tolerance):
            return last_pass, r
        last_pass = r
    return last_pass, None


def _limit_from(
    lo: SweepRow | None, hi: SweepRow | None, tol: float, vmax: float, engine: str
) -> LimitSpeed:
    if hi is None:
        return LimitSpeed(False, None, lo.speed if lo else None, None, tol, vmax, engine)
    if lo is None:
        return LimitSpeed(True, None, None, hi.speed, tol, vmax, engine)
    speed = 0.5 * (lo.speed + hi.speed)
    if hi.status == "ok" and math.isfinite(hi.worst) and hi.worst > lo.worst:
        frac = (tol - lo.worst) / (hi.worst - lo.worst)
        speed = lo.speed + min(1.0, max(0.0, frac)) * (hi.speed - lo.speed)
    return LimitSpeed(True, speed, lo.speed, hi.speed, tol, vmax, engine)


def crossing(lo_v: float, lo_f: float, hi_v: float, hi_f: float, hi_ok: bool, tol: float):
    """Where the figure crosses ``tol`` between two speeds: linear interpolation when the
    upper end is a finished run whose figure rises, else the middle of the bracket."""
    if hi_ok and math.isfinite(hi_f) and hi_f > lo_f:
        frac = (tol - lo_f) / (hi_f - lo_f)
        return lo_v + min(1.0, max(0.0, frac)) * (hi_v - lo_v)
    return 0.5 * (lo_v + hi_v)


def _refine_search(lo: SweepRow | None, hi: SweepRow | None, tol: float):
    """Trisection of one engine's bracket at the default step, as a generator: it yields
    the two speeds of a round, is sent {speed: SweepRow}, and returns (lo, hi)."""
    while lo is not None and hi is not None and abs(hi.speed - lo.speed) > BRACKET:
        k = SECTION_POINTS
        vs = [lo.speed + (hi.speed - lo.speed) * (j + 1) / (k + 1) for j in range(k)]
        got = yield vs
        for v in vs:
            if got[v].exceeds(tol):  # the first failing point becomes the new hi
                hi = got[v]
                break
            lo = got[v]
    return lo, hi


def _converged_search(
    lo: float | None,
    hi: float | None,
    ladder: Sequence[float],
    tol: float,
    refine: bool = True,
    bracket: float = BRACKET,
    lower_first: bool = False,
):
    """The step-converged bracket of one engine, as a generator.

    It yields the speeds it needs evaluated at the converge steps and is sent back a dict
    {speed: Convergence}; it returns (lo, hi), each a Convergence or None. It starts from
    the first bracket, the grid's at the default step (``lo`` the last passing speed, None
    if the slowest fails; ``hi`` the first failing one, None if none fails), moves along
    the grid ``ladder`` (speeds in order of |V|) while the converged figures put the
    crossing outside it, then refines by trisection to ``bracket`` (:data:`BRACKET`). The
    settings spread runs the same search on default-step rows (:func:`_settings_spread`).
    With ``lower_first`` it runs the lower end alone first and the upper one only where the
    lower passes (for a start next to the crossing, a refined bracket: one run at the
    converge steps fewer where the converged crossing lies below it).
    """

    def below(v: float) -> float | None:
        lower = [u for u in ladder if abs(u) < abs(v)]
        return lower[-1] if lower else None

    def above(v: float) -> float | None:
        higher = [u for u in ladder if abs(u) > abs(v)]
        return higher[0] if higher else None

    if lower_first and lo is not None and hi is not None:
        # The lower end alone first: where its figure exceeds, the upper end is not needed
        # (the loop below moves down from it), one run at the converge steps saved.
        c_lo = (yield [lo])[lo]
        c_hi = None if c_lo.exceeds(tol) else (yield [hi])[hi]
    else:
        got = yield [v for v in (lo, hi) if v is not None]
        c_lo = got.get(lo) if lo is not None else None
        c_hi = got.get(hi) if hi is not None else None

    while c_lo is not None and c_lo.exceeds(tol):  # the crossing is lower: move down
        c_hi, v = c_lo, below(c_lo.speed)
        c_lo = None if v is None else (yield [v])[v]
    while c_hi is not None and not c_hi.exceeds(tol):  # the crossing is higher: move up
        c_lo, v = c_hi, above(c_hi.speed)
        c_hi = None if v is None else (yield [v])[v]
    if c_lo is None and c_hi is None:  # below the slowest speed, which was never run
        v = ladder[0]
        c_hi = (yield [v])[v]
    while (
        refine and c_lo is not None and c_hi is not None and abs(c_hi.speed - c_lo.speed) > bracket
    ):
        k = SECTION_POINTS
        a, b = c_lo.speed, c_hi.speed
        vs = [a + (b - a) * (j + 1) / (k + 1) for j in range(k)]
        got = yield vs
        for v in vs:  # the first failing point becomes the new hi
            if got[v].exceeds(tol):
                c_hi = got[v]
                break
            c_lo = got[v]
    return c_lo, c_hi


def _slope(evaluated: Sequence, at: float) -> float | None:
    """d(figure)/d|V| at speed ``at``: the least-squares line through the finished
    step-converged figures within :data:`SLOPE_WINDOW` of it (None with fewer than two).
    Against |V|, so that the figure rises with speed in reverse too."""
    pts = [
        (abs(c.speed), c.figure)
        for c in evaluated
        if not c.failed and abs(c.speed - at) <= SLOPE_WINDOW
    ]
    if len(pts) < 2:
        return None
    v = np.array([q[0] for q in pts])
    f = np.array([q[1] for q in pts])
    return float(np.polyfit(v, f, 1)[0])


def _converged_limit(
    c_lo,
    c_hi,
    tol: float,
    vmax: float,
    engine: str,
    steps,
    default: LimitSpeed,
    default_n: int,
    evaluated: Sequence = (),
) -> LimitSpeed:
    """The LimitSpeed of a step-converged bracket, with its uncertainty U.

    ``U = sqrt((half the bracket)^2 + (GCI / slope)^2)``: the GCI is the larger of the two
    bracket ends' (their worst point's), the slope that of the step-converged figure
    against speed at the crossing (:func:`_slope` over ``evaluated``). Where the figure
    does not rise there (slope <= 0 or undefined), the GCI cannot be turned into speed
    and U is half the bracket; ``gci_speed`` is then None.
    """
    ends = [c for c in (c_hi, c_lo) if c is not None]
    bad = next((c for c in ends if not c.converged), None)
    verdict = bad.verdict if bad else ends[0].verdict
    four = [c for c in (c_lo, c_hi) if c is not None and c.stability]
    four_level = None
    if four:
        four_level = {
            "steps": list(four[0].levels),
            "allowed_spread": P_STABLE_SPREAD,
            "ends": [
                {
                    "speed": c.speed,
                    "agree": not c.unstable,
                    "order_stability": {p: st.to_dict() for p, st in c.stability.items()},
                }
                for c in four
            ],
        }

    def conv(u=None, half=None, gci_v=None, gci=None, slope=None) -> StepConvergence:
        return StepConvergence(
            tuple(steps), bad is None, verdict, u, half, gci_v, gci, slope, default, default_n,
            bad.why if bad else "", four_level,
        )  # fmt: skip

    if c_hi is None:
        return LimitSpeed(False, None, c_lo.speed, None, tol, vmax, engine, conv())
    if c_lo is None:
        return LimitSpeed(True, None, None, c_hi.speed, tol, vmax, engine, conv())
    speed = crossing(c_lo.speed, c_lo.figure, c_hi.speed, c_hi.figure, not c_hi.failed, tol)
    half = 0.5 * abs(c_hi.speed - c_lo.speed)
    gcis = [c.gci for c in (c_lo, c_hi) if not c.failed]
    gci = max(gcis) if gcis else None
    slope = _slope(list(evaluated) or [c_lo, c_hi], speed)
    gci_v = gci / slope if gci is not None and slope is not None and slope > 0 else None
    u = math.hypot(half, gci_v) if gci_v is not None else half
    return LimitSpeed(
        True, speed, c_lo.speed, c_hi.speed, tol, vmax, engine, conv(u, half, gci_v, gci, slope)
    )


def _fine_ladder(lo: float | None, hi: float | None, ladder: Sequence[float]) -> list[float]:
    """The speeds a search started from a refined bracket moves along: steps of the
    bracket's width out from it (up to :data:`FINE_MOVES` each way), then the grid's
    speeds beyond, in order of |V|. Without both ends, the grid itself."""
    if lo is None or hi is None:
        return list(ladder)
    w = hi - lo
    fine = [lo - j * w for j in range(FINE_MOVES, 0, -1)] + [lo, hi]
    fine += [hi + j * w for j in range(1, FINE_MOVES + 1)]
    fine = [v for v in fine if abs(v) >= abs(ladder[0]) and v * lo > 0]
    a, b = min(fine, key=abs), max(fine, key=abs)
    out = [v for v in ladder if abs(v) < abs(a)] + fine + [v for v in ladder if abs(v) > abs(b)]
    return sorted(out, key=abs)


def _coarser_level(steps: Sequence[int]) -> int | None:
    """Steps per second one level coarser than ``steps`` (``steps[0] / r``), for the
    four-level check of the bracket ends: 240 for 480/960/1920. None where ``steps`` has
    four levels already, or the coarser level is not a whole number of steps per second
    of at least 20 (the lowest :func:`study.verification.check_steps` allows)."""
    if len(steps) >= 4:
        return None
    n0 = steps[0] * steps[0] / steps[1]
    return round(n0) if n0 >= 20 and abs(n0 - round(n0)) < 1e-9 * n0 else None


def run_sweep(
    speeds: Sequence[float],
    scenario: Scenario,
    params: VehicleParams,
    steering: Steering,
    physics_settings=None,
    build=None,
    *,
    engines: Sequence[str] | None = None,
    tolerance: float = DEFAULT_TOLERANCE,
    jobs: int | None = None,
    refine: bool = True,
    on_row: Callable[[SweepRow], None] | None = None,
    progress: bool = True,
    keep_runs: bool = False,
    executor: cf.Executor | None = None,
    converge_steps: Sequence[int] | None = None,
    tyre=None,
    settings_spread: bool = False,
    converge_from: str = "grid",
    grid_chunk: int | None = None,
    measure: Callable[[Trajectory, Trajectory | None], dict[str, Any]] = measure,
    tag: tuple[tuple[str, Any], ...] = (),
) -> SweepResult:
    """Run each engine at each speed against the exact model; find each engine's limit.

    Parameters
    ----------
    speeds : sequence of float
        Grid speeds, m/s (negative for reverse).
    scenario : Scenario
        Template; its speed is replaced by each grid speed.
    engines : sequence of str, optional
        Engines of :data:`physics.engine.ENGINES` (aliases accepted); all by default (None).
        Empty, with a ``tyre``: the dynamic model alone.
    tolerance : float
        Max cross-track deviation allowed, m.
    jobs : int, optional
        Worker processes (default: the CPU count) when no ``executor`` is given; 1 runs in
        this process.
    refine : bool
        Refine each limit between the last passing and the first failing grid speed
        (rows of kind ``"refinement"``); False stops at the grid.
    on_row : callable, optional
        Called in the main process with each row as it completes.
    keep_runs : bool
        Bring each run back decimated (for Rerun) in :attr:`SweepResult.runs`.
    executor : concurrent.futures.Executor, optional
        Run the cases on this executor instead of a process pool of ``jobs``.
    converge_steps : sequence of int, optional
        Steps per second (three or more, constant ratio): find each limit again on the
        step-converged figure (:mod:`campaigns.converge`), starting from the bracket found
        at the default step. Only the speeds near the limit are run at these steps (rows
        of kind ``"converge"``); the others keep the default step.
    tyre : physics.dynamic.TyreLaw, optional
        Sweep the linear-tyre dynamic model too, with this law (model ``dynamic``; it has
        no time step, so it is never step-converged).
    settings_spread : bool
        Find each engine's limit again at the default step with each of its
        :func:`settings_variants` (rows in :attr:`SweepResult.spread_rows`), and put the
        lowest and highest in :attr:`LimitSpeed.settings_spread`.
    converge_from : str
        Where the step-converged search starts: ``"grid"`` (the grid's bracket, both
        searches in the same batches) or ``"refined"`` (the default step's refined
        bracket, once that search has ended, moving by the bracket's width: fewer runs at
        the converge steps where each costs many, as at the tyre contact's low speeds).
    grid_chunk : int, optional
        Run the grid this many speeds at a time, slowest first, and stop after the chunk
        in which every model exceeds the tolerance (None: the whole grid in one batch).
    measure : callable
        ``measure(trajectory, reference) -> figures`` of each run (:data:`study.runner.
        Measure`; picklable, it travels to the workers): the cross-track deviation over the
        whole run by default (:func:`compare.runs.measure`). A search measured otherwise
        must say so in ``tag``: the case's key, and so the journal, covers the tag only.
    tag : tuple of (str, value)
        Labels added to every case of the grid and the refinement (part of their key).
    """
    if converge_from not in CONVERGE_FROM:
        raise InputError(
            f"converge_from = {converge_from!r} is not allowed: must be one of {CONVERGE_FROM}"
        )
    chosen = engine_names() if engines is None else engines
    names = tuple(dict.fromkeys(canonical_engine(e) for e in chosen))
    names = (*names, DYNAMIC) if tyre is not None else names
    if not names:
        raise InputError("engines = () is not allowed without a tyre: nothing to sweep")
    jobs = jobs or os.cpu_count() or 1
    if not 1 <= jobs <= MAX_JOBS:
        raise InputError(f"jobs = {jobs!r} is not allowed: must be in [1, {MAX_JOBS}]")
    sweep = _Sweep(
        scenario, params, steering, physics_settings or PhysicsSettings(),
        build or VehicleBuild(), names, tyre, converge_steps,
        keep="decimated" if keep_runs else "none", on_row=on_row, progress=progress,
        converge_from=converge_from, grid_chunk=grid_chunk, measure=measure, tag=tag,
    )  # fmt: skip
    with contextlib.ExitStack() as stack:
        if executor is None and jobs > 1:  # one job: every case in this process
            workers = min(jobs, max(len(speeds) * len(names), SECTION_POINTS * len(names)))
            executor, _ = stack.enter_context(open_executor(workers))
        sweep.executor = executor
        limits, ladder = sweep.limits(speeds, tolerance, refine)
        if settings_spread:
            limits = sweep.with_spread(limits, ladder, tolerance, max(abs(v) for v in speeds))
    return sweep.result(limits, speeds)


class _Sweep:
    """One sweep's runs as they arrive, and the phases that ask for them: the grid, the
    searches of every engine advanced together one batch a round, and the four-level check.

    Each batch draws its own progress bar, whose total is the batch's run count (known
    when it starts).
    """

    def __init__(
        self, scenario, params, steering, settings, build, names, tyre, converge_steps, *,
        keep: str, on_row, progress: bool, converge_from: str = "grid",
        grid_chunk: int | None = None, measure=measure, tag=(),
    ) -> None:  # fmt: skip
        self.converge_from, self.grid_chunk = converge_from, grid_chunk
        self.scenario, self.params, self.steering = scenario, params, steering
        self.settings, self.build, self.names, self.tyre = settings, build, names, tyre
        self.converge_steps = converge_steps
        self.keep, self.on_row, self.progress = keep, on_row, progress
        self.measure, self.tag = measure, tuple(tag)
        self.rigid = [n for n in names if n != DYNAMIC]
        self.executor: cf.Executor | None = None
        self.rows: list[SweepRow] = []
        self.runs: dict[tuple[str, float], Trajectory] = {}
        self.convergence: dict[tuple[str, float], Convergence] = {}
        self.spread_rows: list[SweepRow] = []
        self._bar = _NoBar()
        self._rounds = 0

    def case(self, engine: str, v: float, kind: str) -> Case:
        return Case(
            engine, dataclasses.replace(self.scenario, speed=v), self.params, self.steering,
            self.settings, self.build, keep=self.keep, tag=(("kind", kind), *self.tag),
            tyre=self.tyre if engine == DYNAMIC else None,
        )  # fmt: skip

    def on_result(self, result: CaseResult) -> None:
        row = SweepRow.from_result(result)
        self.rows.append(row)
        if result.trajectory is not None:
            self.runs[(row.engine, row.speed)] = result.trajectory
        if self.on_row:
            self.on_row(row)
        self._bar.update(1)

    def _run(self, cases: list[Case], phase: str) -> list[SweepRow]:
        """Run ``cases`` (longest first, so that the pool is never left with one long tail)
        under a bar of their own; the rows they made."""
        cases.sort(key=lambda c: -c.scenario.duration / c.settings.rig.time_step)
        n = len(self.rows)
        self._bar = _progress(len(cases), self.progress, f"sweep: {phase}")
        try:
            run_cases(cases, self.executor, self.on_result, measure=self.measure)
        finally:
            self._bar.close()
            self._bar = _NoBar()
        return self.rows[n:]

    def run_batch(self, batch: list[tuple[str, float]], kind: str, conv=()) -> dict:
        """Run ``batch`` at the default step and each (engine, speed) of ``conv`` at the
        converge steps, all in one batch; return {(engine, speed): SweepRow} of the former
        and put a Convergence per entry of ``conv`` in ``convergence``."""
        cases = [self.case(e, v, kind) for e, v in batch]
        for e, v in conv:
            cases += convergence_cases(
                e, dataclasses.replace(self.scenario, speed=v), self.params, self.steering,
                self.settings, self.build, self.converge_steps,
            )  # fmt: skip
        if kind == "grid":
            phase = "grid"
        else:
            self._rounds += 1
            phase = f"search round {self._rounds}"
        new = self._run(cases, phase)
        at = {(r.engine, r.speed, r.steps): r for r in new if r.kind == "converge"}
        for e, v in conv:
            self.convergence[(e, v)] = Convergence(
                e, v, tuple(self.converge_steps),
                tuple(at[(e, v, m)] for m in self.converge_steps),
                formal_order(e, self.settings),
            )  # fmt: skip
        return {(r.engine, r.speed): r for r in new if r.kind == kind}

    def four_level(self, ends: dict[str, tuple]) -> dict[str, tuple]:
        """Each bracket end with the coarser level (steps[0] / r) added for the four-level
        check: the default step's row at that speed where the sweep ran one, else a run of
        kind ``converge`` at that step (all in one batch)."""
        n0 = _coarser_level(self.converge_steps)
        if n0 is None:
            return ends
        have = {(r.engine, r.speed): r for r in self.rows if r.kind != "converge" and r.steps == n0}
        need = [
            (e, c.speed)
            for e, pair in ends.items()
            for c in pair
            if c is not None and not c.failed and (e, c.speed) not in have
        ]
        cases = [
            case
            for e, v in dict.fromkeys(need)
            for case in convergence_cases(
                e, dataclasses.replace(self.scenario, speed=v), self.params, self.steering,
                self.settings, self.build, [n0],
            )
        ]  # fmt: skip
        if cases:
            have |= {(r.engine, r.speed): r for r in self._run(cases, "four-level check")}

        def add(c):
            if c is None or c.failed:
                return c
            return dataclasses.replace(c, coarser=have[(c.engine, c.speed)])

        return {e: tuple(add(c) for c in pair) for e, pair in ends.items()}

    def _advance(self, searches: dict) -> dict:
        """Every search's rounds, all engines' in one batch a round; their final values."""
        pending, final = {}, {}
        for key, gen in searches.items():
            try:
                pending[key] = next(gen)
            except StopIteration as stop:  # nothing to refine
                final[key] = stop.value
        while pending:
            plain = [(e, v) for (k, e), vs in pending.items() if k == "refinement" for v in vs]
            conv = [
                (e, v)
                for (k, e), vs in pending.items()
                if k == "converge"
                for v in vs
                if (e, v) not in self.convergence
            ]
            got = self.run_batch(plain, "refinement", list(dict.fromkeys(conv)))
            nxt = {}
            for key, vs in pending.items():
                k, e = key
                src = got if k == "refinement" else self.convergence
                try:
                    nxt[key] = searches[key].send({v: src[(e, v)] for v in vs})
                except StopIteration as stop:
                    final[key] = stop.value
            pending = nxt
        return final

    def grid(self, speeds, tolerance: float) -> dict:
        """The grid's rows, {(model, speed): SweepRow}: in one batch, or with
        ``grid_chunk`` in chunks of that many speeds in order of |V|, stopping after the
        chunk in which every model has exceeded the tolerance (one direction of travel
        only; the first crossing, which the bracket is, is the same either way)."""
        chunk = self.grid_chunk
        if not chunk or len({v > 0 for v in speeds}) > 1:
            return self.run_batch([(e, v) for e in self.names for v in speeds], "grid")
        order, rows = sorted(speeds, key=abs), {}
        for i in range(0, len(order), chunk):
            rows |= self.run_batch([(e, v) for e in self.names for v in order[i : i + chunk]],
                                   "grid")  # fmt: skip
            if all(any(r.exceeds(tolerance) for (m, _), r in rows.items() if m == e)
                   for e in self.names):  # fmt: skip
                break
        return rows

    def limits(self, speeds, tolerance: float, refine: bool):
        """Each model's limit: the grid, then the searches (refinement at the default step
        and, with converge steps, on the step-converged figure with its four-level check).
        Returns ({model: LimitSpeed}, the grid ladder of speeds in order of |V|)."""
        grid = self.grid(speeds, tolerance)
        fwd = [v for v in speeds if v > 0]
        ladder = sorted(fwd or list(speeds), key=abs)
        brackets, searches = {}, {}
        for e in self.names:
            brackets[e] = find_limit([r for r in grid.values() if r.engine == e], tolerance)
            if refine:
                searches[("refinement", e)] = _refine_search(*brackets[e], tolerance)
            if self.converge_steps and e != DYNAMIC and self.converge_from == "grid":
                lo, hi = brackets[e]
                searches[("converge", e)] = _converged_search(
                    lo.speed if lo else None, hi.speed if hi else None, ladder, tolerance, refine
                )
        final = self._advance(searches)
        if self.converge_steps and self.converge_from == "refined":
            later = {}
            for e in self.rigid:
                lo, hi = final.get(("refinement", e), brackets[e])
                lo_v, hi_v = (lo.speed if lo else None), (hi.speed if hi else None)
                later[("converge", e)] = _converged_search(
                    lo_v, hi_v, _fine_ladder(lo_v, hi_v, ladder), tolerance, refine,
                    lower_first=True,
                )  # fmt: skip
            final |= self._advance(later)
        vmax = max(abs(v) for v in speeds)
        limits = {
            e: _limit_from(*final.get(("refinement", e), brackets[e]), tolerance, vmax, e)
            for e in self.names
        }
        if self.converge_steps:
            default_n = round(1.0 / self.settings.rig.time_step)
            ends = self.four_level({e: final[("converge", e)] for e in self.rigid})
            for e in self.rigid:
                evaluated = [c for (ce, _), c in self.convergence.items() if ce == e]
                limits[e] = _converged_limit(
                    *ends[e], tolerance, vmax, e, self.converge_steps, limits[e], default_n,
                    evaluated,
                )  # fmt: skip
        return limits, ladder

    def with_spread(self, limits: dict, ladder, tolerance: float, vmax: float) -> dict:
        """Each engine's limit with the spread over its own settings (:func:`_settings_spread`)."""
        spreads, self.spread_rows = _settings_spread(
            self.rows, self.rigid, ladder, tolerance, vmax, self.scenario, self.params,
            self.steering, self.settings, self.build, self.executor,
        )  # fmt: skip
        return {
            e: dataclasses.replace(lim, settings_spread=spreads[e]) if e in spreads else lim
            for e, lim in limits.items()
        }

    def result(self, limits: dict[str, LimitSpeed], speeds) -> SweepResult:
        """The sweep's result: each limit with the peak a_y / (mu g) at it, and the exact
        model's reference run per direction of travel. mu is the friction setting (with the
        tyre contact, the tyre's), and for the dynamic model on the brush law its tyres'
        (the rear axle's) friction. With each, the largest axle's peak slip at the limit."""
        rig = self.settings.rig
        mu_g = (rig.friction if rig.tyre is None else rig.tyre.friction) * 9.81
        tyre_mu = getattr(getattr(self.tyre, "rear", None), "friction", None)
        limits = {
            e: dataclasses.replace(
                lim,
                peak_ay_mu_g=_ay_at_limit(
                    self.rows, e, lim, tyre_mu * 9.81 if e == DYNAMIC and tyre_mu else mu_g
                ),
                peak_slip_deg=_slip_at_limit(self.rows, e, lim),
            )
            for e, lim in limits.items()
        }
        exact = {
            d: exact_reference(dataclasses.replace(self.scenario, speed=d), self.params,
                               self.steering)
            for d in sorted({1.0 if v > 0 else -1.0 for v in speeds})
        }  # fmt: skip
        return SweepResult(self.rows, limits, exact, self.runs, self.convergence, self.spread_rows)


def _at_limit(rows, engine: str, lim: LimitSpeed, value) -> float | None:
    """``value(row)`` at the limit speed, interpolated in |V| between the engine's
    default-step runs that ended ok and have a finite value (None without a limit or such
    runs)."""
    if lim.speed is None:
        return None
    pts = sorted(
        (abs(r.speed), value(r))
        for r in rows
        if r.engine == engine and r.kind != "converge" and r.status == "ok"
        and math.isfinite(value(r))
    )  # fmt: skip
    if not pts:
        return None
    v, y = zip(*pts, strict=True)
    return float(np.interp(abs(lim.speed), v, y))


def _ay_at_limit(rows, engine: str, lim: LimitSpeed, mu_g: float) -> float | None:
    """Peak a_y of B over mu g at the limit speed (:func:`_at_limit`)."""
    ay = _at_limit(rows, engine, lim, lambda r: r.peak_ay)
    return None if ay is None else ay / mu_g


def _largest_slip(row) -> float:
    """The largest axle's peak |slip| of a row, deg (nan where the run reports none)."""
    slips = [abs(x) for x in row.peak_slip_deg.values() if math.isfinite(x)]
    return max(slips) if slips else math.nan


def _slip_at_limit(rows, engine: str, lim: LimitSpeed) -> float | None:
    """The largest axle's peak |slip| at the limit speed, deg (:func:`_at_limit`)."""
    return _at_limit(rows, engine, lim, _largest_slip)


#: m/s: the width to which each settings variant's limit is refined, the default's
#: :data:`BRACKET`. With it the spread adds 64-83 runs at the default step to the main job,
#: about a quarter of its CPU time (58 s -> 68 s user+sys on 2 cores, measured); a coarser
#: bracket is the lever if the main job has to be faster.
SPREAD_BRACKET = BRACKET


@dataclass(frozen=True)
class SettingVariant:
    """One engine setting moved to one end of its range, all others at their defaults.

    Attributes
    ----------
    engine : str
        The engine whose setting this is.
    setting : str
        The setting's name (the field of :mod:`physics.settings` or
        :class:`physics.rig.VehicleBuild` it changes).
    value : float
        The setting's value at this end, in the setting's units.
    label : str
        The end as printed, for example ``x3`` or ``0.01 s``.
    settings, build
        The full settings and build of the variant's runs.
    """

    engine: str
    setting: str
    value: float
    label: str
    settings: Any = field(repr=False, compare=False)
    build: Any = field(repr=False, compare=False)


def settings_variants(engine: str, settings, build) -> list[SettingVariant]:
    """The one-at-a-time ends of each of ``engine``'s numerical contact settings.

    MuJoCo: the ``solref`` time constant at 0.01 and 0.04 s (its damping ratio kept), and
    the steering servo gain ``steer_kp`` x1/3 and x3. PyBullet: the contact stiffness x0.3
    and x3 with the damping scaled by sqrt of the same factor, which keeps the damping ratio
    c / (2 sqrt(k m)) of a spring-damper (Rao, Mechanical Vibrations, 5th ed., 2011,
    section 2.6), and the steering motor force (``VehicleBuild.steer_effort``, the
    ``force`` of the position motors) x1/3 and x3. Other models: none.
    """
    rp = dataclasses.replace
    out = []
    if engine == "mujoco":
        mj = settings.mujoco
        for tc in (0.01, 0.04):  # s, the range (issue 19, section 3)
            s = rp(settings, mujoco=rp(mj, solref=(tc, mj.solref[1])))
            out.append(SettingVariant(engine, "solref[0]", tc, f"{tc:g} s", s, build))
        for f, lab in ((1 / 3, "x1/3"), (3.0, "x3")):
            s = rp(settings, mujoco=rp(mj, steer_kp=mj.steer_kp * f))
            out.append(SettingVariant(engine, "steer_kp", mj.steer_kp * f, lab, s, build))
    elif engine == "pybullet":
        pbs = settings.pybullet
        for f, lab in ((0.3, "x0.3"), (3.0, "x3")):
            s = rp(
                settings,
                pybullet=rp(
                    pbs,
                    contact_stiffness=pbs.contact_stiffness * f,
                    contact_damping=pbs.contact_damping * math.sqrt(f),
                ),
            )
            k = pbs.contact_stiffness * f
            out.append(SettingVariant(engine, "contact_stiffness", k, lab, s, build))
        for f, lab in ((1 / 3, "x1/3"), (3.0, "x3")):
            b = rp(build, steer_effort=build.steer_effort * f)
            out.append(SettingVariant(engine, "steer_effort", b.steer_effort, lab, settings, b))
    return out


@dataclass(frozen=True)
class SettingsSpread:
    """The limit at the default step over an engine's settings, one at a time.

    Attributes
    ----------
    variants : tuple of (SettingVariant, LimitSpeed)
        Each variant and the limit found with it (``status`` ``found``, ``not_reached``
        or ``below_slowest``), with the status of the run that ended its search
        (``failures``) where that run did not end ok.
    failures : tuple of str
        Per variant: "" or the status of the first failing run when it ended early.
    bracket : float
        m/s, the width to which each variant's limit was refined.
    """

    variants: tuple[tuple[SettingVariant, LimitSpeed], ...]
    failures: tuple[str, ...]
    bracket: float

    @property
    def found(self) -> list[float]:
        return [abs(lim.speed) for _, lim in self.variants if lim.status == "found"]

    @property
    def lo(self) -> float | None:
        """The lowest limit found, m/s (None if no variant found one)."""
        return min(self.found) if self.found else None

    @property
    def hi(self) -> float | None:
        """The highest limit found, m/s (None if no variant found one)."""
        return max(self.found) if self.found else None

    @staticmethod
    def _without_number(v: SettingVariant, lim: LimitSpeed, why: str) -> str | None:
        """What a variant without a limit says in place of its number (None if it has one)."""
        end = f" ({why})" if why else ""
        if lim.status == "not_reached":
            return f"{v.setting} {v.label}: not reached up to {lim.max_speed:.2f} m/s"
        if lim.status == "below_slowest":
            return f"{v.setting} {v.label}: below {abs(lim.hi):.2f} m/s{end}"
        return None

    def fields(self) -> str:
        """``settings a-b m/s (one at a time, default step)``, with each variant without a
        limit said in place of its number."""
        notes = [
            n
            for (v, lim), why in zip(self.variants, self.failures, strict=True)
            if (n := self._without_number(v, lim, why))
        ]
        span = "no limit found" if self.lo is None else f"{self.lo:.2f}-{self.hi:.2f} m/s"
        return f"settings {span} (one at a time, default step{''.join('; ' + n for n in notes)})"

    def to_dict(self) -> dict[str, Any]:
        return {
            "lo": self.lo,
            "hi": self.hi,
            "bracket": self.bracket,
            "definition": "one setting at a time, at each end of its range, at the default step",
            "variants": [
                {
                    "setting": v.setting,
                    "value": v.value,
                    "end": v.label,
                    "status": lim.status,
                    "limit": None if lim.speed is None else abs(lim.speed),
                    "lower": lim.lo,
                    "upper": lim.hi,
                    "failure": why or None,
                }
                for (v, lim), why in zip(self.variants, self.failures, strict=True)
            ],
        }


def _settings_spread(
    rows: Sequence[SweepRow],
    names: Sequence[str],
    ladder: Sequence[float],
    tolerance: float,
    vmax: float,
    scenario: Scenario,
    params: VehicleParams,
    steering: Steering,
    settings,
    build,
    executor: cf.Executor | None,
    on_spread_row: Callable[[SweepRow], None] | None = None,
    bracket: float = SPREAD_BRACKET,
) -> tuple[dict[str, SettingsSpread], list[SweepRow]]:
    """Each engine's limit at the default step with each of its :func:`settings_variants`.

    Each variant's search is the step-converged search's (:func:`_converged_search`) on the
    default-step rows of the variant: it starts from the engine's grid bracket at the
    default settings (``rows`` of kind ``grid``), moves along the grid ``ladder`` while the
    crossing lies outside it, and refines by trisection to ``bracket``. Every variant's
    runs of a round go in one batch on ``executor`` (rows of kind ``spread``, with the
    variant in their case's tags). Returns ({engine: SettingsSpread}, the rows).
    """
    searches, variants = {}, {}
    for e in names:
        lo, hi = find_limit([r for r in rows if r.engine == e and r.kind == "grid"], tolerance)
        for n, var in enumerate(settings_variants(e, settings, build)):
            variants[(e, n)] = var
            searches[(e, n)] = _converged_search(
                lo.speed if lo else None, hi.speed if hi else None, ladder, tolerance,
                bracket=bracket,
            )  # fmt: skip
    spread_rows: list[SweepRow] = []
    pending, final = {}, {}
    for key, gen in searches.items():
        pending[key] = next(gen)
    while pending:
        cases = []
        for (e, n), vs in pending.items():
            var = variants[(e, n)]
            for v in vs:
                cases.append(
                    Case(
                        e, dataclasses.replace(scenario, speed=v), params, steering,
                        var.settings, var.build, tag=(("kind", "spread"), ("variant", n)),
                    )
                )  # fmt: skip
        cases.sort(key=lambda c: -c.scenario.duration / c.settings.rig.time_step)
        got: dict = {}

        def on_result(result: CaseResult, got=got) -> None:
            row = SweepRow.from_result(result)
            spread_rows.append(row)
            got[(row.engine, result.case.tags["variant"], row.speed)] = row
            if on_spread_row:
                on_spread_row(row)

        run_cases(cases, executor, on_result, measure=measure)
        nxt = {}
        for (e, n), vs in pending.items():
            try:
                nxt[(e, n)] = searches[(e, n)].send({v: got[(e, n, v)] for v in vs})
            except StopIteration as stop:
                final[(e, n)] = stop.value
        pending = nxt
    out = {}
    for e in names:
        keys = [k for k in variants if k[0] == e]
        if not keys:
            continue
        pairs, why = [], []
        for k in keys:
            lo, hi = final[k]
            pairs.append((variants[k], _limit_from(lo, hi, tolerance, vmax, e)))
            why.append("" if hi is None or hi.status == "ok" else hi.status)
        out[e] = SettingsSpread(tuple(pairs), tuple(why), bracket)
    return out, spread_rows


def default_sweep(
    scenario: Scenario,
    params: VehicleParams,
    steering: Steering,
    physics_settings,
    build,
    *,
    jobs: int | None = None,
    engines: Sequence[str] | None = None,
    converge_steps: Sequence[int] | None = None,
    speeds: Sequence[float] = DEFAULT_SPEEDS,
) -> SweepResult:
    """The default speeds and tolerance: ``trailer-xval sweep --single-step`` with no other
    options, or, with ``converge_steps`` (the CLI's default is
    :data:`campaigns.converge.DEFAULT_STEPS`), ``trailer-xval sweep`` with no options;
    ``speeds`` a part of the default grid (the golden regression's)."""
    return run_sweep(
        speeds, dataclasses.replace(scenario, speed=speeds[0]), params,
        steering, physics_settings, build, tolerance=DEFAULT_TOLERANCE, jobs=jobs,
        progress=False, engines=engines, converge_steps=converge_steps,
    )  # fmt: skip


class _NoBar:
    total = 0

    def update(self, n: int) -> None:
        pass

    def refresh(self) -> None:
        pass

    def close(self) -> None:
        pass


def _progress(total: int, enabled: bool, desc: str = "sweep"):
    """A progress bar of ``total`` runs (known when it starts), or none."""
    if not enabled:
        return _NoBar()
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, unit="run", leave=False)


def table(rows: Sequence[SweepRow]) -> str:
    """The per-speed table printed by ``trailer-xval sweep``: one row per engine and speed."""
    head = (
        f"{'engine':<9} {'V (m/s)':>8} {'kind':<10} {'A (m)':>8} {'B (m)':>8} {'D (m)':>8} "
        f"{'at s (m)':>9} {'slip F/R/T (deg)':>19} {'ay (m/s2)':>9}  status"
    )
    out = [head]
    rank = {e: i for i, e in enumerate(engine_names())}
    for r in sorted(rows, key=lambda r: (rank.get(r.engine, 99), r.speed < 0, abs(r.speed))):

        def f(x, w=8, d=4):
            return f"{x:{w}.{d}f}" if x is not None and math.isfinite(x) else f"{'-':>{w}}"

        slip = "/".join(
            f"{r.peak_slip_deg.get(k, math.nan):.2f}"
            if math.isfinite(r.peak_slip_deg.get(k, math.nan))
            else "-"
            for k in AXLES
        )
        at = r.s_at_max.get(r.worst_point) if r.max_dev else None
        out.append(
            f"{r.engine:<9} {r.speed:8.3f} {r.kind:<10} {f(r.max_dev.get('A'))} "
            f"{f(r.max_dev.get('B'))} {f(r.max_dev.get('D'))} {f(at, 9, 2)} {slip:>19} "
            f"{f(r.peak_ay, 9, 3)}  {r.status}"
        )
    return "\n".join(out)


def convergence_table(result: SweepResult, tolerance: float) -> str:
    """The step-converged figures of the sweep: one row per engine and speed run at the
    converge steps, with the worst point's deviation at each step, R and its verdict, p,
    f_ext and GCI (m; none where the figure is not step-converged), and whether it is
    within the tolerance."""
    if not result.convergence:
        return ""

    def m(x, w=9, d=6):
        return f"{x:{w}.{d}f}" if x is not None and math.isfinite(x) else f"{'-':>{w}}"

    def g(x, w=6):
        return f"{x:{w}.3g}" if x is not None and math.isfinite(x) else f"{'-':>{w}}"

    steps = next(iter(result.convergence.values())).steps
    cols = " ".join(f"{f'{n}/s (m)':>10}" for n in steps)
    out = [
        f"{'engine':<9} {'V (m/s)':>8} pt {cols} {'R':>6}  {'verdict':<11} {'p':>6} "
        f"{'f_ext (m)':>9} {'GCI (m)':>9}  within {tolerance:.3f} m"
    ]
    rank = {e: i for i, e in enumerate(engine_names())}
    for (e, v), c in sorted(
        result.convergence.items(), key=lambda kv: (rank.get(kv[0][0], 99), abs(kv[0][1]))
    ):
        pt = c.worst_point or c.rows[-1].worst_point  # no extrapolation: the finest run's
        devs = " ".join(m(r.max_dev.get(pt), 10) for r in c.rows)
        w = c.worst
        verdict = c.verdict
        if w is None:
            status = "/".join(r.status for r in c.rows)
            out.append(f"{e:<9} {v:8.3f} {pt:<2} {devs} {'-':>6}  {verdict:<11} ({status})  no")
            continue
        ok = "no" if c.exceeds(tolerance) else "yes"
        out.append(
            f"{e:<9} {v:8.3f} {pt:<2} {devs} {g(w.R)}  {verdict:<11} {g(w.observed_order)} "
            f"{m(w.extrapolated)} {m(w.gci if c.converged else None)}  {ok}"
        )
    return "\n".join(out)


class CsvLog:
    """The sweep's CSV, one row appended (and flushed) as each run completes: an interrupt
    keeps every finished row, and no row is written twice."""

    def __init__(self, path: str | Path) -> None:
        self.path = output_path(path)
        self._file = self.path.open("w", newline="")
        self._writer = csv.writer(self._file)
        self._writer.writerow(SweepRow.CSV_HEADER)
        self._file.flush()

    def append(self, row: SweepRow) -> None:
        self._writer.writerow(row.csv_row())
        self._file.flush()

    def close(self) -> None:
        self._file.close()
