"""Experiment 1 driver end to end at tiny scale (native backend: no MJX compiles).

The closed loop itself is tested in tests/search/test_search_evaluate.py; here: the driver's
files, that its figures are what `stackfix evaluate` says on the same files, the training-only
interval choice, and that a rerun simulates and rebuilds nothing.
"""

from __future__ import annotations

import json

import pytest
from typer.testing import CliRunner

from benchmarks import e1_single_stack as e1
from benchmarks.experiment_common import cached
from search.cli import app
from tests.benchmarks.golden import check
from tests.benchmarks.mtimes import data_mtimes

ARGS = [
    "--train-n",
    "600",
    "--test-n",
    "300",
    "--backend",
    "native",
    "--train-seed",
    "1",
    "--test-seed",
    "2",
    "--epsilons",
    "0.6,0.8",
    "--targets",
    "0.8,0.9,0.95",
]


@pytest.fixture(scope="module")
def first_run(tmp_path_factory):
    root = tmp_path_factory.mktemp("e1")
    argv = [*ARGS, "--out-dir", str(root / "data"), "--results", str(root / "results")]
    r = e1.main(argv)
    return root, argv, r


def test_the_run_reproduces_the_recorded_figures_choices_and_report(first_run):
    root, _, r = first_run
    diffs = check(r, root, "e1.json")
    assert not diffs, "\n".join(diffs[:20])


def test_results_files_and_fields(first_run):
    root, _, r = first_run
    res = root / "results"
    saved = json.loads((res / "e1.json").read_text())
    assert saved["evaluations"] == json.loads(json.dumps(r["evaluations"]))
    assert (res / "e1.md").read_text().startswith("# Experiment 1")
    assert (res / "e1_model.png").stat().st_size > 1000
    assert set(saved["evaluations"]) == {e1.MODEL_NAME, e1.OURS_NAME}
    for ev in saved["evaluations"].values():
        assert ev["n"] == 300 and ev["mode"] == "plan"
    assert saved["seeds"] == {"train": 1, "test": 2}
    assert saved["sizes"] == {"train_n": 600, "test_n": 300}
    assert "mujoco" in saved["versions"] and saved["wall_s"] > 0
    assert "--train-n 600" in saved["command"]
    assert saved["datasets"]["train"]["simulated_rows"] == 600
    assert saved["datasets"]["test"]["simulated_rows"] == 300
    assert len(saved["model"]["intervals"]["xOff_1"]) == 5
    assert len(saved["model"]["intervals"]["dropOff_1"]) == 3
    assert all(b == "onTop_1" for _, b in saved["model"]["arcs"])


def test_the_figures_are_what_stackfix_evaluate_says(first_run):
    root, _, r = first_run
    data = root / "data"
    test = data / "test-s2-n300-native"
    ours = root / "results" / "models" / "e1.json"
    for name, source in ((e1.MODEL_NAME, data / "table.json"), (e1.OURS_NAME, ours)):
        out = CliRunner().invoke(app, ["evaluate", str(source), str(test), "--json"])
        assert out.exit_code == 0, out.output
        assert json.loads(out.stdout)["evaluation"] == r["evaluations"][name]
    ev = r["evaluations"][e1.MODEL_NAME]
    assert ev["baseline"]["failures"] > 0 and ev["changed"] > 0
    assert ev["failure_rate"] < ev["baseline"]["failure_rate"]


def test_our_model_is_chosen_on_training_data_and_committed(first_run):
    import search

    root, _, r = first_run
    held, thr = r["ours"]["held_out"], r["ours"]["thresholds"]
    assert held["held_out"] == 120 and held["fit"] == 480  # every fifth of 600 drops
    assert thr["held_out_towers"] == 120
    good = [p for p in thr["points"] if p["prevented"] >= 0.999]
    best = (
        min(good, key=lambda p: (p["false_alarm_rate"], p["new_failures"], p["target"]))
        if good
        else max(thr["points"], key=lambda p: (p["prevented"], -p["false_alarm_rate"]))
    )
    assert thr["chosen"] == best
    model = search.load_balance(root / "results" / "models" / "e1.json")
    assert (model.options.epsilon, model.options.target) == (best["epsilon"], best["target"])
    assert model.meta["n_rows"] == 600
    assert (root / "results" / "e1_tradeoff.png").stat().st_size > 1000
    assert (root / "results" / "e1_balance_model.png").stat().st_size > 1000
    assert {e1.MODEL_NAME, e1.OURS_NAME} <= set(r["sharpness"])
    assert "How sharply it predicts" in (root / "results" / "e1.md").read_text()


def test_rerun_reuses_everything(first_run):
    root, argv, _ = first_run
    data = root / "data"
    before = data_mtimes(data)
    r = e1.main(argv)
    assert r["reused"] == {"model": True, "table": True, "figure": True}
    assert r["ours"]["reused"] == {"model": True}
    assert all(v["simulated_rows"] == 0 for v in r["datasets"].values())
    assert data_mtimes(data) == before  # the re-simulations were found in the store


def test_same_seeds_refused():
    with pytest.raises(SystemExit):
        e1.parse_args(["--train-seed", "3", "--test-seed", "3"])


@pytest.mark.parametrize(
    "argv",
    [
        ["--train-n", "600", "--train-n", "700"],
        ["--epsilon=0.8", "--epsilon", "0.7"],
        ["--epsilons", "0.5,0.5"],
        ["--targets", "0.9,x"],
        ["--alpha", "2"],
    ],
)
def test_a_repeated_or_impossible_option_is_refused(argv, capsys):
    with pytest.raises(SystemExit) as stop:
        e1.parse_args(argv)
    assert stop.value.code == 2
    assert "error:" in capsys.readouterr().err.strip().splitlines()[-1]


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


def test_the_worked_example_follows_its_rule_and_is_rendered(first_run):
    root, _, r = first_run
    ex = r["example"]
    assert ex is not None
    towers = r["evaluations"][e1.OURS_NAME]
    assert towers["changed"] > 0
    chosen = r["ours"]["thresholds"]["chosen"]
    assert ex["p_current"] <= chosen["epsilon"] < ex["p_solution"]
    assert ex["values"] != ex["corrected"]
    assert (root / "results" / ex["picture"]).stat().st_size > 1000
    gif = (root / "results" / ex["picture"]).with_suffix(".gif")
    assert 1000 < gif.stat().st_size < 1_000_000
    assert f"sample {ex['sample']}" in (root / "results" / "e1.md").read_text()
