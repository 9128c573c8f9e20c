"""Experiment 1 pipeline end to end at tiny scale (native backend: no MJX compiles)."""

from __future__ import annotations

import json

import pytest

from benchmarks import e1_single_stack as e1
from benchmarks.experiment_common import cached, write_text_if_changed

ARGS = ["--train-n", "600", "--test-n", "300", "--backend", "native", "--train-seed", "1",
        "--test-seed", "2"]


def _mtimes(root):
    return {p: p.stat().st_mtime_ns for p in root.rglob("*") if p.is_file()}


@pytest.fixture(scope="module")
def first_run(tmp_path_factory):
    root = tmp_path_factory.mktemp("e1")
    argv = [*ARGS, "--out-dir", str(root / "data"), "--results", str(root / "results")]
    r = e1.main(argv)
    return root, argv, r


def test_results_files_and_fields(first_run):
    root, _, r = first_run
    res = root / "results"
    saved = json.loads((res / "e1.json").read_text())
    assert saved["conditions"] == r["conditions"]
    assert (res / "e1.md").read_text().startswith("# Experiment 1")
    assert (res / "e1_model.png").stat().st_size > 1000
    for cond in ("no_model", e1.MODEL_NAME):
        c = saved["conditions"][cond]
        assert {"failure_rate", "failures_prevented", "n", "failures"} <= set(c)
        assert c["n"] == 300
    assert saved["seeds"] == {"train": 1, "test": 2}
    assert saved["sizes"]["train_n"] == 600 and saved["sizes"]["test_n"] == 300
    assert "mujoco" in saved["versions"] and saved["wall_s"] > 0
    assert "--train-n 600" in saved["command"]
    assert saved["datasets"]["train"]["simulated_rows"] == 600
    assert saved["datasets"]["test"]["simulated_rows"] == 300
    assert len(saved["model"]["intervals"]["xOff_1"]) == 5
    assert len(saved["model"]["intervals"]["dropOff_1"]) == 3
    assert all(b == "onTop_1" for _, b in saved["model"]["arcs"])
    assert set(saved["targets"]) == {e1.MODEL_NAME, e1.VALIDATED_NAME}
    for targets in saved["targets"].values():
        assert set(targets) == {"failures_prevented", "false_alarms"}


def test_validated_intervals_are_chosen_on_training_data_and_evaluated(first_run):
    root, _, r = first_run
    sel = r["validated"]["selection"]
    assert sel["chosen"] in sel["candidates"] == [5, 6, 8, 10, 12]
    assert sel["held_out"] == 120  # every fifth of the 600 training drops
    safe = [k for k in sel["candidates"] if sel["missed_failures"][str(k)] <= sel["max_missed"]]
    if safe:
        assert sel["false_alarms"][str(sel["chosen"])] == min(
            sel["false_alarms"][str(k)] for k in safe)
    else:
        assert sel["missed_failures"][str(sel["chosen"])] == min(sel["missed_failures"].values())
    assert len(r["validated"]["model"]["intervals"]["xOff_1"]) == sel["chosen"]
    vm, nm = r["conditions"][e1.VALIDATED_NAME], r["conditions"]["no_model"]
    assert vm["n"] == 300 and vm["failure_rate"] < nm["failure_rate"]
    vc = r["validated"]["confusion"]
    assert sum(row["predicted_failure"] for row in vc["counts"].values()) == vm["corrected"]
    if vm["corrected"]:
        assert r["datasets"]["validated-corrected"]["rows"] == vm["corrected"]


def test_correction_lowers_failures_and_confusion_sums(first_run):
    _, _, r = first_run
    nm, wm = r["conditions"]["no_model"], r["conditions"][e1.MODEL_NAME]
    assert nm["failures"] > 0
    assert wm["failure_rate"] < nm["failure_rate"]
    assert wm["failures_prevented"] == pytest.approx(
        (nm["failures"] - wm["failures"]) / nm["failures"])
    counts = r["confusion"]["counts"]
    total = sum(v for row in counts.values() for v in row.values())
    assert total == 300 == r["confusion"]["n"]
    predicted_fail = sum(row["predicted_failure"] for row in counts.values())
    assert predicted_fail == wm["corrected"] == r["datasets"]["corrected"]["rows"]
    assert sum(counts["actually_failure"].values()) == nm["failures"]


def test_rerun_reuses_everything(first_run):
    root, argv, _ = first_run
    data = root / "data"
    before = _mtimes(data)
    r = e1.main(argv)
    assert r["reused"] == {"model": True, "table": True, "figure": True}
    assert all(v["simulated_rows"] == 0 for v in r["datasets"].values())
    assert {"train", "test", "corrected"} <= set(r["datasets"])
    assert r["validated"]["reused"] == {"model": True, "table": True}
    after = _mtimes(data)
    assert after == before


def test_same_seeds_refused():
    with pytest.raises(SystemExit):
        e1.parse_args(["--train-seed", "3", "--test-seed", "3"])


def test_cached_rebuilds_on_changed_inputs(tmp_path):
    out = tmp_path / "x.txt"
    calls = []

    def build(v):
        return lambda: calls.append(v) or v

    def save(v, p):
        p.write_text(v)

    def load(p):
        return p.read_text()

    assert cached(out, {"a": 1}, build("one"), save, load) == ("one", False)
    assert cached(out, {"a": 1}, build("two"), save, load) == ("one", True)
    assert cached(out, {"a": 2}, build("three"), save, load) == ("three", False)
    assert calls == ["one", "three"]
    assert write_text_if_changed(tmp_path / "y", "z") is True
    assert write_text_if_changed(tmp_path / "y", "z") is False
