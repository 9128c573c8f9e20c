"""Experiment 2 (paper Sec. 4, Tables 4-6, Fig. 5): predict and prevent three-cube tower failures.

The recipe:

1. simulate the training towers (E2 Gaussian offsets, seed A; the paper's 800,000) and learn
   ``3-Stack-Model_g`` (all nine offsets and three outcomes, goal ``onTop_3``) and
   ``1-Stack-Model_g`` (the first stacking action of the first ``--one-stack-n`` towers, goal
   ``onTop_1``), with the paper's intervals, and their lookup tables;
2. simulate the test towers (seed B): the *no correction* baseline;
3. ``search.evaluate`` three ways, every changed tower re-simulated (MJX): ``1-Stack-Model_g``
   on each cube on its own (per cube, no history), ``3-Stack-Model_g`` on the whole plan, and
   ``3-Stack-Model_g`` online (cube by cube, given the cubes placed and their outcomes; not in
   the paper);
4. the paper's two worked examples through ``stackfix correct``, originals and corrections
   simulated;
5. write ``RESULTS/e2.json``, ``RESULTS/e2.md`` (our figures beside the paper's) and the DAG
   figures.

Every step resumes: data sets and re-simulations resume or skip themselves; models, tables and
figures are rebuilt only when their inputs changed. A model learned from fewer towers than were
simulated uses the first ones (a tower depends only on its seed and index).

    python benchmarks/e2_three_stack.py                       # the paper's 800k train, 40k test
    python benchmarks/e2_three_stack.py --train-n 100000      # a smaller training set
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

if __package__ in (None, ""):  # run as a script: make the repository root importable
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks.experiment_common import (  # noqa: E402
    add_arguments,
    cached,
    check_arguments,
    dataset,
    dataset_identity,
    pct,
    publish_model,
    render_example,
    simulation_seconds,
    simulator,
    versions,
    write_results,
)
from stackfix.variables import KINDS, cube_vars, treatment_names  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
MODEL3 = "3-Stack-Model_g"
MODEL1 = "1-Stack-Model_g"
ONLINE = "3-Stack-Model_g online"
CONDITIONS = (MODEL1, MODEL3, ONLINE)
OURS3 = "3-Stack-Model_g (ours)"
OURS1 = "1-Stack-Model_g (ours)"
OURS_ONLINE = "3-Stack-Model_g (ours) online"
OURS = (OURS1, OURS3, OURS_ONLINE)
# The goal of the tower issue for our 3-stack model (whole plan and online).
AIM = {
    "prevented": 0.99,
    "false_alarm_rate": 0.25,
    "false_alarm_stretch": 0.10,
    "new_failures": 20,
}
TODAY = {"prevented": 0.984, "false_alarm_rate": 0.947, "new_failures": 55}  # 100k, landed
N_EXAMPLES = 3
N_CUBES = 3
TREATMENTS = treatment_names(N_CUBES)
GOAL = "onTop_3"

# The paper's figures (Tables 4-6), fractions. Stage shares are of the failures.
PAPER = {
    "no_correction": {
        "failure_rate": 0.81,
        "failures_prevented": 0.0,
        "share_by_stage": [0.21, 0.42, 0.36],
    },
    MODEL1: {
        "failure_rate": 0.18,
        "failures_prevented": 0.78,
        "share_by_stage": [0.04, 0.12, 0.83],
    },
    MODEL3: {
        "failure_rate": 0.20,
        "failures_prevented": 0.75,
        "share_by_stage": [0.115, 0.055, 0.83],
    },
    ONLINE: None,
    "confusion": {
        "actually_success": {"predicted_success": 0.018, "predicted_failure": 0.173},
        "actually_failure": {"predicted_success": 0.003, "predicted_failure": 0.806},
    },
    "false_alarm_rate": 0.173 / 0.191,
    "intervals": {
        "dropOff": ["[0.005,0.019]", "(0.019,0.036]", "(0.036,0.1]"],
        "x/yOff_1,2": [
            "[-0.03,-0.014]",
            "(-0.014,-0.004]",
            "(-0.004,0.004]",
            "(0.004,0.014]",
            "(0.014,0.03]",
        ],
        "x/yOff_3": ["[-0.03,-0.007]", "(-0.007,0.007]", "(0.007,0.03]"],
    },
    "examples": {
        "example_1": {
            "p_current": 0.36,
            "p_solution": 0.97,
            "changed": {"xOff_1": "x5 -> x4", "yOff_1": "y3 -> y4 (as printed)"},
            "explanation": "The first cube was stacked too far to the right.",
        },
        "example_2": {
            "p_current": 0.40,
            "p_solution": 0.88,
            "changed": {"xOff_1": "x4 -> x3"},
            "explanation": "The first cube was stacked too far to the right.",
        },
    },
}
EXAMPLES = {
    "example_1": {
        "xOff_1": 0.02,
        "yOff_1": 0.0,
        "dropOff_1": 0.01,
        "xOff_2": 0.01,
        "yOff_2": 0.0,
        "dropOff_2": 0.01,
        "xOff_3": 0.0,
        "yOff_3": 0.0,
        "dropOff_3": 0.01,
    },
    "example_2": {
        f"{k}_{i}": v
        for i in (1, 2, 3)
        for k, v in (("xOff", 0.01), ("yOff", -0.01), ("dropOff", 0.01))
    },
}
TARGET_PREVENTED = 0.90


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_arguments(
        ap,
        unit="towers (the paper: 800,000 and 40,000)",
        train_n=800_000,
        test_n=40_000,
        seeds=(3, 4),
        out_dir="data/e2",
        grid="interval:8,10,12;supervised:8,10,12",
        min_supports="0,100",
        tradeoff_n=10_000,
        # one table per target and support (tens of millions of states each): explicit targets
        # rather than one per flag threshold; 0.8 with epsilon 0.8 is the paper's rule
        targets="0.8,0.9,0.95,0.98,0.99,0.995",
    )
    ap.add_argument(
        "--one-stack-n",
        type=int,
        default=40_000,
        help="first training towers whose first stack trains 1-Stack-Model_g",
    )
    args = ap.parse_args(argv)
    check_arguments(ap, args, ("train_n", "test_n", "one_stack_n"))
    if args.one_stack_n > args.train_n:
        ap.error("--one-stack-n cannot exceed --train-n (it is a subset of the training towers)")
    return args


# ----------------------------------------------------------------------------- steps
def _job(args, out: Path, **kw):
    from mjxstack.run import Job

    return Job(
        out=str(out),
        experiment="e2",
        backend=args.backend,
        batch=args.batch,
        workers=args.workers,
        **kw,
    )


def _train_frame(train_dir: Path, rows: int):
    """The first ``rows`` training towers (by sample index)."""
    from mjxstack import read_dataset

    frame = read_dataset(train_dir).sort_values("sample", kind="stable")
    return frame.head(rows).reset_index(drop=True)


def _learn(args, train_dir: Path, name: str):
    """``3-Stack-Model_g`` from every training tower, or ``1-Stack-Model_g`` from the first
    stacking action of the first ``--one-stack-n`` towers (E2's cube-1 intervals: 5 x 5 x 3)."""
    import search

    three = name == MODEL3
    experiment = "e2" if three else "e1"
    rows = args.train_n if three else args.one_stack_n

    def build():
        frame = _train_frame(train_dir, rows)
        if not three:
            frame = frame[[*cube_vars(1), "onTop_1"]]
        return search.learn(frame, search.LearnConfig(experiment, alpha=args.alpha))[0]

    inputs = {
        "step": "learn",
        "model": name,
        "train": dataset_identity(train_dir),
        "experiment": experiment,
        "intervals": search.default_intervals(experiment),
        "alpha": args.alpha,
        "rows": rows,
    }
    path = args.out_dir / ("model_3stack.json" if three else "model_1stack.json")
    model, reused = cached(path, inputs, build, lambda m, p: m.save(p), search.load_model)
    return model, reused, path


def _table(args, model, filename: str, own_options: bool = False):
    """The model's table: at --epsilon (the paper's models) or with the options it stores."""
    import search

    eps = None if own_options else args.epsilon
    inputs = {
        "step": "table",
        "model": model.fingerprint,
        "epsilon": eps,
        "options": model.options.to_json(),
    }
    path = args.out_dir / filename
    table, reused = cached(
        path,
        inputs,
        lambda: search.build_table(model, epsilon=eps),
        lambda t, p: t.save(p),
        search.LookupTable.load,
    )
    return table, reused, path


def _table_stats(table) -> dict[str, Any]:
    """Largest p over the states and the share of states above epsilon (no correction)."""
    import numpy as np

    p = np.asarray(table.p)
    return {
        "n_states": table.n_states,
        "p_max": float(np.nanmax(p)),
        "share_above_epsilon": float(np.mean(p > table.epsilon)),
    }


def _cli(args: list[str]) -> dict[str, Any]:
    """Run ``stackfix`` (``python -m search.cli``) and parse its ``--json`` answer."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), *filter(None, [env.get("PYTHONPATH")])])
    done = subprocess.run(
        [sys.executable, "-m", "search.cli", *args],
        capture_output=True,
        text=True,
        env=env,
        cwd=ROOT,
        check=False,
    )
    if done.returncode != 0:
        msg = f"stackfix {' '.join(args)} failed ({done.returncode}): {done.stderr.strip()}"
        raise RuntimeError(msg)
    return json.loads(done.stdout)


def _examples(args, paths, simulate) -> dict[str, Any]:
    """The paper's Table 6 through ``stackfix correct --json``; originals and corrections
    simulated; the 1-stack model's view of each cube alone."""
    import pandas as pd

    out: dict[str, Any] = {}
    rows = []
    for name, values in EXAMPLES.items():
        pairs = [f"{t}={values[t]!r}" for t in TREATMENTS]
        argv3 = ["correct", str(paths["table3"]), *pairs, "--json"]
        c3 = _cli(argv3)
        per_cube = []
        for k in range(1, N_CUBES + 1):
            c1 = _cli(
                [
                    "correct",
                    str(paths["table1"]),
                    *[f"{kind}_1={values[f'{kind}_{k}']!r}" for kind in KINDS],
                    "--json",
                ]
            )
            per_cube.append(
                {
                    "cube": k,
                    "p_current": c1["p_current"],
                    "needs_correction": c1["needs_correction"],
                    "input_intervals": c1["input_intervals"],
                }
            )
        out[name] = {
            "command": "stackfix " + shlex.join(argv3),
            "stackfix": c3,
            "one_stack_per_cube": per_cube,
        }
        rows += [{"sample": len(rows), **values}, {"sample": len(rows) + 1, **c3["corrected"]}]
    sim = simulate(pd.DataFrame(rows)).set_index("sample")
    for i, name in enumerate(EXAMPLES):
        for j, which in enumerate(("original", "corrected")):
            r = sim.loc[2 * i + j]
            out[name][f"simulated_{which}"] = {
                f"onTop_{k}": None if pd.isna(r[f"onTop_{k}"]) else int(r[f"onTop_{k}"])
                for k in range(1, N_CUBES + 1)
            }
    return out


_FIGURE_CAPTIONS = {
    MODEL1: "Figure: 1-Stack-Model_g, learned from the first stacking action of 40,000 "
    "training towers. Top: its DAG; below: P(onTop_1 = 1) over cube 1's offsets, the same "
    "for every cube it is asked about (it knows no history).",
    MODEL3: "Figure: 3-Stack-Model_g, learned from the 800,000 training towers. Top: its "
    "DAG in layers (treatments cube by cube, outcomes below, the onTop chain in red, the goal "
    "onTop_3 highlighted). Below: P(onTop_3 = 1) over each cube's offsets with the other cubes "
    "centred, as the lookup table reads it: cube 1's panel is the history effect, where the "
    "first cube is placed decides whether the third stands.",
}


def _plots(args, models: dict[str, Any], results: Path) -> tuple[dict[str, str], bool]:
    if args.no_figure:
        return {}, False
    from search.plots import FIGURE_VERSION, plot_model

    names, all_reused = {}, True
    for name, filename in ((MODEL1, "e2_1stack_model.png"), (MODEL3, "e2_3stack_model.png")):
        png = results / filename
        _, reused = cached(
            png,
            {"step": "figure", "model": models[name].fingerprint, "style": FIGURE_VERSION},
            lambda m=models[name]: m,
            lambda m, p: plot_model(m, p),
            lambda p: None,
        )
        names[name] = png.name
        all_reused &= reused
    return names, all_reused


def _ours(args, train_dir: Path, results: Path, sim, console):
    """Our 3-stack and 1-stack models: every choice on held-out training towers
    (``benchmarks/ours.py``); the 1-stack model uses the 3-stack's configuration and
    thresholds on the first stack of every training tower."""
    from benchmarks import ours

    train = _train_frame(train_dir, args.train_n)
    identity = f"{dataset_identity(train_dir)}:{args.train_n}"
    configs = ours.candidate_configs(
        args.grid, "e2", args.drop_intervals, towers=True, max_sx=args.max_sx
    )
    models = results / "models"
    learner, thr, options, model3, reused3 = ours.choose_and_fit(
        args,
        train,
        "e2",
        configs,
        identity,
        model_path=models / "e2_3stack.json",
        simulate=sim("held-out training towers"),
        console=console,
    )
    cfg = learner["config"]
    cfg1 = {
        **cfg,
        "experiment": "e1",
        "goal": None,
        "intervals": {t: v for t, v in cfg["intervals"].items() if t.endswith("_1")},
        "structure_intervals": {
            t: v for t, v in cfg["structure_intervals"].items() if t.endswith("_1")
        },
        "stage_aware": False,
    }
    first = train[[*cube_vars(1), "onTop_1", "sample"]]
    model1, reused1 = ours.final_model(
        models / "e2_1stack.json", first, "e1", cfg1, options, identity
    )
    table3, t3_reused, t3_path = _table(args, model3, "table_ours_3stack", own_options=True)
    table1, t1_reused, t1_path = _table(args, model1, "table_ours_1stack", own_options=True)
    figure = (
        None
        if args.no_figure
        else ours.tradeoff_figure(
            thr,
            results / "e2_tradeoff.png",
            "E2, held-out training towers: prevented vs false alarms (3-Stack-Model_g, ours)",
        )
    )
    rec = {
        "learner": learner,
        "thresholds": thr,
        "models": {OURS3: _model_record(model3, OURS3), OURS1: _model_record(model1, OURS1)},
        "model_path": "benchmarks/results/models/e2_3stack.json",
        "model1_path": "benchmarks/results/models/e2_1stack.json",
        "tables": {
            "3stack": {"path": str(t3_path), **_table_stats(table3)},
            "1stack": {"path": str(t1_path), **_table_stats(table1)},
        },
        "tradeoff_figure": figure,
        "reused": {"model3": reused3, "model1": reused1, "table3": t3_reused, "table1": t1_reused},
    }
    return rec, {
        "model3": model3,
        "table3": table3,
        "table1": table1,
        "table3_path": t3_path,
        "table1_path": t1_path,
    }


def _history(ev3, ev1) -> dict[str, Any]:
    """Where the 3-stack model (whole plan) and the 1-stack model (each cube alone) decide
    differently, and which decision's tower stood (every decision was simulated)."""
    t3 = ev3.towers.set_index("sample").sort_index()
    t1 = ev1.towers.set_index("sample").sort_index()
    plan3 = t3[list(TREATMENTS)].to_numpy()
    plan1 = t1[list(TREATMENTS)].to_numpy()
    f3, f1 = t3["flagged"].to_numpy(), t1["flagged"].to_numpy()
    ok3, ok1 = t3["ok"].to_numpy(), t1["ok"].to_numpy()
    base_ok = t3["baseline_ok"].to_numpy()
    same_plan = (plan3 == plan1).all(axis=1)
    cases = {
        "3-stack flags, 1-stack does not (every cube fine alone)": f3 & ~f1,
        "1-stack flags, 3-stack does not": ~f3 & f1,
        "both flag, different corrections": f3 & f1 & ~same_plan,
    }
    out = {}
    for name, mask in cases.items():
        n = int(mask.sum())
        out[name] = {
            "towers": n,
            "3-stack right": int((mask & ok3).sum()),
            "1-stack right": int((mask & ok1).sum()),
            "stood without correction": int((mask & base_ok).sum()),
        }
    differ = f3 != f1
    differ |= f3 & f1 & ~same_plan
    out["all towers where they differ"] = {
        "towers": int(differ.sum()),
        "3-stack right": int((differ & ok3).sum()),
        "1-stack right": int((differ & ok1).sum()),
        "stood without correction": int((differ & base_ok).sum()),
    }
    return out


def _history_examples(ev3, ev1, test, table3_path: Path, table1) -> list[dict[str, Any]]:
    """The rule, fixed before looking: among test towers that the 1-stack model lets through
    (every cube fine alone), that the 3-stack model flags, that fall without correction and
    stand with the 3-stack correction, the ``N_EXAMPLES`` with the lowest sample index."""
    t3 = ev3.towers.set_index("sample").sort_index()
    t1 = ev1.towers.set_index("sample").sort_index()
    pick = t3.index[(t3["flagged"] & ~t1["flagged"] & ~t3["baseline_ok"] & t3["ok"]).to_numpy()][
        :N_EXAMPLES
    ]
    original = test.set_index("sample")
    out = []
    for s in pick:
        values = {t: float(original.loc[s, t]) for t in TREATMENTS}
        pairs = [f"{t}={values[t]!r}" for t in TREATMENTS]
        explained = _cli(["explain", str(table3_path), *pairs, "--json"])
        per_cube = []
        for k in range(1, N_CUBES + 1):
            c1 = table1.lookup({f"{kind}_1": values[f"{kind}_{k}"] for kind in KINDS})
            per_cube.append({"cube": k, "p": c1.p_current})
        out.append(
            {
                "sample": int(s),
                "values": values,
                "command": "stackfix explain TABLE " + " ".join(pairs),
                "explanation": explained["explanation"],
                "p_current": explained["p_current"],
                "p_solution": explained["p_solution"],
                "corrected": {t: float(t3.loc[s, t]) for t in TREATMENTS},
                "one_stack_p": per_cube,
                "original_onTop": [int(t3.loc[s, f"baseline_onTop_{k}"]) for k in (1, 2, 3)],
                "corrected_onTop": [int(t3.loc[s, f"onTop_{k}"]) for k in (1, 2, 3)],
            }
        )
    return out


# ----------------------------------------------------------------------------- report
def _model_record(model, name: str) -> dict[str, Any]:
    net = model.network
    arcs = sorted([p, n] for n in net.nodes for p in net.parents(n))
    return {
        "name": name,
        "fingerprint": model.fingerprint,
        "arcs": arcs,
        "goal": str(model.goal),
        "intervals": {t: list(model.discretizer.labels(t)) for t in model.treatments},
        "edges": {t: [float(v) for v in model.discretizer.edges(t)] for t in model.treatments},
        "meta": dict(model.meta),
    }


def _goal(evaluations: dict[str, Any]) -> dict[str, Any] | None:
    if OURS3 not in evaluations:
        return None
    out = {}
    for name in (OURS3, OURS_ONLINE):
        ev = evaluations[name]
        out[name] = {
            "prevented": ev["prevented"],
            "false_alarm_rate": ev["false_alarm_rate"],
            "new_failures": ev["new_failures"],
            "met": {
                "prevented": ev["prevented"] >= AIM["prevented"],
                "false_alarms": ev["false_alarm_rate"] <= AIM["false_alarm_rate"],
                "false_alarms_stretch": ev["false_alarm_rate"] <= AIM["false_alarm_stretch"],
                "new_failures": ev["new_failures"] <= AIM["new_failures"],
            },
        }
    return out


def _notes(r: dict[str, Any]) -> list[str]:
    ev = r["evaluations"]
    base = ev[MODEL3]["baseline"]["failure_rate"]
    fa = ev[MODEL3]["false_alarm_rate"]
    notes = [
        f"Baseline failure rate: ours {pct(base)} vs the paper's 81%. Our towers are simulated "
        "in MuJoCo with cubes released at rest and axis-aligned (DESIGN.md); the paper's "
        "Unity/PhysX set-up is not reproduced exactly.",
        "Only the towers whose plan changed are re-simulated; the others keep their parameters "
        "and hence their baseline outcome (a tower's outcome is a deterministic function of its "
        "parameters), so all conditions cover the same test towers.",
        "1-Stack-Model_g (no history) looks up cube k's offsets as if they were cube 1's: its "
        "intervals are the quantile breaks of cube 1's training offsets.",
        "The online row is not in the paper: before cube k is dropped, the 3-stack model is "
        "queried with cubes < k fixed at their executed values and evidence onTop_j = 1 "
        "(j < k); the search may also move later cubes, but only cube k's correction is "
        "executed, later cubes are re-planned at their own turn. Towers that fell before cube "
        "k are not corrected further.",
        f"False alarms: {pct(fa)} of the successful towers are predicted to fail (paper "
        f"{pct(PAPER['false_alarm_rate'])}). With epsilon = {r['epsilon']} and the paper's "
        f"intervals only {pct(r['tables']['3stack']['share_above_epsilon'], 2)} of the treatment "
        "states have p > epsilon: the model flags a tower whenever any offset lies in an outer "
        "interval, a fixed box rule rather than a prediction.",
    ]
    if OURS3 in ev:
        o3, oo, o1 = ev[OURS3], ev[OURS_ONLINE], ev[OURS1]
        missed = o3["missed_failures"]
        failed = o3["failures_after_correction"]
        scores = r["ours"]["learner"]["scores"]
        least = min(scores, key=lambda x: x["by_epsilon"][0]["missed_failure_rate"])
        ch = r["ours"]["thresholds"]["chosen"]
        higher = [
            q
            for q in r["ours"]["thresholds"]["points"]
            if q["epsilon"] > ch["epsilon"]
            and q["target"] == ch["target"]
            and q["min_support"] == ch["min_support"]
        ]
        alt = min(higher, key=lambda q: q["epsilon"]) if higher else None
        alt_text = (
            (
                f", and a flag threshold of {alt['epsilon']:g} misses "
                f"{pct(alt['missed_failure_rate'], 1)} with {pct(alt['false_alarm_rate'], 0)} "
                "false alarms (the trade-off figure)"
            )
            if alt
            else ""
        )
        notes += [
            f"Our whole-plan model leaves {o3['failures']:,} failures: {missed:,} towers it let "
            f"through ({pct(o3['missed_failure_rate'], 2)} of the failures, the cap on what it can "
            f"prevent at epsilon {r['epsilon']}) and {failed:,} corrected towers that fell anyway "
            f"({o3['new_failures']} of them stood uncorrected). The missed failures are towers in "
            "cells whose success probability is above epsilon but not 1: a cell of ten intervals "
            "per offset is 6 mm wide and the tower's edge of balance (the centre of mass of the "
            "cubes above each level over the face below: x1 + 2 x2/3 + x3/3 and x2 + x3/2 for the "
            "x axis) runs diagonally through the cells. On held-out training towers the learner "
            f"that missed fewest ({least['name']}) missed "
            f"{pct(least['by_epsilon'][0]['missed_failure_rate'], 1)} but flagged "
            f"{pct(least['by_epsilon'][0]['false_alarm_rate'], 0)} of the towers that stood"
            f"{alt_text}: 99% prevented and 25% false alarms are not both reached with "
            f"{r['sizes']['train_n']:,} towers. What would close it: more "
            "towers for finer cells (the cells' counts fall with the cube of the interval count "
            "per axis), or outcome variables that follow the physics' diagonal (e.g. the measured "
            "overhang of each level), which would leave the method a causal network and a table.",
            f"Online, our model prevents less ({pct(oo['prevented'])}) than on the whole plan: "
            "before each cube it may move only that cube (the cubes placed are fixed), while the "
            "whole-plan correction moves the cubes together; a first cube moved alone towards a "
            "joint correction can leave the later cubes no correct position. For this model the "
            "whole-plan correction is the one to use.",
            f"{OURS1}, each cube alone, lets {pct(o1['missed_failure_rate'])} of the failures "
            "through: it predicts each cube on the one below well (2% false alarms) but not the "
            "tower, whose balance depends on the cubes below. The paper's coarse 1-stack model "
            "hid this by flagging most towers (83% false alarms).",
        ]
    if r["sizes"]["train_n"] != 800_000:
        notes.append(
            f"This run used {r['sizes']['train_n']:,} training towers, not the paper's 800,000."
        )
    if r["sizes"]["test_n"] != 40_000 or r["sizes"]["one_stack_n"] != 40_000:
        notes.append(
            f"Test towers: {r['sizes']['test_n']:,}; 1-stack training rows: "
            f"{r['sizes']['one_stack_n']:,} (paper: 40,000 each)."
        )
    if r["backend"] != "mjx":
        notes.append(f"Simulated with the `{r['backend']}` backend (MuJoCo C), not MJX.")
    return notes


def render_markdown(r: dict[str, Any]) -> str:
    sizes, ev = r["sizes"], r["evaluations"]
    base = ev[MODEL3]["baseline"]
    lines = [
        "# Experiment 2: three-cube tower, predict and prevent (paper Sec. 4, Tables 4-6, Fig. 5)",
        "",
        f"Scale: {sizes['train_n']:,} training towers (paper 800,000), 1-stack model from the "
        f"first {sizes['one_stack_n']:,} (paper 40,000), {sizes['test_n']:,} test towers "
        f"(paper 40,000); seeds train={r['seeds']['train']}, test={r['seeds']['test']}; "
        f"epsilon={r['epsilon']}; backend `{r['backend']}`; wall time of this run "
        f"{r['wall_s']:.1f} s; simulating its data sets took "
        f"{simulation_seconds(r['datasets']):.0f} s when they were made.",
        "",
        f"Command: `{r['command']}`; the closed loop is `search.evaluate` (`stackfix evaluate "
        "MODEL_OR_TABLE TEST_DATA [--online]` gives the same figures).",
        "",
        "## Table 4: failed towers and failures by stage",
        "",
        "Stage columns are the shares of the failures that happened at stage 1 / 2 / 3.",
        "",
        "| case | failure % (paper) | failure % (ours) | prevented (paper) | prevented (ours) "
        "| by stage (paper) | by stage (ours) |",
        "|---|---|---|---|---|---|---|",
        f"| no correction | 81% | {pct(base['failure_rate'])} | 0% | 0.0% | "
        f"{' / '.join(pct(s) for s in PAPER['no_correction']['share_by_stage'])} | "
        f"{' / '.join(pct(s) for s in base['share_by_stage'])} |",
    ]
    for name in CONDITIONS:
        paper, ours = PAPER[name], ev[name]
        pf = pct(paper["failure_rate"], 0) if paper else "-"
        pp = pct(paper["failures_prevented"], 0) if paper else "-"
        ps = " / ".join(pct(s) for s in paper["share_by_stage"]) if paper else "-"
        lines.append(
            f"| {name} | {pf} | {pct(ours['failure_rate'])} | {pp} | "
            f"{pct(ours['prevented'])} | {ps} | "
            f"{' / '.join(pct(s) for s in ours['share_by_stage'])} |"
        )
    lines += [
        "",
        "Towers re-simulated (plan changed): "
        + "; ".join(f"{name}: {ev[name]['changed']:,}" for name in CONDITIONS)
        + "; new failures "
        "(baseline success, failure after correction): "
        + "; ".join(f"{name}: {ev[name]['new_failures']:,}" for name in CONDITIONS)
        + "; false alarms "
        "(successful towers flagged): "
        + "; ".join(f"{name}: {pct(ev[name]['false_alarm_rate'])}" for name in CONDITIONS)
        + ".",
        "",
    ]
    lines += [
        "Online variant per stage: "
        + "; ".join(
            f"cube {s['cube']}: {s['standing']:,} standing, {s['flagged']:,} predicted to fail, "
            f"{s['changed']:,} corrected"
            for s in ev[ONLINE]["stages"]
        )
        + ".",
        "",
    ]
    cf, pc = ev[MODEL3]["confusion"]["fractions"], PAPER["confusion"]
    cc = ev[MODEL3]["confusion"]["counts"]
    count = {
        "actually_success": ("success_predicted_success", "success_predicted_failure"),
        "actually_failure": ("failure_predicted_success", "failure_predicted_failure"),
    }
    lines += [
        f"## Table 5: confusion matrix of {MODEL3} on the no-correction test towers",
        "",
        "| | predicted correct (paper) | predicted correct (ours) | predicted failure (paper) "
        "| predicted failure (ours) |",
        "|---|---|---|---|---|",
    ]
    for row, label in (
        ("actually_success", "actually correct"),
        ("actually_failure", "actually a failure"),
    ):
        ok_key, fail_key = count[row]
        lines.append(
            f"| {label} | {pct(pc[row]['predicted_success'])} | "
            f"{pct(cf[row]['predicted_success'])} ({cc[ok_key]:,}) | "
            f"{pct(pc[row]['predicted_failure'])} | {pct(cf[row]['predicted_failure'])}"
            f" ({cc[fail_key]:,}) |"
        )
    lines += [
        "",
        f"False alarms (successful towers predicted to fail): paper "
        f"{pct(PAPER['false_alarm_rate'])}, ours {pct(ev[MODEL3]['false_alarm_rate'])}; "
        f"missed failures (failures predicted to succeed): ours "
        f"{pct(ev[MODEL3]['missed_failure_rate'])}. For comparison, {MODEL1} applied to each "
        f"cube (a tower flagged if any cube is): false alarms "
        f"{pct(ev[MODEL1]['false_alarm_rate'])}, missed failures "
        f"{pct(ev[MODEL1]['missed_failure_rate'])}.",
        "",
        "## Targets",
        "",
    ]
    for t in r["targets"].values():
        lines.append(
            f"- {t['description']}: {'met' if t['met'] else '**not met**'} ({t['value_text']})."
        )
    if r.get("ours"):
        lines += ["", *_ours_markdown(r)]
    lines += ["", "## Fig. 5: the DAGs", ""]
    for name in (MODEL1, MODEL3):
        m = r["models"][name]
        lines.append(f"{name}: arcs " + ", ".join(f"{a} -> {b}" for a, b in m["arcs"]) + ".")
        lines.append("")
        if r["figures"].get(name):
            lines += [f"![{name}]({r['figures'][name]})", "", _FIGURE_CAPTIONS[name], ""]
    lines += ["| variable | paper intervals | our intervals |", "|---|---|---|"]
    m3 = r["models"][MODEL3]["intervals"]
    for t in TREATMENTS:
        key = (
            "dropOff"
            if t.startswith("dropOff")
            else ("x/yOff_3" if t.endswith("3") else "x/yOff_1,2")
        )
        lines.append(f"| {t} | {' '.join(PAPER['intervals'][key])} | {' '.join(m3[t])} |")
    lines += ["", "## Table 6: the paper's examples through `stackfix correct`", ""]
    for name, ex in (r.get("examples") or {}).items():
        s, p = ex["stackfix"], PAPER["examples"][name]
        sol = s["solution_intervals"] or {}
        lines += [
            f"### {name.replace('_', ' ')}",
            "",
            f"`{ex['command']}`",
            "",
            "| variable | input | input interval | solution interval | corrected |",
            "|---|---|---|---|---|",
        ]
        for t in TREATMENTS:
            lines.append(
                f"| {t} | {s['input'][t]:g} | {s['input_intervals'][t]} | "
                f"{sol.get(t, s['input_intervals'][t])} | {s['corrected'][t]:.4g} |"
            )
        p_sol = "n/a" if s["p_solution"] is None else f"{s['p_solution']:.3f}"
        p_cur = "n/a" if s["p_current"] is None else f"{s['p_current']:.3f}"
        so, sc = ex["simulated_original"], ex["simulated_corrected"]
        lines += [
            "",
            f"- p(current): paper {p['p_current']}, ours {p_cur}; p(solution): paper "
            f"{p['p_solution']}, ours {p_sol}.",
            f'- Explanation: paper "{p["explanation"]}"; ours "{s["explanation"]}"',
            f"- {MODEL1} on each cube alone: "
            + ", ".join(
                f"cube {q['cube']} p = {q['p_current']:.3f}"
                + (" (fail)" if q["needs_correction"] else " (ok)")
                for q in ex["one_stack_per_cube"]
            )
            + ".",
            "- Simulated onTop_1..3: original "
            + "/".join(str(so[f"onTop_{k}"]) for k in (1, 2, 3))
            + ", corrected "
            + "/".join(str(sc[f"onTop_{k}"]) for k in (1, 2, 3))
            + ".",
            "",
        ]
    lines += ["## Where we differ from the paper, and why", ""]
    lines += [f"- {note}" for note in r["notes"]]
    lines += [
        "",
        "## Provenance",
        "",
        "Package versions: " + ", ".join(f"{k} {v}" for k, v in r["versions"].items()) + ".",
        "",
        "Data sets: "
        + "; ".join(
            f"{k}: `{v['path']}` ({v['rows']:,} rows, "
            f"{v['simulated_rows']:,} simulated this run, "
            f"{v['sim_wall_s']:.1f} s)"
            for k, v in r["datasets"].items()
        )
        + ".",
        "",
    ]
    return "\n".join(lines)


def _ours_markdown(r: dict[str, Any]) -> list[str]:
    from benchmarks.ours import markdown as ours_markdown

    ev, g = r["evaluations"], r["goal"]
    plan = ev[OURS3]

    def cell(name, key, fmt):
        value = g[name][key]
        met = g[name]["met"]
        mark = {
            "prevented": met["prevented"],
            "false_alarm_rate": met["false_alarms"],
            "new_failures": met["new_failures"],
        }[key]
        return f"**{fmt(value)}** ({'met' if mark else 'not met'})"

    paper3 = ev[MODEL3]
    h = r["history"]["all towers where they differ"]
    lines = [
        "## Beyond the paper: our tower model",
        "",
        f"The goal of the tower issue, on the same {plan['n']:,} test towers (seed "
        f"{r['seeds']['test']}), every correction re-simulated with `{r['backend']}`. "
        "\"today\" is what had landed (the paper's model from 100,000 towers); the paper's "
        f"model here is learned from {r['sizes']['train_n']:,}.",
        "",
        "| | paper | today | paper's model | goal | ours, whole plan | ours, online |",
        "|---|---|---|---|---|---|---|",
        f"| failures prevented | 75% | {pct(TODAY['prevented'])} | {pct(paper3['prevented'])} "
        f"| >= {pct(AIM['prevented'], 0)} | {cell(OURS3, 'prevented', pct)} | "
        f"{cell(OURS_ONLINE, 'prevented', pct)} |",
        f"| false alarms | 90.6% | {pct(TODAY['false_alarm_rate'])} | "
        f"{pct(paper3['false_alarm_rate'])} | <= {pct(AIM['false_alarm_rate'], 0)} (stretch "
        f"{pct(AIM['false_alarm_stretch'], 0)}) | {cell(OURS3, 'false_alarm_rate', pct)} | "
        f"{cell(OURS_ONLINE, 'false_alarm_rate', pct)} |",
        f"| new failures caused by a correction | ? | {TODAY['new_failures']} | "
        f"{paper3['new_failures']} | <= {AIM['new_failures']} | "
        f"{cell(OURS3, 'new_failures', str)} | {cell(OURS_ONLINE, 'new_failures', str)} |",
        f"| history effect | Example 2 | artefact | - | shown on many towers, confirmed by "
        f"simulation | {h['towers']:,} towers decided differently from the 1-stack model; "
        f"3-stack right on {h['3-stack right']:,}, 1-stack on {h['1-stack right']:,} | - |",
        "",
        "| model | failure % | prevented | false alarms | missed failures | new failures | "
        "flagged | re-simulated |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for name in (*CONDITIONS, *OURS):
        e = ev[name]
        lines.append(
            f"| {name} | {pct(e['failure_rate'], 2)} | {pct(e['prevented'], 2)} | "
            f"{pct(e['false_alarm_rate'])} | {pct(e['missed_failure_rate'], 2)} | "
            f"{e['new_failures']:,} | {e['flagged']:,} | {e['changed']:,} |"
        )
    lines += ["", *ours_markdown(r["ours"], "towers"), ""]
    m3 = r["ours"]["models"][OURS3]
    lines += [
        "Its DAG: arcs " + ", ".join(f"{a} -> {b}" for a, b in m3["arcs"]) + "; latent "
        "causes " + ", ".join(m3["meta"].get("latent", [])) + " (each onTop_k is the AND "
        "of onTop_(k-1) and its stage's causes).",
        "",
    ]
    lines += [
        "### The history effect, on the test towers",
        "",
        f"Both {OURS3} (the whole plan, history included) and {OURS1} (each cube alone, "
        "as if it were the first) decided every test tower, and both decisions were "
        "simulated. Where they decide differently, whose tower stood:",
        "",
        "| case | towers | 3-stack's tower stood | 1-stack's tower stood | stood without "
        "correction |",
        "|---|---|---|---|---|",
    ]
    for name, c in r["history"].items():
        lines.append(
            f"| {name} | {c['towers']:,} | {c['3-stack right']:,} | "
            f"{c['1-stack right']:,} | {c['stood without correction']:,} |"
        )
    lines += [
        "",
        "Worked examples (rule fixed before looking: towers the 1-stack model lets "
        "through cube by cube, that the 3-stack model flags, that fall uncorrected and "
        f"stand corrected; the {N_EXAMPLES} lowest sample indices):",
        "",
    ]
    for ex in r["history_examples"] or []:
        ps = ", ".join(f"cube {q['cube']} {q['p']:.2f}" for q in ex["one_stack_p"])
        lines += [
            f"- sample {ex['sample']}: "
            + ", ".join(f"{t} = {v:.4f}" for t, v in ex["values"].items())
            + ".",
            f"  1-stack p per cube: {ps} (all above epsilon); 3-stack p = "
            f"{ex['p_current']:.3f} -> {ex['p_solution']:.3f} after correction.",
            f'  `stackfix explain`: "{ex["explanation"]}"',
            "  Simulated onTop_1..3: original "
            + "/".join(map(str, ex["original_onTop"]))
            + ", corrected "
            + "/".join(map(str, ex["corrected_onTop"]))
            + ".",
        ]
        if ex.get("picture"):
            gif = ex["picture"].removesuffix(".png") + ".gif"
            lines += [
                "",
                f"  ![sample {ex['sample']}: the original tower and its correction]"
                f"({ex['picture']}) ([animation]({gif}); rendered with `mjxstack.render`, "
                "re-simulated in native MuJoCo, whose outcome is printed above each tower)",
                "",
            ]
    return lines


def print_table(r: dict[str, Any], console) -> None:
    from rich.table import Table

    t = Table(title=f"Experiment 2 (test n = {r['sizes']['test_n']:,})")
    for col in ("case", "failure % paper", "ours", "prevented paper", "ours ", "false alarms"):
        t.add_column(col)
    base = r["evaluations"][MODEL3]["baseline"]
    t.add_row("no correction", "81%", pct(base["failure_rate"]), "0%", "0%", "-")
    for name in CONDITIONS:
        p, o = PAPER[name], r["evaluations"][name]
        t.add_row(
            name,
            pct(p["failure_rate"], 0) if p else "-",
            pct(o["failure_rate"]),
            pct(p["failures_prevented"], 0) if p else "-",
            pct(o["prevented"]),
            pct(o["false_alarm_rate"]),
        )
    console.print(t)


# ----------------------------------------------------------------------------- main
def run(args: argparse.Namespace, argv: list[str] | None = None) -> dict[str, Any]:
    from rich.console import Console

    import search
    from mjxstack import read_dataset

    console = Console(stderr=True)
    t0 = time.perf_counter()
    out, results = args.out_dir, args.results
    out.mkdir(parents=True, exist_ok=True)
    results.mkdir(parents=True, exist_ok=True)
    train_dir = out / f"train-s{args.train_seed}-n{args.train_n}-{args.backend}"
    test_dir = out / f"test-s{args.test_seed}-n{args.test_n}-{args.backend}"
    datasets = {
        "train": dataset(
            _job(args, train_dir, n=args.train_n, seed=args.train_seed), "train rollouts", console
        ),
        "test": dataset(
            _job(args, test_dir, n=args.test_n, seed=args.test_seed), "test rollouts", console
        ),
    }
    console.print("learning the models (PC-stable, BDeu)...")
    model3, model3_reused, model3_path = _learn(args, train_dir, MODEL3)
    model1, model1_reused, model1_path = _learn(args, train_dir, MODEL1)
    published = {
        MODEL3: publish_model(model3, results / "models" / "e2_paper_3stack.json"),
        MODEL1: publish_model(model1, results / "models" / "e2_paper_1stack.json"),
    }
    table3, table3_reused, table3_path = _table(args, model3, "table_3stack.json")
    table1, table1_reused, table1_path = _table(args, model1, "table_1stack.json")
    tables = {
        "3stack": {"path": str(table3_path), **_table_stats(table3)},
        "1stack": {"path": str(table1_path), **_table_stats(table1)},
    }

    test = read_dataset(test_dir)
    resims: list[dict[str, Any]] = []

    def sim(label: str):
        return simulator(
            test_dir,
            out / "resim",
            backend=args.backend,
            batch=args.batch,
            workers=args.workers,
            label=label,
            console=console,
            records=resims,
        )

    evaluations = {
        MODEL1: search.evaluate(table1, test, sim(f"{MODEL1}: corrections")),
        MODEL3: search.evaluate(table3, test, sim(f"{MODEL3}: corrections")),
        ONLINE: search.evaluate(
            model3,
            test,
            sim(f"{ONLINE}: corrections"),
            mode="online",
            build_table=lambda m, **kw: search.build_table(m, epsilon=args.epsilon, **kw),
        ),
    }
    ours = history = history_examples = None
    if not args.no_ours:
        ours, got = _ours(args, train_dir, results, sim, console)
        evaluations[OURS1] = search.evaluate(got["table1"], test, sim(f"{OURS1}: corrections"))
        evaluations[OURS3] = search.evaluate(got["table3"], test, sim(f"{OURS3}: corrections"))
        evaluations[OURS_ONLINE] = search.evaluate(
            got["model3"], test, sim(f"{OURS_ONLINE}: corrections"), mode="online"
        )
        history = _history(evaluations[OURS3], evaluations[OURS1])
        history_examples = _history_examples(
            evaluations[OURS3], evaluations[OURS1], test, got["table3_path"], got["table1"]
        )
        if not args.no_figure:
            for ex in history_examples:
                ex["picture"] = render_example(
                    results,
                    f"e2_example_{ex['sample']}",
                    ex["values"],
                    ex["corrected"],
                    labels=(
                        f"original, P = {ex['p_current']:.2f}",
                        f"corrected, P = {ex['p_solution']:.2f}",
                    ),
                    caption=ex["explanation"],
                )
    evaluations = {k: v.to_json() for k, v in evaluations.items()}
    paths = {
        "model3": model3_path,
        "model1": model1_path,
        "table3": table3_path,
        "table1": table1_path,
    }
    examples = _examples(args, paths, sim("examples"))
    figures, figures_reused = _plots(args, {MODEL1: model1, MODEL3: model3}, results)
    prevented = evaluations[MODEL3]["prevented"]
    false_alarm = evaluations[MODEL3]["false_alarm_rate"]
    cmd = argv if argv is not None else sys.argv[1:]
    r: dict[str, Any] = {
        "experiment": "e2",
        "command": "python benchmarks/e2_three_stack.py " + shlex.join(cmd),
        "seeds": {"train": args.train_seed, "test": args.test_seed},
        "sizes": {"train_n": args.train_n, "one_stack_n": args.one_stack_n, "test_n": args.test_n},
        "epsilon": args.epsilon,
        "alpha": args.alpha,
        "backend": args.backend,
        "batch": args.batch,
        "workers": args.workers,
        "evaluations": evaluations,
        "targets": {
            "failures_prevented": {
                "description": f"at least {pct(TARGET_PREVENTED, 0)} of failures prevented by "
                f"{MODEL3} (paper 75%)",
                "value": prevented,
                "met": bool(prevented >= TARGET_PREVENTED),
                "value_text": f"ours {pct(prevented)}; {MODEL1} "
                f"{pct(evaluations[MODEL1]['prevented'])}; online "
                f"{pct(evaluations[ONLINE]['prevented'])}",
            },
            "false_alarms": {
                "description": f"fewer false alarms than the paper "
                f"({pct(PAPER['false_alarm_rate'])} of successful towers)",
                "value": false_alarm,
                "met": bool(false_alarm < PAPER["false_alarm_rate"]),
                "value_text": f"ours {pct(false_alarm)}",
            },
        },
        "models": {MODEL3: _model_record(model3, MODEL3), MODEL1: _model_record(model1, MODEL1)},
        "tables": tables,
        "published_models": published,
        "examples": examples,
        "ours": ours,
        "history": history,
        "history_examples": history_examples,
        "goal": _goal(evaluations),
        "figures": figures,
        "reused": {
            "model3": model3_reused,
            "model1": model1_reused,
            "table3": table3_reused,
            "table1": table1_reused,
            "figures": figures_reused,
        },
        "datasets": datasets,
        "resimulations": resims,
        "paper": PAPER,
        "versions": versions(),
        "wall_s": time.perf_counter() - t0,
    }
    r["notes"] = _notes(r)
    write_results(results, "e2", r, render_markdown(r))
    print_table(r, Console())
    return r


def main(argv: list[str] | None = None) -> dict[str, Any]:
    return run(parse_args(argv), argv)


if __name__ == "__main__":
    main()
