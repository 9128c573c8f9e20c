"""Results stay the results: the committed models and a fixed synthetic workload give exactly the
answers recorded in ``tests/search/data/golden.json``.

The file holds the answers the project publishes; every value here must stay equal to the last
bit: the lookup tables of the committed models (a SHA-256 of each array), the
``stackfix`` answers on them, the closed loop on synthetic towers, the held-out scores and the
trade-off, and models learned from synthetic data. A change that moves any of them changes a
result and needs its own reason, never a reorganisation of the code.

Regenerate only on purpose: ``python -m tests.search.test_search_golden --write``.
"""

from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

import search
from benchmarks.e2_three_stack import EXAMPLES
from search.cli import app
from tests.benchmarks.golden import differences
from tests.search.helpers import Physics, towers
from tests.search.synth import stack_frame

ROOT = Path(__file__).resolve().parents[2]
MODELS = ROOT / "benchmarks" / "results" / "models"
GOLDEN = Path(__file__).with_name("data") / "golden.json"
ARRAYS = ("p", "solution", "distance", "reached", "support")
#: Committed table models small enough to rebuild their tables here.
TABLE_MODELS = ("e1_paper.json", "e2_paper_1stack.json")
#: Our committed models (balance models: they answer from the action, no table).
BALANCE_MODELS = ("e1.json", "e2_1stack.json", "e2_3stack.json")
E1_ACTIONS = (
    {"xOff_1": 0.027, "yOff_1": 0.0, "dropOff_1": 0.01},
    {"xOff_1": 0.0, "yOff_1": -0.028, "dropOff_1": 0.09},
    {"xOff_1": 0.001, "yOff_1": 0.002, "dropOff_1": 0.02},
)
E2_ACTION = EXAMPLES["example_1"]  # the paper's Table 6, first example


def _sha(values) -> str:
    return hashlib.sha256(np.ascontiguousarray(values).tobytes()).hexdigest()


def _cli(*args) -> dict:
    out = CliRunner().invoke(app, [str(a) for a in args])
    assert out.exit_code == 0, out.output
    return {"exit_code": out.exit_code, "stdout": out.stdout}


def _pairs(values: dict) -> list[str]:
    return [f"{k}={v!r}" for k, v in values.items()]


def _tables() -> dict:
    out = {}
    for name in TABLE_MODELS:
        model = search.load_model(MODELS / name)
        table = search.build_table(model)
        out[name] = {
            "fingerprint": model.fingerprint,
            "options": table.options.to_json(),
            "arrays": {a: _sha(np.asarray(getattr(table, a))) for a in ARRAYS},
        }
    return out


def _commands(tmp: Path) -> dict:
    e1, paper3 = MODELS / "e1_paper.json", MODELS / "e2_paper_3stack.json"
    ours1, ours3 = MODELS / "e1.json", MODELS / "e2_3stack.json"
    out: dict = {}
    for i, action in enumerate(E1_ACTIONS):
        for command in ("predict", "correct", "explain"):
            out[f"e1 ours {command} {i}"] = _cli(command, ours1, *_pairs(action), "--json")
    for command in ("predict", "correct", "explain"):
        out[f"e2 ours {command}"] = _cli(command, ours3, *_pairs(E2_ACTION), "--json")
    out["e2 ours correct online"] = _cli(
        "correct",
        ours3,
        *_pairs(E2_ACTION),
        "--fixed",
        "xOff_1,yOff_1,dropOff_1",
        "--evidence",
        "onTop_1=1",
        "--json",
    )
    for i, action in enumerate(E1_ACTIONS):
        for command in ("predict", "correct", "explain"):
            out[f"e1 {command} {i}"] = _cli(command, e1, *_pairs(action), "--json")
        out[f"e1 correct text {i}"] = _cli("correct", e1, *_pairs(action))
    out["e1 correct target"] = _cli(
        "correct", e1, *_pairs(E1_ACTIONS[0]), "--target", "0.95", "--min-support", "40", "--json"
    )
    out["e1 predict logic"] = _cli(
        "predict", e1, *_pairs(E1_ACTIONS[0]), "--method", "logic", "--samples", "2000", "--json"
    )
    out["e2 correct"] = _cli("correct", paper3, *_pairs(E2_ACTION), "--json")
    out["e2 correct online"] = _cli(
        "correct",
        paper3,
        *_pairs(E2_ACTION),
        "--fixed",
        "xOff_1,yOff_1,dropOff_1",
        "--evidence",
        "onTop_1=1",
        "--json",
    )
    out["e2 explain"] = _cli("explain", paper3, *_pairs(E2_ACTION))
    out["e1 show"] = _cli("show", e1, "--json")
    table = tmp / "e1-table"
    out["e1 table build"] = _cli("table", "build", e1, "--out", table, "--json")
    out["e1 table build"]["stdout"] = out["e1 table build"]["stdout"].replace(str(table), "TABLE")
    actions = pd.DataFrame(
        {
            "sample": np.arange(40),
            "xOff_1": np.linspace(-0.03, 0.03, 40),
            "yOff_1": np.linspace(0.03, -0.03, 40),
            "dropOff_1": np.linspace(0.005, 0.1, 40),
        }
    )
    actions.to_csv(tmp / "actions.csv", index=False)
    _cli("correct", table, "--input", tmp / "actions.csv", "--out", tmp / "fixed.csv")
    out["e1 batch"] = (tmp / "fixed.csv").read_text()
    return out


