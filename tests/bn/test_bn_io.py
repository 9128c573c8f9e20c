import json

import numpy as np
import pytest

import bn
from tests.bn.bnref import random_network, ref_dag, ref_data, ref_json, ref_path


@pytest.fixture(scope="module")
def alarm():
    return bn.fit(ref_dag("alarm"), ref_data("alarm"), iss=10.0)


def _same(a, b):
    assert a.nodes == b.nodes and a.column_order == b.column_order
    for n in a.nodes:
        assert a.parents(n) == b.parents(n)
        assert a.levels(n) == b.levels(n)
        np.testing.assert_array_equal(a.cpt(n), b.cpt(n))


def test_save_load_lossless_with_discretizer_and_meta(tmp_path, alarm):
    d = bn.discretize({"x": np.linspace(0, 1, 101)}, 4)
    model = bn.DiscreteBN(
        {n: alarm.parents(n) for n in alarm.column_order},
        {n: alarm.levels(n) for n in alarm.column_order},
        {n: alarm.cpt(n) for n in alarm.column_order},
        iss=alarm.iss,
        discretizer=d,
        meta={"experiment": "e2", "seed": 7, "nested": {"a": [1, 2]}},
    )
    path = tmp_path / "m.json"
    bn.save(model, path)
    back = bn.load(path)
    _same(model, back)
    assert back.iss == 10.0
    assert back.discretizer == d
    assert back.meta == {"experiment": "e2", "seed": 7, "nested": {"a": [1, 2]}}
    assert json.loads(path.read_text())["schema_version"] == 1
    assert [p.name for p in tmp_path.iterdir()] == ["m.json"]  # no temp file left


def test_save_overwrites_atomically(tmp_path, alarm):
    path = tmp_path / "m.json"
    path.write_text("old")
    bn.save(alarm, path)
    _same(bn.load(path), alarm)


@pytest.mark.parametrize(
    ("content", "match"),
    [
        ('{"format": "bn.DiscreteBN", "schema_version": 1, "nodes": ["A"]', "not valid JSON"),
        ('{"format": "something-else"}', "not a bn model file"),
        ('{"format": "bn.DiscreteBN", "schema_version": 99}', "unsupported schema_version 99"),
        (
            '{"format": "bn.DiscreteBN", "schema_version": 1, "nodes": ["A"]}',
            "missing field 'levels'",
        ),
        ("[1, 2]", "expected a JSON object"),
        (
            '{"format": "bn.DiscreteBN", "schema_version": 1, "nodes": ["A"], '
            '"levels": {"A": ["a", "b"]}, "parents": {"A": []}, "cpts": {"A": [0.9, 0.3]}}',
            "does not sum to 1",
        ),
        # a repeated name never silently takes the last value
        (
            '{"format": "bn.DiscreteBN", "schema_version": 1, "nodes": ["A"], '
            '"levels": {"A": ["a", "b"]}, "parents": {"A": []}, "cpts": {"A": [0.5, 0.5]}, '
            '"cpts": {"A": [0.1, 0.9]}}',
            "the key 'cpts' appears twice",
        ),
        (
            '{"format": "bn.DiscreteBN", "schema_version": 1, "nodes": ["A"], '
            '"levels": {"A": ["a", "a"]}, "parents": {"A": []}, "cpts": {"A": [0.5, 0.5]}}',
            r"lists the level\(s\) \['a'\] more than once",
        ),
        (
            '{"format": "bn.DiscreteBN", "schema_version": 1, "nodes": ["A", "A"], '
            '"levels": {"A": ["a", "b"]}, "parents": {"A": []}, "cpts": {"A": [0.5, 0.5]}}',
            r"node\(s\) \['A'\] are listed more than once",
        ),
    ],
)
def test_damaged_or_foreign_model_files(tmp_path, content, match):
    path = tmp_path / "bad.json"
    path.write_text(content)
    with pytest.raises(bn.ModelFileError, match=match) as info:
        bn.load(path)
    assert "bad.json" in str(info.value)


def test_missing_model_file(tmp_path):
    with pytest.raises(bn.ModelFileError, match="does not exist"):
        bn.load(tmp_path / "none.json")


@pytest.mark.parametrize("which", ["alarm", "random"])
def test_bif_round_trip_lossless(tmp_path, alarm, which):
    model = alarm if which == "alarm" else random_network(2)
    path = tmp_path / "m.bif"
    bn.write_bif(model, path)
    back = bn.read_bif(path)
    _same(model, back)


