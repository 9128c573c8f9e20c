"""A table's every field is validated when it is read, beyond its checksums: a file whose
checksums were recomputed after a change (or written by other software) is still refused when
its content cannot be a table."""

from __future__ import annotations

import base64
import hashlib
import json
import math

import numpy as np
import pytest

from search.core.errors import TableError
from search.paper.table.build import build_table
from search.paper.table.formats import _document_sha256
from search.paper.table.memory import LookupTable


def _json_table(tmp_path, tower_model):
    path = tmp_path / "t.json"
    build_table(tower_model, epsilon=0.6).save(path, "json")
    return path


def _rewrite(path, change, *, rechecksum=True):
    d = json.loads(path.read_text())
    change(d)
    if rechecksum:
        d["sha256"] = _document_sha256(d)
    path.write_text(json.dumps(d, allow_nan=True))


def _set_array(d, name, index, value, dtype):
    arr = np.frombuffer(base64.b64decode(d["arrays"][name]["data"]), dtype=dtype).copy()
    arr[index] = value
    text = base64.b64encode(arr.tobytes()).decode("ascii")
    d["arrays"][name] = {"data": text, "sha256": hashlib.sha256(text.encode()).hexdigest()}


def _solution_is_itself(d):
    """A flagged state said to be 'reached' whose solution is the state itself (p <= epsilon)."""
    arrays = {k: base64.b64decode(d["arrays"][k]["data"]) for k in ("p", "reached")}
    p = np.frombuffer(arrays["p"], dtype="<f8")
    reached = np.frombuffer(arrays["reached"], dtype=np.uint8)
    i = int(np.flatnonzero((p <= d["options"]["epsilon"]) & (reached == 1))[0])
    _set_array(d, "solution", i, i, "<i4")


def _edges(d, i, values):
    d["space"]["edges"][i] = values


CHANGES = {
    "names reversed": (lambda d: d["space"]["names"].reverse(), "not in model order"),
    "midpoints 5.0": (
        lambda d: d["space"]["midpoints"].__setitem__(0, [5.0] * len(d["space"]["midpoints"][0])),
        "midpoint 5.0 lies outside its interval",
    ),
    "epsilon 5": (lambda d: d["options"].__setitem__("epsilon", 5), "epsilon"),
    "epsilon NaN": (lambda d: d["options"].__setitem__("epsilon", math.nan), "epsilon"),
    "header epsilon differs": (lambda d: d.__setitem__("epsilon", 0.3), "differs"),
    "goal onTop_9": (
        lambda d: d["goal"].__setitem__("variable", "onTop_9"),
        "not an outcome of these towers",
    ),
    "unsorted edges": (
        lambda d: d["space"]["edges"][0].reverse(),
        "not finite and increasing",
    ),
    "NaN edge": (
        lambda d: d["space"]["edges"][0].__setitem__(1, math.nan),
        "not finite and increasing",
    ),
    "p = 7": (lambda d: _set_array(d, "p", 0, 7.0, "<f8"), "['p'] hold impossible values"),
    "p NaN without evidence": (
        lambda d: _set_array(d, "p", 0, math.nan, "<f8"),
        "['p'] hold impossible values",
    ),
    "a flagged state reached by itself": (_solution_is_itself, "['reached'] hold impossible"),
    "solution 10^6": (
        lambda d: _set_array(d, "solution", 3, 10**6, "<i4"),
        "['solution'] hold impossible values",
    ),
    "solution -1": (
        lambda d: _set_array(d, "solution", 3, -1, "<i4"),
        "['solution'] hold impossible values",
    ),
    "fixed unknown": (lambda d: d.__setitem__("fixed", ["xOff_9"]), "not treatments"),
}


@pytest.mark.parametrize("name", sorted(CHANGES))
def test_a_consistent_but_impossible_table_is_refused(tmp_path, tower_model, name):
    change, words = CHANGES[name]
    path = _json_table(tmp_path, tower_model)
    _rewrite(path, change)
    with pytest.raises(TableError, match=words.replace("[", r"\[").replace("]", r"\]")):
        LookupTable.load(path)


def test_any_change_without_its_checksum_is_damage(tmp_path, tower_model):
    path = _json_table(tmp_path, tower_model)
    _rewrite(path, lambda d: d["options"].__setitem__("min_support", 3), rechecksum=False)
    with pytest.raises(TableError, match="content does not match its checksum"):
        LookupTable.load(path)


def test_a_binary_table_with_impossible_values_is_refused_on_load(tmp_path, tower_model):
    table = build_table(tower_model, epsilon=0.6)
    p = np.array(table.p, dtype=np.float64)
    p[5] = 7.0
    table.p = p  # written by a faulty tool: every checksum of the file is consistent
    table.save(tmp_path / "t.bin", "binary")
    LookupTable.open(tmp_path / "t.bin")  # opening reads the header only
    with pytest.raises(TableError, match=r"\['p'\] hold impossible values"):
        LookupTable.load(tmp_path / "t.bin")


def test_tables_written_before_the_document_checksum_still_read(tmp_path, tower_model):
    path = _json_table(tmp_path, tower_model)

    def legacy(d):
        d["schema_version"] = 2
        del d["sha256"]

    _rewrite(path, legacy, rechecksum=False)
    assert LookupTable.load(path).n_states == tower_model.space.size
