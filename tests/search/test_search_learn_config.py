"""One typed learning configuration: every field changes what is learned, or is refused.

A field that is accepted and then ignored is impossible by construction when every field is
checked here: ``CASES`` must name each field of :class:`search.LearnConfig`, with a change from
a base configuration that changes the learned model (its fingerprint: structure, CPTs, support,
intervals, goal; or the tests PC-stable ran), and the refusals name the field.
"""

from __future__ import annotations

import json
from dataclasses import fields

import numpy as np
import pytest

import search
from search import Goal, InputError, LearnConfig, learn, load_model
from tests.search.synth import stack_frame

E2 = LearnConfig("e2")
SMALL = {t: (2 if t.startswith("dropOff") else 3) for t in E2.intervals}
CASES = {
    "experiment": (LearnConfig("e1"), E2),
    "intervals": (E2, E2.replace(intervals=SMALL)),
    "discretization": (E2, E2.replace(discretization="interval")),
    "candidates": (
        E2.replace(discretization="supervised"),
        E2.replace(discretization="supervised", candidates=7),
    ),
    "structure_intervals": (E2, E2.replace(structure_intervals=SMALL)),
    "alpha": (E2, E2.replace(alpha=0.3)),
    "max_sx": (E2, E2.replace(max_sx=1)),
    "iss": (E2, E2.replace(iss=30.0)),
    "goal": (E2, E2.replace(goal=Goal("onTop_2", ("1",)))),
    "stage_aware": (E2, E2.replace(stage_aware=True)),
    "balance": (E2, E2.replace(balance=True)),
}


@pytest.fixture(scope="module")
def frames():
    rng = np.random.default_rng(17)
    return {"e1": stack_frame(3_000, 1, rng), "e2": stack_frame(5_000, 3, rng)}


_SEEN: dict[str, tuple[str, int]] = {}


def _learned(frames, config):
    """(fingerprint, tests run) of the model learned with ``config`` (each learned once)."""
    key = json.dumps(config.to_json(), sort_keys=True)
    if key not in _SEEN:
        model, report = learn(frames[config.experiment], config)
        _SEEN[key] = (model.fingerprint, report.ntests)
    return _SEEN[key]


def test_every_field_has_a_case():
    assert set(CASES) == {f.name for f in fields(LearnConfig)}


@pytest.mark.parametrize("name", sorted(CASES))
def test_every_field_changes_the_learned_model(frames, name):
    base, changed = CASES[name]
    assert getattr(base, name) != getattr(changed, name)
    assert _learned(frames, base) != _learned(frames, changed), name


def test_max_sx_bounds_the_conditioning_sets(frames):
    free = _learned(frames, E2)[1]
    ones = _learned(frames, E2.replace(max_sx=1))[1]
    none = _learned(frames, E2.replace(max_sx=0))[1]
    assert none < ones < free  # fewer conditioning sets, fewer tests


def test_the_model_records_its_configuration_from_itself(frames, tmp_path):
    config = E2.replace(discretization="interval", intervals=SMALL, max_sx=1, balance=True)
    model, _ = learn(frames["e2"], config)
    model.save(tmp_path / "m.json")
    back = load_model(tmp_path / "m.json")
    assert LearnConfig.from_json(back.meta) == config
    assert learn(frames["e2"], LearnConfig.from_json(back.meta))[0].fingerprint == model.fingerprint


@pytest.mark.parametrize(
    ("make", "words"),
    [
        (lambda: LearnConfig("e1", candidates=50), "candidates=50 applies to the supervised"),
        (lambda: LearnConfig("e1", stage_aware=True), "stage_aware needs towers"),
        (lambda: LearnConfig("e1", alpha=1.5), "alpha=1.5 is not in the open interval"),
        (lambda: LearnConfig("e1", alpha=float("nan")), "alpha=nan"),
        (lambda: LearnConfig("e1", iss=0), "iss=0: expected a positive number"),
        (lambda: LearnConfig("e1", max_sx=-1), "max_sx=-1"),
        (lambda: LearnConfig("e1", max_sx=1.5), "max_sx=1.5"),
        (lambda: LearnConfig("e1", discretization="magic"), "unknown discretization"),
        (lambda: LearnConfig("e1", intervals={"xOff_1": 5}), "intervals must list exactly"),
        (
            lambda: LearnConfig("e1", intervals={"xOff_1": 1, "yOff_1": 5, "dropOff_1": 3}),
            "intervals['xOff_1']=1",
        ),
        (lambda: LearnConfig("e1", goal=Goal("onTop_3")), "not an outcome of experiment 'e1'"),
        (lambda: LearnConfig("e1", balance="yes"), "balance='yes': expected True or False"),
        (lambda: LearnConfig("e9"), "e9"),
        (lambda: LearnConfig.from_json({"alpha": "0.1"}), "alpha='0.1'"),
    ],
)
def test_impossible_configurations_are_refused(make, words):
    with pytest.raises(InputError) as err:
        make()
    assert words in str(err.value)


def test_both_kinds_mean_the_same_experiment_when_none_is_named():
    from search.core.experiments import DEFAULT_EXPERIMENT

    assert search.LearnConfig().experiment == DEFAULT_EXPERIMENT
    assert search.BalanceConfig().experiment == DEFAULT_EXPERIMENT
    assert search.BalanceConfig().n_cubes == 1


@pytest.mark.parametrize(
    ("field", "value", "words"),
    [
        ("alpha", 1.5, "alpha=1.5 is not in the open interval (0, 1)"),
        ("alpha", True, "alpha=True is not in the open interval (0, 1)"),
        ("max_sx", -1, "max_sx=-1: expected a whole number >= 0 or None (no limit)"),
    ],
)
def test_both_kinds_refuse_a_structure_setting_in_the_same_words(field, value, words):
    for make in (search.LearnConfig, search.BalanceConfig):
        with pytest.raises(InputError) as err:
            make("e1", **{field: value})
        assert str(err.value) == words
