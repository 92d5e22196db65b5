"""``trailer-xval compare``: the linear, exact and rigid-body models on one scenario,
optionally against a measured trajectory and to a Rerun recording."""

from __future__ import annotations

import argparse
import contextlib
import math
import sys
import tempfile
import warnings
from pathlib import Path

from campaigns import options
from campaigns.options import (
    UserError,
    png_file,
)
from campaigns.report import contact_line
from cli.common import (
    PROG,
    add_models,
    chosen_engines,
    completion_by_model,
    completion_lines,
    gains_line,
    make_output_dirs,
    recording_id,
    scenario_line,
    summary_markdown,
)

__all__ = ["add_parser", "run"]


def add_parser(sub) -> argparse.ArgumentParser:
    """Add the ``compare`` subcommand to ``sub`` (argparse's subparsers); returns its parser."""
    p = sub.add_parser("compare", help="linear, exact and both engines on one scenario")
    p.add_argument(
        "--measured",
        metavar="FILE.csv",
        default=None,
        help="a recorded trajectory (columns t and any of x_A, y_A, x_B, y_B, x_D, y_D; "
        "optional alpha, speed) compared with every model",
    )
    p.add_argument(
        "--measured-start",
        choices=("file", "scenario"),
        default="file",
        help="--measured: the models start from the file's first pose (theta from B to A, beta "
        "from D) or from the scenario's (--theta0, --beta0)",
    )
    options.add_all(p)
    add_models(p, "the rigid-body engines to run (default: every engine)")
    p.add_argument("--rrd", metavar="FILE.rrd", help="write a Rerun recording")
    p.add_argument(
        "--json",
        metavar="FILE",
        help="write the metrics as JSON (default none: the table is printed)",
    )
    p.add_argument(
        "--screenshot",
        type=png_file,
        metavar="FILE.png",
        help="render the recording to a PNG (needs a Vulkan driver); the .rrd is kept only "
        "if --rrd is given",
    )
    p.set_defaults(func=run)
    return p


def _measured_setup(a, params):
    """Read ``--measured``; set the speed (the file's mean unless --speed is given) and the
    start pose (the file's first, where its points give it). Returns (Measured, line)."""
    from compare.measured import read_measured_csv

    m = read_measured_csv(a.measured)
    direction = 1.0 if a.speed > 0 else -1.0
    if not a.speed_given:
        a.speed = m.mean_speed(direction)
        if not (1e-3 <= abs(a.speed) <= 50.0):
            raise UserError(
                f"--measured {a.measured!r}: its mean speed {a.speed:.6g} m/s is not allowed: "
                "must be 0.001 to 50 m/s in magnitude (give --speed)"
            )
    pose = m.start_pose(params) if a.measured_start == "file" else {}
    for key, value in pose.items():
        setattr(a, key, math.degrees(value))
    first = "B" if "B" in m.points else m.points[0]
    x0, y0 = m.columns[f"x_{first}"][0], m.columns[f"y_{first}"][0]
    line = (
        f"measured {a.measured}: {len(m.t)} samples over {m.t[-1] - m.t[0]:.6g} s, points "
        f"{' '.join(m.points)}, models at {a.speed:.4g} m/s"
        + (" (--speed)" if a.speed_given else " (the file's mean)")
        + f"; first {first} at ({x0:.3f}, {y0:.3f}) m; start "
        + (
            ", ".join(f"{k} {math.degrees(v):.3f} deg" for k, v in pose.items())
            if pose
            else "pose of the scenario"
            + (
                " (--measured-start scenario)"
                if a.measured_start == "scenario"
                else " (the file has no A and B)"
            )
        )
    )
    return m, line


def run(a) -> int:
    from compare.comparison import compare_models
    from compare.provenance import write_json

    options.resolve_contact(a)

    params = options.vehicle_params(a)
    gains = options.driver_gains(a, params)
    measured = None
    if a.measured is not None:  # read and checked before anything runs or is written
        measured, measured_line = _measured_setup(a, params)
        gains = options.driver_gains(a, params)
    scenario = options.scenario(a)
    steering = options.steering(a, scenario, gains)
    settings = options.physics_settings(a)
    make_output_dirs(a, "json", "rrd", "screenshot")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        build = options.vehicle_build(a)
        comp = compare_models(
            scenario,
            params,
            steering,
            settings,
            build,
            engines=chosen_engines(a),
            tyre=options.tyre_law(a, params, build, a.contact == "tyre"),
        )
    for w in caught:
        print(f"{PROG}: warning: {w.message}", file=sys.stderr)
    done = completion_by_model(comp, scenario, a.guide)
    if measured is not None:
        from compare.measured import MEASURED, measured_pairs

        mtraj = measured.to_trajectory(params, scenario.direction)
        models = dict(comp.trajectories)
        comp.trajectories[MEASURED] = mtraj
        comp.pairs |= measured_pairs(mtraj, models)
        print(measured_line)
    table = "\n".join([comp.table(), *completion_lines(done)])
    print(f"gains: {gains_line(gains)}; V = {scenario.speed:.6g} m/s, {scenario_line(scenario)}")
    print(contact_line(settings, comp.trajectories.get("dynamic")))
    print(table)
    if a.json:
        write_json(a.json, comp.to_dict() | ({"completion": done} if done else {}))
    with contextlib.ExitStack() as cleanup:
        rrd = a.rrd
        if a.screenshot and not rrd:  # rendered from a recording that is not kept
            tmp = cleanup.enter_context(tempfile.TemporaryDirectory(prefix="trailer-xval-"))
            rrd = str(Path(tmp) / "compare.rrd")
        if rrd:
            from compare.rerun_log import log_comparison

            rec_id = recording_id("compare", scenario, settings)
            md = summary_markdown(
                "trailer-xval compare", params, gains, scenario, comp.physics_settings, table
            )
            log_comparison(
                rrd,
                comp.trajectories,
                recording_id=rec_id,
                summary_markdown=md,
                deviations=comp.deviation_profiles(),
            )
            if a.rrd:
                print(f"wrote {rrd}")
        if a.screenshot:
            from compare.rerun_log import ScreenshotError, render_screenshot

            try:
                render_screenshot(rrd, a.screenshot)
            except ScreenshotError as exc:
                raise UserError(str(exc)) from None
            print(f"wrote {a.screenshot}")
    return 0
