"""Data sets are never lost or silently wrong: one writer at a time, checksums verified on read
and on rerun, damage repaired by re-simulation, no writes through links, workers that die with
their parent."""

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from mjxstack import read_dataset, read_manifest
from mjxstack.dataset import DatasetWriter, verify_dataset
from mjxstack.errors import DatasetError
from mjxstack.lock import DatasetLock
from tests.mjxstack.helpers import assert_one_line_error, invoke

ARGS = ["--n", 40, "--seed", 5, "--part-size", 10, "--backend", "native"]


def _make(out, *extra):
    r = invoke(*ARGS, *extra, "--out", out, "--json")
    assert r.exit_code == 0, r.output
    return json.loads(r.stdout[r.stdout.index("{") :])


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    out = tmp_path_factory.mktemp("ref") / "d"
    _make(out)
    return read_dataset(out)


def _part(out, p):
    return out / "parts" / f"part-{p:05d}.parquet"


def test_a_second_writer_is_refused_while_the_first_runs(tmp_path):
    out = tmp_path / "d"
    _make(out)
    before = read_dataset(out)
    with DatasetLock(out):  # a run in progress holds the data set
        for seed, force in ((5, []), (6, []), (6, ["--force"])):
            args = [seed if i and ARGS[i - 1] == "--seed" else a for i, a in enumerate(ARGS)]
            r = invoke(*args, *force, "--out", out)
            assert_one_line_error(r, "being written by another run", f"process {os.getpid()}")
    pd.testing.assert_frame_equal(read_dataset(out), before)
    # once released, the same command runs again (nothing to simulate)
    assert _make(out)["simulated_rows"] == 0


def test_a_held_lock_is_a_typed_error_naming_the_directory_and_its_holder(tmp_path):
    from mjxstack import DatasetBusyError, DatasetError

    with DatasetLock(tmp_path):
        with pytest.raises(DatasetBusyError) as info:
            DatasetLock(tmp_path).acquire()
    assert isinstance(info.value, DatasetError)
    assert info.value.path == str(tmp_path)
    assert f"process {os.getpid()}" in info.value.holder


def test_the_lock_of_a_killed_run_is_not_stale(tmp_path):
    out = tmp_path / "d"
    out.mkdir()
    code = (
        "import sys, time; from mjxstack.lock import DatasetLock; "
        f"lock = DatasetLock({str(out)!r}); lock.acquire(); print('locked', flush=True); "
        "time.sleep(60)"
    )
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().strip() == "locked"
        with pytest.raises(DatasetError, match=f"process {proc.pid}"):
            DatasetLock(out).acquire()
    finally:
        proc.kill()  # kill -9: the holder cannot clean up
        proc.wait()
        proc.stdout.close()
    lock = DatasetLock(out)
    lock.acquire()
    assert lock.held
    lock.release()


@pytest.mark.parametrize("damage", ["flip", "delete", "copy", "truncate", "extra"])
def test_damage_is_refused_on_read_and_repaired_by_a_rerun(tmp_path, reference, damage):
    out = tmp_path / "d"
    _make(out)
    target = _part(out, 2)
    if damage == "flip":  # values inside the Parquet file change, the file still parses
        data = bytearray(target.read_bytes())
        frame = pd.read_parquet(target)
        raw = frame["xOff_1"].to_numpy()[0].tobytes()
        at = bytes(data).index(raw)
        data[at] ^= 0x01
        target.write_bytes(bytes(data))
        assert pd.read_parquet(target)["xOff_1"].iloc[0] != frame["xOff_1"].iloc[0]
    elif damage == "delete":
        target.unlink()
    elif damage == "copy":
        target.write_bytes(_part(out, 1).read_bytes())
    elif damage == "truncate":
        target.write_bytes(target.read_bytes()[:100])
    else:
        (out / "parts" / "part-00009.parquet").write_bytes(_part(out, 1).read_bytes())
    assert verify_dataset(out)
    with pytest.raises(DatasetError, match="damaged.*rerun"):
        read_dataset(out)
    summary = _make(out)
    # only the damaged part is simulated again; a stray part beyond the set is removed
    assert summary["simulated_rows"] == (0 if damage == "extra" else 10)
    assert verify_dataset(out) == []
    pd.testing.assert_frame_equal(read_dataset(out), reference)
    assert read_manifest(out)["status"] == "complete"


