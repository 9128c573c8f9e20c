"""The ``python -m mjxstack.rollout`` command: data sets, resume, and one-line errors."""

import json
import os

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

import mjxstack.run as run_mod
from mjxstack import read_dataset, read_manifest
from tests.mjxstack.helpers import assert_one_line_error, invoke

runner = CliRunner()


def test_native_csv_data_set_reads_in_pandas(tmp_path):
    out = tmp_path / "e1"
    r = invoke(
        "--n",
        40,
        "--seed",
        3,
        "--out",
        out,
        "--backend",
        "native",
        "--format",
        "csv",
        "--part-size",
        16,
        "--json",
    )
    assert r.exit_code == 0, r.output
    summary = json.loads(r.stdout[r.stdout.index("{") :])
    frame = pd.read_csv(out / "data.csv")
    assert len(frame) == 40 == summary["rows"]
    assert list(frame.columns[:4]) == ["xOff_1", "yOff_1", "dropOff_1", "onTop_1"]
    assert frame["sample"].tolist() == list(range(40))
    assert set(frame["onTop_1"]) <= {0, 1}
    manifest = read_manifest(out)
    assert manifest["status"] == "complete" and manifest["rows"] == 40
    assert manifest["identity"]["distributions"]["xOff_1"] == "uniform(-0.03, 0.03)"
    assert manifest["identity"]["physics"]["friction"] == 0.6
    assert not (out / "parts").exists()
    # Atomic writes go through mkstemp (owner-only); the published files follow the umask.
    mask = os.umask(0)
    os.umask(mask)
    for f in (out / "data.csv", out / "manifest.json"):
        assert f.stat().st_mode & 0o777 == 0o666 & ~mask


@pytest.mark.slow
def test_resume_after_interruption_equals_an_uninterrupted_run(tmp_path, monkeypatch):
    args = [
        "--experiment",
        "e2",
        "--cubes",
        2,
        "--n",
        80,
        "--seed",
        9,
        "--batch",
        64,
        "--part-size",
        32,
        "--workers",
        1,
    ]
    full = invoke(*args, "--out", tmp_path / "full")
    assert full.exit_code == 0, full.output

    real = run_mod.simulate_part
    calls = {"n": 0}

    def dies_on_second_part(*a, **k):
        calls["n"] += 1
        if calls["n"] == 2:
            raise KeyboardInterrupt
        return real(*a, **k)

    monkeypatch.setattr(run_mod, "simulate_part", dies_on_second_part)
    part = tmp_path / "part"
    cut = invoke(*args, "--out", part)
    assert cut.exit_code == 130
    assert read_manifest(part)["status"] == "running"
    assert len(list((part / "parts").glob("part-*.parquet"))) == 1
    (part / "parts" / ".part-00001.parquet.junk.tmp").write_bytes(b"half a part")
    monkeypatch.setattr(run_mod, "simulate_part", real)
    resumed = invoke(*args, "--out", part)
    assert resumed.exit_code == 0, resumed.output
    assert "resuming: 1 part(s)" in resumed.output
    pd.testing.assert_frame_equal(read_dataset(part), read_dataset(tmp_path / "full"))
    again = invoke(*args, "--out", part)
    assert again.exit_code == 0 and "already complete" in again.output


def test_params_table_is_simulated_row_by_row(tmp_path):
    table = pd.DataFrame(
        {"xOff_1": [0.0, 0.04], "yOff_1": [0.0, 0.0], "dropOff_1": [0.01, 0.01], "sample": [7, 9]}
    )
    table.to_csv(tmp_path / "p.csv", index=False)
    r = invoke("--params", tmp_path / "p.csv", "--out", tmp_path / "out", "--backend", "native")
    assert r.exit_code == 0, r.output
    frame = read_dataset(tmp_path / "out")
    assert frame["sample"].tolist() == [7, 9]
    assert frame["onTop_1"].tolist() == [1, 0]
    np.testing.assert_array_equal(frame["xOff_1"], table["xOff_1"])


