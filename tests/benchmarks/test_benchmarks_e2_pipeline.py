"""Experiment 2 driver end to end at tiny scale (native backend: no MJX compiles)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from benchmarks import e2_three_stack as e2
from search.cli import app
from tests.benchmarks.golden import check
from tests.benchmarks.mtimes import data_mtimes

TRAIN_N, ONE_N, TEST_N = 2400, 1200, 300
pytestmark = pytest.mark.slow  # the whole E2 driver at small scale, twice (~50 s)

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
    "--epsilons",
    "0.5,0.8",
    "--targets",
    "0.8,0.9",
    "--tradeoff-n",
    "300",
    "--curve",
    "1000,2400",
    "--small-n",
    "1200",
]


@pytest.fixture(scope="module")
def first_run(tmp_path_factory):
    root = tmp_path_factory.mktemp("e2")
    argv = [*ARGS, "--out-dir", str(root / "data"), "--results", str(root / "results")]
    r = e2.main(argv)
    return root, argv, r


def test_the_run_reproduces_the_recorded_figures_choices_and_report(first_run):
    root, _, r = first_run
    diffs = check(r, root, "e2.json")
    assert not diffs, "\n".join(diffs[:20])


def test_results_files_and_fields(first_run):
    root, _, r = first_run
    res = root / "results"
    saved = json.loads((res / "e2.json").read_text())
    assert saved["evaluations"] == json.loads(json.dumps(r["evaluations"]))
    assert (res / "e2.md").read_text().startswith("# Experiment 2")
    for png in ("e2_1stack_model.png", "e2_3stack_model.png"):
        assert (res / png).stat().st_size > 1000
    assert list(saved["evaluations"]) == [*e2.CONDITIONS, *e2.OURS]
    modes = [saved["evaluations"][c]["mode"] for c in (*e2.CONDITIONS, *e2.OURS)]
    assert modes == ["per-cube", "plan", "online"] * 2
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


def test_our_models_choices_history_and_examples(first_run, tmp_path):
    import search
    from mjxstack import PhysicsConfig
    from mjxstack.simulate import simulate

    root, _, r = first_run
    held, thr = r["ours"]["held_out"], r["ours"]["thresholds"]
    assert held["held_out"] == TRAIN_N // 5 and held["fit"] == TRAIN_N - TRAIN_N // 5
    models = root / "results" / "models"
    m3 = search.load_balance(models / "e2_3stack.json")
    m1 = search.load_balance(models / "e2_1stack.json")
    chosen = thr["chosen"]
    assert m3.options == m1.options
    assert (m3.options.epsilon, m3.options.target) == (chosen["epsilon"], chosen["target"])
    assert m3.n_cubes == 3 and set(m1.treatments) == {"xOff_1", "yOff_1", "dropOff_1"}
    # the rule: the fewest false alarms among the points that reach the goal (if any does)
    good = [p for p in thr["points"] if p["prevented"] >= 0.995]
    if good:
        assert chosen["false_alarm_rate"] == min(p["false_alarm_rate"] for p in good)
    # `stackfix correct` answers from the committed model file itself
    plan = (
        [f"{t}={v!r}" for t, v in r["history_examples"][0]["values"].items()]
        if r["history_examples"]
        else [f"{t}=0.0" if not t.startswith("drop") else f"{t}=0.01" for t in e2.TREATMENTS]
    )
    cli = CliRunner().invoke(app, ["correct", str(models / "e2_3stack.json"), *plan, "--json"])
    assert cli.exit_code == 0, cli.output
    assert "moved_m" in json.loads(cli.stdout)
    h = r["history"]
    parts = [c for name, c in h.items() if name != "all towers where they differ"]
    assert h["all towers where they differ"]["towers"] == sum(c["towers"] for c in parts)
    for c in h.values():
        assert 0 <= c["3-stack right"] <= c["towers"] and 0 <= c["1-stack right"] <= c["towers"]
    for ex in r["history_examples"]:
        assert all(q["p"] > chosen["epsilon"] for q in ex["one_stack_p"])
        assert ex["p_current"] <= chosen["epsilon"]
        for key, plan, want in (("original", ex["values"], 0), ("corrected", ex["corrected"], 1)):
            params = np.array([[[plan[f"{k}_{i}"] for k in e2.CUBE_TREATMENTS] for i in (1, 2, 3)]])
            frame = simulate(params, PhysicsConfig(), backend="native")
            assert int(frame["onTop_3"].iloc[0]) == want, key
    # sharpness, the curve and the closed loop from fewer towers are on the page
    assert {e2.MODEL3, e2.OURS3} <= set(r["sharpness"])
    assert [row["rows"] for row in r["curve"]] == [1000, 2400]
    assert r["small"]["rows"] == 1200 and r["small"]["evaluation"]["n"] == TEST_N
    text = (root / "results" / "e2.md").read_text()
    assert "How sharply it predicts" in text and "Fewer training towers" in text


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
            params = np.array([[[plan[f"{k}_{i}"] for k in e2.CUBE_TREATMENTS] for i in (1, 2, 3)]])
            frame = simulate(params, PhysicsConfig(), backend="native")
            assert ex[f"simulated_{which}"] == {
                f"onTop_{i}": int(frame[f"onTop_{i}"].iloc[0]) for i in (1, 2, 3)
            }


def test_rerun_resimulates_nothing(first_run):
    root, argv, _ = first_run
    data = root / "data"
    before = data_mtimes(data)
    r = e2.main(argv)
    assert all(r["reused"].values()) and len(r["reused"]) >= 5
    assert all(r["ours"]["reused"].values())
    assert {v["simulated_rows"] for v in r["datasets"].values()} == {0}
    assert data_mtimes(data) == before


def test_options_refused():
    with pytest.raises(SystemExit):
        e2.parse_args(["--train-seed", "3", "--test-seed", "3"])
    with pytest.raises(SystemExit):
        e2.parse_args(["--train-n", "100", "--one-stack-n", "200"])