def test_a_damaged_csv_data_set_is_refused_and_rebuilt(tmp_path, reference):
    out = tmp_path / "d"
    _make(out, "--format", "csv")
    text = (out / "data.csv").read_text().splitlines()
    (out / "data.csv").write_text("\n".join(text[:-3]) + "\n")  # three rows lost
    with pytest.raises(DatasetError, match="data.csv differs from its recorded checksum"):
        read_dataset(out)
    assert _make(out, "--format", "csv")["simulated_rows"] == 40
    frame = read_dataset(out)
    assert frame["sample"].tolist() == reference["sample"].tolist()
    pd.testing.assert_series_equal(frame["onTop_1"], reference["onTop_1"])


def test_an_interrupted_part_without_its_checksum_is_redone_only_if_its_rows_are_wrong(tmp_path):
    identity = {"format": "parquet", "n": 20, "part_size": 10}
    with DatasetWriter(tmp_path / "d", identity) as writer:
        frame = pd.DataFrame({"sample": range(10), "onTop_1": [1] * 10})
        writer.write_part(0, frame)
        writer.write_part(1, frame)
        writer._sidecar(0).unlink()  # killed between the part and its side file
        writer._sidecar(1).unlink()
        _part(tmp_path / "d", 1).write_bytes(b"PAR1 not really")
        assert writer.missing_parts() == [1]


def test_no_write_goes_through_a_link_out_of_the_data_set(tmp_path):
    outside = tmp_path / "outside"
    outside.mkdir()
    (outside / "keep.parquet").write_text("precious")
    out = tmp_path / "d"
    out.mkdir()
    (out / "parts").symlink_to(outside, target_is_directory=True)
    for extra in ([], ["--force"]):
        assert_one_line_error(invoke(*ARGS, *extra, "--out", out), "symbolic link")
    assert sorted(p.name for p in outside.iterdir()) == ["keep.parquet"]
    assert (outside / "keep.parquet").read_text() == "precious"


def test_a_damaged_manifest_is_an_error_and_force_replaces_it(tmp_path):
    out = tmp_path / "d"
    _make(out)
    body = json.loads((out / "manifest.json").read_text())
    body["identity"] = "x"
    (out / "manifest.json").write_text(json.dumps(body))
    assert_one_line_error(invoke(*ARGS, "--out", out), "damaged", "--force")
    assert _make(out, "--force")["rows"] == 40
    assert verify_dataset(out) == []


_ORPHAN = """
import multiprocessing as mp, sys, time
from mjxstack.run import _die_with_parent

def child(parent, path):
    _die_with_parent(parent)
    with open(path, "w") as fh:
        fh.write("alive")
    time.sleep(120)

if __name__ == "__main__":
    import os
    proc = mp.get_context("spawn").Process(target=child, args=(os.getpid(), sys.argv[1]))
    proc.start()
    print(proc.pid, flush=True)
    time.sleep(120)
"""


