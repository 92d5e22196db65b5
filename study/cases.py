"""A case: one run of one model on one scenario, and what comes back from it.

A :class:`Case` holds everything a run depends on: the model (``linear``, ``exact`` or an
engine of :data:`physics.engine.ENGINES`), the scenario, the geometry, the driver, the
rigid-body settings and build, and what to keep of the trajectory. It is frozen and
picklable, so that it travels to a worker process or a cluster as it is, and it has a
canonical JSON form. Its :meth:`Case.key` is the SHA-256 of that form together with the
versions of the numerical stack and a hash of the project's own source: a code change
changes the key even when the version number does not.
"""

from __future__ import annotations

import functools
import hashlib
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from kinematic.driver import HODFDriver, OpenLoopSteering, Steering, SteerRamp
from kinematic.errors import InputError
from kinematic.params import Scenario, VehicleParams
from kinematic.provenance import versions
from physics.dynamic import BrushTyre, TyreLaw
from physics.engine import engine_names
from physics.rig import VehicleBuild
from physics.settings import PhysicsSettings

__all__ = ["KEEP", "KINEMATIC_MODELS", "Case", "CaseResult", "source_hash"]

KINEMATIC_MODELS = ("linear", "exact")
#: The linear-tyre dynamic model (physics.dynamic): its case carries a tyre law.
DYNAMIC_MODEL = "dynamic"
#: What a case keeps of its trajectory: nothing (the summary figures only), a CSV the
#: worker writes (``trajectory_dir`` must be set), decimated arrays for Rerun, or the whole
#: trajectory (for cases run in this process: a 0.22 m/s rigid-body run is about 10 MB).
KEEP = ("none", "file", "decimated", "full")
#: The packages whose source the key covers.
PACKAGES = ("kinematic", "physics", "study", "compare", "campaigns", "cli")


@functools.cache
def source_hash() -> str:
    """SHA-256 over the project's own Python source and URDF files, in path order."""
    root = Path(__file__).resolve().parent.parent
    h = hashlib.sha256()
    for pkg in (*PACKAGES, "urdf"):
        for path in sorted((root / pkg).glob("*")):
            if path.suffix in (".py", ".urdf") and path.is_file():
                h.update(f"{pkg}/{path.name}\n".encode())
                h.update(path.read_bytes())
    return h.hexdigest()


def _steering_record(steering: Steering) -> dict[str, Any]:
    if isinstance(steering, OpenLoopSteering) and callable(steering.alpha):
        if not isinstance(steering.alpha, SteerRamp):
            raise InputError(
                "steering = OpenLoopSteering(<function>) is not allowed in a case: use a "
                "constant or a named profile (kinematic.driver.SteerRamp) that can be recorded"
            )
    if not isinstance(steering, HODFDriver | OpenLoopSteering):
        raise InputError(
            f"steering = {type(steering).__name__} is not allowed in a case: must be an "
            "HODFDriver or an OpenLoopSteering"
        )
    return steering.to_dict()


