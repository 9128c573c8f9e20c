"""The balance model: derived geometry, logistic AND causes, queries and least-move corrections.

Synthetic towers follow the model's own physics (:mod:`search.balance.synthetic`), so what is
learned can be checked against what generated the data.
"""

import json

import numpy as np
import pytest

from bn.logistic import LogisticCause, and_probability, fit_logistic_and
from search.balance.config import BalanceConfig
from search.balance.derived import Derived, compute, derived_variables
from search.balance.features import features
from search.balance.io import load_balance
from search.balance.learning import learn_balance
from search.balance.model import BalanceModel
from search.balance.synthetic import THRESHOLD, towers
from search.core.errors import InputError, ModelError


@pytest.fixture(scope="module")
def tower_model():
    model, report = learn_balance(towers(30000, 3, 1), BalanceConfig("e2", max_sx=1))
    return model, report


def test_overhang_is_the_centre_of_mass_of_the_cubes_above_over_the_face_below():
    rng = np.random.default_rng(0)
    off = {f"{a}Off_{i}": rng.uniform(-0.03, 0.03, 50) for a in "xy" for i in (1, 2, 3)}
    got = compute(off, derived_variables(3))
    for axis in "xy":
        pos = np.cumsum([off[f"{axis}Off_{i}"] for i in (1, 2, 3)], axis=0)  # over CubeDown
        pos = np.vstack([np.zeros(50), pos])  # cube 0 .. 3
        for k in (1, 2, 3):
            for lev in range(1, k + 1):
                com = pos[lev : k + 1].mean(axis=0) - pos[lev - 1]
                np.testing.assert_allclose(got[f"{axis}Over_{k}_{lev}"], com, atol=1e-15)
                if lev < k:
                    land = np.sign(com) * (pos[k] - pos[lev - 1])
                    np.testing.assert_allclose(got[f"{axis}Land_{k}_{lev}"], land, atol=1e-15)


def test_a_landing_is_not_defined_for_the_top_level():
    with pytest.raises(ValueError, match="no such variable"):
        Derived("land", "x", 2, 2)


def test_logistic_and_recovers_the_thresholds_of_three_causes_behind_a_gate():
    rng = np.random.default_rng(3)
    n = 40000
    a, b, c = (rng.uniform(0, 1, n) for _ in range(3))
    gate = rng.random(n) < 0.7
    truth = (1 / (1 + np.exp((a - 0.6) / 0.02))) * (1 / (1 + np.exp((b - 0.3) / 0.02)))
    truth = truth * (1 / (1 + np.exp((c - 0.8) / 0.05)))
    child = gate & (rng.random(n) < truth)
    rows = gate
    fit = fit_logistic_and(
        {"fa": {"a": a[rows]}, "fb": {"b": b[rows]}, "fc": {"c": c[rows]}}, child[rows]
    )
    thresholds = [-cause.weights[0] / cause.weights[1] for cause in fit.causes]
    np.testing.assert_allclose(thresholds, [0.6, 0.3, 0.8], atol=0.02)
    p = and_probability(fit.causes, {"a": a, "b": b, "c": c})
    assert np.abs(p - truth).mean() < 0.01
    assert fit.n == rows.sum() and fit.failures == int((rows & ~child).sum())


def test_the_learned_tower_model_finds_every_level_and_its_threshold(tower_model):
    model, report = tower_model
    for k in (1, 2, 3):
        parents = report.parents[f"onTop_{k}"]
        for lev in range(1, k + 1):
            assert f"|xOver_{k}_{lev}|" in parents and f"|yOver_{k}_{lev}|" in parents
        assert f"dropOff_{k}" in parents
    for k, causes in enumerate(model.stages, start=1):
        for c in causes:
            w = dict(zip(c.parents, c.weights[1:], strict=True))
            over = next(p for p in c.parents if p.startswith("|"))
            tip = -(c.weights[0] + w[f"dropOff_{k}"] * 0.005) / w[over]
            assert tip == pytest.approx(THRESHOLD, abs=0.0015), (c.name, tip)


def test_p_follows_the_edge_of_balance_and_uses_evidence(tower_model):
    model, _ = tower_model
    centred = dict.fromkeys(model.treatments, 0.0) | {f"dropOff_{i}": 0.005 for i in (1, 2, 3)}
    assert model.p(centred) > 0.99
    # cube 1 at 20 mm and cube 2 at 15 mm: cubes 1-2 overhang CubeDown by 27.5 mm after stage 2
    leaning = centred | {"xOff_1": 0.02, "xOff_2": 0.015}
    assert model.p(leaning) < 0.05
    # once cube 2 stood, only stage 3 is left (cubes 1-3 overhang by (3*20 + 2*15) / 3 mm)
    assert model.p(leaning, evidence={"onTop_2": "1"}) < model.p(centred)
    from search.balance.why import stage_probabilities

    stages = stage_probabilities(model, model.check_values(leaning), range(1, 4))
    assert model.p(leaning, evidence={"onTop_2": "1"}) == pytest.approx(stages[2])
    assert model.p(leaning) == pytest.approx(np.prod(stages))
    with pytest.raises(InputError, match="fell stays fallen"):
        model.p(leaning, evidence={"onTop_1": "0"})
    with pytest.raises(InputError, match="outside its range"):
        model.p(centred | {"xOff_3": 0.2})
    assert model.p(centred | {"xOff_3": 0.2}, clip=True) < model.p(centred)


