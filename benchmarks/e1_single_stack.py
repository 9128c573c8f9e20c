"""Experiment 1 (paper Sec. 4, Tables 1-3, Fig. 4): predict and prevent single-stack failures.

The recipe:

1. simulate the training drops (uniform E1 offsets, seed A) and learn ``1-Stack-Model_u``
   (the paper's 5 x 5 x 3 quantile intervals, PC-stable, BDeu CPTs) and its lookup table;
2. simulate the test drops (seed B): the *no model* baseline;
3. ``search.evaluate``: predict every test drop, correct those predicted to fail, re-simulate
   the corrections (MJX), score;
4. beyond the paper, ``1-Stack-Model_u (ours)`` (``benchmarks/ours.py``): discretization,
   interval count, correction target and least support chosen on held-out *training*
   drops, then learned on all of them, committed to ``RESULTS/models/e1.json`` and
   evaluated the same way;
5. write ``RESULTS/e1.json``, ``RESULTS/e1.md`` (our figures beside the paper's) and the
   figure ``RESULTS/e1_model.png``.

Every step resumes: data sets and re-simulations resume or skip themselves; models, tables and
the figure are rebuilt only when their inputs changed.

    python benchmarks/e1_single_stack.py                       # the paper's scale (40k/40k)
    python benchmarks/e1_single_stack.py --train-n 4000 --test-n 4000 --out-dir data/e1-small
"""

from __future__ import annotations

import argparse
import shlex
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
from benchmarks.ours import markdown as ours_markdown  # noqa: E402

MODEL_NAME = "1-Stack-Model_u"
OURS_NAME = "1-Stack-Model_u (ours)"
TREATMENTS = ("xOff_1", "yOff_1", "dropOff_1")
GOAL = "onTop_1"

# The paper's figures (Tables 1-3), as fractions of the 40,000 test samples.
PAPER = {
    "no_model": {"failure_rate": 0.74, "failures_prevented": 0.0},
    MODEL_NAME: {"failure_rate": 0.019, "failures_prevented": 0.97},
    "confusion": {
        "actually_success": {"predicted_success": 0.151, "predicted_failure": 0.111},
        "actually_failure": {"predicted_success": 0.007, "predicted_failure": 0.731},
    },
    "false_alarm_rate": 0.111 / 0.262,
    "arcs": [["dropOff_1", "onTop_1"], ["xOff_1", "onTop_1"], ["yOff_1", "onTop_1"]],
    "intervals": {
        "dropOff_1": ["[0.005,0.037]", "(0.037,0.068]", "(0.068,0.100]"],
        "xOff_1": [
            "[-0.03,-0.018]",
            "(-0.018,-0.006]",
            "(-0.006,0.0058]",
            "(0.0058,0.0178]",
            "(0.0178,0.03]",
        ],
        "yOff_1": [
            "[-0.03,-0.018]",
            "(-0.018,-0.006]",
            "(-0.006,0.006]",
            "(0.006,0.018]",
            "(0.018,0.03]",
        ],
    },
}
TARGET_PREVENTED = 0.99
# The goal of the tower issue for E1 (our model): prevented >= 99.9%, false alarms <= 2%.
GOAL = {"prevented": 0.999, "false_alarm_rate": 0.02}


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_arguments(
        ap,
        unit="drops (the paper: 40,000 each)",
        train_n=40_000,
        test_n=40_000,
        seeds=(1, 2),
        out_dir="data/e1",
        grid="quantile:10;interval:10;supervised:4,6,8,10",
        min_supports="0,20",
        tradeoff_n=8_000,
    )
    args = ap.parse_args(argv)
    check_arguments(ap, args)
    return args


# ----------------------------------------------------------------------------- steps
def _job(args, out: Path, **kw):
    from mjxstack.run import Job

    return Job(
        out=str(out),
        experiment="e1",
        backend=args.backend,
        batch=args.batch,
        workers=args.workers,
        **kw,
    )


def _learn_model(
    args, train_dir: Path, intervals: dict[str, int] | None = None, name: str = "model.json"
):
    import search

    intervals = intervals or search.default_intervals("e1")

    def build():
        from mjxstack import read_dataset

        config = search.LearnConfig("e1", intervals, alpha=args.alpha)
        return search.learn(read_dataset(train_dir), config)[0]

    inputs = {
        "step": "learn",
        "train": dataset_identity(train_dir),
        "experiment": "e1",
        "intervals": intervals,
        "alpha": args.alpha,
    }
    return cached(args.out_dir / name, inputs, build, lambda m, p: m.save(p), search.load_model)


