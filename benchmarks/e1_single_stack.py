"""Experiment 1 (paper Sec. 4, Tables 1-3, Fig. 4): predict and prevent single-stack failures.

The recipe (on the skeleton of ``benchmarks/recipe.py``):

1. simulate the training drops (uniform E1 offsets, seed A) and learn ``1-Stack-Model_u``
   (the paper's 5 x 5 x 3 quantile intervals, PC-stable, BDeu CPTs) and its lookup table;
2. simulate the test drops (seed B): the *no model* baseline;
3. ``search.evaluate``: predict every test drop, correct those predicted to fail, re-simulate
   the corrections (MJX), score;
4. beyond the paper, ``1-Stack-Model_u (ours)``, the balance model (``search.BalanceModel``:
   derived overhang nodes, a logistic balance cause per axis): its flag threshold and
   correction target chosen on held-out *training* drops by ``search.select_balance``'s
   steps, then learned on all of them, committed to ``RESULTS/models/e1.json`` and evaluated
   the same way; the worked example is the first corrected drop that stands; how sharply it
   predicts, beside the paper's model and a gradient-boosted reference
   (``benchmarks/reference.py``) trained on the same drops;
5. write ``RESULTS/e1.json``, ``RESULTS/e1.md`` (``benchmarks/report_e1.py``: our figures
   beside the paper's) and the figure ``RESULTS/e1_model.png``.

Every step resumes: data sets and re-simulations resume or skip themselves; models, tables and
the figure are rebuilt only when their inputs changed.

    python benchmarks/e1_single_stack.py                       # the paper's scale (40k/40k)
    python benchmarks/e1_single_stack.py --train-n 4000 --test-n 4000 --out-dir data/e1-small
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

if __package__ in (None, ""):  # run as a script: make the repository root importable
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks import recipe, report_e1  # noqa: E402
from benchmarks.experiment_common import dataset_identity, render_example  # noqa: E402
from benchmarks.report_e1 import MODEL_NAME, OURS_NAME, PAPER, REFERENCE  # noqa: E402, F401
from benchmarks.report_ours import tradeoff_figure  # noqa: E402

PAPER_MODEL = recipe.PaperModel(MODEL_NAME, "e1", "model.json", "e1_paper.json")


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    recipe.add_arguments(
        ap,
        experiment="e1",
        unit="drops (the paper: 40,000 each)",
        train_n=40_000,
        test_n=40_000,
        seeds=(1, 2),
        out_dir="data/e1",
    )
    recipe.refuse_repeats(ap, argv)
    args = ap.parse_args(argv)
    recipe.check_arguments(ap, args, "e1")
    return args


def _example(args, source, test, towers, results: Path) -> dict[str, Any] | None:
    """The worked example: the lowest-index test drop that fails uncorrected and stands with
    our correction (a rule fixed before looking), rendered side by side."""
    import search

    pick = towers[towers["changed"] & ~towers["baseline_ok"] & towers["ok"]]
    if not len(pick):
        return None
    sample = int(pick["sample"].min())
    row = test[test["sample"] == sample].iloc[0]
    values = {t: float(row[t]) for t in source.space.names}
    c = search.correct(source, values)
    ex = {
        "sample": sample,
        "values": values,
        "corrected": dict(c.corrected),
        "p_current": c.p_current,
        "p_solution": c.p_solution,
        "explanation": " ".join(c.explanation),
    }
    if not args.no_figure:
        ex["picture"] = render_example(
            results,
            f"e1_example_{sample}",
            values,
            ex["corrected"],
            labels=(f"original, P = {c.p_current:.2f}", f"corrected, P = {c.p_solution:.2f}"),
            caption=ex["explanation"],
        )
    return ex


def _ours(run: recipe.Run, train):
    """Our model: its thresholds chosen on held-out training drops."""
    args = run.args
    got = recipe.ours(
        run,
        train,
        dataset_identity(run.train_dir),
        run.results / "models" / "e1.json",
        label="held-out training drops",
    )
    figure = (
        None
        if args.no_figure
        else tradeoff_figure(
            got.thresholds,
            run.results / "e1_tradeoff.png",
            "E1, held-out training drops: prevented vs false alarms",
        )
    )
    rec = {
        "held_out": got.held_out,
        "thresholds": got.thresholds,
        "model": recipe.balance_record(got.model, OURS_NAME),
        "model_path": "benchmarks/results/models/e1.json",
        "tradeoff_figure": figure,
        "reused": {"model": got.reused},
    }
    return rec, got.model


def run(args: argparse.Namespace, argv: list[str] | None = None) -> dict[str, Any]:
    import search
    from mjxstack import read_dataset

    r = recipe.start(args, "e1")
    model, model_reused, _, published = recipe.paper_model(r, PAPER_MODEL)
    table, table_reused, table_path = recipe.table(args, model, "table.json")
    test = read_dataset(r.test_dir)
    train = read_dataset(r.train_dir)
    sim = r.simulator
    evaluations = {MODEL_NAME: search.evaluate(table, test, sim(f"{MODEL_NAME}: corrections"))}
    sharpness = {MODEL_NAME: recipe.sharpness_of(recipe.source_p(table, test), test, "onTop_1")}
    ours = example = None
    if not args.no_ours:
        ours, o_model = _ours(r, train)
        evaluations[OURS_NAME] = search.evaluate(o_model, test, sim(f"{OURS_NAME}: corrections"))
        example = _example(args, o_model, test, evaluations[OURS_NAME].towers, r.results)
        sharpness[OURS_NAME] = recipe.sharpness_of(recipe.source_p(o_model, test), test, "onTop_1")
    identity = dataset_identity(r.train_dir)
    ref = recipe.reference_p(r, train, test, identity, 1, "onTop_1", "e1")
    if ref is not None:
        sharpness[REFERENCE] = recipe.sharpness_of(ref, test, "onTop_1")
    evaluations = {k: v.to_json() for k, v in evaluations.items()}
    figures, figure_reused = recipe.figures(args, {MODEL_NAME: (model, r.results / "e1_model.png")})
    if ours is not None and not args.no_figure:
        from search.balance.figure import plot_balance

        plot_balance(o_model, r.results / "e1_balance_model.png")
        ours["figure"] = "e1_balance_model.png"
    record: dict[str, Any] = {
        **r.head("e1_single_stack.py", argv),
        "sizes": {"train_n": args.train_n, "test_n": args.test_n},
        **r.settings(),
        "evaluations": evaluations,
        "targets": {name: report_e1.targets(ev) for name, ev in evaluations.items()},
        "ours": ours,
        "example": example,
        "sharpness": sharpness,
        "goal": report_e1.aim(evaluations.get(OURS_NAME)),
        "model": recipe.model_record(model, MODEL_NAME),
        "table": {"path": str(table_path), "epsilon": table.epsilon, "n_states": table.n_states},
        "figure": figures.get(MODEL_NAME),
        "published_model": published,
        "reused": {"model": model_reused, "table": table_reused, "figure": figure_reused},
        "paper": PAPER,
    }
    return r.finish(record, report_e1)


def main(argv: list[str] | None = None) -> dict[str, Any]:
    return run(parse_args(argv), argv)


if __name__ == "__main__":
    main()