def _closed_loop() -> dict:
    out = {}
    e1 = search.load_model(MODELS / "e1_paper.json")
    ours1 = search.load_balance(MODELS / "e1.json")
    ours3 = search.load_balance(MODELS / "e2_3stack.json")
    paper3 = search.load_model(MODELS / "e2_paper_3stack.json")
    paper1 = search.load_model(MODELS / "e2_paper_1stack.json")
    one = towers(3000, 1, seed=3, spread=0.02)
    three = towers(2000, 3, seed=4, spread=0.012)
    runs = {
        "e1 plan": (search.build_table(e1), one, None),
        "e2 plan": (search.build_table(paper3), three, None),
        "e2 online": (paper3, three, "online"),
        "e2 per-cube": (search.build_table(paper1), three, None),
        "e1 ours plan": (ours1, one, None),
        "e2 ours plan": (ours3, three, None),
        "e2 ours online": (ours3, three, "online"),
    }
    for name, (source, test, mode) in runs.items():
        ev = search.evaluate(source, test, Physics(), mode=mode)
        towers_csv = ev.towers.to_csv(index=False, float_format="%.17g")
        out[name] = {"evaluation": ev.to_json(), "towers_sha256": _sha(towers_csv.encode())}
    return out


def _selection() -> dict:
    e1 = search.load_model(MODELS / "e1_paper.json").with_options(target=0.9)
    paper = search.load_model(MODELS / "e1_paper.json")
    frame = towers(2500, 1, seed=8, spread=0.02)
    train, held = search.holdout(frame)
    scores = {
        name: search.prediction_scores(m, held, [0.5, 0.8, 0.9])
        for name, m in (("e1", e1), ("e1_paper", paper))
    }
    points = search.tradeoff(
        e1, held, Physics(), epsilons=[0.6, 0.8], targets=[None, 0.9, 0.95], min_supports=[0, 30]
    )
    chosen = search.choose(points, epsilon=0.8)
    return {
        "split": [len(train), len(held), int(held["sample"].sum())],
        "scores": scores,
        "points": [p.to_json() for p in points],
        "chosen": chosen.to_json(),
    }


LEARN_CONFIGS = {
    "e1 paper": ("e1", {}),
    "e1 supervised": ("e1", {"discretization": "supervised", "candidates": 50}),
    "e1 interval balance": (
        "e1",
        {
            "intervals": {"xOff_1": 6, "yOff_1": 6, "dropOff_1": 2},
            "discretization": "interval",
            "structure_intervals": {"xOff_1": 5, "yOff_1": 5, "dropOff_1": 3},
            "balance": True,
            "iss": 2.0,
            "alpha": 0.01,
        },
    ),
    "e2 paper": ("e2", {}),
    "e2 stage-aware balance": (
        "e2",
        {
            "discretization": "interval",
            "intervals": {
                t: (3 if t.startswith("dropOff") else 4) for t in search.default_intervals("e2")
            },
            "structure_intervals": search.default_intervals("e2"),
            "stage_aware": True,
            "balance": True,
        },
    ),
}


def _learned() -> dict:
    frames = {
        "e1": stack_frame(6000, 1, np.random.default_rng(21)),
        "e2": stack_frame(20000, 3, np.random.default_rng(22)),
    }
    out = {}
    for name, (experiment, cfg) in LEARN_CONFIGS.items():
        model, report = search.learn(frames[experiment], search.LearnConfig(experiment, **cfg))
        out[name] = {
            "fingerprint": model.fingerprint,
            "arcs": [list(a) for a in report.arcs],
            "ntests": report.ntests,
            "n_rows": report.n_rows,
            "latent": list(model.latent),
        }
    return out


def _balance() -> dict:
    return {
        name: {
            "fingerprint": m.fingerprint,
            "options": m.options.to_json(),
            "parents": m.structure.get("parents"),
        }
        for name in BALANCE_MODELS
        if (m := search.load_balance(MODELS / name))
    }


#: The areas of the record, each its own test (a failure names the area that changed).
AREAS = {
    "tables": lambda tmp: _tables(),
    "balance": lambda tmp: _balance(),
    "commands": _commands,
    "closed_loop": lambda tmp: _closed_loop(),
    "selection": lambda tmp: _selection(),
    "learned": lambda tmp: _learned(),
}


def compute(tmp: Path) -> dict:
    return {area: make(tmp) for area, make in AREAS.items()}


@pytest.fixture(scope="module")
def recorded() -> dict:
    return json.loads(GOLDEN.read_text())


@pytest.mark.parametrize("area", AREAS)
def test_results_equal_the_recorded_ones(area, recorded, tmp_path):
    got = json.loads(json.dumps(AREAS[area](tmp_path)))
    diffs = differences(got, recorded[area])
    assert not diffs, f"{area}:\n" + "\n".join(diffs[:20])


def test_the_record_holds_every_area_and_nothing_else(recorded):
    assert sorted(recorded) == sorted(AREAS)


if __name__ == "__main__" and "--write" in sys.argv:
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        GOLDEN.parent.mkdir(exist_ok=True)
        GOLDEN.write_text(json.dumps(compute(Path(tmp)), indent=1, sort_keys=True) + "\n")