def _build_table(args, model, name: str = "table.json", own_options: bool = False):
    """The model's table: at --epsilon (the paper's model) or with the options it stores."""
    import search

    eps = None if own_options else args.epsilon
    inputs = {
        "step": "table",
        "model": model.fingerprint,
        "epsilon": eps,
        "options": model.options.to_json(),
    }
    return cached(
        args.out_dir / name,
        inputs,
        lambda: search.build_table(model, epsilon=eps),
        lambda t, p: t.save(p),
        search.LookupTable.load,
    )


def _plot(args, model, results: Path) -> tuple[str | None, bool]:
    if args.no_figure:
        return None, False
    from search.plots import FIGURE_VERSION, plot_model

    png = results / "e1_model.png"
    _, reused = cached(
        png,
        {"step": "figure", "model": model.fingerprint, "style": FIGURE_VERSION},
        lambda: model,
        lambda m, p: plot_model(m, p),
        lambda p: None,
    )
    return png.name, reused


def _example(args, table, test, towers, results: Path) -> dict[str, Any] | None:
    """The worked example: the lowest-index test drop that fails uncorrected and stands with
    our correction (a rule fixed before looking), rendered side by side."""
    pick = towers[towers["changed"] & ~towers["baseline_ok"] & towers["ok"]]
    if not len(pick):
        return None
    sample = int(pick["sample"].min())
    row = test[test["sample"] == sample].iloc[0]
    values = {t: float(row[t]) for t in table.space.names}
    c = table.lookup(values)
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


def _ours(args, train_dir: Path, results: Path, sim, console):
    """Our model: every choice on held-out training drops (``benchmarks/ours.py``)."""
    from benchmarks import ours
    from mjxstack import read_dataset

    train = read_dataset(train_dir)
    identity = dataset_identity(train_dir)
    configs = ours.candidate_configs(
        args.grid,
        "e1",
        args.drop_intervals,
        towers=False,
        balance=(False, True),
        max_sx=args.max_sx,
    )
    models = results / "models"
    learner, thr, _, model, reused = ours.choose_and_fit(
        args,
        train,
        "e1",
        configs,
        identity,
        model_path=models / "e1.json",
        simulate=sim("held-out training drops"),
        console=console,
    )
    table, table_reused = _build_table(args, model, "table-ours.json", own_options=True)
    figure = (
        None
        if args.no_figure
        else ours.tradeoff_figure(
            thr,
            results / "e1_tradeoff.png",
            "E1, held-out training drops: prevented vs false alarms",
        )
    )
    rec = {
        "learner": learner,
        "thresholds": thr,
        "model": _model_record(model, OURS_NAME),
        "model_path": "benchmarks/results/models/e1.json",
        "tradeoff_figure": figure,
        "reused": {"model": reused, "table": table_reused},
    }
    return rec, model, table


# ----------------------------------------------------------------------------- report
def _model_record(model, name: str = MODEL_NAME) -> dict[str, Any]:
    net = model.network
    arcs = sorted([p, n] for n in net.nodes for p in net.parents(n))
    return {
        "name": name,
        "fingerprint": model.fingerprint,
        "arcs": arcs,
        "intervals": {t: list(model.discretizer.labels(t)) for t in TREATMENTS},
        "edges": {t: [float(v) for v in model.discretizer.edges(t)] for t in TREATMENTS},
        "meta": dict(model.meta),
    }


def _targets(ev: dict[str, Any]) -> dict[str, Any]:
    prevented, false_alarm = ev["prevented"], ev["false_alarm_rate"]
    return {
        "failures_prevented": {
            "description": f"at least {pct(TARGET_PREVENTED, 0)} of failures prevented",
            "value": prevented,
            "met": bool(prevented >= TARGET_PREVENTED),
            "value_text": f"ours {pct(prevented, 2)}",
        },
        "false_alarms": {
            "description": "fewer false alarms than the paper (42% of successes)",
            "value": false_alarm,
            "met": bool(false_alarm < PAPER["false_alarm_rate"]),
            "value_text": f"ours {pct(false_alarm)}",
        },
    }


def _goal(ev: dict[str, Any] | None) -> dict[str, Any] | None:
    if ev is None:
        return None
    met = (
        ev["prevented"] >= GOAL["prevented"] and ev["false_alarm_rate"] <= GOAL["false_alarm_rate"]
    )
    return {
        **GOAL,
        "prevented_ours": ev["prevented"],
        "false_alarm_rate_ours": ev["false_alarm_rate"],
        "met": bool(met),
    }


