"""The registry of model kinds: names, formats, lazy parts, the options each kind takes, and the
commands that dispatch through it."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

import search
from search import kinds
from search.cli import app
from search.core.errors import InputError
from search.core.sources import load_source

ROOT = Path(__file__).resolve().parents[2]
MODELS = ROOT / "benchmarks" / "results" / "models"
runner = CliRunner()


def test_importing_the_registry_and_the_options_loads_no_numpy():
    code = (
        "import sys, search.kinds, search.core.options, search.core.protocol\n"
        "heavy = [m for m in ('numpy', 'pandas', 'bn', 'scipy') if m in sys.modules]\n"
        "assert heavy == [], heavy"
    )
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    r = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, cwd=ROOT, timeout=60
    )
    assert r.returncode == 0, r.stderr


def test_a_kind_is_found_by_name_alias_format_and_source():
    assert kinds.get("table") is kinds.get("paper") is kinds.KINDS["paper"]
    assert kinds.choices() == ("paper", "balance", "table")
    known = r"^unknown model kind 'x'; known: \['paper', 'balance'\]$"
    with pytest.raises(InputError, match=known):
        kinds.get("x")
    for kind in kinds.KINDS.values():
        assert kinds.of_format(kind.format) is kind
    assert kinds.of_format("stackfix.table") is None
    assert kinds.of_source(load_source(MODELS / "e1_paper.json")).name == "paper"
    assert kinds.of_source(load_source(MODELS / "e1.json")).name == "balance"


def test_each_kinds_parts_are_the_public_ones():
    paper, balance = kinds.KINDS["paper"], kinds.KINDS["balance"]
    assert (paper.config, paper.learner) == (search.LearnConfig, search.learn)
    assert (paper.selection, paper.select) == (search.SelectionConfig, search.select)
    assert (balance.config, balance.learner) == (search.BalanceConfig, search.learn_balance)
    assert (balance.selection, balance.select) == (search.BalanceSelection, search.select_balance)
    from search.balance.figure import plot_balance
    from search.paper.figure import plot_model

    assert (paper.figure, balance.figure) == (plot_model, plot_balance)
    with open(MODELS / "e1.json") as fh:
        model = balance.load(json.load(fh), "'e1.json'")
    assert model.fingerprint == search.load_balance(MODELS / "e1.json").fingerprint


def test_every_kind_takes_or_refuses_each_kind_specific_option():
    for command in ("learn", "choose", "show"):
        options = [set(k.accepted(command)) | set(k.refused(command)) for k in kinds.KINDS.values()]
        assert all(o == options[0] for o in options), command
        for k in kinds.KINDS.values():
            assert not set(k.accepted(command)) & set(k.refused(command)), (command, k.name)


def test_every_kinds_plugin_implements_the_interface():
    from search.core.plugin import ModelKind

    wanted = [n for n in vars(ModelKind) if not n.startswith("_")]
    for kind in kinds.KINDS.values():
        missing = [n for n in wanted if not hasattr(kind.plugin, n)]
        assert missing == [], kind.name


def test_kind_paper_and_its_old_name_table_learn_the_same_model(tmp_path):
    import numpy as np

    from tests.search.synth import stack_frame

    stack_frame(3000, 1, np.random.default_rng(1)).to_csv(tmp_path / "e1.csv", index=False)
    out = {}
    for name in ("paper", "table"):
        args = ["learn", str(tmp_path / "e1.csv"), "--experiment", "e1", "--kind", name]
        r = runner.invoke(app, [*args, "--out", str(tmp_path / f"{name}.json"), "--json"])
        assert r.exit_code == 0, r.output
        out[name] = json.loads(r.output)["fingerprint"]
    assert out["paper"] == out["table"]
    r = runner.invoke(app, ["learn", str(tmp_path / "e1.csv"), "--kind", "tree", "--out", "m"])
    assert r.exit_code == 2 and "unknown model kind 'tree'; known: ['paper', 'balance']" in r.output
    args = ["learn", str(tmp_path / "e1.csv"), "--kind", "balance", "--iss", "5", "--stage-aware"]
    r = runner.invoke(app, [*args, "--out", str(tmp_path / "b.json")])
    assert r.exit_code == 2
    assert r.output.splitlines() == [
        "error: --iss, --stage-aware belong to --kind table; a balance model does not take them"
    ]
