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
4. beyond the paper, ours: the balance model (``search.BalanceModel``: derived overhang and
   landing nodes, logistic balance causes per level), its flag threshold and target chosen on
   held-out training towers by ``search.select_balance``'s steps, on the whole plan and
   online; how sharply it predicts beside the paper's model and a gradient-boosted reference
   trained on the same towers (``benchmarks/reference.py``); how it does with fewer training
   towers (``--curve``; the closed loop from ``--small-n`` towers); the history effect
   (``search.disagreement`` of our 3-stack model and our 1-stack model per cube), with worked
   examples; the paper's two worked examples through the query interface (``stackfix
   correct`` gives the same), originals and corrections simulated;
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
from stackfix.variables import CUBE_TREATMENTS, cube_vars  # noqa: E402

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


def _sizes(text: str) -> tuple[int, ...]:
    out = tuple(int(v) for v in text.split(",") if v.strip())
    if not out or any(v < 100 for v in out) or len(set(out)) != len(out):
        msg = f"--curve {text!r}: expected distinct sizes >= 100, e.g. 10000,80000"
        raise argparse.ArgumentTypeError(msg)
    return out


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
    ap.add_argument(
        "--curve",
        type=_sizes,
        default=(10_000, 30_000, 80_000, 200_000, 800_000),
        help="our model (and the reference) learned from these first training towers, "
        "scored on the test towers (sizes above --train-n are left out)",
    )
    ap.add_argument(
        "--small-n",
        type=int,
        default=80_000,
        help="the closed loop of our model chosen and learned on the first towers only (0: none)",
    )
    recipe.refuse_repeats(ap, argv)
    args = ap.parse_args(argv)
    recipe.check_arguments(ap, args, "e2", ("train_n", "test_n", "one_stack_n"))
    if args.one_stack_n > args.train_n:
        ap.error("--one-stack-n cannot exceed --train-n (it is a subset of the training towers)")
    if args.small_n < 0 or args.small_n > args.train_n:
        ap.error("--small-n must be in [0, --train-n] (0: no closed loop from fewer towers)")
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
            cube = {f"{kind}_1": values[f"{kind}_{k}"] for kind in CUBE_TREATMENTS}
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


def _ours(run: recipe.Run, train):
    """Our 3-stack and 1-stack models: the thresholds chosen on held-out training towers
    (``search.select_balance``'s steps); the 1-stack model, learned on the first stack of every
    training tower, keeps the 3-stack's thresholds."""
    args = run.args
    identity = f"{dataset_identity(run.train_dir)}:{args.train_n}"
    models = run.results / "models"
    got = recipe.ours(
        run, train, identity, models / "e2_3stack.json", label="held-out training towers"
    )
    first = train[[*cube_vars(1), "onTop_1", "sample"]]
    config1 = recipe.balance_config(args, "e1")
    model1, reused1 = recipe.final_model(
        models / "e2_1stack.json", first, config1, got.options, identity
    )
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
        "held_out": got.held_out,
        "thresholds": got.thresholds,
        "model": recipe.balance_record(got.model, OURS3),
        "models": {
            OURS3: recipe.balance_record(got.model, OURS3),
            OURS1: recipe.balance_record(model1, OURS1),
        },
        "model_path": "benchmarks/results/models/e2_3stack.json",
        "model1_path": "benchmarks/results/models/e2_1stack.json",
        "tradeoff_figure": figure,
        "reused": {"model3": got.reused, "model1": reused1},
    }
    return rec, {"model3": got.model, "model1": model1}


def _small(run: recipe.Run, train, test, sim):
    """Our model chosen and learned on the first ``--small-n`` training towers only, in the
    closed loop on the test towers (the same steps, their own hold-out)."""
    import search

    args = run.args
    n = args.small_n
    small = train.sort_values("sample", kind="stable").head(n).reset_index(drop=True)
    identity = f"{dataset_identity(run.train_dir)}:{n}"
    sub = argparse.Namespace(**{**vars(args), "out_dir": args.out_dir / f"small-{n}"})
    sub.out_dir.mkdir(parents=True, exist_ok=True)
    got = recipe.ours(
        recipe.Run(sub, "e2", run.console, run.train_dir, run.test_dir, run.datasets,
                   run.resimulations),
        small,
        identity,
        sub.out_dir / "model.json",
        label=f"held-out training towers (first {n:,})",
    )  # fmt: skip
    ev = search.evaluate(got.model, test, sim(f"{OURS3}, {n:,} towers: corrections"))
    return {
        "rows": n,
        "thresholds": got.thresholds["chosen"],
        "evaluation": ev.to_json(),
        "sharpness": recipe.sharpness_of(recipe.source_p(got.model, test), test, "onTop_3"),
    }


