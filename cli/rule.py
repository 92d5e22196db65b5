"""``trailer-xval rule``: the limit as a rule, fitted on some vehicles, checked on the others.

Runs a rule study file (``studies/rule.toml``): every vehicle on every tyre preset on the
scaled lane change and steady turn, each limit found on the dynamic model through the
study layer (a journal in the output directory: a rerun resumes), the spot checks on the
engines with ``--contact tyre``; then prints the rule a_y L / (k g T) < Pi* with its fitted
constant and each left-out vehicle's error, and draws the limit against it and against
a_y / (mu g) (docs/rule.md).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from campaigns.options import MAX_JOBS, UserError, jobs_count, png_file
from kinematic.errors import InputError

__all__ = ["add_parser", "run"]

DEFAULT_FILE = "studies/rule.toml"


def add_parser(sub) -> argparse.ArgumentParser:
    """Add the ``rule`` subcommand to ``sub`` (argparse's subparsers); returns its parser."""
    p = sub.add_parser(
        "rule", help="the limit as a rule a_y L / (k g T) < Pi*, fitted leaving one vehicle out",
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter,
    )  # fmt: skip
    p.add_argument(
        "file", metavar="FILE.toml", nargs="?", default=DEFAULT_FILE,
        help=f"the rule study file (default {DEFAULT_FILE})",
    )  # fmt: skip
    p.add_argument(
        "--out-dir", metavar="DIR", default=None,
        help="output directory: the journal, rule.json, limits.csv (default out/<file name>)",
    )  # fmt: skip
    p.add_argument(
        "--jobs", type=jobs_count, default=None,
        help=f"worker processes, 1 to {MAX_JOBS} (default: the CPU count)",
    )  # fmt: skip
    p.add_argument(
        "--scheduler", metavar="ADDRESS|local-dask", default=None,
        help="run on a Dask cluster (needs the dask extra), as for `study`",
    )  # fmt: skip
    p.add_argument(
        "--plot", type=png_file, metavar="FILE.png", default=None,
        help="draw the limit against the rule's variable and against a_y / (mu g) "
        "(default DIR/rule.png; needs the plot extra)",
    )  # fmt: skip
    p.add_argument("--no-spot", action="store_true", help="skip the spot checks on the engines")
    p.set_defaults(func=run)
    return p


def run(a) -> int:
    import os

    from campaigns.rule import (
        fit_rule,
        load_rule_spec,
        plot_rule,
        report_lines,
        run_rule,
        write_outputs,
    )
    from study.executors import ExecutorError

    spec = load_rule_spec(a.file)
    out = Path(a.out_dir) if a.out_dir else Path("out") / spec.name
    if out.exists() and not out.is_dir():
        raise UserError(f"--out-dir {str(out)!r} is not allowed: it is a file, not a directory")
    try:
        outcome = run_rule(
            spec, out, jobs=a.jobs or os.cpu_count() or 1, scheduler=a.scheduler,
            spot=not a.no_spot,
        )  # fmt: skip
    except ExecutorError as exc:
        raise UserError(str(exc)) from None
    if outcome.interrupted:
        print(f"interrupted: the journal {out / 'journal.jsonl'} keeps every finished case; "
              "run the same command again to resume")  # fmt: skip
        return 130
    fits = fit_rule(outcome.limits)
    for line in report_lines(outcome, fits):
        print(line)
    written = write_outputs(outcome, fits, out)
    try:
        written.append(plot_rule(outcome.limits, fits, a.plot or out / "rule.png"))
    except InputError as exc:  # no matplotlib: the plot extra
        print(f"no plot: {exc}")
    print(
        f"{outcome.ran} cases ran, {outcome.skipped} from the journal, "
        f"{outcome.wall_time:.1f} s wall time"
    )
    for path in written:
        print(f"wrote {path}")
    return 0