def test_worker_processes_die_with_their_parent(tmp_path):
    script = tmp_path / "orphan.py"
    script.write_text(_ORPHAN)
    flag = tmp_path / "alive"
    env = {**os.environ, "PYTHONPATH": os.getcwd()}
    parent = subprocess.Popen(
        [sys.executable, str(script), str(flag)], stdout=subprocess.PIPE, text=True, env=env
    )
    child = int(parent.stdout.readline())
    deadline = time.monotonic() + 60
    while not flag.exists() and time.monotonic() < deadline:
        time.sleep(0.1)
    assert flag.exists(), "the child never started"
    parent.send_signal(signal.SIGKILL)
    parent.wait()
    parent.stdout.close()
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline:
        try:
            os.kill(child, 0)
        except ProcessLookupError:
            return
        # a zombie is dead too; its parent (now init) reaps it
        with open(f"/proc/{child}/stat") as fh:
            if fh.read().split(") ")[-1].startswith("Z"):
                return
        time.sleep(0.1)
    os.kill(child, signal.SIGKILL)
    pytest.fail("the worker outlived its killed parent")


def _interrupted(out):
    """Make a complete data set look like a run that was stopped before it finished."""
    body = json.loads((out / "manifest.json").read_text())
    for key in ("parts", "columns", "finished", "wall_s", "env_steps", "workers"):
        body.pop(key, None)
    body.update(status="running", rows=0)
    (out / "manifest.json").write_text(json.dumps(body))


@pytest.mark.parametrize("state", ["complete", "interrupted"])
@pytest.mark.parametrize("with_side_file", [True, False])
def test_a_part_copied_in_from_another_data_set_is_simulated_again(
    tmp_path, reference, state, with_side_file
):
    out, other = tmp_path / "d", tmp_path / "other"
    _make(out)
    r = invoke(*ARGS[:2], "--seed", 21, *ARGS[4:], "--out", other)  # another seed
    assert r.exit_code == 0, r.output
    for suffix in (".parquet", ".parquet.sha256"):
        name = f"part-00002{suffix}"
        (out / "parts" / name).unlink()
        if suffix == ".parquet" or with_side_file:
            (out / "parts" / name).write_bytes((other / "parts" / name).read_bytes())
    if state == "interrupted":
        _interrupted(out)
    else:
        with pytest.raises(DatasetError, match="damaged.*rerun"):
            read_dataset(out)
    assert _make(out)["simulated_rows"] == 10
    pd.testing.assert_frame_equal(read_dataset(out), reference)


def test_a_part_copied_over_another_of_the_same_set_is_simulated_again(tmp_path, reference):
    out = tmp_path / "d"
    _make(out)
    _interrupted(out)
    for suffix in (".parquet", ".parquet.sha256"):  # part 1 and its side file as part 2
        (out / "parts" / f"part-00002{suffix}").write_bytes(
            (out / "parts" / f"part-00001{suffix}").read_bytes()
        )
    assert _make(out)["simulated_rows"] == 10
    pd.testing.assert_frame_equal(read_dataset(out), reference)


def test_a_complete_manifest_without_its_checksums_is_damaged_and_repaired(tmp_path, reference):
    out = tmp_path / "d"
    _make(out)
    body = json.loads((out / "manifest.json").read_text())
    del body["parts"]
    (out / "manifest.json").write_text(json.dumps(body))
    _part(out, 2).write_bytes(_part(out, 1).read_bytes())  # and a part copied over another
    with pytest.raises(DatasetError, match="records no .*checksums.*rerun the command"):
        read_dataset(out)
    assert _make(out)["simulated_rows"] == 10  # the side files tell the copy
    assert [rec["file"] for rec in read_manifest(out)["parts"]] == [
        f"part-{p:05d}.parquet" for p in range(4)
    ]
    pd.testing.assert_frame_equal(read_dataset(out), reference)