def render_markdown(r: dict[str, Any]) -> str:
    ev = r["evaluations"][MODEL_NAME]
    vev = r["evaluations"].get(OURS_NAME)
    c, pc = ev["confusion"]["fractions"], PAPER["confusion"]
    base, sizes = ev["baseline"], r["sizes"]
    lines = [
        "# Experiment 1: single stack, predict and prevent (paper Sec. 4, Tables 1-3, Fig. 4)",
        "",
        f"Scale: {sizes['train_n']:,} training and {sizes['test_n']:,} test drops "
        f"(paper: 40,000 and 40,000); seeds train={r['seeds']['train']}, "
        f"test={r['seeds']['test']}; epsilon={r['epsilon']}; backend `{r['backend']}`; "
        f"wall time of this run {r['wall_s']:.1f} s; simulating its data sets took "
        f"{simulation_seconds(r['datasets']):.0f} s when they were made.",
        "",
        f"Command: `{r['command']}`; the closed loop is `search.evaluate` (`stackfix evaluate "
        "MODEL_OR_TABLE TEST_DATA` gives the same figures).",
        "",
        "## Table 2: failed stacking actions",
        "",
        "| Single stack case | failure % (paper) | failure % (ours) | corrected failures (paper) "
        "| corrected failures (ours) |",
        "|---|---|---|---|---|",
        f"| no model | {pct(PAPER['no_model']['failure_rate'], 0)} | "
        f"{pct(base['failure_rate'])} | 0% | 0% |",
        f"| {MODEL_NAME} | {pct(PAPER[MODEL_NAME]['failure_rate'])} | "
        f"{pct(ev['failure_rate'], 2)} | {pct(PAPER[MODEL_NAME]['failures_prevented'], 0)} | "
        f"{pct(ev['prevented'], 2)} |",
        *(
            [
                f"| {OURS_NAME} (ours only) | - | {pct(vev['failure_rate'], 2)} | - | "
                f"{pct(vev['prevented'], 2)} |"
            ]
            if vev
            else []
        ),
        "",
        f"Ours: {base['failures']:,} of {ev['n']:,} test drops fail without the model; "
        f"{ev['flagged']:,} were predicted to fail and {ev['changed']:,} corrected (re-simulated "
        f"with the `{r['backend']}` backend); {ev['failures']:,} fail with the model "
        f"({ev['missed_failures']:,} failures the model let through, "
        f"{ev['failures_after_correction']:,} corrected drops that still failed, of which "
        f"{ev['new_failures']:,} had succeeded without correction).",
        "",
        "## Table 3: confusion matrix of the success prediction (share of the test set)",
        "",
        "| | predicted correct (paper) | predicted correct (ours) | predicted failure (paper) "
        "| predicted failure (ours) |",
        "|---|---|---|---|---|",
    ]
    for key, name in (
        ("actually_success", "actually correct"),
        ("actually_failure", "actually a failure"),
    ):
        lines.append(
            f"| {name} | {pct(pc[key]['predicted_success'])} | "
            f"{pct(c[key]['predicted_success'])} | {pct(pc[key]['predicted_failure'])}"
            f" | {pct(c[key]['predicted_failure'])} |"
        )
    lines += [
        "",
        f"False alarms (actually successful drops predicted to fail): paper "
        f"{pct(PAPER['false_alarm_rate'])} (11.1/26.2), ours {pct(ev['false_alarm_rate'])}. "
        f"Missed failures (actual failures predicted to succeed): ours "
        f"{pct(ev['missed_failure_rate'], 2)}.",
        "",
        "## Targets",
        "",
    ]
    for name, targets in r["targets"].items():
        for t in targets.values():
            lines.append(
                f"- {name}: {t['description']}: "
                f"{'**met**' if t['met'] else '**not met**'} ({t['value_text']})"
            )
    if r.get("ours"):
        g = r["goal"]
        lines += [
            "",
            "## Beyond the paper: our model",
            "",
            "| | paper | paper's model, ours | goal | our model |",
            "|---|---|---|---|---|",
            f"| E1 failures prevented / false alarms | 97% / 42% | {pct(ev['prevented'], 2)} / "
            f"{pct(ev['false_alarm_rate'])} | >= {pct(GOAL['prevented'], 1)} / <= "
            f"{pct(GOAL['false_alarm_rate'], 0)} | **{pct(vev['prevented'], 2)} / "
            f"{pct(vev['false_alarm_rate'])}** ({'met' if g['met'] else 'not met'}) |",
            "",
            f"{OURS_NAME} on the {vev['n']:,} test drops: failure rate "
            f"{pct(vev['failure_rate'], 2)} ({vev['failures']:,} drops), {vev['flagged']:,} "
            f"flagged and {vev['changed']:,} corrected, {vev['missed_failures']:,} failures "
            f"let through, {vev['new_failures']:,} new failures caused by a correction.",
            "",
            *ours_markdown(r["ours"], "drops"),
        ]
        ex = r.get("example")
        if ex:
            lines += [
                "",
                "**A worked example** (rule fixed before looking: the test drop with the lowest "
                "sample index that fails uncorrected and stands with our correction): sample "
                f"{ex['sample']}, "
                + ", ".join(f"{t} = {v:.4f}" for t, v in ex["values"].items())
                + f"; p = {ex['p_current']:.3f} -> {ex['p_solution']:.3f}; `stackfix explain`: "
                f'"{ex["explanation"]}"',
            ]
            if ex.get("picture"):
                gif = ex["picture"].removesuffix(".png") + ".gif"
                lines += [
                    "",
                    f"![sample {ex['sample']}: the drop and its correction]({ex['picture']})",
                    "",
                    f"Figure: the drop and its correction ([animation]({gif})), rendered with "
                    "`mjxstack.render`, re-simulated in native MuJoCo (outcome above each).",
                ]
    m = r["model"]
    lines += [
        "",
        "## Table 1 and the DAG: the learned model",
        "",
        f"DAG arcs (ours): {', '.join(f'{a} -> {b}' for a, b in m['arcs']) or 'none'}. "
        f"Paper: {', '.join(f'{a} -> {b}' for a, b in PAPER['arcs'])}.",
        "",
        "| variable | paper intervals | our intervals |",
        "|---|---|---|",
    ]
    for t in ("dropOff_1", "xOff_1", "yOff_1"):
        lines.append(f"| {t} | {' '.join(PAPER['intervals'][t])} | {' '.join(m['intervals'][t])} |")
    if r.get("figure"):
        lines += [
            "",
            "## Fig. 4: the model",
            "",
            f"![DAG and P(onTop_1 = 1 | treatments)]({r['figure']})",
            "",
            "Figure: the paper's 1-Stack-Model_u learned from the training drops. Top: its DAG "
            "(only the arcs PC-stable found; the goal highlighted). Below: P(onTop_1 = 1) over "
            "xOff_1 and yOff_1, as the lookup table reads it, one panel per drop interval only "
            "where the drop height is a parent of the goal.",
        ]
    lines += ["", "## Where we differ from the paper, and why", ""]
    lines += [f"- {note}" for note in r["notes"]]
    lines += [
        "",
        "## Provenance",
        "",
        "Package versions: " + ", ".join(f"{k} {v}" for k, v in r["versions"].items()) + ".",
        "",
        "Data sets: "
        + "; ".join(
            f"{k}: `{v['path']}` ({v['rows']:,} rows, {v['simulated_rows']:,} simulated this run)"
            for k, v in r["datasets"].items()
        )
        + ".",
        "",
    ]
    return "\n".join(lines)


