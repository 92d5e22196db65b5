"""``trailer-xval sweep``: each engine against the exact model over speed, and each one's
limit speed (the main job)."""

from __future__ import annotations

import argparse
import dataclasses
import os
from pathlib import Path

from campaigns import options
from campaigns.options import (
    MAX_JOBS,
    UserError,
    jobs_count,
    nonzero_float,
    png_file,
    positive_float,
    positive_int,
)
from cli.common import (
    add_models,
    checked_steps,
    chosen_engines,
    make_output_dirs,
    recording_id,
    summary_markdown,
)

__all__ = ["add_parser", "run"]


def add_parser(sub) -> argparse.ArgumentParser:
    """Add the ``sweep`` subcommand to ``sub`` (argparse's subparsers); returns its parser."""
    from campaigns.converge import DEFAULT_STEPS
    from campaigns.sweep import DEFAULT_SPEEDS, DEFAULT_TOLERANCE

    p = sub.add_parser("sweep", help="each engine vs exact over speed; find each limit speed")
    add_models(p, "the rigid-body engines to sweep: pybullet, mujoco (default both)")
    p.add_argument(
        "--speeds",
        nargs="+",
        type=nonzero_float,
        default=list(DEFAULT_SPEEDS),
        metavar="V",
        help="speeds, m/s",
    )
    p.add_argument(
        "--tolerance",
        type=positive_float,
        default=DEFAULT_TOLERANCE,
        help="max cross-track deviation allowed, m",
    )
    p.add_argument(
        "--jobs",
        type=jobs_count,
        default=None,
        help=f"worker processes, 1 to {MAX_JOBS} (default: the CPU count)",
    )
    p.add_argument(
        "--rrd",
        default="out/sweep.rrd",
        metavar="FILE.rrd",
        help="Rerun recording (default out/sweep.rrd; '' for none)",
    )
    p.add_argument(
        "--json",
        default="out/sweep.json",
        metavar="FILE",
        help="results as JSON (default out/sweep.json: the main job's record, written before "
        "the first run and again at the end, so that an interrupted sweep keeps its finished "
        "rows; '' for none)",
    )
    p.add_argument(
        "--csv",
        default="out/sweep.csv",
        metavar="FILE.csv",
        help="one row per run (default out/sweep.csv; '' for none)",
    )
    p.add_argument(
        "--plot",
        default=None,
        type=png_file,
        metavar="FILE.png",
        help="deviation against speed (needs the plot extra)",
    )
    p.add_argument(
        "--steps",
        nargs="+",
        type=positive_int,
        default=None,
        metavar="N",
        help="steps per second of the step-converged limit, ascending with a constant ratio "
        f"(default {' '.join(map(str, DEFAULT_STEPS))}); the speeds near each limit run at "
        "these, the others at the default step",
    )
    p.add_argument(
        "--single-step",
        action="store_true",
        help="find each limit at the default step only (no step convergence)",
    )
    p.add_argument(
        "--no-settings-spread",
        action="store_true",
        help="do not search each limit again at the default step with each engine contact "
        "setting at each end of its range (MuJoCo: solref time constant 0.01 and 0.04 s, "
        "steering servo gain x1/3 and x3; PyBullet: contact stiffness x0.3 and x3 with the "
        "damping ratio kept, steering motor force x1/3 and x3), which the limit lines report "
        "as 'settings a-b m/s'",
    )
    p.add_argument(
        "--quick",
        action="store_true",
        help="the tyre section alone, its engines at the default step only (no step "
        "convergence); the dynamic model's band as without it; no engine-contact section",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    options.add_scenario(p, speed_option=False)
    options.add_vehicle(p)
    options.add_gains(p)
    options.add_physics(p)
    options.add_dynamic(p)
    options.add_contact(p)
    p.set_defaults(func=run)
    return p


def setup(a):
    """The sweep's inputs from the options, every one checked before any run starts."""
    from campaigns.sweep import SweepSetup

    params = options.vehicle_params(a)
    gains = options.driver_gains(a, params)
    for v in a.speeds:  # validate every speed before any run starts
        options.scenario(a, speed=v)
    scenario = options.scenario(a, speed=a.speeds[0])
    engines = chosen_engines(a)
    if a.single_step and a.steps is not None:
        raise UserError(
            f"--steps {' '.join(map(str, a.steps))} is not allowed with --single-step: "
            "give one or the other"
        )
    if a.single_step:
        converge_steps = None
    else:
        from campaigns.converge import DEFAULT_STEPS

        a.steps = a.steps or list(DEFAULT_STEPS)
        converge_steps = tuple(checked_steps(a))
    return SweepSetup(
        params=params,
        gains=gains,
        guide=a.guide,
        steering=options.steering(a, scenario, gains),
        scenario=scenario,
        speeds=tuple(a.speeds),
        settings=options.physics_settings(a),
        build=options.vehicle_build(a),
        engines=engines,
        tolerance=a.tolerance,
        converge_steps=converge_steps,
    )


#: The head of the engine-contact section's limit lines.
ENGINE_CONTACT = "engine contact, not a tyre"


def sections(a) -> tuple[bool, bool]:
    """(tyre, engine): which sections the options ask for. No ``--contact``: both (the
    main job), ``--quick`` the tyre section alone; ``--contact tyre`` or ``engine``: that
    one."""
    if a.quick and a.contact == "engine":
        raise UserError(
            "--quick is not allowed with --contact engine: it is the tyre section alone "
            "(give one or the other)"
        )
    if a.contact is None:
        return True, not a.quick
    return a.contact == "tyre", a.contact == "engine"


def tyre_setup(a, s):
    """The tyre section's inputs: its preset, the engines' settings with the tyre contact
    and the dynamic model's brush law at the preset's (k, mu); UserError for an option
    that has no place in it."""
    from physics.dynamic import BrushTyre
    from physics.tyre_presets import DEFAULT_PRESET, tyre_preset_spec

    for opt in ("cornering_stiffness", "tyre_fit", "tyre_engine", "cornering_coefficient"):
        if getattr(a, opt, None) is not None:
            raise UserError(
                f"--{opt.replace('_', '-')} is not allowed in the sweep's tyre section: its "
                "band is a tyre preset's source range (give --tyre-preset, or --contact engine)"
            )
    if getattr(a, "tyre_law", None) == "linear":
        raise UserError(
            "--tyre-law linear is not allowed in the sweep's tyre section: the engines' tyre "
            "is the brush law (give --tyre-law brush or none)"
        )
    t = argparse.Namespace(**vars(a))
    t.contact, t.friction = "tyre", None  # --friction is the engine section's
    preset = tyre_preset_spec(a.tyre_preset or DEFAULT_PRESET)
    settings = options.physics_settings(t)
    law = options.tyre_law(t, s.params, s.build, True)
    if not isinstance(law, BrushTyre):  # the options above rule a linear law out
        raise UserError("the sweep's tyre section needs the brush law (--tyre-law brush)")
    return preset, settings, law


def engine_namespace(a) -> argparse.Namespace:
    """The options of the engine-contact section: ``a``'s with the engines' own contact
    and without the tyre's options (the tyre section's)."""
    t = argparse.Namespace(**vars(a))
    t.contact = "engine"
    for opt in (*options.CONTACT_OPTIONS, *options.SHARED_TYRE_OPTIONS, "tyre_law"):
        if hasattr(t, opt):
            setattr(t, opt, None)
    return t


def run(a) -> int:
    from campaigns import sweep as sw
    from compare.provenance import write_json
    from study.executors import open_executor

    tyre_on, engine_on = sections(a)
    if a.plot and not engine_on:
        raise UserError(
            f"--plot {a.plot} needs the engine-contact section (the plot is its deviation "
            "against speed): not with --contact tyre or --quick"
        )
    s = setup(engine_namespace(a) if engine_on else a)
    tyre_in = tyre_setup(a, s) if tyre_on else None
    make_output_dirs(a, "json", "csv", "rrd", "plot")
    out_json = Path(a.json) if a.json else None
    done: list = []
    csv_log = sw.CsvLog(a.csv) if a.csv else None
    header = s.header() | {"sections": {"tyre": tyre_on, "engine_contact": engine_on}}
    if out_json:
        write_json(out_json, header | {"complete": False, "runs": []})

    def on_row(row, section=""):  # each row is appended to the CSV as it completes
        row = dataclasses.replace(row, kind=f"{section}{row.kind}")
        done.append(row)
        if csv_log:
            csv_log.append(row)

    answer = res = None
    try:  # one pool for both sections: its workers start, and import the engines, once
        with open_executor(a.jobs or os.cpu_count() or 1) as (executor, _):
            if tyre_on:
                answer = run_tyre_section(a, s, tyre_in, lambda r: on_row(r, "tyre "), executor)
            if engine_on:
                res = sw.run_sweep(
                    s.speeds, s.scenario, s.params, s.steering, s.settings, s.build,
                    engines=s.engines,
                    tolerance=s.tolerance,
                    executor=executor,
                    on_row=on_row,
                    progress=not a.no_progress,
                    keep_runs=bool(a.rrd),
                    converge_steps=s.converge_steps,
                    settings_spread=not a.no_settings_spread,
                )  # fmt: skip
                res.limits = {
                    e: dataclasses.replace(lim, contact=ENGINE_CONTACT)
                    for e, lim in res.limits.items()
                }
    except KeyboardInterrupt:
        if out_json:  # the finished rows, marked incomplete; the CSV has them too
            runs = [r.to_dict() for r in done]
            write_json(out_json, header | {"complete": False, "runs": runs})
        raise
    finally:
        if csv_log:
            csv_log.close()
    for line in report(a, s, tyre_in, answer, res):
        print(line)
    if out_json:
        record = res.to_json(header) if res is not None else header | {"complete": True}
        if answer is not None:
            record["tyre"] = answer.to_dict()
            record["tyre_runs"] = [r.to_dict() for r in done if r.kind.startswith("tyre ")]
        write_json(out_json, record)
        print(f"wrote {out_json}")
    if a.csv:
        print(f"wrote {a.csv}")
    write_pictures(a, s, res, answer)
    return 0


def run_tyre_section(a, s, tyre_in, on_row, executor):
    """The tyre section (:func:`campaigns.tyre_limit.tyre_limits`) from the options, on
    ``executor``."""
    from campaigns.tyre_limit import tyre_limits

    preset, settings, law = tyre_in
    steps = None if a.quick else s.converge_steps
    return tyre_limits(
        s.scenario, s.params, s.steering, settings, s.build, law, preset,
        engines=s.engines, tolerance=s.tolerance, converge_steps=steps,
        progress=not a.no_progress, keep_runs=bool(a.rrd),
        vehicle=a.vehicle or "table3", executor=executor, on_row=on_row, speeds=s.speeds,
    )  # fmt: skip


def report(a, s, tyre_in, answer, res) -> list[str]:
    """What the sweep prints: the set-up, then each section's tables and limit lines, then
    the closing line."""
    from campaigns.sweep import convergence_table, table

    out = s.lines()
    if answer is not None:
        preset, settings, law = tyre_in
        out += [
            f"Real tyre: {preset.name}, k = {preset.k:.4g} 1/rad, mu = {preset.mu:g} "
            f"({preset.source}); band k = {preset.band[0].k:.4g}-{preset.band[1].k:.4g} "
            "1/rad",
            f"  dynamic: {law.source}",
            f"  engines: {settings.rig.tyre.line()}",
        ]
        mid = answer.results["dynamic mid"]
        rows = mid.at_default_step
        eng = answer.results.get("engines")
        if eng is not None:
            rows = rows + eng.at_default_step
        out.append(table(rows))
        if eng is not None and eng.convergence:
            out.append(convergence_table(eng, s.tolerance))
        out += answer.lines()
        if a.quick:
            out.append("  (--quick: the engines at the default step only, no engine section)")
    if res is not None:
        out.append("Engine contact (each engine's own wheel-ground contact, not a tyre):")
        out += res.report_lines(s.tolerance, bool(s.converge_steps))
    if answer is not None:
        out.append(answer.closing_line())
    return out


def write_pictures(a, s, res, answer=None) -> None:
    """The Rerun recording (``--rrd``: the engine section's runs and every model's run at
    its tyre limit) and the plot (``--plot``, the engine section), where asked for."""
    if a.rrd:
        from campaigns.sweep import table
        from compare.rerun_log import log_sweep

        runs = dict(res.runs) if res is not None else {}
        lines = [] if res is None else res.lines()
        body = "" if res is None else table(res.at_default_step)
        if answer is not None:
            for name, m in answer.limits.items():
                if m.run is not None:
                    runs[(f"{name}_tyre_limit", abs(m.limit.speed))] = m.run
            lines = answer.lines() + lines + [answer.closing_line()]
        md = summary_markdown(
            "trailer-xval sweep", s.params, s.gains, s.scenario, s.settings.to_record(),
            body + "\n" + "\n".join(lines),
        )  # fmt: skip
        from study.runner import exact_reference

        exact = exact_reference(dataclasses.replace(s.scenario, speed=1.0), s.params, s.steering)
        log_sweep(
            a.rrd,
            exact,
            runs,
            recording_id=recording_id("sweep", s.scenario, s.settings),
            summary_markdown=md,
        )
        print(f"wrote {a.rrd}")
    if a.plot:
        from compare.plot import plot_sweep

        plot_sweep(res, a.plot)
        print(f"wrote {a.plot}")
