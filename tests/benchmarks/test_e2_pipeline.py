"""Experiment 2 pipeline end to end at tiny scale (native backend: no MJX compiles)."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from benchmarks import e2_three_stack as e2

TRAIN_N, ONE_N, TEST_N = 2400, 1200, 300
ARGS = ["--train-n", str(TRAIN_N), "--one-stack-n", str(ONE_N), "--test-n", str(TEST_N),
        "--backend", "native", "--train-seed", "3", "--test-seed", "4"]


def _mtimes(root):
    return {p: p.stat().st_mtime_ns for p in root.rglob("*") if p.is_file()}


@pytest.fixture(scope="module")
def first_run(tmp_path_factory):
    root = tmp_path_factory.mktemp("e2")
    argv = [*ARGS, "--out-dir", str(root / "data"), "--results", str(root / "results")]
    r = e2.main(argv)
    return root, argv, r


def _first_fail(frame):
    """Independent count of the first failed stage of each tower (0: standing)."""
    out = np.zeros(len(frame), dtype=int)
    for i in (3, 2, 1):
        out[(frame[f"onTop_{i}"] != 1).fillna(True).to_numpy(dtype=bool)] = i
    return out


def test_results_files_and_fields(first_run):
    root, _, r = first_run
    res = root / "results"
    saved = json.loads((res / "e2.json").read_text())
    assert saved["conditions"] == json.loads(json.dumps(r["conditions"]))
    assert (res / "e2.md").read_text().startswith("# Experiment 2")
    for png in ("e2_1stack_model.png", "e2_3stack_model.png"):
        assert (res / png).stat().st_size > 1000
    assert list(saved["conditions"]) == list(e2.CONDITIONS)
    assert saved["seeds"] == {"train": 3, "test": 4}
    assert saved["sizes"]["train_n"] == TRAIN_N and saved["sizes"]["one_stack_n"] == ONE_N
    assert saved["sizes"]["test_n"] == TEST_N
    assert "--train-n 2400" in saved["command"] and saved["wall_s"] > 0
    assert "mujoco" in saved["versions"]
    assert saved["datasets"]["train"]["simulated_rows"] == TRAIN_N
    assert saved["datasets"]["test"]["simulated_rows"] == TEST_N
    assert set(saved["targets"]) == {"failures_prevented", "false_alarms"}
    m3, m1 = saved["models"][e2.MODEL3], saved["models"][e2.MODEL1]
    assert m3["meta"]["n_rows"] == TRAIN_N and m1["meta"]["n_rows"] == ONE_N
    assert [len(m3["intervals"][f"xOff_{i}"]) for i in (1, 2, 3)] == [5, 5, 3]
    assert set(m1["intervals"]) == {"xOff_1", "yOff_1", "dropOff_1"}
    assert m3["goal"].startswith("onTop_3") and m1["goal"].startswith("onTop_1")


def test_conditions_are_consistent(first_run):
    root, _, r = first_run
    conds = r["conditions"]
    base = conds["no_correction"]
    from mjxstack import read_dataset

    frame = read_dataset(r["datasets"]["test"]["path"])
    stage = _first_fail(frame)
    assert base["failures_by_stage"] == [int((stage == i).sum()) for i in (1, 2, 3)]
    assert base["failures"] > 0
    for name in e2.CONDITIONS:
        c = conds[name]
        assert c["n"] == TEST_N
        assert 0.0 <= c["failure_rate"] <= 1.0
        assert sum(c["failures_by_stage"]) == c["failures"]
        assert c["failure_rate"] == pytest.approx(c["failures"] / TEST_N)
        assert c["failures_prevented"] == pytest.approx(
            (base["failures"] - c["failures"]) / base["failures"])
        if c["failures"]:
            assert sum(c["share_by_stage"]) == pytest.approx(1.0)
    for name in e2.CONDITIONS[1:]:
        c = conds[name]
        # every changed tower is re-simulated (one row each); the others keep the baseline
        assert c["failures_after_correction"] + c["failures_unchanged"] == c["failures"]
    assert r["datasets"]["corrected-1stack"]["rows"] == conds[e2.MODEL1]["changed"]
    assert r["datasets"]["corrected-3stack"]["rows"] == conds[e2.MODEL3]["changed"]
    counts = r["confusion"]["counts"]
    assert sum(v for row in counts.values() for v in row.values()) == TEST_N
    assert sum(counts["actually_failure"].values()) == base["failures"]
    assert sum(row["predicted_failure"] for row in counts.values()) == \
        conds[e2.MODEL3]["predicted_failure"]


def test_corrections_follow_the_tables(first_run):
    """The re-simulated plans are the tables' answers: 1-stack per cube, 3-stack whole plan,
    online cube 1 = the 3-stack correction of cube 1, later stages keep earlier cubes."""
    import search
    from mjxstack import read_dataset

    root, _, r = first_run
    data = root / "data"
    test = read_dataset(r["datasets"]["test"]["path"]).set_index("sample").sort_index()
    t1 = search.LookupTable.load(data / "table_1stack.json")
    t3 = search.LookupTable.load(data / "table_3stack.json")
    one = pd.read_csv(next(data.glob("corrected-1stack-*.csv"))).set_index("sample")
    three = pd.read_csv(next(data.glob("corrected-3stack-*.csv"))).set_index("sample")
    for s in one.index[:20]:
        for k in (1, 2, 3):
            c = t1.lookup({f"{kind}_1": test.loc[s, f"{kind}_{k}"] for kind in e2.KINDS})
            for kind in e2.KINDS:
                assert one.loc[s, f"{kind}_{k}"] == pytest.approx(c.corrected[f"{kind}_1"])
    for s in three.index[:20]:
        c = t3.lookup({t: test.loc[s, t] for t in e2.TREATMENTS})
        assert c.changed
        for t in e2.TREATMENTS:
            assert three.loc[s, t] == pytest.approx(c.corrected[t])
    k1 = pd.read_csv(next(data.glob("online-k1-*.csv"))).set_index("sample")
    for s in k1.index:
        for t in e2.cube_vars(1):
            assert k1.loc[s, t] == pytest.approx(three.loc[s, t])
        for t in (*e2.cube_vars(2), *e2.cube_vars(3)):
            assert k1.loc[s, t] == test.loc[s, t]
    for k in (2, 3):
        path = next(data.glob(f"online-k{k}-*.csv"), None)
        if path is None:
            continue
        later = pd.read_csv(path).set_index("sample")
        for s in later.index:
            for t in e2.cube_vars(1):
                expected = k1.loc[s, t] if s in k1.index else test.loc[s, t]
                assert later.loc[s, t] == pytest.approx(expected)


def test_examples_through_stackfix(first_run):
    from mjxstack import PhysicsConfig
    from mjxstack.simulate import simulate

    _, _, r = first_run
    assert set(r["examples"]) == {"example_1", "example_2"}
    for name, ex in r["examples"].items():
        s = ex["stackfix"]
        assert {"input", "p_current", "solution_intervals", "corrected", "explanation"} <= set(s)
        assert s["input"] == e2.EXAMPLES[name]
        assert "correct" in ex["command"] and "--json" in ex["command"]
        assert len(ex["one_stack_per_cube"]) == 3
        assert ex["history_effect"] == (s["needs_correction"] and not any(
            c["needs_correction"] for c in ex["one_stack_per_cube"]))
        for which, plan in (("original", s["input"]), ("corrected", s["corrected"])):
            params = np.array([[[plan[f"{k}_{i}"] for k in e2.KINDS] for i in (1, 2, 3)]])
            frame = simulate(params, PhysicsConfig(), backend="native")
            assert ex[f"simulated_{which}"] == {f"onTop_{i}": int(frame[f"onTop_{i}"].iloc[0])
                                                for i in (1, 2, 3)}


def test_rerun_resimulates_nothing(first_run):
    root, argv, _ = first_run
    data = root / "data"
    before = _mtimes(data)
    r = e2.main(argv)
    assert all(r["reused"].values()) and len(r["reused"]) >= 5
    assert {v["simulated_rows"] for v in r["datasets"].values()} == {0}
    assert {"train", "test", "examples"} <= set(r["datasets"])
    assert _mtimes(data) == before


def test_options_refused():
    with pytest.raises(SystemExit):
        e2.parse_args(["--train-seed", "3", "--test-seed", "3"])
    with pytest.raises(SystemExit):
        e2.parse_args(["--train-n", "100", "--one-stack-n", "200"])
