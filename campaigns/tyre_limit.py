"""The main job's answer for a real vehicle: each model's limit speed on one brush tyre, its
band over the tyre's measured range, and the safe-side figure a user can take away.

Every model runs the tyre of one preset (:mod:`physics.tyre_presets`): the dynamic model
with its axle law (:func:`physics.dynamic.brush_tyre`, the rigid bodies' relaxation length),
each engine with the tyre contact (:mod:`physics.tyre_contact`). The searches are
:func:`campaigns.sweep.run_sweep`'s, in this order, all on one executor:

1. the dynamic model at the preset's (k, mu), on the grid :data:`TYRE_SPEEDS` (run
   :data:`GRID_CHUNK` speeds at a time, slowest first, stopping once the tolerance is
   exceeded), refined to the sweep's bracket;
2. the dynamic model at each end of the preset's band (``band.lo``, ``band.hi``: the
   low-k and high-k (k, mu) pairs of its source). Each search starts from two speeds
   :data:`SEED_SPREAD` either side of the mid limit times ``sqrt(k_end / k_mid)``, the
   scaling of a deviation that depends on V^2 / C only (docs/tyre.md); where those two do
   not bracket the crossing it moves to the bracket next to them, twice as wide (up to
   :data:`SEED_MOVES` times), then falls back on the grid;
3. the dynamic model's integrator tolerance: the mid limit's bracket ends run again with
   ``rtol`` divided by :data:`TIGHTEN`; the crossing moves by the tolerance effect (taken
   for the band ends in proportion to their speed), and U = sqrt((half the bracket)^2 +
   effect^2). Not a GCI: the dynamic model has no step;
4. each engine at the preset's (k, mu), from two speeds :data:`SEED_SPREAD` either side of
   the dynamic model's limit (the grid where they do not bracket it), refined at the
   default step, then step-converged from that refined bracket (``converge_from=
   "refined"``: each run at 1920 steps per s of a 30 s lane change costs about 10 s);
5. one run of every model at its limit speed, kept for the Rerun recording.

The engines' band is the dynamic model's, scaled by the ratio of each engine's limit to the
dynamic model's (the time budget does not hold two more step-converged searches per
engine); their lines say so. The closing line, :meth:`TyreAnswer.closing_line`, takes the
lowest band end less its U over the three models: the safe side.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from campaigns.sweep import (
    DEFAULT_SPEEDS,
    DEFAULT_TOLERANCE,
    DYNAMIC,
    LimitSpeed,
    SweepResult,
    crossing,
    run_sweep,
)
from compare.runs import SweepRow, measure
from kinematic.driver import Steering
from kinematic.errors import InputError
from kinematic.params import Scenario, VehicleParams
from kinematic.trajectory import Trajectory
from physics.dynamic import RTOL, BrushTyre
from physics.rig import VehicleBuild
from physics.settings import PhysicsSettings
from physics.tyre_presets import TyrePreset
from study.cases import Case
from study.executors import MAX_JOBS, open_executor
from study.runner import run_cases

__all__ = [
    "SEED_SPREAD",
    "TIGHTEN",
    "TYRE_SPEEDS",
    "ModelLimit",
    "TyreAnswer",
    "band_tyre",
    "tyre_limits",
]

#: The dynamic model's grid at the preset's mid (k, mu): the sweep's own.
TYRE_SPEEDS = DEFAULT_SPEEDS
#: Relative distance of a seeded search's two first speeds from the predicted limit.
SEED_SPREAD = 0.05
#: Which engine's status a seeded search of several engines follows (the first).
_SEED_ORDER = {"below_slowest": 0, "not_reached": 1, "found": 2}
#: How often a seeded search moves its two speeds before it falls back on the grid.
SEED_MOVES = 3
#: Grid speeds run at a time; the grid stops after the chunk where every model exceeds.
GRID_CHUNK = 2
#: The factor by which the dynamic model's rtol is tightened to measure its effect.
TIGHTEN = 100.0


def band_tyre(tyre: BrushTyre, k: float, mu: float, source: str) -> BrushTyre:
    """``tyre`` with cornering coefficient ``k`` (1/rad) and friction ``mu`` on every axle
    (each axle's static load and relaxation length kept)."""

    def axle(tp):
        return dataclasses.replace(tp, cornering_coefficient=k, friction=mu)

    return dataclasses.replace(
        tyre, front=axle(tyre.front), rear=axle(tyre.rear), trailer=axle(tyre.trailer),
        source=f"{source}: k = {k:.4g} 1/rad, mu = {mu:g} on every axle",
    )  # fmt: skip


@dataclass(frozen=True)
class ModelLimit:
    """One model's limit on the tyre, with its band and its uncertainty.

    Attributes
    ----------
    model : str
        ``dynamic`` or an engine.
    limit : LimitSpeed
        At the preset's (k, mu); an engine's step-converged where it could be.
    band : tuple of (float or None)
        The limit at the band's low-k and high-k end, m/s (None: not found there).
    band_scaled : bool
        The band is the dynamic model's, scaled by this model's limit over the dynamic
        model's (the engines).
    uncertainty : float or None
        U, m/s: the dynamic model's from its integrator tolerance and its bracket
        (:attr:`tolerance_effect`), an engine's its step convergence's (None where the
        limit is not step-converged, or not found).
    band_uncertainty : tuple of (float or None)
        U at each band end (an engine's: its own U, scaled like the band).
    tolerance_effect : float or None
        The dynamic model only: how far the limit moves when rtol is tightened by
        :data:`TIGHTEN`, m/s.
    run : Trajectory or None
        The model's run at its limit speed (decimated), for the Rerun recording.
    """

    model: str
    limit: LimitSpeed
    band: tuple[float | None, float | None]
    band_scaled: bool
    uncertainty: float | None
    band_uncertainty: tuple[float | None, float | None]
    tolerance_effect: float | None = None
    run: Trajectory | None = None

    @property
    def safe_lower(self) -> float | None:
        """The lowest speed this model vouches for: its band's low end less its U. Where
        it has no U (not step-converged), the band's low end scaled from the last speed
        that passed instead of the interpolated limit, with no U."""
        lo_band, lo_u = self.band[0], self.band_uncertainty[0]
        if lo_band is None or self.limit.status != "found":
            return None
        if lo_u is not None:
            return lo_band - lo_u
        return lo_band * abs(self.limit.lo) / abs(self.limit.speed)


@dataclass(frozen=True)
class TyreAnswer:
    """The tyre section of the main job: each model's limit on the preset's tyre."""

    preset: TyrePreset
    vehicle: str
    tolerance: float
    scenario: Scenario
    limits: dict[str, ModelLimit]
    results: dict[str, SweepResult]  # "dynamic", "dynamic band lo/hi", "engines"
    rtol: float = RTOL
    steps: tuple[int, ...] | None = None

    @property
    def family(self) -> str:
        """The preset's set: ``tractor-bias`` for ``tractor-bias-mid``."""
        for end in ("-low", "-mid", "-high"):
            if self.preset.name.endswith(end):
                return self.preset.name[: -len(end)]
        return self.preset.name

    def model_line(self, m: ModelLimit) -> str:
        """``limit speed (MODEL, tyre PRESET): X m/s (tolerance T m, between a and b m/s,
        +- U m/s ..., band lo-hi m/s over k = k_lo-k_hi per rad, peak a_y A mu g, peak slip
        S deg)``; the other forms of :meth:`campaigns.sweep.LimitSpeed.line` where the
        limit is not found."""
        lim = m.limit
        head = f"limit speed ({m.model}, tyre {self.preset.name}):"
        parts = [f"tolerance {self.tolerance:.3f} m"]
        if lim.status == "found":
            parts.append(f"between {abs(lim.lo):.2f} and {abs(lim.hi):.2f} m/s")
        if m.model == DYNAMIC:
            if m.uncertainty is not None:
                parts.append(
                    f"+- {m.uncertainty:.3f} m/s (half the bracket and the integrator's "
                    f"tolerance: rtol {self.rtol:g} tightened x{TIGHTEN:g} moves it "
                    f"{m.tolerance_effect:.2g} m/s)"
                )
        elif lim.convergence is not None:
            parts.append(lim.convergence.fields(lim.status == "found"))
        lo_k, hi_k = (e.k for e in self.preset.band)
        if all(b is not None for b in m.band):
            scaled = " (the dynamic model's, scaled)" if m.band_scaled else ""
            parts.append(
                f"band {m.band[0]:.2f}-{m.band[1]:.2f} m/s{scaled} over k = {lo_k:.2f}-"
                f"{hi_k:.2f} per rad"
            )
        else:
            parts.append(f"band not found over k = {lo_k:.2f}-{hi_k:.2f} per rad")
        if lim.peak_ay_mu_g is not None:
            parts.append(f"peak a_y {lim.peak_ay_mu_g:.3f} mu g")
        if lim.peak_slip_deg is not None:
            parts.append(f"peak slip {lim.peak_slip_deg:.2f} deg")
        inner = ", ".join(parts)
        rev = " in reverse" if any(v is not None and v < 0 for v in (lim.lo, lim.hi)) else ""
        if lim.status == "not_reached":
            return f"{head} not reached up to {lim.max_speed:.2f} m/s{rev} ({inner})"
        if lim.status == "below_slowest":
            return (
                f"{head} below {abs(lim.hi):.2f} m/s{rev} ({inner}, exceeded at the slowest speed)"
            )
        return f"{head} {abs(lim.speed):.2f} m/s{rev} ({inner})"

    def lines(self) -> list[str]:
        return [self.model_line(m) for m in self.limits.values()]

    def agreement(self) -> float | None:
        """The models' spread: (highest - lowest) / lowest of their limits at the preset's
        (k, mu), as a fraction (None unless every model found one)."""
        found = [abs(m.limit.speed) for m in self.limits.values() if m.limit.status == "found"]
        if len(found) != len(self.limits) or len(found) < 2:
            return None
        return (max(found) - min(found)) / min(found)

    def safe_speed(self) -> float | None:
        """The lowest :attr:`ModelLimit.safe_lower` of the models (None unless every model
        has one)."""
        lows = [m.safe_lower for m in self.limits.values()]
        if not lows or any(v is None for v in lows):
            return None
        return min(lows)

    def closing_line(self) -> str:
        """The answer a user can take away, on the safe side."""
        cm = f"{self.tolerance * 100:g} cm"
        safe = self.safe_speed()
        if safe is None:
            missing = [m.model for m in self.limits.values() if m.safe_lower is None]
            return (
                f"no safe-side figure on {self.family} tyres within {cm}: no limit with its "
                f"band for {', '.join(missing)} (its line says why)"
            )
        los = [m.band[0] for m in self.limits.values()]
        his = [m.band[1] for m in self.limits.values()]
        agree = self.agreement()
        n = len(self.limits)
        many = {1: "one model", 2: "two models", 3: "three models"}.get(n, f"{n} models")
        tail = "" if agree is None else f"; {many} agree within {agree * 100:.0f} %"
        return (
            f"kinematic model within {cm} on this manoeuvre ({self.scenario.name}) up to "
            f"{safe:.2f} m/s on {self.family} tyres (band {min(los):.2f}-{max(his):.2f} m/s"
            f"{tail}; the lowest band end less its U)"
        )

    def to_dict(self) -> dict[str, Any]:
        """Per model: ``limit``, ``lower``, ``upper``, ``tolerance``, ``status``,
        ``uncertainty``, ``band`` {``lo``, ``hi``, ``parameters``}, ``tyre``, ``vehicle``,
        ``contact``; then the closing line and its figures."""
        p = self.preset
        tyre = {
            "preset": p.name,
            "k": p.k,
            "mu": p.mu,
            "sigma": p.sigma,
            "load_sensitivity": p.load_slope_ratio,
            "source": p.source,
            "mu_source": p.mu_source or p.source,
        }
        params = {
            "lo": {"k": p.band[0].k, "mu": p.band[0].mu, "source": p.band[0].source},
            "hi": {"k": p.band[1].k, "mu": p.band[1].mu, "source": p.band[1].source},
        }
        models = {}
        for name, m in self.limits.items():
            lim = m.limit
            contact = (
                "the dynamic model's axle law (static loads, no load sensitivity)"
                if name == DYNAMIC
                else "tyre (physics/tyre_contact.py on the engine's normal contact)"
            )
            models[name] = {
                "limit": lim.speed,
                "lower": lim.lo,
                "upper": lim.hi,
                "tolerance": lim.tolerance,
                "status": lim.status,
                "uncertainty": m.uncertainty,
                "tolerance_effect": m.tolerance_effect,
                "band": {
                    "lo": m.band[0],
                    "hi": m.band[1],
                    "lo_uncertainty": m.band_uncertainty[0],
                    "hi_uncertainty": m.band_uncertainty[1],
                    "scaled_from_dynamic": m.band_scaled,
                    "parameters": params,
                },
                "tyre": tyre,
                "vehicle": self.vehicle,
                "contact": contact,
                "peak_ay_mu_g": lim.peak_ay_mu_g,
                "peak_slip_deg": lim.peak_slip_deg,
                "search": lim.to_dict(),
                "line": self.model_line(m),
            }
        return {
            "models": models,
            "safe_speed": self.safe_speed(),
            "agreement": self.agreement(),
            "closing_line": self.closing_line(),
            "rtol": self.rtol,
            "tightened_rtol": self.rtol / TIGHTEN,
            "converge_steps": list(self.steps) if self.steps else None,
        }


def _seeded(
    predicted: float | None, search, grid: Sequence[float]
) -> tuple[SweepResult, LimitSpeed]:
    """``search(speeds)`` from the two speeds :data:`SEED_SPREAD` either side of
    ``predicted`` (signed: negative in reverse); where both exceed (or both pass), again
    from a bracket below (above) them in |V|, up to :data:`SEED_MOVES` times; then on
    ``grid``."""
    if predicted is not None:
        lo, hi = predicted * (1 - SEED_SPREAD), predicted * (1 + SEED_SPREAD)
        for _ in range(SEED_MOVES):
            res, lim = search([round(lo, 3), round(hi, 3)])
            if lim.status == "found":
                return res, lim
            step = 4 * SEED_SPREAD  # a bracket twice as wide, next to the last one
            if lim.status == "below_slowest":
                lo, hi = lo * (1 - step), lo
            elif lim.lo is not None:  # not reached, but every speed run passed
                lo, hi = hi, hi * (1 + step)
            else:
                break
    return search(list(grid))


def _tolerance_effects(
    dyn: dict[str, tuple[BrushTyre, LimitSpeed, SweepResult]],
    base: Case,
    executor,
    on_row,
    tolerance: float,
) -> dict[str, float | None]:
    """Per dynamic search (key of ``dyn``): how far its limit moves with rtol / TIGHTEN,
    measured on the mid search's bracket ends and scaled to each end's speed."""
    tyre, mid, _ = dyn["mid"]
    if mid.status != "found":
        return dict.fromkeys(dyn)
    cases = [
        dataclasses.replace(
            base, scenario=dataclasses.replace(base.scenario, speed=v), tyre=tyre,
            tag=(("kind", "tolerance"), ("search", "mid")), rtol=RTOL / TIGHTEN,
        )
        for v in (mid.lo, mid.hi)
    ]  # fmt: skip
    got: dict[float, SweepRow] = {}

    def keep(result):
        row = SweepRow.from_result(result)
        on_row(row)
        got[row.speed] = row

    run_cases(cases, executor, keep, measure=measure)
    lo, hi = got[mid.lo], got[mid.hi]
    tight = crossing(lo.speed, lo.worst, hi.speed, hi.worst, hi.status == "ok", tolerance)
    effect = abs(abs(tight) - abs(mid.speed))
    # The band ends share the integrator and the manoeuvre: the mid's effect, in
    # proportion to each end's speed (measured at the mid only, two runs instead of six).
    return {
        key: None if lim.status != "found" else effect * abs(lim.speed) / abs(mid.speed)
        for key, (_, lim, _) in dyn.items()
    }


def tyre_limits(
    scenario: Scenario,
    params: VehicleParams,
    steering: Steering,
    settings: PhysicsSettings,
    build: VehicleBuild,
    dynamic_tyre: BrushTyre,
    preset: TyrePreset,
    *,
    engines: Sequence[str] = (),
    tolerance: float = DEFAULT_TOLERANCE,
    converge_steps: Sequence[int] | None = None,
    jobs: int = 1,
    progress: bool = False,
    keep_runs: bool = False,
    vehicle: str = "table3",
    executor: cf.Executor | None = None,
    on_row=None,
    speeds: Sequence[float] = TYRE_SPEEDS,
) -> TyreAnswer:
    """Each model's limit speed on the tyre of ``preset`` (the module docstring's steps).

    Parameters
    ----------
    settings : PhysicsSettings
        The engines' settings, with the tyre contact of ``preset`` (``rig.tyre``).
    dynamic_tyre : BrushTyre
        The dynamic model's law at the preset's (k, mu); the band ends replace k and mu.
    engines : sequence of str
        The engines to search beside the dynamic model (none: the dynamic model alone).
    converge_steps : sequence of int, optional
        The engines' step-converged search (None: the default step only).
    jobs : int
        Worker processes when no ``executor`` is given.
    keep_runs : bool
        Run every model once more at its limit speed, kept decimated (:attr:`ModelLimit.run`).
    on_row : callable, optional
        Called with every run's row as it completes.
    speeds : sequence of float
        The grid of the dynamic model's search at the preset's (k, mu), and the fallback
        of every seeded search.
    """
    if settings.rig.tyre is None and engines:
        raise InputError("settings.rig.tyre = None is not allowed: the engines need the tyre")
    if not 1 <= jobs <= MAX_JOBS:
        raise InputError(f"jobs = {jobs!r} is not allowed: must be in [1, {MAX_JOBS}]")
    seen = on_row or (lambda row: None)
    k_mid = preset.k
    results: dict[str, SweepResult] = {}
    with contextlib.ExitStack() as stack:
        if executor is None and jobs > 1:
            executor, _ = stack.enter_context(open_executor(jobs))

        def sweep(speeds, tyre, names=(), conv=None):
            return run_sweep(
                speeds, scenario, params, steering, settings, build, engines=names, tyre=tyre,
                tolerance=tolerance, executor=executor, progress=progress, on_row=seen,
                converge_steps=conv, converge_from="refined", jobs=1, grid_chunk=GRID_CHUNK,
            )  # fmt: skip

        def dyn_search(tyre):
            def search(speeds):
                res = sweep(speeds, tyre)
                return res, res.limits[DYNAMIC]

            return search

        dyn: dict[str, tuple[BrushTyre, LimitSpeed, SweepResult]] = {}
        res, mid = dyn_search(dynamic_tyre)(list(speeds))
        dyn["mid"] = (dynamic_tyre, mid, res)
        for key, end in zip(("lo", "hi"), preset.band, strict=True):
            tyre = band_tyre(dynamic_tyre, end.k, end.mu, end.source)
            pred = mid.speed * math.sqrt(end.k / k_mid) if mid.status == "found" else None
            res, lim = _seeded(pred, dyn_search(tyre), speeds)
            dyn[key] = (tyre, lim, res)
        base = Case(DYNAMIC, scenario, params, steering, settings, build, tyre=dynamic_tyre)
        effects = _tolerance_effects(dyn, base, executor, seen, tolerance)
        us = {
            key: None if effects[key] is None else math.hypot(0.5 * abs(lim.hi - lim.lo),
                                                               effects[key])
            for key, (_, lim, _) in dyn.items()
        }  # fmt: skip
        results |= {f"dynamic {k}": r for k, (_, _, r) in dyn.items()}
        band = tuple(abs(dyn[k][1].speed) if dyn[k][1].status == "found" else None
                     for k in ("lo", "hi"))  # fmt: skip
        limits = {
            DYNAMIC: ModelLimit(
                DYNAMIC, mid, band, False, us["mid"], (us["lo"], us["hi"]), effects["mid"]
            )
        }
        if engines:

            def eng_search(speeds):
                res = sweep(speeds, None, tuple(engines), converge_steps)
                # One LimitSpeed stands for the lot: an engine's that was not found (one
                # below the slowest speed first, so the seeds move down), else the first.
                lims = sorted(res.limits.values(), key=lambda m: _SEED_ORDER[m.status])
                return res, lims[0]

            pred = mid.speed if mid.status == "found" else None
            res, _ = _seeded(pred, eng_search, speeds)
            results["engines"] = res
            for e, lim in res.limits.items():
                limits[e] = _engine_limit(e, lim, limits[DYNAMIC])
        if keep_runs:
            limits = _runs_at_limits(limits, scenario, params, steering, settings, build,
                                     dynamic_tyre, executor)  # fmt: skip
    return TyreAnswer(
        preset, vehicle, tolerance, scenario, limits, results,
        steps=tuple(converge_steps) if converge_steps else None,
    )  # fmt: skip


def _engine_limit(engine: str, lim: LimitSpeed, dyn: ModelLimit) -> ModelLimit:
    """An engine's limit with the dynamic model's band scaled by their limits' ratio."""
    conv = lim.convergence
    u = conv.uncertainty if conv is not None and conv.converged else None  # none: no U
    if lim.status != "found" or dyn.limit.status != "found":
        return ModelLimit(engine, lim, (None, None), True, u, (None, None))
    ratio = abs(lim.speed) / abs(dyn.limit.speed)
    band = tuple(None if b is None else b * ratio for b in dyn.band)
    band_u = tuple(None if u is None else u * (b or 0.0) / abs(lim.speed) for b in band)
    return ModelLimit(engine, lim, band, True, u, band_u)  # type: ignore[arg-type]


def _runs_at_limits(limits, scenario, params, steering, settings, build, tyre, executor):
    """Each model once more at its limit speed, kept decimated for the recording."""
    cases = {}
    for name, m in limits.items():
        if m.limit.status != "found":
            continue
        sc = dataclasses.replace(scenario, speed=m.limit.speed)
        cases[name] = Case(
            name, sc, params, steering, settings, build, keep="decimated",
            tag=(("kind", "at_limit"),), tyre=tyre if name == DYNAMIC else None,
        )  # fmt: skip
    by_key = {c.key(): n for n, c in cases.items()}
    runs: dict[str, Trajectory] = {}

    def keep(result):
        runs[by_key[result.key]] = result.trajectory

    run_cases(list(cases.values()), executor, keep, measure=measure)
    return {n: dataclasses.replace(m, run=runs.get(n)) for n, m in limits.items()}
