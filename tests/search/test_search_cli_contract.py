"""stackfix's command-line contract on real commands: file-system failures, messages that name
only options the command has, and one rule for a repeated option or name.

Every refusal is one ``error:`` line with exit code 2 naming the path or value and what is
wrong, and a failed write loses nothing already written.
"""

from __future__ import annotations

import json
import os
import stat

import numpy as np
import pytest
from typer.testing import CliRunner

import search
from search.cli import app
from tests.helpers import one_line
from tests.search.synth import stack_frame

runner = CliRunner()
ACTION = ["xOff_1=0.025", "yOff_1=0", "dropOff_1=0.01"]


def run(*args):
    return runner.invoke(app, [str(a) for a in args])


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    from mjxstack.rollout import app as rollout

    d = tmp_path_factory.mktemp("contract")
    stack_frame(5_000, 1, np.random.default_rng(4)).to_csv(d / "train.csv", index=False)
    r = run("learn", d / "train.csv", "--out", d / "m.json")
    assert r.exit_code == 0, r.output
    r = runner.invoke(
        rollout, ["--n", "300", "--seed", "8", "--backend", "native", "--out", str(d / "data")]
    )
    assert r.exit_code == 0, r.output
    return d


def _read_only(folder, monkeypatch):
    """Make ``folder`` read-only; where the permission bits bind no one (root), make creating a
    file in it fail as the kernel would."""
    folder.mkdir()
    folder.chmod(stat.S_IRUSR | stat.S_IXUSR)
    if os.access(folder, os.W_OK):
        import stackfix.files

        real = stackfix.files.tempfile.mkstemp

        def refuse(*args, dir=None, **kw):  # noqa: A002 - mkstemp's name
            if dir is not None and os.path.samefile(dir, folder):
                raise PermissionError(13, "Permission denied", os.path.join(dir, "x.tmp"))
            return real(*args, dir=dir, **kw)

        monkeypatch.setattr(stackfix.files.tempfile, "mkstemp", refuse)


def test_a_file_where_a_folder_should_be_is_one_line(files, tmp_path):
    (tmp_path / "afile").write_text("mine")
    for args in (
        ["learn", files / "train.csv", "--out", tmp_path / "afile" / "out.json"],
        ["show", files / "m.json", "--plot", tmp_path / "afile" / "p.png"],
        ["table", "build", files / "m.json", "--out", tmp_path / "afile" / "sub" / "t"],
        ["correct", files / "m.json", *ACTION, "--out", tmp_path / "afile" / "out.csv"],
    ):
        one_line(run(*args), "afile", "is a file")
    assert (tmp_path / "afile").read_text() == "mine"
    one_line(run("learn", files / "train.csv", "--out", tmp_path), "is a folder, not a file")


def test_a_read_only_folder_is_one_line_and_nothing_written_is_lost(files, tmp_path, monkeypatch):
    ro = tmp_path / "ro"
    _read_only(ro, monkeypatch)
    try:
        for args, name in (
            (["learn", files / "train.csv", "--out", ro / "m.json"], "m.json"),
            (["show", files / "m.json", "--plot", ro / "p.png"], "p.png"),
        ):
            one_line(run(*args), "ro", "permission denied")
            assert not (ro / name).exists()
    finally:
        ro.chmod(stat.S_IRWXU)
    # a model already there stays as it was when writing over it fails
    before = (files / "m.json").read_bytes()
    (ro / "m.json").write_bytes(before)
    ro.chmod(stat.S_IRUSR | stat.S_IXUSR)
    try:
        one_line(run("learn", files / "train.csv", "--iss", "5", "--out", ro / "m.json"))
        assert (ro / "m.json").read_bytes() == before
    finally:
        ro.chmod(stat.S_IRWXU)


def test_a_damaged_data_set_layout_is_one_line(files, tmp_path):
    import shutil

    bad = tmp_path / "data"
    shutil.copytree(files / "data", bad)
    (bad / "manifest.json").unlink()
    (bad / "manifest.json").mkdir()
    for args in (
        ["learn", bad, "--out", tmp_path / "m.json"],
        ["evaluate", files / "m.json", bad, "--backend", "native", "--json"],
    ):
        one_line(run(*args), "manifest.json")
    assert not (tmp_path / "m.json").exists()


