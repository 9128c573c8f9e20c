"""Rollouts as Ray tasks on a local Ray instance (2 CPUs): the same data as a local run,
a killed worker retried, resume across local and Ray, a clean error for a missing cluster."""

from __future__ import annotations

import os
import threading
import time
from pathlib import Path

import pandas as pd
import pytest
import ray  # the dev extra installs it: CI runs these tests, a missing Ray is a failure

from mjxstack import read_dataset, read_manifest
from mjxstack.run import Job, execute, prepare
from tests.mjxstack.test_rollout_cli import assert_one_line_error, invoke

ARGS = {"experiment": "e2", "n": 60, "seed": 21, "part_size": 10, "backend": "native"}


@pytest.fixture(scope="module", autouse=True)
def local_ray():
    os.environ.pop("RAY_ADDRESS", None)
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield
    ray.shutdown()


@pytest.fixture(scope="module")
def local(tmp_path_factory):
    out = tmp_path_factory.mktemp("local") / "d"
    execute(*prepare(Job(out=str(out), **ARGS)))
    return read_dataset(out)


def test_ray_gives_the_data_of_a_local_run(tmp_path, local):
    out = tmp_path / "d"
    summary = execute(*prepare(Job(out=str(out), cluster="ray", **ARGS)))
    assert summary["simulated_rows"] == 60
    pd.testing.assert_frame_equal(read_dataset(out), local)
    assert read_manifest(out)["cluster"] == "ray"


def test_resume_across_local_and_ray(tmp_path, local):
    out = tmp_path / "d"
    execute(*prepare(Job(out=str(out), **ARGS)))
    for p in (1, 4):  # two parts lost: a rerun on Ray simulates only those
        (out / "parts" / f"part-{p:05d}.parquet").unlink()
    summary = execute(*prepare(Job(out=str(out), cluster="ray", **ARGS)))
    assert summary["simulated_rows"] == 20
    pd.testing.assert_frame_equal(read_dataset(out), local)


def _busy_part_worker() -> int | None:
    """The pid of a Ray worker process running a part (its title names the task)."""
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            title = (d / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="ignore")
        except OSError:
            continue
        if title.startswith("ray::_task"):
            return int(d.name)
    return None


def test_a_worker_killed_mid_part_is_retried_and_nothing_is_lost(tmp_path, local):
    out = tmp_path / "d"
    killed = []

    def killer():
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and not killed:
            pid = _busy_part_worker()
            if pid is not None:
                os.kill(pid, 9)
                killed.append(pid)
            time.sleep(0.02)

    thread = threading.Thread(target=killer)
    thread.start()
    execute(*prepare(Job(out=str(out), cluster="ray", **ARGS)))
    thread.join()
    assert killed, "no worker was found running a part"
    pd.testing.assert_frame_equal(read_dataset(out), local)
    assert sorted(p.name for p in (out / "parts").glob("*.parquet")) == [
        f"part-{p:05d}.parquet" for p in range(6)
    ]


def test_an_unreachable_cluster_is_one_line(tmp_path, monkeypatch):
    ray.shutdown()
    try:
        monkeypatch.setenv("RAY_ADDRESS", "127.0.0.1:1")
        r = invoke("--n", 4, "--backend", "native", "--cluster", "ray", "--out", tmp_path / "x")
        assert_one_line_error(r, "cannot reach the Ray cluster", "127.0.0.1:1")
    finally:
        monkeypatch.delenv("RAY_ADDRESS")
        ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)


def test_evaluate_simulates_its_corrections_on_ray_with_the_same_result(tmp_path):
    from search.closed_loop import evaluate_files

    test = tmp_path / "test"
    execute(
        *prepare(Job(out=str(test), experiment="e1", n=80, seed=5, part_size=40, backend="native"))
    )
    model = Path(__file__).resolve().parents[2] / "benchmarks/results/models/e1_paper.json"
    runs = {}
    for cluster in ("local", "ray"):
        ev, record = evaluate_files(
            model, test, backend="native", quiet=True, cluster=cluster, work=tmp_path / cluster
        )
        runs[cluster] = ev.to_json()
        assert record["simulator"]["cluster"] == cluster
    assert runs["ray"] == runs["local"] and runs["local"]["changed"] > 0
