"""Data sets are never lost or silently wrong: one writer at a time, checksums verified on read
and on rerun, damage repaired by re-simulation, no writes through links, workers that die with
their parent."""

import json
import os
import signal
import subprocess
import sys
import time

import pandas as pd
import pytest

from mjxstack import read_dataset, read_manifest
from mjxstack.dataset import DatasetWriter, verify_dataset
from mjxstack.errors import DatasetError
from mjxstack.lock import DatasetLock
from tests.mjxstack.test_rollout_cli import assert_one_line_error, invoke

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
