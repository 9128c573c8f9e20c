"""The closed loop (search.evaluate) against an independent recount, with a rigid-block physics.

The simulator here is a deterministic rule (a cube stays if its centre, and the centre of mass of
the cubes above each level, lies over the face below), so every number of an evaluation can be
recounted by hand from the plans: which towers were flagged, what they were corrected to, and
what the rule says of the corrected plans.
"""

from __future__ import annotations

import re

import numpy as np
import pandas as pd
import pytest

import search
from search.core.errors import InputError
from search.evaluation.closed_loop import evaluate
from search.evaluation.scoring import Evaluation, first_failed_stage
from search.paper.batch import table_answers
from stackfix.variables import cube_vars, treatment_names
from tests.search.helpers import Physics, block_rule, towers


@pytest.fixture(scope="module")
def tower_models():
    """A three-cube model learned from rigid-block towers, and a one-cube model."""
    train3 = towers(30_000, 3, seed=1)
    model3, _ = search.learn(train3, search.LearnConfig("e2"))
    model1, _ = search.learn(towers(20_000, 1, seed=2), search.LearnConfig("e1"))
    return model3, model1


def _recount_plan(table, test: pd.DataFrame):
    plan = {t: test[t].to_numpy() for t in table.space.names}
    ans = table_answers(table, plan)
    new = pd.DataFrame(ans.corrected)
    new["sample"] = test["sample"].to_numpy()
    return ans.needs, block_rule(new), ans.any_changed


def test_plan_mode_equals_a_recount(tower_models):
    model3, _ = tower_models
    test = towers(3_000, 3, seed=7)
    table = search.build_table(model3, epsilon=0.8)
    physics = Physics()
    ev = evaluate(table, test, physics)
    assert isinstance(ev, Evaluation) and ev.mode == "plan" and ev.n == 3_000
    order = np.argsort(test["sample"].to_numpy())  # evaluate sorts by sample
    test = test.iloc[order].reset_index(drop=True)
    flagged, after, changed = _recount_plan(table, test)
    base = block_rule(test)
    base_ok, ok = base.all(1), np.where(changed[:, None], after, base).all(1)
    assert ev.flagged == int(flagged.sum()) and ev.changed == int(changed.sum())
    assert 0 < ev.changed < ev.n
    assert ev.baseline_failures == int((~base_ok).sum())
    assert ev.failures == int((~ok).sum())
    assert ev.false_alarms == int((flagged & base_ok).sum())
    assert ev.missed_failures == int((~base_ok & ~flagged).sum())
    assert ev.new_failures == int((changed & base_ok & ~ok).sum())
    assert ev.prevented == pytest.approx(
        (base_ok.size - base_ok.sum() - (~ok).sum()) / (~base_ok).sum()
    )
    stage = first_failed_stage(np.where(changed[:, None], after, base))
    assert list(ev.failures_by_stage) == [int((stage == i).sum()) for i in (1, 2, 3)]
    conf = ev.confusion
    assert conf.success_predicted_failure == ev.false_alarms
    assert conf.n == ev.n
    # Only the changed towers were simulated, once, with their corrected plans.
    assert len(physics.calls) == 1
    asked = physics.calls[0].sort_values("sample")
    assert asked["sample"].tolist() == test["sample"][changed].tolist()
    towers_ = ev.towers.set_index("sample")
    for t in treatment_names(3):
        np.testing.assert_array_equal(asked[t].to_numpy(), towers_.loc[asked["sample"], t])
    # The model gives the same evaluation as its table (built with the same options).
    again = evaluate(model3, test, Physics())
    assert again.to_json() == ev.to_json()