def _curve(run: recipe.Run, train, test, sizes):
    """Our model and the reference learned from the first towers of each size, their
    predictions scored on the test towers (no threshold chosen: sharpness only)."""
    import search
    from benchmarks.experiment_common import cached

    args = run.args
    config = recipe.balance_config(args, "e2")
    ordered = train.sort_values("sample", kind="stable").reset_index(drop=True)
    out = []
    for n in sizes:
        if n > len(ordered):
            continue
        first = ordered.head(n)
        identity = f"{dataset_identity(run.train_dir)}:{n}"
        model, _ = cached(
            args.out_dir / f"curve-{n}.json",
            {"step": "curve model", "train": identity, "config": config.to_json()},
            lambda first=first: search.learn_balance(first, config)[0],
            lambda m, p: m.save(p),
            search.load_balance,
        )
        row = {
            "rows": n,
            "ours": recipe.sharpness_of(recipe.source_p(model, test), test, "onTop_3"),
        }
        ref = recipe.reference_p(run, first, test, identity, N_CUBES, "onTop_3", f"e2-{n}")
        if ref is not None:
            row["reference"] = recipe.sharpness_of(ref, test, "onTop_3")
        out.append(row)
    return out


def _history_examples(ev3, ev1, test, source3, source1) -> list[dict[str, Any]]:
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
        explained = search.explanation(source3, values)
        per_cube = []
        for k in range(1, N_CUBES + 1):
            cube = {f"{kind}_1": values[f"{kind}_{k}"] for kind in CUBE_TREATMENTS}
            per_cube.append({"cube": k, "p": search.predict(source1, cube).p})
        out.append(
            {
                "sample": int(s),
                "values": values,
                "command": "stackfix explain MODEL " + " ".join(pairs),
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
    ours = history = history_examples = curve = small = None
    train = recipe.train_frame(r.train_dir, args.train_n)
    sharpness = {
        MODEL3: recipe.sharpness_of(recipe.source_p(table3, test), test, "onTop_3"),
    }
    if not args.no_ours:
        ours, got = _ours(r, train)
        m3, m1 = got["model3"], got["model1"]
        evaluations[OURS1] = search.evaluate(m1, test, sim(f"{OURS1}: corrections"))
        evaluations[OURS3] = search.evaluate(m3, test, sim(f"{OURS3}: corrections"))
        evaluations[OURS_ONLINE] = search.evaluate(
            m3, test, sim(f"{OURS_ONLINE}: corrections"), mode="online"
        )
        sharpness[OURS3] = recipe.sharpness_of(recipe.source_p(m3, test), test, "onTop_3")
        history = report_e2.history(search.disagreement(evaluations[OURS3], evaluations[OURS1]))
        history_examples = _history_examples(evaluations[OURS3], evaluations[OURS1], test, m3, m1)
        if not args.no_figure:
            from search.balance.figure import plot_balance

            plot_balance(m3, r.results / "e2_balance_model.png")
            ours["figure"] = "e2_balance_model.png"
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
        curve = _curve(r, train, test, args.curve)
        if args.small_n:
            small = _small(r, train, test, sim)
    identity = f"{dataset_identity(r.train_dir)}:{args.train_n}"
    ref = recipe.reference_p(r, train, test, identity, N_CUBES, "onTop_3", f"e2-{args.train_n}")
    if ref is not None:
        sharpness[report_e2.REFERENCE] = recipe.sharpness_of(ref, test, "onTop_3")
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
        "sharpness": sharpness,
        "curve": curve,
        "small": small,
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