def _notes(r: dict[str, Any]) -> list[str]:
    nm = r["evaluations"][MODEL_NAME]["baseline"]["failure_rate"]
    notes = [
        f"Baseline failure rate: ours {pct(nm)} vs the paper's 74%. Our simulator is MuJoCo "
        "(MJX) with cubes released at rest and axis-aligned; with |xOff|, |yOff| <= 0.03 m and "
        "a 0.025 m half-size, the dropped cube's centre is over the lower cube's face for "
        "(0.05/0.06)^2 = 69% of uniform drops, so a physically faithful simulation succeeds "
        "about 69% of the time (31% failures). The paper's Unity/PhysX set-up failed 74% of "
        "drops, i.e. far more than the geometry alone implies; we did not try to reproduce that.",
        "Hence the class balance differs (the paper's test set is 74% failures, ours about "
        "31%), and the confusion-matrix cells are not comparable cell by cell; compare the "
        "conditional rates (false alarms among successes, missed failures among failures).",
        "False alarms follow from the discretization: the quantile breaks of uniform x/y are "
        "+-0.006 and +-0.018 m, while our failure boundary is at +-0.025 m, inside the outer "
        "interval (0.018, 0.03]. That interval's success probability is about 0.6 < epsilon, so "
        "every drop in it is corrected, including the ~half that would have succeeded. With "
        "5 x 5 x 3 intervals and epsilon = 0.8 (both fixed by the paper), this cannot be avoided; "
        "the validated model (interval count chosen on held-out training drops, never on the "
        "test seed) puts a break near the boundary and removes most false alarms.",
        "Only the drops whose action was corrected are re-simulated; the others keep their "
        "parameters and therefore their simulated outcome (a sample's outcome depends only on its "
        "parameters), so the with-model condition covers the same test samples as the baseline.",
    ]
    if r["sizes"]["train_n"] != 40_000 or r["sizes"]["test_n"] != 40_000:
        notes.append(
            f"This run used {r['sizes']['train_n']:,} training and "
            f"{r['sizes']['test_n']:,} test drops, not the paper's 40,000 each."
        )
    if r["backend"] != "mjx":
        notes.append(f"Simulated with the `{r['backend']}` backend (MuJoCo C), not MJX.")
    if ["dropOff_1", "onTop_1"] not in r["model"]["arcs"]:
        notes.append(
            "Our PC-stable found no dropOff_1 -> onTop_1 arc: in our physics the drop "
            "height (<= 0.1 m, released at rest) hardly changes the outcome, unlike the "
            "paper's Fig. 3/4 where larger drops fail more often."
        )
    return notes