def test_online_mode_moves_one_cube_at_a_time_given_the_history(tower_models):
    model3, _ = tower_models
    test = towers(2_000, 3, seed=8)
    physics = Physics()
    built = []

    def build(model, **kw):
        built.append((tuple(kw["fixed"]), dict(kw["evidence"])))
        return search.build_table(model, epsilon=0.8, **kw)

    ev = evaluate(model3, test, physics, mode="online", build_table=build)
    assert ev.mode == "online"
    assert built == [
        ((), {}),
        (cube_vars(1), {"onTop_1": "1"}),
        (cube_vars(1) + cube_vars(2), {"onTop_1": "1", "onTop_2": "1"}),
    ]
    assert [s.cube for s in ev.stages] == [1, 2, 3]
    assert len(physics.calls) == sum(1 for s in ev.stages if s.changed)
    # Stage k moved only cube k, and only in towers that still stood.
    seen: dict[int, dict[str, float]] = {}
    plan = test.set_index("sample")
    for call, stage in zip(physics.calls, [s for s in ev.stages if s.changed], strict=True):
        assert len(call) == stage.changed
        for _, row in call.iterrows():
            s = int(row["sample"])
            prev = seen.get(s, {t: plan.loc[s, t] for t in treatment_names(3)})
            moved = [t for t in treatment_names(3) if row[t] != prev[t]]
            assert moved and set(moved) <= set(cube_vars(stage.cube))
            if stage.cube > 1:  # the tower stood when cube k was about to be dropped
                assert block_rule(pd.DataFrame([prev]))[0, stage.cube - 2]
            seen[s] = {t: row[t] for t in treatment_names(3)}
    # Every tower's final outcome is the rule applied to its final plan.
    final = ev.towers.sort_values("sample")
    np.testing.assert_array_equal(
        final[[f"onTop_{i}" for i in (1, 2, 3)]].to_numpy(), block_rule(final)
    )
    assert ev.stages[0].standing == ev.n


def test_a_one_cube_model_is_applied_per_cube(tower_models):
    _, model1 = tower_models
    test = towers(2_000, 3, seed=9)
    table1 = search.build_table(model1, epsilon=0.8)
    ev = evaluate(table1, test, Physics())
    assert ev.mode == "per-cube" and [s.cube for s in ev.stages] == [1, 2, 3]
    t = test.sort_values("sample").reset_index(drop=True)
    needs = np.zeros(len(t), dtype=bool)
    for k in (1, 2, 3):
        ans = table_answers(
            table1,
            {f"{kind}_1": t[f"{kind}_{k}"].to_numpy() for kind in ("xOff", "yOff", "dropOff")},
        )
        needs |= ans.needs
        got = ev.towers.sort_values("sample")
        for kind in ("xOff", "yOff", "dropOff"):
            np.testing.assert_array_equal(got[f"{kind}_{k}"].to_numpy(), ans.corrected[f"{kind}_1"])
    assert ev.flagged == int(needs.sum())


def test_a_nonfinite_baseline_counts_as_a_failure(tower_models):
    model3, _ = tower_models
    test = towers(500, 3, seed=10)
    test.loc[test.index[:7], "onTop_2"] = pd.NA
    ev = evaluate(search.build_table(model3), test, Physics())
    assert ev.outcome_unknown == 7
    assert ev.baseline_failures >= 7


def test_bad_inputs_are_one_line_errors(tower_models):
    model3, model1 = tower_models
    table3 = search.build_table(model3)
    test = towers(100, 3, seed=11)
    with pytest.raises(search.SearchError, match="answer from the model file"):
        evaluate(table3, test, Physics(), mode="online")
    with pytest.raises(InputError, match="covers 3 cube"):
        evaluate(table3, towers(100, 2, seed=12), Physics())
    with pytest.raises(InputError, match="lacks column"):
        evaluate(table3, test.drop(columns=["yOff_2"]), Physics())
    with pytest.raises(InputError, match="no onTop_1"):
        evaluate(table3, test.drop(columns=["onTop_1", "onTop_2", "onTop_3"]), Physics())
    dup = test.copy()
    dup.loc[dup.index[1], "sample"] = dup["sample"].iloc[0]
    with pytest.raises(InputError, match="holds sample .* more than once"):
        evaluate(table3, dup, Physics())

    def lossy(plans):
        return Physics()(plans).iloc[1:]

    with pytest.raises(InputError, match="exactly once"):
        evaluate(table3, test, lossy)


