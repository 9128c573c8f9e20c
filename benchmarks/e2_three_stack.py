"""Experiment 2 (paper Sec. 4, Tables 4-6, Fig. 5): predict and prevent three-cube tower failures.

The recipe (on the skeleton of ``benchmarks/recipe.py``):

1. simulate the training towers (E2 Gaussian offsets, seed A; the paper's 800,000) and learn
   ``3-Stack-Model_g`` (all nine offsets and three outcomes, goal ``onTop_3``) and
   ``1-Stack-Model_g`` (the first stacking action of the first ``--one-stack-n`` towers, goal
   ``onTop_1``), with the paper's intervals, and their lookup tables;
2. simulate the test towers (seed B): the *no correction* baseline;
3. ``search.evaluate`` three ways, every changed tower re-simulated (MJX): ``1-Stack-Model_g``
   on each cube on its own (per cube, no history), ``3-Stack-Model_g`` on the whole plan, and
   ``3-Stack-Model_g`` online (cube by cube, given the cubes placed and their outcomes; not in
   the paper);
4. beyond the paper, ours (``search.select``'s steps on held-out training towers) and the
   history effect (``search.disagreement`` of our 3-stack and 1-stack models), with worked
   examples; the paper's two worked examples through the query interface
   (``stackfix correct`` gives the same), originals and corrections simulated;
5. write ``RESULTS/e2.json``, ``RESULTS/e2.md`` (``benchmarks/report_e2.py``: our figures
   beside the paper's) and the DAG figures.

Every step resumes: data sets and re-simulations resume or skip themselves; models, tables and
figures are rebuilt only when their inputs changed. A model learned from fewer towers than were
simulated uses the first ones (a tower depends only on its seed and index).

    python benchmarks/e2_three_stack.py                       # the paper's 800k train, 40k test
    python benchmarks/e2_three_stack.py --train-n 100000      # a smaller training set
"""

from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path
from typing import Any

if __package__ in (None, ""):  # run as a script: make the repository root importable
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks import recipe, report_e2  # noqa: E402
from benchmarks.experiment_common import dataset_identity, render_example  # noqa: E402
from benchmarks.report_e2 import (  # noqa: E402, F401
    CONDITIONS,
    MODEL1,
    MODEL3,
    N_CUBES,
    N_EXAMPLES,
    ONLINE,
    OURS,
    OURS1,
    OURS3,
    OURS_ONLINE,
    PAPER,
    TREATMENTS,
)
from benchmarks.report_ours import tradeoff_figure  # noqa: E402
from stackfix.variables import KINDS, cube_vars  # noqa: E402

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


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    recipe.add_arguments(
        ap,
        experiment="e2",
        unit="towers (the paper: 800,000 and 40,000)",
        train_n=800_000,
        test_n=40_000,
        seeds=(3, 4),
        out_dir="data/e2",
    )
    ap.add_argument(
        "--one-stack-n",
        type=int,
        default=40_000,
        help="first training towers whose first stack trains 1-Stack-Model_g",
    )
    recipe.refuse_repeats(ap, argv)
    args = ap.parse_args(argv)
    recipe.check_arguments(ap, args, "e2", ("train_n", "test_n", "one_stack_n"))
    if args.one_stack_n > args.train_n:
        ap.error("--one-stack-n cannot exceed --train-n (it is a subset of the training towers)")
    return args


def _paper_models(args) -> dict[str, recipe.PaperModel]:
    """``3-Stack-Model_g`` from every training tower, ``1-Stack-Model_g`` from the first
    stacking action of the first ``--one-stack-n`` towers (E2's cube-1 intervals: 5 x 5 x 3)."""
    return {
        MODEL3: recipe.PaperModel(
            MODEL3, "e2", "model_3stack.json", "e2_paper_3stack.json", rows=args.train_n
        ),
        MODEL1: recipe.PaperModel(
            MODEL1,
            "e1",
            "model_1stack.json",
            "e2_paper_1stack.json",
            rows=args.one_stack_n,
            first_cube=True,
        ),
    }