def print_table(r: dict[str, Any], console) -> None:
    from rich.table import Table

    ev, vev = r["evaluations"][MODEL_NAME], r["evaluations"].get(OURS_NAME)
    c, pc = ev["confusion"]["fractions"], PAPER["confusion"]
    t = Table(title=f"Experiment 1 (test n = {r['sizes']['test_n']:,})")
    for col in ("figure", "paper", "ours"):
        t.add_column(col, justify="right" if col != "figure" else "left")
    rows = [
        ("failure %, no model", pct(0.74, 0), pct(ev["baseline"]["failure_rate"])),
        (f"failure %, {MODEL_NAME}", pct(0.019), pct(ev["failure_rate"], 2)),
        ("failures prevented", pct(0.97, 0), pct(ev["prevented"], 2)),
        (
            "act. ok / pred. fail",
            pct(pc["actually_success"]["predicted_failure"]),
            pct(c["actually_success"]["predicted_failure"]),
        ),
        (
            "act. fail / pred. ok",
            pct(pc["actually_failure"]["predicted_success"]),
            pct(c["actually_failure"]["predicted_success"]),
        ),
        (
            "false alarms (of successes)",
            pct(PAPER["false_alarm_rate"]),
            pct(ev["false_alarm_rate"]),
        ),
    ]
    if vev:
        rows += [
            (f"failure %, {OURS_NAME}", "-", pct(vev["failure_rate"], 2)),
            ("failures prevented, ours", "-", pct(vev["prevented"], 2)),
            ("false alarms, ours", "-", pct(vev["false_alarm_rate"])),
        ]
    for row in rows:
        t.add_row(*row)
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
    model, model_reused = _learn_model(args, train_dir)
    table, table_reused = _build_table(args, model)
    published = publish_model(model, results / "models" / "e1_paper.json")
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

    evaluations = {MODEL_NAME: search.evaluate(table, test, sim(f"{MODEL_NAME}: corrections"))}
    ours = example = None
    if not args.no_ours:
        ours, o_model, o_table = _ours(args, train_dir, results, sim, console)
        evaluations[OURS_NAME] = search.evaluate(o_table, test, sim(f"{OURS_NAME}: corrections"))
        example = _example(args, o_table, test, evaluations[OURS_NAME].towers, results)
    evaluations = {k: v.to_json() for k, v in evaluations.items()}
    figure, figure_reused = _plot(args, model, results)
    cmd = argv if argv is not None else sys.argv[1:]
    r: dict[str, Any] = {
        "experiment": "e1",
        "command": "python benchmarks/e1_single_stack.py " + shlex.join(cmd),
        "seeds": {"train": args.train_seed, "test": args.test_seed},
        "sizes": {"train_n": args.train_n, "test_n": args.test_n},
        "epsilon": args.epsilon,
        "alpha": args.alpha,
        "backend": args.backend,
        "batch": args.batch,
        "workers": args.workers,
        "evaluations": evaluations,
        "targets": {name: _targets(ev) for name, ev in evaluations.items()},
        "ours": ours,
        "example": example,
        "goal": _goal(evaluations.get(OURS_NAME)),
        "model": _model_record(model),
        "table": {
            "path": str(out / "table.json"),
            "epsilon": table.epsilon,
            "n_states": table.n_states,
        },
        "figure": figure,
        "published_model": published,
        "reused": {"model": model_reused, "table": table_reused, "figure": figure_reused},
        "datasets": datasets,
        "resimulations": resims,
        "paper": PAPER,
        "versions": versions(),
        "wall_s": time.perf_counter() - t0,
    }
    r["notes"] = _notes(r)
    write_results(results, "e1", r, render_markdown(r))
    print_table(r, Console())
    return r


def main(argv: list[str] | None = None) -> dict[str, Any]:
    return run(parse_args(argv), argv)


if __name__ == "__main__":
    main()