@pytest.mark.parametrize("value", [2, -1, 0.5])
def test_an_outcome_other_than_0_or_1_is_refused_by_evaluate_and_learn_alike(tower_models, value):
    model3, _ = tower_models
    test = towers(200, 3, seed=13)
    test["onTop_2"] = test["onTop_2"].astype("float64")
    test.loc[test.index[5], "onTop_2"] = value
    needle = f"onTop_2 in row 6 is {float(value)!r}; expected 0, 1 or missing"
    with pytest.raises(InputError, match=re.escape(needle)):
        evaluate(search.build_table(model3), test, Physics())
    with pytest.raises(search.ModelError, match=re.escape(needle)):
        search.learn(test, search.LearnConfig("e2"))


def test_a_stopped_evaluate_leaves_no_temporary_folders(tmp_path):
    import os
    import signal
    import subprocess
    import sys
    import time
    from pathlib import Path

    from mjxstack.run import Job, execute, prepare

    test = tmp_path / "test"
    execute(*prepare(Job(out=str(test), n=6000, seed=5, part_size=1000, backend="native")))
    model = Path(__file__).resolve().parents[2] / "benchmarks/results/models/e1_paper.json"
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    code = (
        "import sys; from search.evaluation.files import evaluate_files; "
        "evaluate_files(sys.argv[1], sys.argv[2], backend='mjx', quiet=True)"
    )
    proc = subprocess.Popen(
        [sys.executable, "-c", code, str(model), str(test)],
        env={**os.environ, "TMPDIR": str(tmp)},
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
    )
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not list(tmp.glob("*/resim-*/parts")):
        time.sleep(0.1)  # the corrections are being simulated
    assert list(tmp.glob("stackfix-evaluate-*")), "the evaluation never started"
    proc.send_signal(signal.SIGTERM)
    out, _ = proc.communicate(timeout=120)
    assert proc.returncode == 143, out
    assert list(tmp.iterdir()) == [], out


@pytest.mark.parametrize("kind", ["paper", "balance"])
def test_online_without_an_error_of_the_hand_executes_the_whole_plans_correction(
    tower_models, kind
):
    """Observing adds nothing when every cube lands where it was planned: the online policy
    keeps the corrected plan, so its towers, plans and outcomes are the whole plan's."""
    from search.balance.synthetic import physics_model

    source = tower_models[0] if kind == "paper" else physics_model(3)
    test = towers(1_500, 3, seed=21)
    plan = evaluate(source, test, Physics(), mode="plan")
    online = evaluate(source, test, Physics(), mode="online")
    assert plan.flagged > 100
    a, b = plan.towers.sort_values("sample"), online.towers.sort_values("sample")
    for t in ["ok", "flagged", "onTop_1", "onTop_2", "onTop_3"]:
        np.testing.assert_array_equal(a[t].to_numpy(), b[t].to_numpy(), err_msg=t)
    stood = a["ok"].to_numpy(dtype=bool)  # every cube placed: the plans executed are equal
    for t in treatment_names(3):
        np.testing.assert_array_equal(a[t].to_numpy()[stood], b[t].to_numpy()[stood], err_msg=t)
    assert (online.prevented, online.false_alarms) == (plan.prevented, plan.false_alarms)


def test_online_is_not_below_the_whole_plan_under_the_hands_error():
    """The same towers and draws of the hand: re-planning from where the cubes landed prevents
    at least as many failures as planning ahead."""
    from search.balance.synthetic import physics_model

    model, test = physics_model(3), towers(1_500, 3, seed=22)
    noise = "xy=2mm,drop=1mm"
    runs = {
        mode: evaluate(
            model, test, Physics(), mode=mode, noise=noise, execution=noise, noise_seed=5
        )  # fmt: skip
        for mode in ("plan", "online")
    }
    assert runs["plan"].baseline_failures == runs["online"].baseline_failures > 100
    assert runs["online"].failures <= runs["plan"].failures


