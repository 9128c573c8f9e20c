"""Experiment 1 (paper Sec. 4, Tables 1-3, Fig. 4): predict and prevent single-stack failures.

The recipe:

1. simulate the training drops (uniform E1 offsets, seed A) and learn ``1-Stack-Model_u``
   (the paper's 5 x 5 x 3 quantile intervals, PC-stable, BDeu CPTs) and its lookup table;
2. simulate the test drops (seed B): the *no model* baseline;
3. ``search.evaluate``: predict every test drop, correct those predicted to fail, re-simulate
   the corrections (MJX), score;
4. beyond the paper, ``1-Stack-Model_u (validated intervals)``: the x/y interval count chosen
   on held-out *training* drops, then learned on all of them and evaluated the same way;
5. write ``RESULTS/e1.json``, ``RESULTS/e1.md`` (our figures beside the paper's) and the
   figure ``RESULTS/e1_model.png``.

Every step resumes: data sets and re-simulations resume or skip themselves; models, tables and
the figure are rebuilt only when their inputs changed.

    python benchmarks/e1_single_stack.py                       # the paper's scale (40k/40k)
    python benchmarks/e1_single_stack.py --train-n 4000 --test-n 4000 --out-dir data/e1-small
"""

from __future__ import annotations

import argparse
import json
import shlex
import sys
import time
from pathlib import Path
from typing import Any

if __package__ in (None, ""):  # run as a script: make the repository root importable
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks.experiment_common import (  # noqa: E402
    cached,
    dataset,
    dataset_identity,
    pct,
    simulation_seconds,
    simulator,
    versions,
    write_results,
)

MODEL_NAME = "1-Stack-Model_u"
VALIDATED_NAME = "1-Stack-Model_u (validated intervals)"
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
MAX_MISSED = 0.01  # validated model: at most 1% of held-out training failures let through


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--train-n", type=int, default=40_000)
    ap.add_argument("--test-n", type=int, default=40_000)
    ap.add_argument("--train-seed", type=int, default=1)
    ap.add_argument("--test-seed", type=int, default=2)
    ap.add_argument("--epsilon", type=float, default=0.8)
    ap.add_argument("--alpha", type=float, default=0.05, help="PC-stable significance level")
    ap.add_argument("--out-dir", type=Path, default=Path("data/e1"))
    ap.add_argument("--results", type=Path, default=Path("benchmarks/results"))
    ap.add_argument("--backend", choices=("mjx", "native"), default="mjx")
    ap.add_argument("--batch", type=int, default=256)
    ap.add_argument("--workers", type=int, default=0, help="0: one per core (MJX)")
    ap.add_argument("--no-figure", action="store_true", help="skip the PNG (matplotlib)")
    ap.add_argument(
        "--candidates",
        default="5,6,8,10,12",
        help="x/y interval counts tried for the validated model (training data only)",
    )
    args = ap.parse_args(argv)
    if args.train_seed == args.test_seed:
        ap.error("--train-seed and --test-seed must differ (the paper tests on another seed)")
    for name in ("train_n", "test_n"):
        if getattr(args, name) < 2:
            ap.error(f"--{name.replace('_', '-')} must be >= 2")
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

        return search.learn(read_dataset(train_dir), "e1", intervals=intervals, alpha=args.alpha)[0]

    inputs = {
        "step": "learn",
        "train": dataset_identity(train_dir),
        "experiment": "e1",
        "intervals": intervals,
        "alpha": args.alpha,
    }
    return cached(args.out_dir / name, inputs, build, lambda m, p: m.save(p), search.load_model)


def _build_table(args, model, name: str = "table.json"):
    import search

    inputs = {"step": "table", "model": model.fingerprint, "epsilon": args.epsilon}
    return cached(
        args.out_dir / name,
        inputs,
        lambda: search.build_table(model, epsilon=args.epsilon),
        lambda t, p: t.save(p),
        search.LookupTable.load,
    )


def _select_intervals(args, train_dir: Path) -> dict[str, Any]:
    """Choose the x/y interval count on the *training* data only.

    Every fifth training sample (by index) is held out; for each candidate count a model is
    learned on the rest and its success prediction (p > epsilon) scored on the held-out drops:
    the share of failures it lets through (missed) and the share of successes it would correct
    (false alarms). The rule follows the experiment's aims: the fewest false alarms among the
    counts that miss at most ``MAX_MISSED`` of the held-out failures (else the fewest missed).
    The test set is never looked at.
    """
    import numpy as np

    import search
    from search.batch import table_answers

    candidates = sorted({int(k) for k in str(args.candidates).split(",") if k.strip()})

    def build():
        from mjxstack import read_dataset

        frame = read_dataset(train_dir).sort_values("sample").reset_index(drop=True)
        held = (frame["sample"].to_numpy() % 5) == 0
        ok = (frame.loc[held, GOAL] == 1).fillna(False).to_numpy(dtype=bool)
        missed, false_alarms = {}, {}
        for k in candidates:
            intervals = {"xOff_1": k, "yOff_1": k, "dropOff_1": 3}
            model, _ = search.learn(frame[~held], "e1", intervals=intervals, alpha=args.alpha)
            table = search.build_table(model, epsilon=args.epsilon)
            ans = table_answers(
                table, {t: frame.loc[held, t].to_numpy(dtype=np.float64) for t in TREATMENTS}
            )
            pred_ok = ~ans.needs
            missed[str(k)] = float(np.mean(pred_ok[~ok])) if (~ok).any() else 0.0
            false_alarms[str(k)] = float(np.mean(~pred_ok[ok])) if ok.any() else 0.0
        safe = [k for k in candidates if missed[str(k)] <= MAX_MISSED]
        best = (
            min(safe, key=lambda k: (false_alarms[str(k)], k))
            if safe
            else min(candidates, key=lambda k: (missed[str(k)], k))
        )
        return {
            "candidates": candidates,
            "missed_failures": missed,
            "false_alarms": false_alarms,
            "max_missed": MAX_MISSED,
            "chosen": best,
            "held_out": int(held.sum()),
        }

    inputs = {
        "step": "select",
        "rule": f"fewest false alarms, missed <= {MAX_MISSED}",
        "train": dataset_identity(train_dir),
        "candidates": candidates,
        "epsilon": args.epsilon,
        "alpha": args.alpha,
    }
    from stackfix.files import atomic_write_text

    result, _ = cached(
        args.out_dir / "intervals.json",
        inputs,
        build,
        lambda r, p: atomic_write_text(p, json.dumps(r, indent=2) + "\n"),
        lambda p: json.loads(Path(p).read_text()),
    )
    return result


