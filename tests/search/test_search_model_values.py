"""A balance model is a value: frozen, changed only by ``replace`` (checked as a new model),
its transfers and adaptations made by ``replace`` of their causes, its goal the model's own
whatever the plan's height, and its scenes cached as its heights are."""

from __future__ import annotations

import ast
import dataclasses
from pathlib import Path

import pytest

import search
from search.balance.synthetic import physics_model
from search.core.goal import Goal

ROOT = Path(__file__).resolve().parents[2]


def test_a_model_cannot_be_changed_in_place():
    m = physics_model(2)
    with pytest.raises(dataclasses.FrozenInstanceError):
        m.n_cubes = 3
    with pytest.raises(dataclasses.FrozenInstanceError):
        m.options = search.SearchOptions(epsilon=0.5)


def test_replace_makes_a_new_model_checked_again():
    m = physics_model(2)
    m2 = m.replace(options=m.options.replace(epsilon=0.5))
    assert (m2.options.epsilon, m.options.epsilon) == (0.5, search.SearchOptions().epsilon)
    assert m2.fingerprint == m.fingerprint  # options are not part of what answers depend on
    with pytest.raises(search.ModelError, match="one set of causes per stage"):
        m.replace(n_cubes=3)
    with pytest.raises(search.ModelError, match="goal is onTop_k = 1"):
        m.replace(goal=Goal("onTop_3", ("1",)))


def test_replace_starts_with_empty_caches():
    m = physics_model(2)
    plan = {"xOff_1": 0.01, "yOff_1": 0.0, "dropOff_1": 0.01}
    plan |= {"xOff_2": 0.01, "yOff_2": 0.0, "dropOff_2": 0.01}
    m.p(plan)
    assert "_program" in m.__dict__
    assert "_program" not in m.replace(meta={"n": 1}).__dict__


def test_a_scene_is_made_once_as_a_height_is():
    m = physics_model(3)
    small = search.Scene(cube_size=0.045)
    assert m.for_scene(small) is m.for_scene(search.Scene(cube_size=0.045))
    assert m.for_height(4) is m.for_height(4)
    assert m.for_scene(None) is m and m.for_scene(search.Scene()) is m


def test_the_goal_is_the_models_own_whatever_the_height():
    whole = physics_model(3)
    assert whole.for_height(4).goal.variable == "onTop_4"  # the whole tower, of any height
    second = physics_model(3).replace(goal=Goal("onTop_2", ("1",)))
    assert second.for_height(4).goal.variable == "onTop_2"
    assert second.for_height(2).goal.variable == "onTop_2"
    with pytest.raises(search.InputError, match="goal is onTop_2 = 1; a tower of 1 cube"):
        second.for_height(1)


def _positional_rebuilds(path: Path) -> list[str]:
    """Calls of ``BalanceModel(...)`` in ``path`` that give more than ``n_cubes`` and
    ``stages`` by position."""
    out = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if (
            isinstance(node, ast.Call)
            and isinstance(node.func, ast.Name)
            and node.func.id == "BalanceModel"
            and len(node.args) > 2
        ):
            out.append(f"{path.relative_to(ROOT)}:{node.lineno}")
    return out


def test_no_model_is_rebuilt_by_position():
    found = [c for p in sorted((ROOT / "search").rglob("*.py")) for c in _positional_rebuilds(p)]
    assert found == []


def test_a_height_answers_with_the_thresholds_chosen_for_it(tmp_path):
    base = physics_model(3, search.SearchOptions(epsilon=0.8, target=0.95))
    own = search.SearchOptions(epsilon=0.9, target=0.999)
    m = base.replace(height_options={4: own})
    assert m.for_height(4).options == own  # chosen for towers of 4 cubes
    assert m.for_height(5).options == base.options  # none chosen: the model's own
    assert m.for_height(4).height_options == {}
    m.save(tmp_path / "m.json")
    back = search.load_balance(tmp_path / "m.json")
    assert back.height_options == {4: own} and back.for_height(4).options == own
    text = (tmp_path / "m.json").read_text().replace('"epsilon": 0.9,', '"epsilon": 0.5,', 1)
    (tmp_path / "m.json").write_text(text)
    with pytest.raises(search.ModelError, match="modified"):
        search.load_balance(tmp_path / "m.json")  # the height options are in the checksum
    with pytest.raises(search.ModelError, match="towers of 1 to 10 cubes, not 11"):
        base.replace(height_options={11: own})