def test_compiled_p_equals_the_product_of_the_causes(tower_model):
    model, _ = tower_model
    frame = towers(500, 3, 9)
    vals = model.check_values({t: frame[t].to_numpy() for t in model.treatments})
    feats = features(vals, 3, range(1, 4))
    expected = np.prod([and_probability(causes, feats) for causes in model.stages], axis=0)
    np.testing.assert_allclose(model.p_values(vals), expected, rtol=1e-9, atol=1e-15)


def test_corrections_reach_the_target_with_fixed_cubes_held_and_in_range(tower_model):
    model, _ = tower_model
    frame = towers(400, 3, 11)
    vals = {t: frame[t].to_numpy() for t in model.treatments}
    ans = model.answers(vals, options=model.options.replace(epsilon=0.8, target=0.95))
    assert ans.needs.sum() > 100
    assert ans.reached[ans.needs].mean() > 0.99
    assert (ans.p_solution[ans.needs & ans.reached] > 0.95).all()
    # the answers' p_solution is the model's p of the corrected plan
    np.testing.assert_allclose(model.p_values(ans.corrected), ans.p_solution, rtol=1e-9)
    # plans above epsilon are untouched
    assert not ans.changed[~ans.needs].any()
    for t, (lo, hi) in model.ranges.items():
        assert (ans.corrected[t] >= lo - 1e-12).all() and (ans.corrected[t] <= hi + 1e-12).all()
    # drops are only ever lowered
    for i in (1, 2, 3):
        assert (ans.corrected[f"dropOff_{i}"] <= vals[f"dropOff_{i}"] + 1e-15).all()
    held = ("xOff_1", "yOff_1", "dropOff_1")
    fixed = model.answers(
        vals, fixed=held, evidence={"onTop_1": "1"}, options=model.options.replace(target=0.95)
    )
    for t in held:
        np.testing.assert_array_equal(fixed.corrected[t], vals[t])


def test_a_correction_moves_no_more_than_centring_the_tower(tower_model):
    model, _ = tower_model
    frame = towers(300, 3, 12)
    vals = {t: frame[t].to_numpy() for t in model.treatments}
    ans = model.answers(vals, options=model.options.replace(target=0.9))
    centred = {t: (np.zeros_like(v) if t.startswith(("x", "y")) else v) for t, v in vals.items()}
    centred_ok = model.p_values(model.check_values(centred)) > 0.9
    move = np.sqrt(sum((ans.corrected[t] - vals[t]) ** 2 for t in model.treatments))
    centring = np.sqrt(sum((centred[t] - vals[t]) ** 2 for t in model.treatments))
    rows = ans.needs & centred_ok
    assert rows.sum() > 50
    assert (move[rows] <= centring[rows] + 1e-4).all()


def test_one_correction_explains_the_level_that_tips_and_the_moves(tower_model):
    model, _ = tower_model
    plan = {
        "xOff_1": 0.02, "yOff_1": 0.0, "dropOff_1": 0.01,
        "xOff_2": 0.015, "yOff_2": 0.0, "dropOff_2": 0.01,
        "xOff_3": 0.0, "yOff_3": 0.0, "dropOff_3": 0.01,
    }  # fmt: skip
    c = model.correct_one(plan, target=0.95)
    assert c.needs_correction and c.reached and c.p_solution > 0.95
    assert c.weakest["stage"] == 2 and c.weakest["level"] == 1 and c.weakest["axis"] == "x"
    text = " ".join(c.explanation)
    assert "the centre of mass of cubes 1-2 overhangs CubeDown by 27.5 mm in +x" in text
    assert "in -x" in text  # the correction moves a cube back
    fine = model.correct_one(plan | {"xOff_1": 0.0, "xOff_2": 0.0})
    assert not fine.needs_correction and fine.corrected == fine.input


def test_a_model_file_round_trips_and_a_modified_one_is_refused(tower_model, tmp_path):
    model, _ = tower_model
    path = tmp_path / "balance.json"
    model.save(path)
    again = load_balance(path)
    assert again.fingerprint == model.fingerprint
    plan = dict.fromkeys(model.treatments, 0.01)
    assert again.p(plan) == model.p(plan)
    obj = json.loads(path.read_text())
    obj["stages"][1][0]["weights"][0] += 1.0
    path.write_text(json.dumps(obj))
    with pytest.raises(ModelError, match="fingerprint"):
        load_balance(path)


def test_every_field_of_the_configuration_changes_the_model_or_is_refused():
    from search.core.errors import InputError

    changes = {
        "alpha": 0.9,
        "max_sx": 0,
        "bins": 3,
        "prior_sd": 0.05,
        "drops": False,
    }
    frame3 = towers(6000, 3, 4)
    base, _ = learn_balance(frame3, BalanceConfig("e2"))
    for name, value in changes.items():
        other, _ = learn_balance(frame3, BalanceConfig("e2", **{name: value}))
        # the causes or their weights change (the structure's test count too, for PC's fields)
        assert other.fingerprint != base.fingerprint, name
        assert other.meta["config"][name] == value
    with pytest.raises(InputError, match="drops"):
        BalanceConfig("e2", drops="yes")
    with pytest.raises(InputError, match="max_sx"):
        BalanceConfig("e2", max_sx=-1)


def test_a_cause_with_a_parent_of_another_stage_is_refused():
    c = LogisticCause("xBal_1_1", ("|xOver_2_1|",), (1.0, -1.0))
    with pytest.raises(ModelError, match="parent"):
        BalanceModel(2, [(c,), ()])