def test_bif_reads_table_layout_and_comments(tmp_path):
    text = """// a comment
network test { }
variable A { type discrete [ 2 ] { a0, a1 }; }
variable B { type discrete [ 3 ] { b0, b1, b2 }; property "x"; }
probability ( A ) { table 0.25, 0.75; }
probability ( B | A ) { table 0.1, 0.2, 0.7, 0.3, 0.3, 0.4; }
"""
    (tmp_path / "t.bif").write_text(text)
    m = bn.read_bif(tmp_path / "t.bif")
    np.testing.assert_allclose(m.cpt("B"), [[0.1, 0.2, 0.7], [0.3, 0.3, 0.4]])
    np.testing.assert_allclose(m.cpt("A"), [0.25, 0.75])


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("hello", "not a BIF file"),
        (
            "network x { }\nvariable A { type discrete [ 3 ] { a, b }; }\n",
            "declares 3 levels but lists 2",
        ),
        ("network x { }\nvariable A { type discrete [ 2 ] { a, b }; }\n", "no probability block"),
        (
            "network x { }\nvariable A { type discrete [ 2 ] { a, b }; }\nprobability ( A | Z ) "
            "{ (a) 0.5, 0.5; }\n",
            "undeclared variable",
        ),
        (
            "network x { }\nvariable A { type discrete [ 2 ] { a, b }; }\nprobability ( A ) "
            "{ table 0.5, 0.6; }\n",
            "does not sum to 1",
        ),
        (
            "network x { }\nvariable A { type discrete [ 2 ] { a, b }; }\n"
            "variable A { type discrete [ 2 ] { c, d }; }\nprobability ( A ) { table 0.5, 0.5; }\n",
            "variable 'A' is defined more than once",
        ),
        (
            "network x { }\nvariable A { type discrete [ 2 ] { a, a }; }\n"
            "probability ( A ) { table 0.5, 0.5; }\n",
            r"lists the level\(s\) \['a'\] more than once",
        ),
        (
            "network x { }\nvariable A { type discrete [ 2 ] { a, b }; }\n"
            "probability ( A ) { table 0.5, 0.5; }\nprobability ( A ) { table 0.1, 0.9; }\n",
            "probability of 'A' is defined more than once",
        ),
        (
            "network x { }\nvariable A { type discrete [ 2 ] { a, b }; }\n"
            "variable B { type discrete [ 2 ] { a, b }; }\nprobability ( A ) { table 0.5, 0.5; }\n"
            "probability ( B | A ) { (a) 0.5, 0.5; (a) 0.1, 0.9; (b) 0.5, 0.5; }\n",
            r"row \(a\) is given more than once",
        ),
    ],
)
def test_bad_bif(tmp_path, text, match):
    path = tmp_path / "bad.bif"
    path.write_text(text)
    with pytest.raises(bn.ModelFileError, match=match) as info:
        bn.read_bif(path)
    assert "bad.bif" in str(info.value)


def test_bif_rejects_unwritable_labels(tmp_path):
    model = bn.DiscreteBN({"A": ()}, {"A": ["[0,1]", "(1,2]"]}, {"A": [0.5, 0.5]})
    with pytest.raises(bn.ModelFileError, match=r"level '\[0,1\]' of 'A' cannot be written to BIF"):
        bn.write_bif(model, tmp_path / "x.bif")
    assert not list(tmp_path.iterdir())


def test_we_read_a_bif_written_by_pgmpy():
    # Golden file written by pgmpy 1.1.2 from bnlearn's asia CPTs (tests/bn/data/README.md).
    theirs = bn.read_bif(ref_path("asia.pgmpy.bif"))
    ref = ref_json("asia.fit-bayes-iss1.json")
    assert set(theirs.nodes) == set(ref["cpts"])
    for node, c in ref["cpts"].items():
        assert set(theirs.parents(node)) == set(c["parents"])
        assert list(theirs.levels(node)) == c["states"]
        arr = np.array(c["prob"]).reshape(c["dim"], order="F")
        perm = [1 + c["parents"].index(p) for p in theirs.parents(node)] + [0]
        np.testing.assert_allclose(theirs.cpt(node), np.transpose(arr, perm), rtol=1e-15)
    # pgmpy lists D's parents as (E, B): the order of the file is kept, not sorted.
    assert theirs.parents("D") == ("E", "B")
