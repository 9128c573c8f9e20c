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
from tests.mjxstack.helpers import assert_one_line_error, invoke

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
    from search.evaluation.files import evaluate_files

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


def test_a_params_file_need_not_reach_the_nodes(tmp_path):
    """The rows travel with the tasks: the params file is read once, where the command runs."""
    params = tmp_path / "towers.csv"
    pd.DataFrame(
        {
            "xOff_1": [0.0, 0.01, 0.02, 0.04] * 5,
            "yOff_1": [0.0, -0.01, 0.0, 0.0] * 5,
            "dropOff_1": [0.01, 0.02, 0.05, 0.01] * 5,
            "sample": range(100, 120),
        }
    ).to_csv(params, index=False)
    args = {"params_file": str(params), "part_size": 5, "backend": "native"}
    execute(*prepare(Job(out=str(tmp_path / "local"), **args)))
    prepared = prepare(Job(out=str(tmp_path / "ray"), cluster="ray", **args))
    params.unlink()  # the nodes have no copy of it
    summary = execute(*prepared)
    assert summary["simulated_rows"] == 20
    pd.testing.assert_frame_equal(read_dataset(tmp_path / "ray"), read_dataset(tmp_path / "local"))


def test_mjxstack_has_no_import_cycle():
    import ast

    package = Path(__file__).resolve().parents[2] / "mjxstack"
    imports = {}
    for path in package.glob("*.py"):
        found = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("mjxstack."):
                found.add(node.module.split(".")[1])
            elif isinstance(node, ast.Import):
                found |= {
                    a.name.split(".")[1] for a in node.names if a.name.startswith("mjxstack.")
                }
        imports[path.stem] = found

    def reaches(start, goal, seen=()):
        return any(
            m == goal or (m not in seen and reaches(m, goal, (*seen, m)))
            for m in imports.get(start, ())
        )

    assert [m for m in imports if reaches(m, m)] == []


def _ours(tag: str) -> list[tuple[int, str]]:
    """``(pid, command line)`` of the processes whose command line names ``tag``."""
    found = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit() and int(d.name) != os.getpid():
            try:
                cmd = (d / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="ignore")
            except OSError:
                continue
            if tag in cmd:
                found.append((int(d.name), cmd))
    return found


def _parent(pid: int) -> int | None:
    try:
        return int(Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[1])
    except (OSError, IndexError, ValueError):
        return None


@pytest.mark.slow
def test_a_node_lost_mid_run_ends_in_one_line_and_a_rerun_completes(tmp_path, local):
    import shutil
    import signal
    import socket
    import subprocess
    import sys
    import tempfile

    temp = tempfile.mkdtemp(prefix="rk", dir="/tmp")  # Ray's socket paths must stay short
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    env = {
        **os.environ,
        "RAY_health_check_period_ms": "500",
        "RAY_health_check_timeout_ms": "500",
        "RAY_health_check_failure_threshold": "3",
        "RAY_health_check_initial_delay_ms": "0",
    }
    env.pop("RAY_ADDRESS", None)
    ray_cli = [sys.executable, "-m", "ray.scripts.scripts"]
    out = tmp_path / "data"
    run = None
    cmd = [sys.executable, "-m", "mjxstack.rollout", "--experiment", "e2", "--n", "60"]
    cmd += ["--seed", "21", "--part-size", "10", "--backend", "native", "--out", str(out)]
    try:
        for extra in (
            ["--head", "--num-cpus", "0", "--port", str(port), "--temp-dir", temp],
            ["--address", f"127.0.0.1:{port}", "--num-cpus", "2"],
        ):
            subprocess.run(
                [*ray_cli, "start", *extra, "--disable-usage-stats"],
                env=env,
                check=True,
                capture_output=True,
                timeout=120,
            )
        run = subprocess.Popen(
            [*cmd, "--cluster", "ray"],
            env={**env, "RAY_ADDRESS": f"127.0.0.1:{port}"},
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
        )
        raylets = sorted(p for p, c in _ours(temp) if "raylet/raylet " in c and "raylet.1" in c)
        assert raylets, "the second node's raylet was not found"
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and not any(  # a part runs on that node
            c.startswith("ray::_task") and _parent(pid) == raylets[0]
            for pid, c in _ours("ray::_task")
        ):
            time.sleep(0.1)
        os.kill(raylets[0], signal.SIGKILL)  # the node is lost with parts running on it
        output, _ = run.communicate(timeout=180)
    finally:
        if run is not None and run.poll() is None:
            run.kill()
            run.communicate()
        for pid, _ in _ours(temp):
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
        shutil.rmtree(temp, ignore_errors=True)
    assert run.returncode == 2, output
    assert "Traceback" not in output
    errors = [ln for ln in output.splitlines() if ln.startswith("error:")]
    assert len(errors) == 1 and "node(s) were lost" in errors[0], output
    assert output.strip().splitlines()[-1] == errors[0]
    rerun = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=300)
    assert rerun.returncode == 0, rerun.stdout + rerun.stderr
    pd.testing.assert_frame_equal(read_dataset(out), local)
