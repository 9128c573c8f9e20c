"""The binary table format: equal to the JSON table in every state, recognised by content,
memory-mapped, and refused when damaged."""

from __future__ import annotations

import itertools
import json

import numpy as np
import pytest
from typer.testing import CliRunner

from search.cli import app
from search.core.errors import TableError
from search.paper.table.build import build_table
from search.paper.table.formats import MAGIC
from search.paper.table.memory import LookupTable
from tests.search.models import midpoint_values

ARRAYS = ("p", "solution", "distance", "reached", "support")


@pytest.fixture(params=["e1", "tower"])
def table(request, e1_model, tower_model):
    model = e1_model if request.param == "e1" else tower_model
    return model, build_table(model, epsilon=0.6)


def test_binary_equals_json_in_every_state(table, tmp_path):
    model, tab = table
    assert tab.save(tmp_path / "t.bin.json", "binary") == "binary"  # the name does not decide
    assert tab.save(tmp_path / "t.json", "json") == "json"
    assert (tmp_path / "t.bin.json").read_bytes().startswith(MAGIC)
    binary = LookupTable.load(tmp_path / "t.bin.json")
    plain = LookupTable.load(tmp_path / "t.json")
    assert isinstance(binary.p, np.memmap) and not isinstance(plain.p, np.memmap)
    assert binary.header() == plain.header() == tab.header()
    for name in ARRAYS:
        np.testing.assert_array_equal(
            np.asarray(getattr(binary, name)), np.asarray(getattr(plain, name))
        )
    for state in itertools.product(*map(range, model.space.shape)):
        vals = midpoint_values(model, state)
        assert binary.lookup(vals) == plain.lookup(vals)


def test_format_follows_the_size_unless_told(e1_model, tmp_path, monkeypatch):
    import search.paper.table.formats as table_mod

    tab = build_table(e1_model)
    assert tab.save(tmp_path / "small") == "json"
    monkeypatch.setattr(table_mod, "BINARY_ABOVE", 10)
    assert tab.save(tmp_path / "large") == "binary"
    assert (tmp_path / "large").read_bytes()[:16] == MAGIC


def _binary(tmp_path, e1_model):
    path = tmp_path / "t.table"
    build_table(e1_model).save(path, "binary")
    return path


def test_damaged_arrays_fail_the_checksum(e1_model, tmp_path):
    path = _binary(tmp_path, e1_model)
    raw = bytearray(path.read_bytes())
    raw[-40] ^= 0xFF  # inside the last array
    path.write_bytes(bytes(raw))
    LookupTable.open(path)  # the header is intact: opening is O(1) and does not read arrays
    with pytest.raises(TableError, match="does not match its checksum"):
        LookupTable.load(path)
    r = CliRunner().invoke(app, ["correct", str(path), "xOff_1=0", "yOff_1=0", "dropOff_1=0.01"])
    assert r.exit_code == 2 and r.output.startswith("error: ") and "checksum" in r.output


@pytest.mark.parametrize(
    ("change", "words"),
    [
        (lambda raw: raw[:100], "header does not match its checksum"),
        (lambda raw: raw[:-7], "truncated"),
        (lambda raw: raw[:16] + bytes([raw[16] ^ 1]) + raw[17:], "header"),
        (lambda raw: raw[:70] + bytes([raw[70] ^ 0x20]) + raw[71:], "header does not match"),
        (lambda raw: b"\x00\xff" * 40, "neither a JSON nor a binary table"),
    ],
)
def test_damaged_headers_are_refused_on_open(e1_model, tmp_path, change, words):
    path = _binary(tmp_path, e1_model)
    path.write_bytes(change(path.read_bytes()))
    with pytest.raises(TableError, match=words):
        LookupTable.open(path)


def test_cli_builds_and_reads_either_format(e1_model, tmp_path):
    e1_model.save(tmp_path / "m.json")
    action = ["xOff_1=0.027", "yOff_1=0", "dropOff_1=0.01", "--json"]
    answers = []
    for fmt in ("json", "binary"):
        out = tmp_path / f"t-{fmt}"
        r = CliRunner().invoke(
            app,
            [
                "table",
                "build",
                str(tmp_path / "m.json"),
                "--out",
                str(out),
                "--format",
                fmt,
                "--json",
            ],
        )
        assert r.exit_code == 0, r.output
        assert json.loads(r.stdout)["format"] == fmt
        r = CliRunner().invoke(app, ["correct", str(out), *action])
        assert r.exit_code == 0, r.output
        answers.append(json.loads(r.stdout))
    assert answers[0] == answers[1]


def _patch(path, table, name, state, value):
    """Write ``value`` into entry ``state`` of array ``name`` of a binary table file, as a
    damaged disk (or a hand edit) would: no checksum is updated."""
    opened = LookupTable.open(path, verify=False)
    arr = getattr(opened, name)
    at = arr.offset + state * arr.itemsize
    raw = bytearray(path.read_bytes())
    raw[at : at + arr.itemsize] = np.array([value], dtype=arr.dtype).tobytes()
    del opened, arr
    path.write_bytes(bytes(raw))


@pytest.mark.parametrize(
    "name, value, needle",
    [
        ("p", "flip", "impossible p"),  # one flipped bit of the exponent
        ("p", 0.99, "do not match their checksum"),  # a possible value, but not this table's
        ("solution", -1, "impossible solution -1"),  # would wrap to the last state
        ("solution", 10**6, "impossible solution 1000000"),  # would be an IndexError
        ("support", -7, "impossible distance"),
    ],
)
def test_a_damaged_binary_table_never_answers_even_unverified(
    tmp_path, tower_model, name, value, needle
):
    tab = build_table(tower_model, epsilon=0.6)
    path = tmp_path / "t.table"
    tab.save(path, "binary")
    vals = midpoint_values(tower_model, (0,) * len(tower_model.space.shape))
    state = tower_model.space.flat(tower_model.space.state_of(vals))
    if name == "support" and not tab.p[state] > tab.epsilon:
        state = int(tab.solution[state])  # the support read is the correction's
    if value == "flip":
        bits = np.array([tab.p[state]], dtype="<f8").view("<u8") ^ np.uint64(1 << 62)
        value = float(bits.view("<f8")[0])
        assert value > 1 or value < 0
    _patch(path, tab, name, state, value)
    opened = LookupTable.open(path)  # memory-mapped, its arrays not read
    with pytest.raises(TableError, match="do not match their checksum"):
        opened.lookup(vals)
    # damage after the block was checked (the file changed under the open table)
    path.unlink()
    tab.save(path, "binary")
    opened = LookupTable.open(path)
    assert opened.lookup(vals) == tab.lookup(vals)
    _patch(path, tab, name, state, value)
    if name == "p" and value == 0.99:
        return  # a block checked once is not hashed again: the ranges are what remains
    with pytest.raises(TableError, match=needle):
        opened.lookup(vals)
