"""Where a study runs: the process pool, a real Dask LocalCluster, and the one-line errors."""

from __future__ import annotations

import socket
import sys

import pytest

from campaigns.studies import run_study
from campaigns.studyfile import load_study
from cli.main import main
from study import executors

STUDY = """
[scenario]
distance = 2.0
lane_width = 1.0
[grid]
speed = [2.0, 4.0]
"""
#: What may differ between two executors: the wall times (and nothing else).
TIMES = ("wall_time",)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def study_file(tmp_path):
    path = tmp_path / "c.toml"
    path.write_text(STUDY)
    return path


def figures(rows):
    return [{k: v for k, v in r.items() if k not in TIMES} for r in rows]


def test_a_local_cluster_gives_the_process_pools_results_bit_for_bit(study_file, tmp_path):
    pytest.importorskip("distributed", reason="the cluster test needs the dask extra")
    study = load_study(study_file)
    pool = run_study(study, tmp_path / "pool", jobs=2, progress=False)
    # One Dask worker (each one is a spawned nanny and worker process that import the
    # project: about 2 s of CPU apiece); the pool's two forked workers run the same cases.
    cluster = run_study(study, tmp_path / "dask", jobs=1, scheduler="local-dask", progress=False)
    assert pool.workers.kind == "process pool" and cluster.workers.kind == "local-dask"
    assert cluster.workers.count == 1 and cluster.ran == pool.ran == 4
    assert figures(cluster.rows) == figures(pool.rows)  # == on floats: bit for bit
    assert {r["status"] for r in cluster.rows} == {"ok"}
    assert all(r["max_B"] > 0 for r in cluster.rows)


def test_a_scheduler_address_runs_on_that_clusters_workers(study_file, tmp_path):
    distributed = pytest.importorskip("distributed", reason="needs the dask extra")
    with distributed.LocalCluster(
        n_workers=1, threads_per_worker=1, processes=True, dashboard_address="127.0.0.1:0"
    ) as cluster:
        res = run_study(
            load_study(study_file), tmp_path / "o", scheduler=cluster.scheduler_address,
            progress=False,
        )  # fmt: skip
    assert res.workers.line() == f"dask at {cluster.scheduler_address}, 1 worker process"
    assert res.ran == 4 and {r["status"] for r in res.rows} == {"ok"}


class _Client:
    """A client whose one worker runs another checkout of the project."""

    def run(self, fn):
        return {"tcp://10.0.0.9:4000": {"version": "0.1.0", "source": "0123456789abcdef"}}


def test_a_worker_with_another_project_source_is_refused():
    with pytest.raises(executors.ExecutorError) as exc:
        executors._check_workers(_Client(), "tcp://sched:8786")
    msg = str(exc.value)
    assert msg.startswith("worker tcp://10.0.0.9:4000 of tcp://sched:8786 runs")
    assert "(source 0123456789ab)" in msg
    assert msg.endswith("install the same project version on every worker")


def test_an_unreachable_scheduler_is_one_line_and_exit_code_2(
    study_file, tmp_path, monkeypatch, capsys
):
    pytest.importorskip("distributed", reason="needs the dask extra")
    monkeypatch.setattr(executors, "CONNECT_TIMEOUT", 1.0)
    address = f"tcp://127.0.0.1:{free_port()}"  # nothing listens there
    code = main(["study", str(study_file), "--out", str(tmp_path / "o"), "--scheduler", address,
                 "--no-progress"])  # fmt: skip
    _, err = capsys.readouterr()
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert f"--scheduler '{address}': cannot reach the scheduler within 1 s" in lines[0]
    assert "Traceback" not in err


def test_without_dask_the_scheduler_option_says_what_to_install(
    study_file, tmp_path, monkeypatch, capsys
):
    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed fails
    code = main(["study", str(study_file), "--out", str(tmp_path / "o"), "--scheduler",
                 "local-dask", "--no-progress"])  # fmt: skip
    _, err = capsys.readouterr()
    assert code == 2
    assert err.strip() == (
        "trailer-xval study: error: --scheduler needs Dask distributed: "
        "pip install 'tractor-trailer-xval[dask]'"
    )


def _depth() -> int:
    """The caller's Python call depth, in frames."""
    frame, n = sys._getframe(1), 0
    while frame is not None:
        frame, n = frame.f_back, n + 1
    return n


def _depth_in_a_worker(extra: int) -> int:
    """The call depth at which a local pool's worker runs a case, with the pool opened
    ``extra`` frames deeper than the caller."""
    if extra:
        return _depth_in_a_worker(extra - 1)
    with executors.open_executor(2) as (pool, _):
        return pool.submit(_depth).result()


def test_a_pools_workers_run_at_one_depth_wherever_it_is_opened():
    """The workers are forked from a thread of their own: a case runs at the same call
    depth whether the pool was opened from the command line or 40 frames down inside
    pytest (CPython 3.11's frame-stack chunks thrash at an unlucky depth: _LocalPool)."""
    assert _depth_in_a_worker(0) == _depth_in_a_worker(40)
