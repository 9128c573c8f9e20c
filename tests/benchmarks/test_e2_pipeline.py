"""Experiment 2 driver end to end at tiny scale (native backend: no MJX compiles)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from benchmarks import e2_three_stack as e2
from search.cli import app

TRAIN_N, ONE_N, TEST_N = 2400, 1200, 300
ARGS = [
    "--train-n",
    str(TRAIN_N),
    "--one-stack-n",
    str(ONE_N),
    "--test-n",
    str(TEST_N),
    "--backend",
    "native",
    "--train-seed",
    "3",
    "--test-seed",
    "4",
]


def _mtimes(root):
    return {p: p.stat().st_mtime_ns for p in root.rglob("*") if p.is_file()}


@pytest.fixture(scope="module")
def first_run(tmp_path_factory):
    root = tmp_path_factory.mktemp("e2")
    argv = [*ARGS, "--out-dir", str(root / "data"), "--results", str(root / "results")]
    r = e2.main(argv)
    return root, argv, r


def test_results_files_and_fields(first_run):
    root, _, r = first_run
    res = root / "results"
    saved = json.loads((res / "e2.json").read_text())
    assert saved["evaluations"] == json.loads(json.dumps(r["evaluations"]))
    assert (res / "e2.md").read_text().startswith("# Experiment 2")
    for png in ("e2_1stack_model.png", "e2_3stack_model.png"):
        assert (res / png).stat().st_size > 1000
    assert list(saved["evaluations"]) == list(e2.CONDITIONS)
    assert [saved["evaluations"][c]["mode"] for c in e2.CONDITIONS] == [
        "per-cube",
        "plan",
        "online",
    ]
    assert saved["seeds"] == {"train": 3, "test": 4}
    assert saved["sizes"] == {"train_n": TRAIN_N, "one_stack_n": ONE_N, "test_n": TEST_N}
    assert saved["datasets"]["train"]["simulated_rows"] == TRAIN_N
    m3, m1 = saved["models"][e2.MODEL3], saved["models"][e2.MODEL1]
    assert m3["meta"]["n_rows"] == TRAIN_N and m1["meta"]["n_rows"] == ONE_N
    assert [len(m3["intervals"][f"xOff_{i}"]) for i in (1, 2, 3)] == [5, 5, 3]
    assert set(m1["intervals"]) == {"xOff_1", "yOff_1", "dropOff_1"}
    assert m3["goal"].startswith("onTop_3") and m1["goal"].startswith("onTop_1")


def test_the_figures_are_what_stackfix_evaluate_says(first_run):
    root, _, r = first_run
    data = root / "data"
    test = str(data / f"test-s4-n{TEST_N}-native")
    runs = {
        e2.MODEL1: ["evaluate", str(data / "table_1stack.json"), test],
        e2.MODEL3: ["evaluate", str(data / "table_3stack.json"), test],
        e2.ONLINE: ["evaluate", str(data / "model_3stack.json"), test, "--online"],
    }
    for name, argv in runs.items():
        out = CliRunner().invoke(app, [*argv, "--json"])
        assert out.exit_code == 0, out.output
        assert json.loads(out.stdout)["evaluation"] == r["evaluations"][name], name


def test_examples_through_stackfix(first_run):
    from mjxstack import PhysicsConfig
    from mjxstack.simulate import simulate

    _, _, r = first_run
    assert set(r["examples"]) == {"example_1", "example_2"}
    for name, ex in r["examples"].items():
        s = ex["stackfix"]
        assert s["input"] == e2.EXAMPLES[name]
        assert "correct" in ex["command"] and "--json" in ex["command"]
        assert [c["cube"] for c in ex["one_stack_per_cube"]] == [1, 2, 3]
        for which, plan in (("original", s["input"]), ("corrected", s["corrected"])):
            params = np.array([[[plan[f"{k}_{i}"] for k in e2.KINDS] for i in (1, 2, 3)]])
            frame = simulate(params, PhysicsConfig(), backend="native")
            assert ex[f"simulated_{which}"] == {
                f"onTop_{i}": int(frame[f"onTop_{i}"].iloc[0]) for i in (1, 2, 3)
            }


def test_rerun_resimulates_nothing(first_run):
    root, argv, _ = first_run
    data = root / "data"
    before = _mtimes(data)
    r = e2.main(argv)
    assert all(r["reused"].values()) and len(r["reused"]) >= 5
    assert {v["simulated_rows"] for v in r["datasets"].values()} == {0}
    assert _mtimes(data) == before


def test_options_refused():
    with pytest.raises(SystemExit):
        e2.parse_args(["--train-seed", "3", "--test-seed", "3"])
    with pytest.raises(SystemExit):
        e2.parse_args(["--train-n", "100", "--one-stack-n", "200"])