def test_a_different_command_is_refused_without_force(tmp_path):
    out = tmp_path / "d"
    assert invoke("--n", 8, "--out", out, "--backend", "native").exit_code == 0
    before = read_dataset(out)
    r = invoke("--n", 8, "--seed", 1, "--out", out, "--backend", "native")
    assert_one_line_error(r, "different command", "seed", "--force")
    pd.testing.assert_frame_equal(read_dataset(out), before)
    r = invoke("--n", 8, "--seed", 1, "--out", out, "--backend", "native", "--force")
    assert r.exit_code == 0
    assert read_manifest(out)["identity"]["seed"] == 1


@pytest.mark.parametrize(
    "args, needles",
    [
        (["--n", 0], ["--n=0", "[1, 100,000,000]"]),
        (["--n", -5], ["--n=-5"]),
        # choices are the library's (EXPERIMENTS, BACKENDS, FORMATS), checked by typer
        (["--experiment", "e3"], ["Invalid value for '--experiment'", "'e3' is not one of"]),
        (["--backend", "gpu"], ["'gpu' is not one of 'mjx', 'native'"]),
        (["--format", "xlsx"], ["'xlsx' is not one of 'parquet', 'csv'"]),
        (["--dist", "xOff=uniform(-1,1)"], ["valid range"]),
        (["--friction", "-1"], ["friction"]),
        (["--seed", 2**64], ["--seed=18446744073709551616", "[0, 2^64)"]),
        # typer's own refusals look like the project's errors: one line, the --help to try
        (["--n", "1.5"], ["Invalid value for '--n'", "--help"]),
        (["--n", "abc"], ["Invalid value for '--n'", "--help"]),
        (["--bogus", "1"], ["No such option: --bogus", "--help"]),
        (["--n", 10**12], ["--n=1000000000000", "[1, 100,000,000]"]),
    ],
)
def test_bad_options_are_one_line_errors(tmp_path, args, needles):
    assert_one_line_error(
        invoke(*args, "--out", tmp_path / "x", "--backend", "native")
        if "--backend" not in args
        else invoke(*args, "--out", tmp_path / "x"),
        *needles,
    )
    assert not (tmp_path / "x" / "manifest.json").exists()


@pytest.mark.parametrize(
    "body, needles",
    [
        ("xOff_1,yOff_1,dropOff_1\n0.0,0.0,0.2\n0.3,0.0,0.01\n", ["xOff_1=0.3", "row 2", "range"]),
        ("xOff_1,yOff_1,dropOff_1\n0.0,nan,0.01\n", ["yOff_1", "row 1", "finite"]),
        ("xOff_1,yOff_1\n0.0,0.0\n", ["missing column", "dropOff_1"]),
        ("xOff_1,yOff_1,dropOff_1\n0.0,abc,0.01\n", ["yOff_1", "'abc'"]),
        # one field more than the header: pandas would shift the columns
        ("xOff_1,yOff_1,dropOff_1\n0.01,0.0,0.02,0.03\n", ["Expected 3 columns, got 4"]),
        ("xOff_1,yOff_1,dropOff_1,xOff_1\n0,0,0.01,0.02\n", ["['xOff_1']", "more than once"]),
        ("xOff_1,yOff_1,dropOff_1,sample\n0,0,0.01,1e30\n", ["sample in row 1", "whole"]),
        ("xOff_1,yOff_1,dropOff_1,sample\n0,0,0.01,1.5\n", ["sample in row 1", "1.5"]),
        ("", ["is empty"]),
    ],
)
def test_bad_params_files_are_one_line_errors(tmp_path, body, needles):
    (tmp_path / "p.csv").write_text(body)
    r = invoke("--params", tmp_path / "p.csv", "--out", tmp_path / "o", "--backend", "native")
    assert_one_line_error(r, *needles)