def test_only_a_command_with_clip_suggests_it(files, tmp_path):
    frame = stack_frame(20, 1, np.random.default_rng(0))
    frame["sample"] = np.arange(20)
    frame.loc[3, "xOff_1"] = 0.05
    frame.to_csv(tmp_path / "test.csv", index=False)
    r = run("evaluate", files / "m.json", tmp_path / "test.csv", "--json")
    line = one_line(r, "row 4", "xOff_1")
    assert "--clip" not in line
    bad = ["xOff_1=0.05", "yOff_1=0", "dropOff_1=0.01"]
    one_line(run("correct", files / "m.json", *bad), "outside its range", "(--clip)")


def test_a_busy_store_names_the_option_that_moves_it(files, tmp_path):
    from mjxstack.lock import DatasetLock

    work = tmp_path / "work"
    args = ["evaluate", files / "m.json", files / "data", "--backend", "native", "--work", work]
    assert run(*args, "--json").exit_code == 0
    stores = sorted(work.iterdir())
    assert stores
    locks = [DatasetLock(s) for s in stores]
    for lock in locks:
        lock.acquire()
    try:
        line = one_line(run(*args, "--json"), "being written by another run", "another --work")
        assert "--out" not in line
    finally:
        for lock in locks:
            lock.release()


def test_an_unreached_target_says_what_was_not_reached(files):
    r = run("correct", files / "m.json", *ACTION, "--target", "0.99", "--min-support", 10**9)
    assert r.exit_code == 0, r.output
    assert "epsilon not reached" not in r.output
    assert "no reachable state has P > 0.99 on at least 1000000000 training rows" in r.output


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (["--epsilon", "0.5", "--epsilon", "0.9"], ["'--epsilon'", "('0.5' and '0.9')"]),
        (["-e", "0.5", "--epsilon=0.6"], ["'--epsilon'", "given more than once"]),
        (["--fixed", "xOff_1", "--fixed", "xOff_1"], ["fixed variable 'xOff_1' given twice"]),
        (["--fixed", "xOff_1,xOff_1"], ["fixed variable 'xOff_1' given twice"]),
        (["--evidence", "onTop_1=1", "--evidence", "onTop_1=0"], ["evidence for 'onTop_1'"]),
        (["yOff_1=0.01"], ["value for 'yOff_1' given twice"]),
        (["--json", "--json"], ["'--json'", "given more than once"]),
    ],
)
def test_a_repeated_option_or_name_is_refused_in_every_command(files, args, words):
    one_line(run("correct", files / "m.json", *ACTION, *args), *words)


def test_learn_refuses_a_repeated_interval_count_and_option(files, tmp_path):
    out = tmp_path / "m.json"
    one_line(
        run("learn", files / "train.csv", "--intervals", "xOff=4,xOff=5", "--out", out),
        "interval count for 'xOff' given twice",
    )
    one_line(
        run("learn", files / "train.csv", "--alpha", "0.1", "--alpha", "0.2", "--out", out),
        "'--alpha'",
    )
    assert not out.exists()


def test_choose_writes_the_model_the_recipe_chooses(files, tmp_path):
    out, rec = tmp_path / "ours.json", tmp_path / "choices.json"
    grid = ["--grid", "interval:3", "--epsilons", "0.8", "--targets", "eps,0.9"]
    grid += ["--min-supports", "0", "--tradeoff-n", "40", "--min-each", "10"]
    r = run("choose", files / "data", "--out", out, *grid, "--backend", "native", "--record", rec)
    assert r.exit_code == 0, r.output
    assert "learner: interval 3" in r.output
    model, record = search.load_model(out), json.loads(rec.read_text())
    chosen = record["thresholds"]["chosen"]
    assert (model.options.epsilon, model.options.target) == (chosen["epsilon"], chosen["target"])
    assert record["fingerprint"] == model.fingerprint
    assert [s["name"] for s in record["learner"]["scores"]] == ["interval 3", "interval 3, balance"]
    # the library's recipe on the same data and grid gives the same model
    from mjxstack import read_dataset

    selection = search.SelectionConfig.for_experiment(
        "e1",
        grid=(("interval", (3,)),),
        epsilons=(0.8,),
        targets=(None, 0.9),
        min_supports=(0,),
        tradeoff_n=40,
        min_each=10,
    )
    sim = search.DataSetSimulator(files / "data", tmp_path / "work", backend="native", quiet=True)
    chosen = search.select(read_dataset(files / "data"), selection, sim)
    assert chosen.model.fingerprint == model.fingerprint
    assert chosen.model.options == model.options
    assert chosen.to_json() == {k: record[k] for k in ("learner", "thresholds", "fingerprint")}
