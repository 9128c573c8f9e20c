"""Every command with every kind of source it accepts: the paper's model, its lookup table and
our balance model, each command answering or refusing in one line (never a traceback)."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from search.cli import app

runner = CliRunner()
MODELS = "benchmarks/results/models"
ACTION = ["xOff_1=0.028", "yOff_1=0", "dropOff_1=0.01"]
KINDS = ("balance", "paper", "table")


def run(*args):
    return runner.invoke(app, [str(a) for a in args])


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    from mjxstack.rollout import app as rollout

    d = tmp_path_factory.mktemp("every-kind")
    r = run("table", "build", f"{MODELS}/e1_paper.json", "--out", d / "table.json",
            "--format", "json")  # fmt: skip
    assert r.exit_code == 0, r.output
    rng = np.random.default_rng(0)
    plans = pd.DataFrame({"sample": range(20), "xOff_1": rng.uniform(-0.03, 0.03, 20),
                          "yOff_1": rng.uniform(-0.03, 0.03, 20),
                          "dropOff_1": rng.uniform(0.005, 0.1, 20)})  # fmt: skip
    plans.to_csv(d / "plans.csv", index=False)
    r = runner.invoke(rollout, ["--experiment", "e1", "--n", "200", "--seed", "99", "--backend",
                                "native", "--out", str(d / "test")])  # fmt: skip
    assert r.exit_code == 0, r.output
    sources = {"balance": f"{MODELS}/e1.json", "paper": f"{MODELS}/e1_paper.json",
               "table": d / "table.json"}  # fmt: skip
    return d, sources


#: (name, arguments after the source, {kind: words of its one-line refusal}); a kind absent
#: from the refusals must answer with exit code 0.
COMMANDS = [
    ("predict", ["predict", "{src}", *ACTION, "--json"], {}),
    ("correct one", ["correct", "{src}", *ACTION, "--json"], {}),
    ("correct many", ["correct", "{src}", "--input", "{d}/plans.csv", "--out", "{d}/o.csv"], {}),
    ("explain", ["explain", "{src}", *ACTION], {}),
    ("predict under noise", ["predict", "{src}", *ACTION, "--noise", "xy=2mm"],
     {"paper": "answers for the exact action", "table": "answers for the exact action"}),
    ("show", ["show", "{src}"], {"table": "is a lookup table; this command needs a model"}),
    ("show --plot", ["show", "{src}", "--plot", "{d}/s.png"],
     {"table": "is a lookup table; this command needs a model"}),
    ("evaluate", ["evaluate", "{src}", "{d}/test", "--backend", "native", "--out",
                  "{d}/ev.json"], {}),
    ("table build", ["table", "build", "{src}", "--out", "{d}/tb.json"],
     {"balance": "is a balance model: it needs no lookup table",
      "table": "is a lookup table; this command needs a model"}),
    ("table export", ["table", "export", "{src}", "--out", "{d}/ex.csv"],
     {"balance": "not a stackfix table", "paper": "not a stackfix table"}),
    ("adapt", ["adapt", "{src}", "{d}/test", "--out", "{d}/adapted.json", "--prior-sd", "1"],
     {"paper": "adapt takes a balance model", "table": "is a lookup table"}),
]  # fmt: skip


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize(("name", "args", "refusals"), COMMANDS, ids=[c[0] for c in COMMANDS])
def test_every_command_answers_or_refuses_every_kind_in_one_line(files, kind, name, args, refusals):
    d, sources = files
    r = run(*(a.format(src=sources[kind], d=d) for a in args))
    assert "Traceback" not in r.output, r.output
    if kind in refusals:
        last = r.output.strip().splitlines()[-1]
        assert r.exit_code == 2 and last.startswith("error: "), r.output
        assert refusals[kind] in last, last
        return
    assert r.exit_code == 0, r.output
    if args[-1] == "--json":
        answer = json.loads(r.stdout.strip().splitlines()[-1])
        p = answer.get("p", answer.get("p_current"))
        assert p is not None and 0 <= p <= 1, answer
    if name == "correct many":
        out = pd.read_csv(d / "o.csv")
        assert len(out) == 20 and {"sample", "xOff_1", "p_current", "reached"} <= set(out.columns)
    if name == "evaluate":
        ev = json.loads((d / "ev.json").read_text())["evaluation"]
        assert ev["n"] == 200 and 0 <= ev["prevented"] <= 1