@dataclass(frozen=True)
class Case:
    """One run: a model on a scenario with a driver, and what to keep of it.

    Attributes
    ----------
    model : str
        ``"linear"``, ``"exact"``, ``"dynamic"`` or a name of :data:`physics.engine.ENGINES`.
    scenario : Scenario
    params : VehicleParams
    steering : HODFDriver or OpenLoopSteering
        Frozen and recordable: an open-loop input is a constant or a named profile.
    settings : PhysicsSettings
        The rig's and the engines' settings (used by the rigid-body models).
    build : VehicleBuild
        Masses and sizes of the rigid body.
    keep : str
        One of :data:`KEEP`.
    tyre : TyreLaw, BrushTyre or None
        The dynamic model's lateral law of each axle (required for ``"dynamic"``, and only
        there); its record (``to_dict``) names the law and the load sensitivity.
    tag : dict
        Labels that travel with the case and its result (for example the sweep's
        ``kind``); part of the key, like every other field.
    rtol : float or None
        The dynamic model's integrator tolerance (None: :data:`physics.dynamic.RTOL`); a
        tighter one measures the tolerance's effect on a figure. Only for ``"dynamic"``.
    """

    model: str
    scenario: Scenario
    params: VehicleParams = field(default_factory=VehicleParams)
    steering: Steering | None = None
    settings: PhysicsSettings = field(default_factory=PhysicsSettings)
    build: VehicleBuild = field(default_factory=VehicleBuild)
    keep: str = "none"
    tag: tuple[tuple[str, Any], ...] = ()
    tyre: TyreLaw | BrushTyre | None = None
    rtol: float | None = None

    def __post_init__(self) -> None:
        allowed = (*KINEMATIC_MODELS, DYNAMIC_MODEL, *engine_names())
        if self.model not in allowed:
            raise InputError(f"model = {self.model!r} is not allowed: must be one of {allowed}")
        if self.keep not in KEEP:
            raise InputError(f"keep = {self.keep!r} is not allowed: must be one of {KEEP}")
        if self.steering is None:
            raise InputError("steering = None is not allowed: a case needs a driver")
        _steering_record(self.steering)
        if (self.model == DYNAMIC_MODEL) != (self.tyre is not None):
            raise InputError(
                f"tyre = {self.tyre!r} is not allowed for model {self.model!r}: the dynamic "
                "model needs a tyre law, and no other model takes one"
            )
        if self.rtol is not None and (self.model != DYNAMIC_MODEL or not 0 < self.rtol < 1):
            raise InputError(
                f"rtol = {self.rtol!r} is not allowed for model {self.model!r}: the dynamic "
                "model's integrator tolerance, in (0, 1), and only there"
            )
        if self.tyre is not None and not isinstance(self.tyre, TyreLaw | BrushTyre):
            raise ValueError(
                f"tyre = {self.tyre!r} is not allowed: must be a TyreLaw or a BrushTyre"
            )

    @property
    def rigid(self) -> bool:
        return self.model not in (*KINEMATIC_MODELS, DYNAMIC_MODEL)

    @property
    def tags(self) -> dict[str, Any]:
        return dict(self.tag)

    def canonical(self) -> dict[str, Any]:
        """Everything the run depends on, as plain JSON values."""
        d: dict[str, Any] = {
            "model": self.model,
            "scenario": self.scenario.to_dict(),
            "params": self.params.to_dict(),
            "steering": _steering_record(self.steering),
            "keep": self.keep,
            "tag": {k: v for k, v in self.tag},
        }
        if self.rigid:
            from physics.engine import engine_spec

            d["settings"] = self.settings.run_record(engine_spec(self.model).settings)
            d["build"] = self.build.to_dict()
        elif self.model == DYNAMIC_MODEL:
            d["tyre"] = self.tyre.to_dict()
            d["build"] = self.build.to_dict()  # the masses and inertias
            d["start"] = self.settings.rig.start
            if self.rtol is not None:  # absent at the default, so that keys stay the same
                d["rtol"] = self.rtol
        return d

    def canonical_json(self) -> str:
        return json.dumps(self.canonical(), sort_keys=True, separators=(",", ":"))

    def key(self) -> str:
        """SHA-256 over the canonical form, the versions and the project's source."""
        blob = json.dumps(
            {"case": self.canonical(), "versions": versions(), "source": source_hash()},
            sort_keys=True,
            separators=(",", ":"),
        )
        return hashlib.sha256(blob.encode()).hexdigest()


@dataclass
class CaseResult:
    """What comes back from :func:`study.runner.run_case`: small, whatever the run's length.

    Attributes
    ----------
    key : str
        The case's :meth:`Case.key`.
    case : Case
    status : str
        The run's end status (``ok``, ``jackknife``, ...), or ``error`` when it raised.
    message : str
    figures : dict
        What the caller's ``measure`` function computed (the metric per pair and point,
        peak slip, peak lateral acceleration, ...).
    wall_time : float
        Wall time of the run and its measurement in the worker, s.
    trajectory : object
        The CSV path the worker wrote, the decimated or whole trajectory, or None
        (``keep``).
    """

    key: str
    case: Case
    status: str
    message: str
    figures: dict[str, Any]
    wall_time: float
    trajectory: Any = None

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    @property
    def failed(self) -> bool:
        """The run raised (as opposed to ending with a physical status)."""
        return self.status == "error"

    def to_dict(self) -> dict[str, Any]:
        return {
            "key": self.key,
            "case": self.case.canonical(),
            "status": self.status,
            "message": self.message,
            "figures": _finite_or_none(self.figures),
            "wall_time": self.wall_time,
        }


def _finite_or_none(obj: Any) -> Any:
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, dict):
        return {k: _finite_or_none(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_finite_or_none(v) for v in obj]
    return obj
