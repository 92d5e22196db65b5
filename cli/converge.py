"""``trailer-xval converge``: one case at refined time steps, Richardson extrapolation
and the GCI."""

from __future__ import annotations

import argparse

from campaigns import options
from campaigns.options import (
    ENGINE_CHOICES,
    MAX_JOBS,
    UserError,
    jobs_count,
    positive_int,
)
from cli.common import (
    checked_steps,
    make_output_dirs,
    open_pool,
)

__all__ = ["add_parser", "run"]


def add_parser(sub) -> argparse.ArgumentParser:
    """Add the ``converge`` subcommand to ``sub`` (argparse's subparsers); returns its parser."""
    from campaigns.converge import DEFAULT_STEPS

    p = sub.add_parser(
        "converge",
        help="one case at refined time steps: Richardson extrapolation and GCI",
        description="One case at refined time steps: Richardson extrapolation and the GCI. "
        "It draws no progress bar (one run per step, run at once on the pool), so it has "
        "no --no-progress.",
    )
    p.add_argument(
        "--model",
        choices=ENGINE_CHOICES,
        required=True,
        help="the rigid-body engine ('physics' means pybullet)",
    )
    p.add_argument(
        "--steps",
        nargs="+",
        type=positive_int,
        default=list(DEFAULT_STEPS),
        metavar="N",
        help="steps per second, ascending with a constant ratio (default "
        f"{' '.join(map(str, DEFAULT_STEPS))})",
    )
    p.add_argument(
        "--json",
        metavar="FILE",
        help="write the results as JSON ('-': stdout; default none: the table is printed)",
    )
    p.add_argument(
        "--jobs",
        type=jobs_count,
        default=None,
        help=f"worker processes, 1 to {MAX_JOBS} (default: the CPU count)",
    )
    options.add_scenario(p)
    options.add_vehicle(p)
    options.add_gains(p)
    options.add_physics(p)
    options.add_contact(p, shared=False)
    p.set_defaults(func=run)
    return p


def run(a) -> int:
    from campaigns.converge import ConvergeSetup, run_convergence
    from compare.provenance import write_json
    from physics.engine import canonical_engine

    if a.time_step is not None:
        raise UserError(
            f"--time-step {a.time_step:g} is not allowed with converge: the steps come from "
            "--steps (steps per second, time step 1/N)"
        )
    options.resolve_contact(a)
    steps = checked_steps(a)
    params = options.vehicle_params(a)
    gains = options.driver_gains(a, params)
    scenario = options.scenario(a)
    s = ConvergeSetup(
        engine=canonical_engine(a.model),
        params=params,
        gains=gains,
        guide=a.guide,
        steering=options.steering(a, scenario, gains),
        scenario=scenario,
        settings=options.physics_settings(a),
        build=options.vehicle_build(a),
        steps=tuple(steps),
    )
    make_output_dirs(a, "json")
    case = (s.engine, scenario.speed)
    with open_pool(a.jobs, len(steps)) as (pool, _):
        conv = run_convergence(
            [case], scenario, params, s.steering, s.settings, s.build, steps, executor=pool
        )[case]
    if a.json:
        write_json(a.json, s.to_json(conv))
        if a.json == "-":
            return 0
    for line in s.report_lines(conv):
        print(line)
    if a.json:
        print(f"wrote {a.json}")
    return 0
