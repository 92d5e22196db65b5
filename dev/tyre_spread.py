"""The tyre contact's golden figures under round-off: how far they move, per model.

Run: ``python dev/tyre_spread.py`` (about a minute on one core).

The same perturbations as ``bench/cross_machine.py`` (the start state and the time step by
a few ulp, the run loop's arithmetic in another order, the engine's own step nudged) on the
tyre contact's golden runs (:func:`campaigns.regression.tyre_setup`, at
:data:`campaigns.regression.TYRE_SPEEDS`); for the dynamic model, which has no step, its
Radau tolerance moved by one part in 10^6 (another step-size sequence, as another CPU's
round-off in the error estimate could give) and its start moved by a few ulp. Prints the
largest change of every model's max and RMS cross-track deviation, peak slips and peak a_y,
which tests/test_regression.py's tyre tolerances are set above.
"""

from __future__ import annotations

import contextlib
import dataclasses
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import bench.cross_machine as cm
from campaigns.regression import TYRE_SPEEDS, tyre_figures, tyre_setup
from physics import loop
from physics.dynamic import RTOL, simulate_dynamic
from study.runner import exact_reference


def _figures(model: str, speed: float, dt_ulps: int = 0, rtol: float = RTOL) -> dict:
    scenario, params, driver, settings, build, law = tyre_setup(speed)
    if dt_ulps:
        rig = dataclasses.replace(settings.rig, time_step=cm.ulp_shift(settings.rig.time_step,
                                                                       dt_ulps))  # fmt: skip
        settings = dataclasses.replace(settings, rig=rig)
    if model == "dynamic":
        mass = build.mass_properties(params)
        traj = simulate_dynamic(scenario, params, driver, mass, law, rtol=rtol)
    else:
        traj = loop.simulate_rigid(scenario, params, driver, settings, build, engine=model)
    exact = exact_reference(scenario, params, driver)
    return _flat(tyre_figures({"exact": exact, model: traj}, (model,))[model])


def _flat(fig: dict) -> dict[str, float]:
    out = {f"max {p}": v for p, v in fig["max"].items()}
    out |= {f"rms {p}": v for p, v in fig["rms"].items()}
    out |= {f"slip {k}": v for k, v in fig["peak_slip_deg"].items()}
    out["ay"] = fig["peak_ay"]
    return out


def main() -> int:
    for speed in TYRE_SPEEDS:
        for model in ("pybullet", "mujoco", "dynamic"):
            base = _figures(model, speed)
            worst: dict[str, float] = dict.fromkeys(base, 0.0)
            runs = []
            if model == "dynamic":
                runs += [
                    ("rtol x(1 + 1e-6)", contextlib.nullcontext, 0, RTOL * (1 + 1e-6)),
                    ("rtol x(1 - 1e-6)", contextlib.nullcontext, 0, RTOL * (1 - 1e-6)),
                ]
            else:
                for kind, label, ctx in cm.perturbations(model):
                    n = int(label.split()[1]) if kind == "time_step" else 0
                    runs.append((label, ctx, n, RTOL))
            for label, ctx, n, rtol in runs:
                with ctx():
                    new = _figures(model, speed, n, rtol)
                for k in base:
                    worst[k] = max(worst[k], abs(new[k] - base[k]))
                moved = max(abs(new[k] - base[k]) for k in base if k.startswith(("max", "rms")))
                print(f"  {model} {label}: deviations moved {moved:.3g} m", flush=True)
            dev = max(v for k, v in worst.items() if k.startswith(("max", "rms")))
            slip = max(v for k, v in worst.items() if k.startswith("slip"))
            print(f"V = {speed:g} m/s {model}: deviations {dev:.3g} m, slips {slip:.3g} deg, "
                  f"a_y {worst['ay']:.3g} m/s^2 (of {len(runs)} perturbations)")  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