@pytest.mark.parametrize(
    "fmt, name, make, needle",
    [
        ("parquet", "parts", "file", "not a directory"),
        ("parquet", "manifest.json", "dir", "a directory, not a file"),
        ("csv", "data.csv", "dir", "a directory, not a file"),
    ],
)
def test_a_name_of_the_wrong_kind_is_one_line_and_a_rerun_completes(
    tmp_path, reference, fmt, name, make, needle
):
    out = tmp_path / "d"
    _make(out, "--format", fmt)
    manifest = (out / "manifest.json").read_text() if name != "manifest.json" else None
    path = out / name
    if path.is_dir():
        import shutil

        shutil.rmtree(path)
    else:
        path.unlink()
    if make == "file":
        path.write_text("in the way")
    else:
        path.mkdir()
        (path / "x").write_text("in the way")
    assert_one_line_error(invoke(*ARGS, "--format", fmt, "--out", out), repr(str(path)), needle)
    if manifest is not None:  # the manifest was not touched (not left "repairing")
        assert (out / "manifest.json").read_text() == manifest
    assert _make(out, "--format", fmt, "--force")["rows"] == 40
    frame = read_dataset(out)
    assert frame["sample"].tolist() == reference["sample"].tolist()
    pd.testing.assert_series_equal(frame["onTop_1"], reference["onTop_1"])


def test_a_full_disk_is_one_line_keeps_the_written_parts_and_a_rerun_completes(
    tmp_path, reference, monkeypatch
):
    import errno

    import pyarrow.parquet as pq

    real = pq.write_table
    calls = []

    def fills_the_disk(table, where, *a, **k):
        calls.append(where)
        if len(calls) == 3:
            with open(where, "wb") as fh:  # half a file, then the disk is full
                fh.write(b"PAR1")
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return real(table, where, *a, **k)

    monkeypatch.setattr(pq, "write_table", fills_the_disk)
    out = tmp_path / "d"
    r = invoke(*ARGS, "--out", out)
    assert r.exit_code == 2 and "Traceback" not in r.output, r.output
    errors = [ln for ln in r.output.splitlines() if "error" in ln]  # under the progress bar
    assert len(errors) == 1 and errors[0].startswith("error: cannot write"), r.output
    assert "No space left on device" in errors[0] and "rerun" in errors[0]
    assert read_manifest(out)["status"] == "running"
    assert sorted(p.name for p in (out / "parts").iterdir()) == [
        f"part-{p:05d}.parquet{s}" for p in range(2) for s in ("", ".sha256")
    ]  # two parts kept, no temporary file left
    monkeypatch.setattr(pq, "write_table", real)
    assert _make(out)["simulated_rows"] == 20
    pd.testing.assert_frame_equal(read_dataset(out), reference)


@pytest.mark.parametrize(
    "change, needle",
    [
        ({"friction": "0.6"}, "friction='0.6'"),
        ({"timestep": None}, "timestep=None"),
        ({"iterations": True}, "iterations=True"),
        ({"free_base": "no"}, "free_base='no'"),
        ({"condim": 3.5}, "condim=3.5"),
    ],
)
def test_a_manifest_with_a_wrong_physics_value_is_one_line_in_evaluate(tmp_path, change, needle):
    from mjxstack.config import PhysicsConfig
    from mjxstack.errors import ConfigError
    from search.evaluation.files import evaluate_files

    out = tmp_path / "d"
    _make(out)
    body = json.loads((out / "manifest.json").read_text())
    body["identity"]["physics"].update(change)
    (out / "manifest.json").write_text(json.dumps(body))
    with pytest.raises(ConfigError, match=re.escape(needle)):
        PhysicsConfig.from_dict(body["identity"]["physics"])
    model = Path(__file__).resolve().parents[2] / "benchmarks/results/models/e1_paper.json"
    with pytest.raises(ConfigError, match=re.escape(needle)):
        evaluate_files(model, out, backend="native", quiet=True)


def test_a_manifest_naming_a_key_twice_is_damaged(tmp_path):
    out = tmp_path / "d"
    _make(out)
    text = (out / "manifest.json").read_text()
    (out / "manifest.json").write_text(text.replace('"rows": 40', '"rows": 40, "rows": 10', 1))
    with pytest.raises(DatasetError, match="damaged manifest.*'rows' appears twice"):
        read_dataset(out)
