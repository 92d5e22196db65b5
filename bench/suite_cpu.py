"""Where the test suite's CPU time goes: a pytest plugin that charges each test its CPU.

Run (from the project root)::

    PYTHONPATH=bench .venv/bin/python -m pytest -q -p suite_cpu
    .venv/bin/python bench/suite_cpu.py            # the summary of the last run

Each process of the run (every pytest-xdist worker, or the one process with ``-n 0``)
charges each test the CPU time (user and system, of the process and of the children it
has waited for: a sweep's process pool, a Dask worker, a subprocess) between the start of
its protocol and its last report: its fixtures' set-up included, so a module's shared runs
are charged to the first test that needs them. It writes ``bench/suite-cpu-<worker>.json``
(per test, and the process's total, whose rest is collection and start-up). The script
prints the totals, the modules and the tests that cost most.

The figures inflate with the machine's load (two busy processes on SMT siblings each get
less done per CPU second), so they rank the costs; the suite's time is measured with
``time .venv/bin/python -m pytest`` (docs/performance.md).
"""

from __future__ import annotations

import collections
import json
import os
import resource
import sys
from pathlib import Path

OUT = Path(__file__).resolve().parent
_charged: dict[str, float] = collections.defaultdict(float)
_started: list[tuple[float, str]] = []


def _cpu() -> float:
    own = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def pytest_runtest_protocol(item, nextitem):
    _started[:] = [(_cpu(), item.nodeid)]


def pytest_runtest_logfinish(nodeid, location):
    if _started and _started[0][1] == nodeid:  # the controller of xdist runs no test
        _charged[nodeid] += _cpu() - _started[0][0]


def pytest_sessionfinish(session):
    if not _charged:
        return
    worker = os.environ.get("PYTEST_XDIST_WORKER", "main")
    doc = {"process_total": _cpu(), "tests": dict(_charged)}
    (OUT / f"suite-cpu-{worker}.json").write_text(json.dumps(doc, indent=1))


def summary(top: int = 20) -> str:
    """The last run's totals, its costliest modules and tests, one per line."""
    files = sorted(OUT.glob("suite-cpu-*.json"))
    if not files:
        return "no bench/suite-cpu-*.json: run the suite with -p suite_cpu first"
    tests: dict[str, float] = {}
    lines = []
    for f in files:
        doc = json.loads(f.read_text())
        tests.update(doc["tests"])
        charged = sum(doc["tests"].values())
        lines.append(f"{f.stem}: {doc['process_total']:.1f} s CPU, {charged:.1f} s in tests")
    modules: dict[str, float] = collections.defaultdict(float)
    for nodeid, cpu in tests.items():
        modules[nodeid.split("::")[0]] += cpu
    lines.append("modules:")
    lines += [f"{v:7.1f} {k}" for k, v in sorted(modules.items(), key=lambda kv: -kv[1])[:top]]
    lines.append("tests:")
    lines += [f"{v:7.1f} {k}" for k, v in sorted(tests.items(), key=lambda kv: -kv[1])[:top]]
    return "\n".join(lines)


if __name__ == "__main__":
    print(summary(int(sys.argv[1]) if len(sys.argv) > 1 else 20))
