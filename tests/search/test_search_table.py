"""Lookup tables: every query equals direct computation; files are versioned and guarded."""

from __future__ import annotations

import csv
import itertools
import json

import numpy as np
import pytest

from search.core.errors import FingerprintError, TableError
from search.paper.prevention import prevent
from search.paper.table.build import build_table
from search.paper.table.memory import LookupTable
from tests.search.models import make_model, midpoint_values


def _same(a, b):
    ja, jb = a.to_json(), b.to_json()
    ja.pop("method"), jb.pop("method")
    assert ja == jb


@pytest.mark.parametrize("tie", ["first", "best"])
def test_every_state_of_e1_model(e1_model, tie, tmp_path):
    tab = build_table(e1_model, epsilon=0.8, tie_break=tie)
    tab.save(tmp_path / "t.json")
    loaded = LookupTable.load(tmp_path / "t.json")
    rng = np.random.default_rng(0)
    for state in itertools.product(*map(range, e1_model.space.shape)):
        vals = {
            n: v + rng.uniform(-1e-4, 1e-4) for n, v in midpoint_values(e1_model, state).items()
        }
        want = prevent(e1_model, vals, epsilon=0.8, tie_break=tie)
        _same(tab.lookup(vals), want)
        _same(loaded.lookup(vals), want)


def test_tower_with_fixed_cube_and_evidence(tower_model):
    fixed, ev = ["xOff_1", "yOff_1", "dropOff_1"], {"onTop_1": "1"}
    tab = build_table(tower_model, epsilon=0.7, fixed=fixed, evidence=ev)
    for i, state in enumerate(itertools.product(*map(range, tower_model.space.shape))):
        if i % 7:
            continue
        vals = midpoint_values(tower_model, state)
        _same(tab.lookup(vals), prevent(tower_model, vals, epsilon=0.7, fixed=fixed, evidence=ev))


def test_interval_rule_matches_discretizer(tower_model):
    d, space = tower_model.discretizer, tower_model.space
    for i, name in enumerate(space.names):
        e = np.asarray(space.edges[i])
        values = np.concatenate(
            [e, e - 1e-12, e + 1e-12, [-1.0, 1.0], np.linspace(e[0], e[-1], 50)]
        )
        want = d.interval_index(name, values)
        assert [space.interval(name, float(v)) for v in values] == want.tolist()


def test_fingerprint_refuses_other_models(e1_model):
    tab = build_table(e1_model)
    tab.check_model(e1_model)
    other = make_model(1, {"xOff_1": 5, "yOff_1": 5, "dropOff_1": 3}, seed=12)
    with pytest.raises(FingerprintError, match="built for model"):
        tab.check_model(other)


def test_options_mismatch_refused(e1_model):
    tab = build_table(e1_model, epsilon=0.8)
    tab.check_options(epsilon=0.8, fixed=[], tie_break="first")
    with pytest.raises(FingerprintError, match="epsilon"):
        tab.check_options(epsilon=0.9)
    with pytest.raises(FingerprintError, match="fixed"):
        tab.check_options(fixed=["xOff_1"])
    with pytest.raises(FingerprintError, match="tie-break"):
        tab.check_options(tie_break="best")


def test_damaged_files(e1_model, tmp_path):
    path = tmp_path / "t.json"
    build_table(e1_model).save(path)
    text = path.read_text()
    (tmp_path / "cut.json").write_text(text[: len(text) // 2])
    with pytest.raises(TableError, match="not valid JSON"):
        LookupTable.load(tmp_path / "cut.json")
    d = json.loads(text)
    data = d["arrays"]["p"]["data"]
    d["arrays"]["p"]["data"] = ("B" if data[5] != "B" else "C").join([data[:5], data[6:]])
    (tmp_path / "flip.json").write_text(json.dumps(d))
    with pytest.raises(TableError, match="checksum"):
        LookupTable.load(tmp_path / "flip.json")
    d = json.loads(text)
    d["schema_version"] = 99
    (tmp_path / "v.json").write_text(json.dumps(d))
    with pytest.raises(TableError, match="schema_version"):
        LookupTable.load(tmp_path / "v.json")
    with pytest.raises(TableError, match="does not exist"):
        LookupTable.load(tmp_path / "missing.json")


def test_export_csv_and_json(e1_model, tmp_path):
    tab = build_table(e1_model)
    tab.export(tmp_path / "t.csv", "csv")
    tab.export(tmp_path / "t.rows.json", "json")
    with (tmp_path / "t.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    grid = e1_model.success_grid().reshape(-1)
    assert len(rows) == grid.size == 75
    assert [float(r["p"]) for r in rows] == grid.tolist()
    # Row by row: the state's intervals, its correction and distance, as a query answers them.
    space = e1_model.space
    for i, row in enumerate(rows):
        state = space.unflat(i)
        c = tab.lookup(midpoint_values(e1_model, state))
        assert [row[n] for n in space.names] == [c.input_intervals[n] for n in space.names]
        solution = c.solution_intervals or c.input_intervals
        assert [row[f"solution_{n}"] for n in space.names] == [solution[n] for n in space.names]
        assert int(row["distance"]) == c.distance and int(row["reached"]) == c.reached
    assert {int(r["distance"]) for r in rows} >= {0, 1}  # successes and corrections both
    js = json.loads((tmp_path / "t.rows.json").read_text())
    assert [r["p"] for r in js["rows"]] == grid.tolist()
    assert [r["distance"] for r in js["rows"]] == [int(r["distance"]) for r in rows]
    assert js["fingerprint"] == e1_model.fingerprint