def test_unwritable_and_missing_paths_are_one_line_errors(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    assert_one_line_error(invoke("--out", blocker, "--backend", "native"), "not a directory")
    assert blocker.read_text() == "not a directory"
    assert_one_line_error(invoke("--out", blocker / "sub", "--backend", "native"), "cannot write")
    assert_one_line_error(
        invoke("--params", tmp_path / "none.csv", "--out", tmp_path / "o"), "does not exist"
    )


@pytest.mark.slow
def test_two_worker_processes_give_the_same_data_as_one(tmp_path):
    args = ["--n", 48, "--seed", 4, "--batch", 64, "--part-size", 16]
    one = invoke(*args, "--workers", 1, "--out", tmp_path / "one")
    two = invoke(*args, "--workers", 2, "--out", tmp_path / "two")
    assert one.exit_code == 0 and two.exit_code == 0, two.output
    pd.testing.assert_frame_equal(read_dataset(tmp_path / "one"), read_dataset(tmp_path / "two"))
    assert read_manifest(tmp_path / "two")["workers"] == 2


def test_writers_opening_one_directory_at_once_do_not_trip_each_other(tmp_path):
    # Worker processes each open the data set the parent prepared; their write probes
    # must not collide (a shared probe name made one worker's unlink fail).
    from concurrent.futures import ThreadPoolExecutor

    from mjxstack.dataset import DatasetWriter

    identity = {"format": "csv", "n": 4, "part_size": 2}
    parent = DatasetWriter(tmp_path / "out", identity)  # holds the lock, as the parent run

    def open_many(_):
        for _ in range(200):
            DatasetWriter(tmp_path / "out", identity, lock=False)

    with ThreadPoolExecutor(4) as pool:
        list(pool.map(open_many, range(4)))
    parent.close()
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == [".lock", "manifest.json"]


@pytest.mark.parametrize(
    "args, needles",
    [
        (["--dist", "[/foo]"], ["distribution '[/foo]'"]),
        (["--experiment", "[/x]"], ["'[/x]' is not one of 'e1', 'e2'"]),
        (["--dist", "xOff=normal(1,0.001,-0.01,0.01)"], ["[lo, hi] holds no probability mass"]),
    ],
)
def test_user_text_is_printed_as_given_never_as_markup(tmp_path, args, needles):
    assert_one_line_error(invoke(*args, "--out", tmp_path / "x", "--backend", "native"), *needles)


def test_an_output_path_that_looks_like_markup_is_written_and_named(tmp_path):
    out = tmp_path / "a[/x]ds"
    r = invoke("--n", 4, "--out", out, "--backend", "native")
    assert r.exit_code == 0, r.output
    assert "a[/x]ds" in r.output.replace("\n", "")
    assert len(read_dataset(out)) == 4


def test_native_mujoco_warnings_go_to_the_data_set_not_the_working_directory(tmp_path, monkeypatch):
    cwd = tmp_path / "cwd"
    cwd.mkdir()
    monkeypatch.chdir(cwd)
    out = tmp_path / "d"
    r = invoke("--n", 2, "--backend", "native", "--friction", "1e300", "--out", out)  # blows up
    assert r.exit_code == 0, r.output
    assert list(cwd.iterdir()) == []  # no MUJOCO_LOG.TXT
    assert "Nan, Inf or huge value" in (out / "mujoco.log").read_text()
    assert "WARNING" not in r.output
    assert read_dataset(out)["nonfinite_1"].all()


def test_no_more_worker_processes_than_parts(tmp_path, monkeypatch):
    from mjxstack.run import Job, execute, prepare

    seen = {}

    def parallel(job, todo, workers, *rest):
        seen["workers"] = workers
        raise KeyboardInterrupt  # counted; nothing to simulate here

    monkeypatch.setattr(run_mod, "_run_parallel", parallel)
    job = Job(out=str(tmp_path / "d"), n=20, part_size=10, workers=8, backend="mjx")
    with pytest.raises(KeyboardInterrupt):
        execute(*prepare(job))
    assert seen["workers"] == 2


def test_a_cube_edge_that_is_not_a_number_is_named_as_such(tmp_path):
    from mjxstack.rollout import app

    r = CliRunner().invoke(app, ["--cube-size", "nan", "--n", "5", "--out", str(tmp_path / "x")])
    assert r.exit_code == 2 and "nan: expected a finite cube edge in [0.01, 0.2] m" in r.output
    assert "less than or equal" not in r.output