def _examples(tables: dict[str, Any], paths: dict[str, Path], simulate) -> dict[str, Any]:
    """The paper's Table 6 through the query interface (``stackfix correct TABLE ... --json``
    answers the same); originals and corrections simulated; the 1-stack model's view of each
    cube alone."""
    import pandas as pd

    import search

    out: dict[str, Any] = {}
    rows = []
    for name, values in EXAMPLES.items():
        pairs = [f"{t}={values[t]!r}" for t in TREATMENTS]
        command = ["correct", str(paths["table3"]), *pairs, "--json"]
        c3 = search.correct(tables["table3"], values).to_json()
        per_cube = []
        for k in range(1, N_CUBES + 1):
            cube = {f"{kind}_1": values[f"{kind}_{k}"] for kind in KINDS}
            c1 = search.correct(tables["table1"], cube)
            per_cube.append(
                {
                    "cube": k,
                    "p_current": c1.to_json()["p_current"],
                    "needs_correction": c1.needs_correction,
                    "input_intervals": dict(c1.input_intervals),
                }
            )
        out[name] = {
            "command": "stackfix " + shlex.join(command),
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


def _ours(run: recipe.Run):
    """Our 3-stack and 1-stack models: every choice on held-out training towers
    (``search.select``'s steps); the 1-stack model uses the 3-stack's configuration and
    thresholds on the first stack of every training tower."""
    args = run.args
    train = recipe.train_frame(run.train_dir, args.train_n)
    identity = f"{dataset_identity(run.train_dir)}:{args.train_n}"
    models = run.results / "models"
    got = recipe.ours(
        run, train, identity, models / "e2_3stack.json", label="held-out training towers"
    )
    first = train[[*cube_vars(1), "onTop_1", "sample"]]
    model1, reused1 = recipe.final_model(
        models / "e2_1stack.json", first, got.config.first_cube(), got.options, identity
    )
    table3, t3_reused, t3_path = recipe.table(
        args, got.model, "table_ours_3stack", own_options=True
    )
    table1, t1_reused, t1_path = recipe.table(args, model1, "table_ours_1stack", own_options=True)
    figure = (
        None
        if args.no_figure
        else tradeoff_figure(
            got.thresholds,
            run.results / "e2_tradeoff.png",
            "E2, held-out training towers: prevented vs false alarms (3-Stack-Model_g, ours)",
        )
    )
    rec = {
        "learner": got.learner,
        "thresholds": got.thresholds,
        "models": {
            OURS3: recipe.model_record(got.model, OURS3),
            OURS1: recipe.model_record(model1, OURS1),
        },
        "model_path": "benchmarks/results/models/e2_3stack.json",
        "model1_path": "benchmarks/results/models/e2_1stack.json",
        "tables": {
            "3stack": {"path": str(t3_path), **recipe.table_stats(table3)},
            "1stack": {"path": str(t1_path), **recipe.table_stats(table1)},
        },
        "tradeoff_figure": figure,
        "reused": {
            "model3": got.reused,
            "model1": reused1,
            "table3": t3_reused,
            "table1": t1_reused,
        },
    }
    return rec, {"model3": got.model, "table3": table3, "table1": table1}


def _history_examples(ev3, ev1, test, table3, table1) -> list[dict[str, Any]]:
    """The rule, fixed before looking: among test towers that the 1-stack model lets through
    (every cube fine alone), that the 3-stack model flags, that fall without correction and
    stand with the 3-stack correction, the ``N_EXAMPLES`` with the lowest sample index."""
    import search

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
        explained = search.explanation(table3, values)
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


def run(args: argparse.Namespace, argv: list[str] | None = None) -> dict[str, Any]:
    import search
    from mjxstack import read_dataset

    r = recipe.start(args, "e2")
    specs = _paper_models(args)
    model3, model3_reused, model3_path, pub3 = recipe.paper_model(r, specs[MODEL3])
    model1, model1_reused, model1_path, pub1 = recipe.paper_model(r, specs[MODEL1])
    table3, table3_reused, table3_path = recipe.table(args, model3, "table_3stack.json")
    table1, table1_reused, table1_path = recipe.table(args, model1, "table_1stack.json")
    test = read_dataset(r.test_dir)
    sim = r.simulator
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
        ours, got = _ours(r)
        evaluations[OURS1] = search.evaluate(got["table1"], test, sim(f"{OURS1}: corrections"))
        evaluations[OURS3] = search.evaluate(got["table3"], test, sim(f"{OURS3}: corrections"))
        evaluations[OURS_ONLINE] = search.evaluate(
            got["model3"], test, sim(f"{OURS_ONLINE}: corrections"), mode="online"
        )
        history = report_e2.history(search.disagreement(evaluations[OURS3], evaluations[OURS1]))
        history_examples = _history_examples(
            evaluations[OURS3], evaluations[OURS1], test, got["table3"], got["table1"]
        )
        if not args.no_figure:
            for ex in history_examples:
                ex["picture"] = render_example(
                    r.results,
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
    paths = {"table3": table3_path, "table1": table1_path}
    examples = _examples({"table3": table3, "table1": table1}, paths, sim("examples"))
    figures, figures_reused = recipe.figures(
        args,
        {
            MODEL1: (model1, r.results / "e2_1stack_model.png"),
            MODEL3: (model3, r.results / "e2_3stack_model.png"),
        },
    )
    record: dict[str, Any] = {
        **r.head("e2_three_stack.py", argv),
        "sizes": {"train_n": args.train_n, "one_stack_n": args.one_stack_n, "test_n": args.test_n},
        **r.settings(),
        "evaluations": evaluations,
        "targets": report_e2.targets(evaluations),
        "models": {
            MODEL3: recipe.model_record(model3, MODEL3),
            MODEL1: recipe.model_record(model1, MODEL1),
        },
        "tables": {
            "3stack": {"path": str(table3_path), **recipe.table_stats(table3)},
            "1stack": {"path": str(table1_path), **recipe.table_stats(table1)},
        },
        "published_models": {MODEL3: pub3, MODEL1: pub1},
        "examples": examples,
        "ours": ours,
        "history": history,
        "history_examples": history_examples,
        "goal": report_e2.aim(evaluations),
        "figures": figures,
        "reused": {
            "model3": model3_reused,
            "model1": model1_reused,
            "table3": table3_reused,
            "table1": table1_reused,
            "figures": figures_reused,
        },
        "paper": PAPER,
    }
    return r.finish(record, report_e2)


def main(argv: list[str] | None = None) -> dict[str, Any]:
    return run(parse_args(argv), argv)


if __name__ == "__main__":
    main()