def _plot(args, model, results: Path) -> tuple[str | None, bool]:
    if args.no_figure:
        return None, False
    from search.plots import plot_model

    png = results / "e1_model.png"
    _, reused = cached(
        png,
        {"step": "figure", "model": model.fingerprint},
        lambda: model,
        lambda m, p: plot_model(m, p),
        lambda p: None,
    )
    return png.name, reused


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


def render_markdown(r: dict[str, Any]) -> str:
    ev, vev = r["evaluations"][MODEL_NAME], r["evaluations"][VALIDATED_NAME]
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
        f"| {VALIDATED_NAME} (ours only) | - | {pct(vev['failure_rate'], 2)} | - | "
        f"{pct(vev['prevented'], 2)} |",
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
    sel = r["validated"]["selection"]
    scores = ", ".join(
        f"{k}: {pct(sel['missed_failures'][k], 1)} missed / "
        f"{pct(sel['false_alarms'][k], 1)} false alarms"
        for k in sel["missed_failures"]
    )
    lines += [
        "",
        "## Beyond the paper: the interval count chosen on training data",
        "",
        f"The paper fixes 5 x/y intervals. We also choose the count among {sel['candidates']} "
        f"on the training set alone: every fifth training drop ({sel['held_out']:,}) is held "
        "out, a model is learned on the rest for each count and its prediction scored on the "
        f"held-out drops ({scores}); the rule is the fewest false alarms among the counts that "
        f"let at most {pct(sel['max_missed'], 0)} of the held-out failures through. Chosen: "
        f"**{sel['chosen']}** x/y intervals (dropOff 3), then learned on the whole training set "
        "and evaluated on the same test drops, with every correction re-simulated.",
        "",
        f"{VALIDATED_NAME}: failure rate {pct(vev['failure_rate'], 2)}, failures prevented "
        f"{pct(vev['prevented'], 2)}, {vev['changed']:,} drops corrected, false alarms "
        f"{pct(vev['false_alarm_rate'])} of successes (paper {pct(PAPER['false_alarm_rate'])}),"
        f" missed failures {pct(vev['missed_failure_rate'], 2)} of failures.",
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
            "## Fig. 4: success CPT",
            "",
            f"![DAG and P(onTop_1 = 1 | xOff_1, yOff_1, dropOff_1)]({r['figure']})",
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

    ev, vev = r["evaluations"][MODEL_NAME], r["evaluations"][VALIDATED_NAME]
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
        (
            f"failure %, validated ({r['validated']['selection']['chosen']} x/y intervals)",
            "-",
            pct(vev["failure_rate"], 2),
        ),
        ("failures prevented, validated", "-", pct(vev["prevented"], 2)),
        ("false alarms, validated", "-", pct(vev["false_alarm_rate"])),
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
    selection = _select_intervals(args, train_dir)
    k = selection["chosen"]
    v_model, v_model_reused = _learn_model(
        args, train_dir, {"xOff_1": k, "yOff_1": k, "dropOff_1": 3}, "model-validated.json"
    )
    v_table, v_table_reused = _build_table(args, v_model, "table-validated.json")

    test = read_dataset(test_dir)
    resims: list[dict[str, Any]] = []
    evaluations = {}
    for name, t in ((MODEL_NAME, table), (VALIDATED_NAME, v_table)):
        simulate = simulator(
            test_dir,
            out / "resim",
            backend=args.backend,
            batch=args.batch,
            workers=args.workers,
            label=f"{name}: corrections",
            console=console,
            records=resims,
        )
        evaluations[name] = search.evaluate(t, test, simulate).to_json()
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
        "validated": {
            "selection": selection,
            "model": _model_record(v_model, VALIDATED_NAME),
            "reused": {"model": v_model_reused, "table": v_table_reused},
        },
        "model": _model_record(model),
        "table": {
            "path": str(out / "table.json"),
            "epsilon": table.epsilon,
            "n_states": table.n_states,
        },
        "figure": figure,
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
