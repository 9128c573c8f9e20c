"""A model knows where it was checked: answers outside its domain say so in one line, never
"expected to succeed"; the heights where its closed loop was measured to fail are refused
unless forced, by every query and by the closed loop alike."""

from __future__ import annotations

import json

import pandas as pd
import pytest
from typer.testing import CliRunner

import search
from search.cli import app
from tests.helpers import one_line

TOWER = "benchmarks/results/models/e2_3stack.json"
SINGLE = "benchmarks/results/models/e1.json"


def run(*args):
    return CliRunner().invoke(app, [str(a) for a in args])


def careful(n_cubes: int) -> list[str]:
    """A careful plan: every cube within a millimetre of the one below, dropped from 1 cm."""
    return [f"{t}_{i}={v}" for i in range(1, n_cubes + 1)
            for t, v in (("xOff", 0.001), ("yOff", 0.0), ("dropOff", 0.01))]  # fmt: skip


def test_the_committed_tower_model_records_where_it_was_checked():
    domain = search.load_balance(TOWER).meta["domain"]
    assert domain["heights"] == [1, 2, 3, 4, 5, 6, 7] and domain["refused_heights"] == [8, 9, 10]
    careful10 = [e for e in domain["entries"] if e["what"] == "careful_cubes"]
    assert careful10 and careful10[0]["prevented"] < 0.5  # careful 10-cube towers: all missed
    assert all(e["towers"] >= 2000 for e in domain["entries"])


@pytest.mark.parametrize("command", ["predict", "correct", "explain"])
def test_a_height_measured_wrong_is_refused_unless_forced(command):
    line = one_line(run(command, TOWER, *careful(10)), "towers of 10 cubes are outside")
    assert "prevented 0.0% of 799 failures on 2,000 such towers" in line and "--force" in line
    r = run(command, TOWER, *careful(10), "--force")
    assert r.exit_code == 0, r.output
    assert "note: towers of 10 cubes are outside" in r.output
    assert "expected this action to succeed" not in r.output


def test_inside_the_domain_no_note_and_outside_one_line_per_thing():
    assert "note:" not in run("predict", TOWER, *careful(7)).output  # checked at 7 cubes
    r = run("predict", TOWER, *careful(3), "--cube-size", "0.03", "--noise", "xy=5mm", "--json")
    assert r.exit_code == 0, r.output
    notes = json.loads(r.stdout)["notes"]
    assert len(notes) == 2
    assert notes[0].startswith("this model was checked on cubes of 40-60 mm, not 30 mm")
    assert notes[1].startswith("this model was checked under execution noise up to 3 mm, not 5")


def test_a_one_cube_model_on_a_tower_says_it_answers_cube_by_cube():
    r = run("explain", SINGLE, *careful(3))
    assert r.exit_code == 0, r.output
    assert "checked on a single cube, not a tower of 3" in r.output
    assert "without the tower's history" in r.output
    assert "expected this action to succeed" not in r.output


def test_the_closed_loop_refuses_what_the_queries_refuse(tmp_path):
    from mjxstack.rollout import app as rollout

    args = ["--experiment", "e2", "--cubes", "9", "--n", "20", "--seed", "7", "--backend",
            "native", "--out", str(tmp_path / "t")]  # fmt: skip
    r = CliRunner().invoke(rollout, args)
    assert r.exit_code == 0, r.output
    args = ["evaluate", TOWER, tmp_path / "t", "--backend", "native"]
    one_line(run(*args), "towers of 9 cubes are outside")
    r = run(*args, "--force", "--out", tmp_path / "ev.json")
    assert r.exit_code == 0 and "note: towers of 9 cubes are outside" in r.output, r.output
    notes = json.loads((tmp_path / "ev.json").read_text())["evaluation"]["notes"]
    assert notes and notes[0].startswith("towers of 9 cubes")


def test_the_python_api_says_the_same():
    model = search.load_source(TOWER)
    plan = dict(a.split("=") for a in careful(8))
    with pytest.raises(search.InputError, match="towers of 8 cubes are outside"):
        search.predict(model, plan)
    forced = search.Query(force=True)
    assert search.predict(model, plan, forced).p > 0.99  # the answer it was measured wrong on
    assert search.domain_notes(model, plan, forced)[0].startswith("towers of 8 cubes")
    assert search.domain_notes(model, pd.DataFrame([plan])) == search.domain_notes(model, plan)


def test_each_height_answers_with_the_thresholds_chosen_on_towers_of_its_height():
    model = search.load_balance(TOWER)
    choices = model.meta["height_choices"]
    for n, o in model.height_options.items():  # every one rests on 30 of each, and says so
        c = choices[str(n)]
        assert (
            c["failed"] >= 30
            and c["stood"] >= 30
            and (c["epsilon"], c["target"])
            == (
                o.epsilon,
                o.target,
            )
        )
    r = run("correct", TOWER, *careful(5), "--json")
    assert r.exit_code == 0 and json.loads(r.stdout)["epsilon"] == model.height_options[5].epsilon
    r = run("correct", TOWER, *careful(3), "--json")  # its own height: its own thresholds
    assert json.loads(r.stdout)["epsilon"] == model.options.epsilon
    shown = run("show", TOWER).output
    assert "towers of 5 cube(s): flag at p <= 0.9" in shown and "181 stood" in shown


def test_show_says_which_cubes_a_model_answers_for(tmp_path):
    model = search.load_balance(TOWER).for_scene(search.Scene(cube_size=0.045))
    model.save(tmp_path / "m.json")
    r = run("show", tmp_path / "m.json", "--json")
    assert json.loads(r.stdout)["scene"]["cube_size"] == 0.045
    assert search.Scene(cube_size=0.045).label() in run("show", tmp_path / "m.json").output