def test_a_displaced_observation_of_cube_1_changes_the_correction_of_cube_2():
    model = search.load_balance("benchmarks/results/models/e2_3stack.json")
    plan = {"xOff_1": 0.0, "yOff_1": 0.0, "dropOff_1": 0.01, "xOff_2": 0.02, "yOff_2": 0.0,
            "dropOff_2": 0.01, "xOff_3": 0.0, "yOff_3": 0.0, "dropOff_3": 0.01}  # fmt: skip
    placed = {"fixed": cube_vars(1), "evidence": {"onTop_1": "1"}}
    as_planned = model.correct_one(plan, **placed)
    landed = model.correct_one(plan | {"xOff_1": 0.012}, **placed)  # cube 1 landed 12 mm off
    assert landed.needs_correction and "xOff_2" in landed.changed
    assert landed.corrected["xOff_2"] < as_planned.corrected["xOff_2"] - 0.005
    assert landed.corrected["xOff_1"] == 0.012  # a placed cube is not moved


def test_a_camera_error_changes_the_online_decisions_and_is_recorded():
    from search.balance.synthetic import physics_model

    model, test = physics_model(3), towers(1_500, 3, seed=22)
    noise = "xy=2mm,drop=1mm"
    runs = {
        cam: evaluate(
            model,
            test,
            Physics(),
            mode="online",
            noise=noise,
            execution=noise,
            noise_seed=5,
            observation=cam,
        )  # fmt: skip
        for cam in (None, "xy=2mm")
    }
    exact, seen = runs[None], runs["xy=2mm"]
    assert seen.conditions["observation_noise"] == {"xy": 0.002, "drop": 0.0}
    assert "observation_noise" not in exact.conditions
    a, b = exact.towers.sort_values("sample"), seen.towers.sort_values("sample")
    names = list(treatment_names(3))
    moved = (a[names].to_numpy() != b[names].to_numpy()).any(axis=1)
    assert moved.sum() > 10  # believing the cubes elsewhere re-plans other towers
    assert seen.baseline_failures == exact.baseline_failures  # the same hand


def test_a_camera_error_needs_online_the_hands_error_and_a_model_that_answers_under_noise(
    tower_models,
):
    from search.balance.synthetic import physics_model

    test = towers(200, 3, seed=23)
    with pytest.raises(InputError, match="give mode='online'"):
        evaluate(physics_model(3), test, Physics(), observation="xy=1mm")
    with pytest.raises(InputError, match="give mode='online'"):
        evaluate(physics_model(3), test, Physics(), mode="online", observation="xy=1mm")
    with pytest.raises(InputError, match=r"an observation error \(--observation-noise"):
        evaluate(tower_models[0], test, Physics(), mode="online", execution="xy=1mm",
                 observation="xy=1mm")  # fmt: skip


def test_what_a_camera_leaves_unknown_of_a_placed_cube_is_in_p():
    model = search.load_balance("benchmarks/results/models/e2_3stack.json")
    plan = {"xOff_1": 0.012, "yOff_1": 0.0, "dropOff_1": 0.01, "xOff_2": 0.01, "yOff_2": 0.0,
            "dropOff_2": 0.01, "xOff_3": 0.0, "yOff_3": 0.0, "dropOff_3": 0.01}  # fmt: skip
    placed = {"fixed": cube_vars(1), "evidence": {"onTop_1": "1"}, "noise": "xy=2mm,drop=1mm"}
    known = model.correct_one(plan, **placed)
    seen = model.correct_one(plan, **placed, observation="xy=2mm")
    assert seen.p_current < known.p_current  # cube 1 may be further out than it looks
    assert model.correct_one(plan, **placed, observation="xy=0.01mm").p_current == pytest.approx(
        known.p_current, abs=1e-4
    )
