"""No command writes over its own input, nor over what is not a regular file.

Every output path is compared (links followed) with every input and with the other outputs of
the same command before anything runs; an output that exists and is not a regular file is
written as a stream (``-``) where the command offers one, else refused. Inputs are regular
files of a bounded size. Each refusal is one ``error:`` line and leaves every file as it was.
"""

from __future__ import annotations

import os

import numpy as np
import pytest
from typer.testing import CliRunner

from search.cli import app
from tests.helpers import one_line
from tests.search.synth import stack_frame

runner = CliRunner()
ACTION = ["xOff_1=0.025", "yOff_1=0", "dropOff_1=0.01"]


def run(*args):
    return runner.invoke(app, [str(a) for a in args])


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("paths")
    stack_frame(3_000, 1, np.random.default_rng(5)).to_csv(d / "train.csv", index=False)
    r = run("learn", d / "train.csv", "--out", d / "m.json")
    assert r.exit_code == 0, r.output
    r = run("table", "build", d / "m.json", "--out", d / "t.json", "--format", "json")
    assert r.exit_code == 0, r.output
    test = stack_frame(50, 1, np.random.default_rng(6))
    test.insert(0, "sample", np.arange(len(test)))
    test.to_csv(d / "test.csv", index=False)
    test[["sample", "xOff_1", "yOff_1", "dropOff_1"]].to_csv(d / "plans.csv", index=False)
    return d


def _snapshot(folder):
    return {p.name: p.read_bytes() for p in folder.iterdir() if p.is_file()}


#: (arguments with {d} for the folder, the words the one line must hold)
CLASHES = [
    (["evaluate", "{d}/m.json", "{d}/test.csv", "--out", "{d}/m.json"], ["--out", "SOURCE"]),
    (
        ["evaluate", "{d}/m.json", "{d}/test.csv", "--towers", "{d}/test.csv"],
        ["--towers", "TEST"],
    ),
    (
        ["evaluate", "{d}/m.json", "{d}/test.csv", "--out", "{d}/x", "--towers", "{d}/x"],
        ["same file"],
    ),
    (["learn", "{d}/train.csv", "--out", "{d}/train.csv"], ["--out", "DATA"]),
    (["table", "build", "{d}/m.json", "--out", "{d}/m.json"], ["--out", "MODEL"]),
    (["show", "{d}/m.json", "--plot", "{d}/m.json"], ["--plot"]),
    (["table", "export", "{d}/t.json", "--out", "{d}/t.json"], ["--out", "TABLE"]),
    (["correct", "{d}/m.json", *ACTION, "--render", "{d}/m.json"], ["--render", "SOURCE"]),
    (["correct", "{d}/m.json", *ACTION, "--render", "{d}/m.gif", "--out", "{d}/m.png"], ["same"]),
    (["correct", "{d}/m.json", "--input", "{d}/plans.csv", "--out", "{d}/plans.csv"], ["--in"]),
    (
        ["choose", "{d}/train.csv", "--out", "{d}/new.json", "--record", "{d}/new.json"],
        ["same file"],
    ),
]


@pytest.mark.parametrize(("args", "words"), CLASHES, ids=[" ".join(a[:2]) for a, _ in CLASHES])
def test_an_output_that_is_an_input_is_refused_before_anything_is_written(files, args, words):
    before = _snapshot(files)
    one_line(run(*[a.format(d=files) for a in args]), *words)
    assert _snapshot(files) == before


def test_an_output_through_a_link_to_an_input_is_refused(files, tmp_path):
    link = tmp_path / "alias.json"
    link.symlink_to(files / "m.json")
    before = _snapshot(files)
    one_line(run("table", "build", files / "m.json", "--out", link), "is the input MODEL")
    assert _snapshot(files) == before and link.is_symlink()


def test_the_default_export_path_that_is_the_table_itself_is_refused(files, tmp_path):
    table = tmp_path / "t.csv"  # a JSON table named .csv: its default export path is itself
    table.write_bytes((files / "t.json").read_bytes())
    one_line(run("table", "export", table), "is the table itself")
    assert table.read_bytes() == (files / "t.json").read_bytes()


@pytest.mark.skipif(not os.path.exists("/dev/null"), reason="needs /dev/null")
def test_a_device_is_never_replaced_by_a_regular_file(files):
    line = one_line(
        run("correct", files / "m.json", "--input", files / "plans.csv", "--out", "/dev/null"),
        "character device",
        "not a regular file",
    )
    assert "- for standard output" in line
    assert not os.path.isfile("/dev/null")
    one_line(run("evaluate", files / "m.json", files / "test.csv", "--out", "/dev/null"))


def test_a_fifo_is_refused_and_its_reader_is_not_robbed(files, tmp_path):
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    one_line(run("table", "build", files / "m.json", "--out", fifo), "a FIFO")
    assert not fifo.is_file()


def test_dash_writes_the_csv_to_standard_output_and_the_words_to_stderr(files):
    r = CliRunner().invoke(
        app,
        ["correct", str(files / "m.json"), "--input", str(files / "plans.csv"), "--out", "-"],
    )
    assert r.exit_code == 0, r.output
    assert "sample" in r.stdout.splitlines()[0]
    assert len(r.stdout.splitlines()) == 51  # the header and one row per plan
    assert "corrected" in r.stderr and "corrected" not in r.stdout.splitlines()[-1]
    r = run("table", "export", files / "t.json", "--out", "-")
    assert r.exit_code == 0 and r.stdout.count("\n") > 5


def test_dash_is_refused_where_the_output_is_not_a_stream(files):
    one_line(run("table", "build", files / "m.json", "--out", "-"), "standard output")


def test_a_link_to_a_regular_file_is_written_through_and_kept(files, tmp_path):
    target = tmp_path / "real.csv"
    target.write_text("old\n")
    link = tmp_path / "link.csv"
    link.symlink_to(target)
    r = run("correct", files / "m.json", "--input", files / "plans.csv", "--out", link)
    assert r.exit_code == 0, r.output
    assert link.is_symlink() and "sample" in target.read_text().splitlines()[0]


def test_an_input_that_is_not_a_regular_file_is_one_line(files):
    one_line(run("predict", "/dev/zero", *ACTION), "character device")
    one_line(run("correct", files / "m.json", "--input", "/dev/zero", "--out", "x.csv"))


def test_an_input_too_large_to_read_whole_is_one_line(files, tmp_path, monkeypatch):
    import stackfix.files

    monkeypatch.setattr(stackfix.files, "MAX_INPUT_BYTES", 100)
    one_line(run("predict", files / "m.json", *ACTION), "GiB, more than")


def test_a_file_name_too_long_is_one_line_in_every_command(files, tmp_path):
    long = tmp_path / ("x" * 300 + ".json")
    one_line(run("table", "build", files / "m.json", "--out", long), "longer than 255 bytes")
    one_line(run("learn", files / "train.csv", "--out", long), "longer than 255 bytes")
    one_line(run("predict", long, *ACTION))
