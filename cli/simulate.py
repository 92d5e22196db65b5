"""``trailer-xval simulate``: run one model and write its trajectory as CSV."""

from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path

from campaigns import options
from campaigns.options import (
    ENGINE_CHOICES,
    MASS_OPTIONS,
    PHYSICS_OPTIONS,
    UserError,
)
from cli.common import (
    PROG,
    make_output_dirs,
)

__all__ = ["add_parser", "run"]


def add_parser(sub) -> argparse.ArgumentParser:
    """Add the ``simulate`` subcommand to ``sub`` (argparse's subparsers); returns its parser."""
    p = sub.add_parser("simulate", help="run one model and write its trajectory as CSV")
    p.add_argument(
        "--model",
        choices=("linear", "exact", "dynamic", *ENGINE_CHOICES),
        required=True,
        help="a kinematic model, the linear-tyre dynamic model or a rigid-body engine "
        "('physics' means pybullet)",
    )
    options.add_scenario(p)
    options.add_vehicle(p)
    options.add_gains(p)
    options.add_physics(p)
    options.add_dynamic(p)
    options.add_contact(p)
    out = p.add_mutually_exclusive_group(required=True)
    out.add_argument(
        "--csv",
        metavar="FILE.csv",
        help="CSV of the channels; the metadata goes to FILE.json beside it",
    )
    out.add_argument(
        "--out",
        metavar="FILE.csv",
        help="the old spelling of --csv, kept (study --out is a directory: --out-dir)",
    )
    p.set_defaults(func=run)
    return p


def run(a) -> int:
    from kinematic.exact import simulate_exact
    from kinematic.linear import analyze, simulate_linear

    params = options.vehicle_params(a)
    gains = options.driver_gains(a, params)
    scenario = options.scenario(a)
    steering = options.steering(a, scenario, gains)
    tyre_options = ("cornering_stiffness", "tyre_fit", "tyre_engine", "tyre_preset")
    tyre_options += ("tyre_law", *options.BRUSH_OPTIONS)
    rigid = a.model in ENGINE_CHOICES
    options.resolve_contact(a, rigid)
    if a.contact_given and not rigid:
        raise UserError(
            f"--contact applies to the rigid-body models ({', '.join(ENGINE_CHOICES[:2])}) "
            f"only, not --model {a.model}"
        )
    for opt in () if rigid else options.CONTACT_OPTIONS:
        if getattr(a, opt) is not None:
            raise UserError(
                f"--{opt.replace('_', '-')} applies to the rigid-body models with --contact "
                f"tyre only, not --model {a.model}"
            )
    if a.contact == "tyre":  # the rigid body's tyre takes the shared tyre options
        tyre_options = tuple(o for o in tyre_options if o not in options.SHARED_TYRE_OPTIONS)
    elif rigid:
        options.tyre_contact(a)  # refuses the tyre's own options without --contact tyre
    if a.model != "dynamic":
        for opt in tyre_options:
            if getattr(a, opt) is not None:
                raise UserError(
                    f"--{opt.replace('_', '-')} applies to --model dynamic only, "
                    f"not --model {a.model}"
                )
    rigid_options = [o for o in PHYSICS_OPTIONS if o not in ("physics_start", *MASS_OPTIONS)]
    if a.model == "dynamic":
        for opt in rigid_options:
            if getattr(a, opt) is not None:
                raise UserError(
                    f"--{opt.replace('_', '-')} applies to the rigid-body models "
                    f"({', '.join(ENGINE_CHOICES[:2])}) only, not --model dynamic"
                )
    if a.model not in (*ENGINE_CHOICES, "dynamic"):
        for opt in PHYSICS_OPTIONS:
            if getattr(a, opt) is not None:
                raise UserError(
                    f"--{opt.replace('_', '-')} applies to the rigid-body models "
                    f"({', '.join(ENGINE_CHOICES[:2])}) only, not --model {a.model}"
                )
    make_output_dirs(a, "csv", "out")
    if a.open_loop_steer is None:
        from kinematic.driver import HODFDriver

        res = analyze(params, HODFDriver(gains, guide=a.guide), scenario.speed)
        if not res["stable"]:
            print(
                f"{PROG}: warning: the closed loop is unstable at V = {scenario.speed} m/s "
                "(see `trailer-xval analyze`); simulating anyway",
                file=sys.stderr,
            )
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        if a.model == "linear":
            traj = simulate_linear(scenario, params, steering)
        elif a.model == "exact":
            traj = simulate_exact(scenario, params, steering)
        elif a.model == "dynamic":
            from physics.dynamic import simulate_dynamic

            build = options.vehicle_build(a)
            traj = simulate_dynamic(
                scenario, params, steering, build.mass_properties(params),
                options.tyre_law(a, params, build, required=True),
                start=options.physics_settings(a).rig.start,
            )  # fmt: skip
        else:
            from physics.loop import simulate_rigid

            traj = simulate_rigid(
                scenario,
                params,
                steering,
                options.physics_settings(a),
                options.vehicle_build(a),
                engine=a.model,
            )
    for w in caught:
        print(f"{PROG}: warning: {w.message}", file=sys.stderr)
    out = Path(a.csv or a.out)
    meta = traj.write_csv(out)
    msg = f" ({traj.message})" if traj.message else ""
    if rigid:
        from physics.tyre_contact import TyreContact

        tyre = options.physics_settings(a).rig.tyre
        print(f"{a.model}: " + (TyreContact.line(tyre) if tyre else "contact engine, "
              f"friction {options.physics_settings(a).rig.friction:g}"))  # fmt: skip
    elif a.model == "dynamic":
        print(f"dynamic: tyre {traj.settings['tyre'].get('law')}, "
              f"{traj.settings['tyre'].get('source', '')}")  # fmt: skip
    print(
        f"{a.model}: {len(traj)} samples, s = {traj['s'][-1]:.3f} m, "
        f"y_B = {traj['y_B'][-1]:.4f} m at the end, status {traj.status}{msg}"
    )
    print(f"wrote {out} and {meta}")
    return 0
