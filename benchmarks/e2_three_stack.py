"""Experiment 2 (paper Sec. 4, Tables 4-6, Fig. 5): predict and prevent three-cube tower failures.

1. simulate the training towers (E2 Gaussian offsets, seed A) and learn ``3-Stack-Model_g``
   (all nine offsets and three outcomes; goal ``onTop_3``) and ``1-Stack-Model_g`` (the first
   stacking action of the first ``--one-stack-n`` towers; 5 x 5 x 3 intervals, goal ``onTop_1``);
2. simulate the test towers (seed B): the *no correction* baseline;
3. correct the test plans three ways and re-simulate the towers whose plan changed:
   (b) ``1-Stack-Model_g`` on each cube on its own (no history: cube k's offsets are looked up
   as if they were cube 1's); (c) ``3-Stack-Model_g`` on the whole nine-variable plan with its
   lookup table; (d) *online*, not in the paper: before cube k is dropped, the 3-stack model
   corrects cube k given the cubes already placed (their variables fixed) and their outcomes
   (evidence ``onTop_j = 1`` for j < k); the towers are re-simulated after each stage;
4. report failure rates, failures prevented, failures by stage, the confusion matrix of the
   3-stack model, the DAGs and the paper's two worked examples (through ``stackfix correct``),
   beside the paper's numbers (``RESULTS/e2.json``, ``RESULTS/e2.md``, PNGs).

Towers whose plan did not change keep their baseline outcome (the simulation is a
deterministic function of a tower's parameters), so every condition covers the same towers.
Every step resumes: data sets resume/skip themselves; models, tables and figures are rebuilt
only when their inputs changed.

    PYTHONPATH=. python benchmarks/e2_three_stack.py                      # 100k train, 40k test
    PYTHONPATH=. python benchmarks/e2_three_stack.py --train-n 800000     # the paper's size
    PYTHONPATH=. python benchmarks/e2_three_stack.py --backend native --train-n 3000 \\
        --one-stack-n 1500 --test-n 400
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
    cached,
    confusion,
    dataset_identity,
    pct,
    rate,
    record_dataset,
    run_dataset,
    simulation_seconds,
    versions,
    write_results,
    write_text_if_changed,
)
from search.batch import table_answers, table_array  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
MODEL3 = "3-Stack-Model_g"
MODEL1 = "1-Stack-Model_g"
ONLINE = "3-Stack-Model_g online"
CONDITIONS = ("no_correction", MODEL1, MODEL3, ONLINE)
N_CUBES = 3
KINDS = ("xOff", "yOff", "dropOff")
TREATMENTS = tuple(f"{k}_{i}" for i in range(1, N_CUBES + 1) for k in KINDS)
GOAL = "onTop_3"


def cube_vars(k: int) -> tuple[str, ...]:
    return tuple(f"{kind}_{k}" for kind in KINDS)


# The paper's figures (Tables 4-6), fractions. Stage shares are of the failures.
PAPER = {
    "no_correction": {"failure_rate": 0.81, "failures_prevented": 0.0,
                      "share_by_stage": [0.21, 0.42, 0.36]},
    MODEL1: {"failure_rate": 0.18, "failures_prevented": 0.78,
             "share_by_stage": [0.04, 0.12, 0.83]},
    MODEL3: {"failure_rate": 0.20, "failures_prevented": 0.75,
             "share_by_stage": [0.115, 0.055, 0.83]},
    ONLINE: None,
    "confusion": {
        "actually_success": {"predicted_success": 0.018, "predicted_failure": 0.173},
        "actually_failure": {"predicted_success": 0.003, "predicted_failure": 0.806},
    },
    "false_alarm_rate": 0.173 / 0.191,
    "intervals": {
        "dropOff": ["[0.005,0.019]", "(0.019,0.036]", "(0.036,0.1]"],
        "x/yOff_1,2": ["[-0.03,-0.014]", "(-0.014,-0.004]", "(-0.004,0.004]", "(0.004,0.014]",
                       "(0.014,0.03]"],
        "x/yOff_3": ["[-0.03,-0.007]", "(-0.007,0.007]", "(0.007,0.03]"],
    },
    "examples": {
        "example_1": {"p_current": 0.36, "p_solution": 0.97,
                      "changed": {"xOff_1": "x5 -> x4", "yOff_1": "y3 -> y4 (as printed)"},
                      "explanation": "The first cube was stacked too far to the right."},
        "example_2": {"p_current": 0.40, "p_solution": 0.88, "changed": {"xOff_1": "x4 -> x3"},
                      "explanation": "The first cube was stacked too far to the right."},
    },
}
EXAMPLES = {
    "example_1": {"xOff_1": 0.02, "yOff_1": 0.0, "dropOff_1": 0.01,
                  "xOff_2": 0.01, "yOff_2": 0.0, "dropOff_2": 0.01,
                  "xOff_3": 0.0, "yOff_3": 0.0, "dropOff_3": 0.01},
    "example_2": {f"{k}_{i}": v for i in (1, 2, 3)
                  for k, v in (("xOff", 0.01), ("yOff", -0.01), ("dropOff", 0.01))},
}
TARGET_PREVENTED = 0.90


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--train-n", type=int, default=100_000,
                    help="training towers (the paper: 800,000)")
    ap.add_argument("--test-n", type=int, default=40_000)
    ap.add_argument("--one-stack-n", type=int, default=40_000,
                    help="first training towers whose first stack trains 1-Stack-Model_g")
    ap.add_argument("--train-seed", type=int, default=3)
    ap.add_argument("--test-seed", type=int, default=4)
    ap.add_argument("--epsilon", type=float, default=0.8)
    ap.add_argument("--alpha", type=float, default=0.05, help="PC-stable significance level")
    ap.add_argument("--out-dir", type=Path, default=Path("data/e2"))
    ap.add_argument("--results", type=Path, default=Path("benchmarks/results"))
    ap.add_argument("--backend", choices=("mjx", "native"), default="mjx")
    ap.add_argument("--batch", type=int, default=256)
    ap.add_argument("--workers", type=int, default=0, help="0: one per core (MJX)")
    ap.add_argument("--no-figure", action="store_true", help="skip the PNGs (matplotlib)")
    args = ap.parse_args(argv)
    if args.train_seed == args.test_seed:
        ap.error("--train-seed and --test-seed must differ (the paper tests on another seed)")
    for name in ("train_n", "test_n", "one_stack_n"):
        if getattr(args, name) < 2:
            ap.error(f"--{name.replace('_', '-')} must be >= 2")
    if args.one_stack_n > args.train_n:
        ap.error("--one-stack-n cannot exceed --train-n (it is a subset of the training towers)")
    return args


# ----------------------------------------------------------------------------- steps
def _job(args, out: Path, **kw):
    from mjxstack.run import Job

    return Job(out=str(out), experiment="e2", backend=args.backend, batch=args.batch,
               workers=args.workers, **kw)


def _learn(args, train_dir: Path, name: str):
    """``3-Stack-Model_g`` from every training tower, or ``1-Stack-Model_g`` from the first
    stacking action of the first ``--one-stack-n`` towers (E2's cube-1 intervals: 5 x 5 x 3)."""
    import search

    three = name == MODEL3
    experiment = "e2" if three else "e1"

    def build():
        from mjxstack import read_dataset

        frame = read_dataset(train_dir)
        if not three:
            frame = frame.sort_values("sample").head(args.one_stack_n)
            frame = frame[[*cube_vars(1), "onTop_1"]].reset_index(drop=True)
        model, _report = search.learn(frame, experiment, alpha=args.alpha)
        return model

    inputs = {"step": "learn", "model": name, "train": dataset_identity(train_dir),
              "experiment": experiment, "intervals": search.default_intervals(experiment),
              "alpha": args.alpha, "rows": None if three else args.one_stack_n}
    path = args.out_dir / ("model_3stack.json" if three else "model_1stack.json")
    model, reused = cached(path, inputs, build, lambda m, p: m.save(p), search.load_model)
    return model, reused, path


def _table(args, model, filename: str, fixed=(), evidence=None):
    import search

    inputs = {"step": "table", "model": model.fingerprint, "epsilon": args.epsilon,
              "fixed": list(fixed), "evidence": dict(evidence or {})}
    path = args.out_dir / filename
    table, reused = cached(path, inputs,
                           lambda: search.build_table(model, epsilon=args.epsilon, fixed=fixed,
                                                      evidence=evidence),
                           lambda t, p: t.save(p), search.LookupTable.load)
    return table, reused, path


def _table_stats(table) -> dict[str, Any]:
    """Largest p over the states and the share of states above epsilon (no correction)."""
    import numpy as np

    p = table_array(table, "p", np.float64)
    return {"n_states": table.n_states, "p_max": float(np.nanmax(p)),
            "share_above_epsilon": float(np.mean(p > table.epsilon))}


def _plan_of(frame) -> dict[str, Any]:
    import numpy as np

    return {t: frame[t].to_numpy(dtype=np.float64).copy() for t in TREATMENTS}


def _on_top(frame):
    """(n, 3) bool: onTop_1..3 with <NA> (non-finite simulation) counted as a failure."""
    import numpy as np

    return np.stack([(frame[f"onTop_{i}"] == 1).fillna(False).to_numpy(dtype=bool)
                     for i in range(1, N_CUBES + 1)], axis=1)


class Resimulator:
    """Re-simulates chosen towers of the test set under a new plan (a params CSV with
    ``sample``) and records every re-simulated data set."""

    def __init__(self, args, test_dir: Path, samples, datasets, console) -> None:
        self.args, self.test_dir, self.samples = args, test_dir, samples
        self.datasets, self.console = datasets, console

    def __call__(self, name: str, rows, plan: dict[str, Any]):
        """Outcomes (len(rows), 3) of the towers at ``rows`` (indices) under ``plan``."""
        import numpy as np
        import pandas as pd

        from mjxstack import read_dataset

        if len(rows) == 0:
            return np.zeros((0, N_CUBES), dtype=bool)
        out = self.args.out_dir
        csv = out / f"{name}-{self.test_dir.name}.csv"
        frame = pd.DataFrame({t: plan[t][rows] for t in TREATMENTS})
        frame["sample"] = self.samples[rows]
        write_text_if_changed(csv, frame.to_csv(index=False, float_format="%.17g"))
        target = out / f"{name}-{self.test_dir.name}"
        summary = run_dataset(_job(self.args, target, params_file=str(csv), force=True),
                              f"{name} rollouts", self.console)
        record_dataset(self.datasets, name, target, summary)
        resim = read_dataset(target)
        ontop = _on_top(resim)
        pos = {int(s): i for i, s in enumerate(resim["sample"].to_numpy())}
        return ontop[[pos[int(s)] for s in self.samples[rows]]]


def _fail_stage(ontop):
    """First failed stage per tower (1..3), 0 for a standing tower."""
    import numpy as np

    ok = ontop.all(axis=1)
    first = np.argmin(ontop, axis=1) + 1
    return np.where(ok, 0, first)


def _condition(ontop, base_fail: int, **extra) -> dict[str, Any]:
    import numpy as np

    n = len(ontop)
    stage = _fail_stage(ontop)
    failures = int((stage > 0).sum())
    by_stage = [int((stage == i).sum()) for i in range(1, N_CUBES + 1)]
    return {"n": n, "failures": failures, "failure_rate": rate(failures, n),
            "failures_prevented": rate(base_fail - failures, base_fail),
            "failures_by_stage": by_stage,
            "share_by_stage": [rate(c, failures) for c in by_stage],
            "success_by_stage": [int(v) for v in np.asarray(ontop).sum(axis=0)],
            **extra}


def _one_stack(table1, plan):
    """Condition (b): each cube corrected on its own as if it were cube 1 (no history)."""
    new = {t: v.copy() for t, v in plan.items()}
    predicted_ok = None
    per_cube = []
    for k in range(1, N_CUBES + 1):
        ans = table_answers(table1, {f"{kind}_1": plan[f"{kind}_{k}"] for kind in KINDS})
        for kind in KINDS:
            new[f"{kind}_{k}"] = ans.corrected[f"{kind}_1"]
        ok = ~ans.needs
        predicted_ok = ok if predicted_ok is None else predicted_ok & ok
        per_cube.append({"cube": k, "predicted_failure": int(ans.needs.sum()),
                         "changed": int(ans.any_changed.sum())})
    return new, predicted_ok, per_cube


def _changed_rows(plan, new):
    import numpy as np

    mask = np.zeros(len(plan[TREATMENTS[0]]), dtype=bool)
    for t in TREATMENTS:
        mask |= plan[t] != new[t]
    return mask


def _online(args, model3, table3, plan, base_ontop, resim, tables_used):
    """Condition (d): correct cube k just before its drop, given cubes < k and their outcomes."""
    import numpy as np

    cur = {t: v.copy() for t, v in plan.items()}
    ontop = base_ontop.copy()
    stages = []
    for k in range(1, N_CUBES + 1):
        fixed = [v for j in range(1, k) for v in cube_vars(j)]
        evidence = {f"onTop_{j}": "1" for j in range(1, k)}
        if k == 1:
            table = table3
        else:
            table, reused, path = _table(args, model3, f"table_3stack_online_k{k}.json",
                                         fixed, evidence)
            tables_used[f"online_k{k}"] = {"path": str(path), "fixed": fixed,
                                           "evidence": evidence, "reused": reused}
        standing = ontop[:, k - 2] if k > 1 else np.ones(len(ontop), dtype=bool)
        ans = table_answers(table, cur)
        changed = np.zeros(len(ontop), dtype=bool)
        for t in cube_vars(k):
            new = np.where(standing, ans.corrected[t], cur[t])
            changed |= new != cur[t]
            cur[t] = new
        rows = np.flatnonzero(changed)
        if len(rows):
            ontop[rows] = resim(f"online-k{k}", rows, cur)
        stages.append({"cube": k, "standing_before": int(standing.sum()),
                       "predicted_failure": int((standing & ans.needs).sum()),
                       "changed": int(len(rows)),
                       "unreached": int((standing & ~ans.reached).sum())})
    return cur, ontop, stages


def _cli(args: list[str]) -> dict[str, Any]:
    """Run ``stackfix`` (``python -m search.cli``) and parse its ``--json`` answer."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), *filter(None, [env.get("PYTHONPATH")])])
    cmd = [sys.executable, "-m", "search.cli", *args]
    done = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=ROOT, check=False)
    if done.returncode != 0:
        msg = f"stackfix {' '.join(args)} failed ({done.returncode}): {done.stderr.strip()}"
        raise RuntimeError(msg)
    return json.loads(done.stdout)


def _examples(args, paths, datasets, console) -> dict[str, Any]:
    """The paper's Table 6 through ``stackfix correct --json``; originals and corrections
    re-simulated; the 1-stack model's view of each cube alone."""
    import pandas as pd

    from mjxstack import read_dataset

    out: dict[str, Any] = {}
    rows = []
    for name, values in EXAMPLES.items():
        pairs = [f"{t}={values[t]!r}" for t in TREATMENTS]
        argv3 = ["correct", str(paths["model3"]), *pairs, "--table", str(paths["table3"]),
                 "--json"]
        c3 = _cli(argv3)
        per_cube = []
        for k in range(1, N_CUBES + 1):
            argv1 = ["correct", str(paths["model1"]),
                     *[f"{kind}_1={values[f'{kind}_{k}']!r}" for kind in KINDS],
                     "--table", str(paths["table1"]), "--json"]
            c1 = _cli(argv1)
            per_cube.append({"cube": k, "p_current": c1["p_current"],
                             "needs_correction": c1["needs_correction"],
                             "input_intervals": c1["input_intervals"],
                             "corrected": c1["corrected"]})
        out[name] = {"command": "stackfix " + shlex.join(argv3), "stackfix": c3,
                     "one_stack_per_cube": per_cube,
                     "history_effect": bool(c3["needs_correction"]
                                            and not any(c["needs_correction"] for c in per_cube))}
        rows.append({"sample": len(rows), **values})
        rows.append({"sample": len(rows), **c3["corrected"]})
    csv = args.out_dir / "examples.csv"
    frame = pd.DataFrame(rows)[[*TREATMENTS, "sample"]]
    write_text_if_changed(csv, frame.to_csv(index=False, float_format="%.17g"))
    target = args.out_dir / f"examples-{args.backend}"
    summary = run_dataset(_job(args, target, params_file=str(csv), force=True),
                          "example rollouts", console)
    record_dataset(datasets, "examples", target, summary)
    sim = read_dataset(target).set_index("sample")
    for i, name in enumerate(EXAMPLES):
        for j, which in enumerate(("original", "corrected")):
            r = sim.loc[2 * i + j]
            out[name][f"simulated_{which}"] = {
                f"onTop_{k}": None if pd.isna(r[f"onTop_{k}"]) else int(r[f"onTop_{k}"])
                for k in range(1, N_CUBES + 1)}
    return out


def _plots(args, models: dict[str, Any], results: Path) -> tuple[dict[str, str], bool]:
    if args.no_figure:
        return {}, False
    from search.plots import plot_model

    names, all_reused = {}, True
    for name, filename in ((MODEL1, "e2_1stack_model.png"), (MODEL3, "e2_3stack_model.png")):
        png = results / filename
        _, reused = cached(png, {"step": "figure", "model": models[name].fingerprint},
                           lambda m=models[name]: m, lambda m, p: plot_model(m, p),
                           lambda p: None)
        names[name] = png.name
        all_reused &= reused
    return names, all_reused


# ----------------------------------------------------------------------------- report
def _model_record(model, name: str) -> dict[str, Any]:
    net = model.network
    arcs = sorted([p, n] for n in net.nodes for p in net.parents(n))
    return {
        "name": name, "fingerprint": model.fingerprint, "arcs": arcs,
        "goal": str(model.goal),
        "intervals": {t: list(model.discretizer.labels(t)) for t in model.treatments},
        "edges": {t: [float(v) for v in model.discretizer.edges(t)] for t in model.treatments},
        "meta": dict(model.meta),
    }


def _notes(r: dict[str, Any]) -> list[str]:
    c = r["conditions"]
    notes = [
        f"Baseline failure rate: ours {pct(c['no_correction']['failure_rate'])} vs the paper's "
        "81%. Our towers are simulated in MuJoCo with cubes released at rest and axis-aligned "
        "(DESIGN.md); the paper's Unity/PhysX set-up is not reproduced exactly.",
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
    ]
    t = r["targets"]["failures_prevented"]
    if not t["met"]:
        notes.append(
            f"Target missed: {MODEL3} prevents {pct(t['value'])} of failures, below "
            f"{pct(TARGET_PREVENTED, 0)}. What limits it: (1) the intervals are coarse "
            "(5 x 5 x 3 for cubes 1-2, 3 x 3 x 3 for cube 3): a corrected offset moves to the "
            "middle of an interval whose success probability is an average over the interval, "
            "and the tower's stability depends on the *sum* of offsets, which the coarse "
            "intervals of each offset represent poorly; (2) with fewer training towers than the "
            "paper's 800,000, PC-stable finds fewer parents of onTop_2/onTop_3 (the cumulative "
            "effect needs the offsets of all lower cubes as parents), so the model cannot see "
            "the history; (3) the tie-break among equally close solutions and epsilon fix how "
            "far a correction goes. Closing it: more training towers (the paper's size), finer "
            "intervals for x/y (needs more data), tie-break 'best' (highest p among the "
            "closest), the online variant, or a higher epsilon, chosen on a validation seed, "
            "never on the test seed.")
    t3 = r["tables"]["3stack"]
    if t3["p_max"] <= r["epsilon"]:
        notes.append(
            f"No state of {MODEL3} beats epsilon = {r['epsilon']} (largest p = "
            f"{t3['p_max']:.3f}): every tower is predicted to fail and corrected to the best "
            "reachable state. With this few training towers the network has too few parents "
            "of onTop_2/onTop_3 to tell good towers from bad ones; this is a data-size effect.")
    fa = r["targets"]["false_alarms"]
    if not fa["met"]:
        share = r["tables"].get("3stack", {}).get("share_above_epsilon")
        above = f" only {pct(share, 1)} of the treatment states have p > epsilon, so" \
            if share is not None else ""
        notes.append(
            f"More false alarms than the paper: {pct(fa['value'])} of the successful towers are "
            f"predicted to fail (paper {pct(PAPER['false_alarm_rate'])}). A tower stands only "
            f"when all three cubes are well placed, and with epsilon = {r['epsilon']} and the "
            f"paper's intervals{above} almost every plan is corrected, including most that "
            "would have stood. What would close it, without touching the test seed: finer x/y "
            "intervals chosen on held-out training towers, as E1's validated model (there it cut "
            "false alarms from 46% to 5% with 99.99% of failures still prevented), which needs "
            "more training towers for the larger CPTs (the paper's 800,000), or an epsilon "
            "chosen on held-out training towers.")
    for name in EXAMPLES:
        ex = r["examples"].get(name) if r.get("examples") else None
        if ex:
            s = ex["stackfix"]
            notes.append(
                f"{name}: our 3-stack model gives p = {s['p_current']:.3f} "
                f"(paper {PAPER['examples'][name]['p_current']}); "
                + ("a correction is proposed: " + s["explanation"] if s["needs_correction"]
                   else "no correction is needed according to our model")
                + f"; history effect (3-stack says fail, 1-stack says every cube is fine): "
                f"{'yes' if ex['history_effect'] else 'no'}.")
    if r["sizes"]["train_n"] != 800_000:
        notes.append(f"This run used {r['sizes']['train_n']:,} training towers, not the "
                     "paper's 800,000.")
    if r["sizes"]["test_n"] != 40_000 or r["sizes"]["one_stack_n"] != 40_000:
        notes.append(f"Test towers: {r['sizes']['test_n']:,}; 1-stack training rows: "
                     f"{r['sizes']['one_stack_n']:,} (paper: 40,000 each).")
    if r["backend"] != "mjx":
        notes.append(f"Simulated with the `{r['backend']}` backend (MuJoCo C), not MJX.")
    return notes


def _stage_cells(shares) -> str:
    return " | ".join(pct(s) for s in shares)


def render_markdown(r: dict[str, Any]) -> str:
    sizes, c = r["sizes"], r["conditions"]
    lines = [
        "# Experiment 2: three-cube tower, predict and prevent (paper Sec. 4, Tables 4-6, Fig. 5)",
        "",
        f"Scale: {sizes['train_n']:,} training towers (paper 800,000), 1-stack model from the "
        f"first {sizes['one_stack_n']:,} (paper 40,000), {sizes['test_n']:,} test towers "
        f"(paper 40,000); seeds train={r['seeds']['train']}, test={r['seeds']['test']}; "
        f"epsilon={r['epsilon']}; backend `{r['backend']}`; wall time of this run {r['wall_s']:.1f} s; "
        f"simulating its data sets took {simulation_seconds(r['datasets']):.0f} s when they "
        "were made.",
        "",
        f"Command: `{r['command']}`",
        "",
        "## Table 4: failed towers and failures by stage",
        "",
        "Stage columns are the shares of the failures that happened at stage 1 / 2 / 3.",
        "",
        "| case | failure % (paper) | failure % (ours) | prevented (paper) | prevented (ours) "
        "| by stage (paper) | by stage (ours) |",
        "|---|---|---|---|---|---|---|",
    ]
    for name in CONDITIONS:
        paper, ours = PAPER[name], c[name]
        pf = pct(paper["failure_rate"], 0) if paper else "-"
        pp = pct(paper["failures_prevented"], 0) if paper else "-"
        ps = " / ".join(pct(s) for s in paper["share_by_stage"]) if paper else "-"
        lines.append(f"| {name} | {pf} | {pct(ours['failure_rate'])} | {pp} | "
                     f"{pct(ours['failures_prevented'])} | {ps} | "
                     f"{' / '.join(pct(s) for s in ours['share_by_stage'])} |")
    lines += ["", "Towers re-simulated (plan changed): " + "; ".join(
        f"{name}: {c[name]['changed']:,}" for name in CONDITIONS[1:]) + "; new failures "
        "(baseline success, failure after correction): " + "; ".join(
        f"{name}: {c[name]['new_failures']:,}" for name in CONDITIONS[1:]) + ".", ""]
    online = c[ONLINE]["stages"]
    lines += ["Online variant per stage: " + "; ".join(
        f"cube {s['cube']}: {s['standing_before']:,} standing, {s['predicted_failure']:,} "
        f"predicted to fail, {s['changed']:,} corrected" for s in online) + ".", ""]
    cf, pc = r["confusion"]["fractions"], PAPER["confusion"]
    cc = r["confusion"]["counts"]
    lines += [
        f"## Table 5: confusion matrix of {MODEL3} on the no-correction test towers",
        "",
        "| | predicted correct (paper) | predicted correct (ours) | predicted failure (paper) "
        "| predicted failure (ours) |",
        "|---|---|---|---|---|",
    ]
    for row, label in (("actually_success", "actually correct"),
                       ("actually_failure", "actually a failure")):
        lines.append(f"| {label} | {pct(pc[row]['predicted_success'])} | "
                     f"{pct(cf[row]['predicted_success'])} ({cc[row]['predicted_success']:,}) | "
                     f"{pct(pc[row]['predicted_failure'])} | {pct(cf[row]['predicted_failure'])}"
                     f" ({cc[row]['predicted_failure']:,}) |")
    lines += [
        "",
        f"False alarms (successful towers predicted to fail): paper "
        f"{pct(PAPER['false_alarm_rate'])}, ours {pct(r['confusion']['false_alarm_rate'])}; "
        f"missed failures (failures predicted to succeed): ours "
        f"{pct(r['confusion']['missed_failure_rate'])}. For comparison, {MODEL1} applied to "
        f"each cube (a tower predicted fine iff every cube is): false alarms "
        f"{pct(r['confusion_1stack']['false_alarm_rate'])}, missed failures "
        f"{pct(r['confusion_1stack']['missed_failure_rate'])}.",
        "",
        "## Targets",
        "",
    ]
    for t in r["targets"].values():
        lines.append(f"- {t['description']}: {'met' if t['met'] else '**not met**'} "
                     f"({t['value_text']}).")
    lines += ["", "## Fig. 5: the DAGs", ""]
    for name in (MODEL1, MODEL3):
        m = r["models"][name]
        lines.append(f"{name}: arcs " + ", ".join(f"{a} -> {b}" for a, b in m["arcs"]) + ".")
        lines.append("")
        if r["figures"].get(name):
            lines += [f"![{name}]({r['figures'][name]})", ""]
    lines += ["| variable | paper intervals | our intervals |", "|---|---|---|"]
    m3 = r["models"][MODEL3]["intervals"]
    for t in TREATMENTS:
        key = "dropOff" if t.startswith("dropOff") else ("x/yOff_3" if t.endswith("3")
                                                           else "x/yOff_1,2")
        lines.append(f"| {t} | {' '.join(PAPER['intervals'][key])} | {' '.join(m3[t])} |")
    lines += ["", "## Table 6: the paper's examples through `stackfix correct`", ""]
    for name, ex in (r.get("examples") or {}).items():
        s, p = ex["stackfix"], PAPER["examples"][name]
        sol = s["solution_intervals"] or {}
        lines += [
            f"### {name.replace('_', ' ')}", "",
            f"`{ex['command']}`", "",
            "| variable | input | input interval | solution interval | corrected |",
            "|---|---|---|---|---|",
        ]
        for t in TREATMENTS:
            lines.append(f"| {t} | {s['input'][t]:g} | {s['input_intervals'][t]} | "
                         f"{sol.get(t, s['input_intervals'][t])} | {s['corrected'][t]:.4g} |")
        p_sol = "n/a" if s["p_solution"] is None else f"{s['p_solution']:.3f}"
        p_cur = "n/a" if s["p_current"] is None else f"{s['p_current']:.3f}"
        so, sc = ex["simulated_original"], ex["simulated_corrected"]
        lines += [
            "",
            f"- p(current): paper {p['p_current']}, ours {p_cur}; p(solution): paper "
            f"{p['p_solution']}, ours {p_sol}.",
            f"- Explanation: paper \"{p['explanation']}\"; ours \"{s['explanation']}\"",
            f"- {MODEL1} on each cube alone: " + ", ".join(
                f"cube {q['cube']} p = {q['p_current']:.3f}"
                + (" (fail)" if q["needs_correction"] else " (ok)")
                for q in ex["one_stack_per_cube"]) + ".",
            f"- History effect (3-stack predicts failure, every cube fine alone): "
            f"{'yes' if ex['history_effect'] else 'no'}.",
            "- Simulated onTop_1..3: original " + "/".join(str(so[f'onTop_{k}'])
                                                          for k in (1, 2, 3))
            + ", corrected " + "/".join(str(sc[f'onTop_{k}']) for k in (1, 2, 3)) + ".",
            "",
        ]
    lines += ["## Where we differ from the paper, and why", ""]
    lines += [f"- {note}" for note in r["notes"]]
    lines += ["", "## Provenance", "",
              "Package versions: " + ", ".join(f"{k} {v}" for k, v in r["versions"].items()) + ".",
              "", "Data sets: " + "; ".join(f"{k}: `{v['path']}` ({v['rows']:,} rows, "
                                            f"{v['simulated_rows']:,} simulated this run, "
                                            f"{v['sim_wall_s']:.1f} s)"
                                            for k, v in r["datasets"].items()) + ".", ""]
    return "\n".join(lines)


def print_table(r: dict[str, Any], console) -> None:
    from rich.table import Table

    t = Table(title=f"Experiment 2 (test n = {r['sizes']['test_n']:,})")
    for col in ("case", "failure % paper", "ours", "prevented paper", "ours ",
                "by stage paper", "ours  "):
        t.add_column(col)
    for name in CONDITIONS:
        p, o = PAPER[name], r["conditions"][name]
        t.add_row(name, pct(p["failure_rate"], 0) if p else "-", pct(o["failure_rate"]),
                  pct(p["failures_prevented"], 0) if p else "-", pct(o["failures_prevented"]),
                  "/".join(pct(s, 0) for s in p["share_by_stage"]) if p else "-",
                  "/".join(pct(s, 0) for s in o["share_by_stage"]))
    console.print(t)
    for target in r["targets"].values():
        console.print(f"{target['description']}: {'met' if target['met'] else 'NOT met'} "
                      f"({target['value_text']})")


# ----------------------------------------------------------------------------- main
def run(args: argparse.Namespace, argv: list[str] | None = None) -> dict[str, Any]:
    import numpy as np
    from rich.console import Console

    from mjxstack import read_dataset

    console = Console(stderr=True)
    t0 = time.perf_counter()
    timings: dict[str, float] = {}
    out, results = args.out_dir, args.results
    out.mkdir(parents=True, exist_ok=True)
    results.mkdir(parents=True, exist_ok=True)
    train_dir = out / f"train-s{args.train_seed}-n{args.train_n}-{args.backend}"
    test_dir = out / f"test-s{args.test_seed}-n{args.test_n}-{args.backend}"
    datasets: dict[str, dict[str, Any]] = {}

    def lap(name: str, since: float) -> float:
        now = time.perf_counter()
        timings[name] = now - since
        return now

    # 1. training towers and both models
    t = time.perf_counter()
    summary = run_dataset(_job(args, train_dir, n=args.train_n, seed=args.train_seed),
                          "train rollouts", console)
    record_dataset(datasets, "train", train_dir, summary)
    t = lap("train_simulation", t)
    console.print("learning the models (PC-stable, BDeu)...")
    model3, model3_reused, model3_path = _learn(args, train_dir, MODEL3)
    model1, model1_reused, model1_path = _learn(args, train_dir, MODEL1)
    t = lap("learning", t)
    table3, table3_reused, table3_path = _table(args, model3, "table_3stack.json")
    table1, table1_reused, table1_path = _table(args, model1, "table_1stack.json")
    tables = {"3stack": {"path": str(table3_path), "reused": table3_reused,
                         **_table_stats(table3)},
              "1stack": {"path": str(table1_path), "reused": table1_reused,
                         **_table_stats(table1)}}
    t = lap("tables", t)

    # 2. test towers: the no-correction baseline
    summary = run_dataset(_job(args, test_dir, n=args.test_n, seed=args.test_seed),
                          "test rollouts", console)
    record_dataset(datasets, "test", test_dir, summary)
    t = lap("test_simulation", t)
    test = read_dataset(test_dir).sort_values("sample").reset_index(drop=True)
    unknown = int(test[GOAL].isna().sum())
    samples = test["sample"].to_numpy()
    plan = _plan_of(test)
    base = _on_top(test)
    base_ok = base[:, -1]
    base_fail = int((~base_ok).sum())
    resim = Resimulator(args, test_dir, samples, datasets, console)

    def corrected_condition(name: str, new_plan, **extra):
        changed = _changed_rows(plan, new_plan)
        rows = np.flatnonzero(changed)
        ontop = base.copy()
        ontop[rows] = resim(name, rows, new_plan)
        return ontop, changed, extra

    conditions: dict[str, dict[str, Any]] = {"no_correction": _condition(base, base_fail)}

    def finish(name: str, ontop, changed, extra) -> None:
        ok = ontop.all(axis=1)
        conditions[name] = _condition(
            ontop, base_fail, changed=int(changed.sum()),
            new_failures=int((changed & base_ok & ~ok).sum()),
            failures_after_correction=int((changed & ~ok).sum()),
            failures_unchanged=int((~changed & ~ok).sum()), **extra)

    # 3b. 1-Stack-Model_g on each cube (no history)
    plan1, predicted1_ok, per_cube = _one_stack(table1, plan)
    finish(MODEL1, *corrected_condition("corrected-1stack", plan1, per_cube=per_cube))
    # 3c. 3-Stack-Model_g on the whole plan
    ans3 = table_answers(table3, plan)
    finish(MODEL3, *corrected_condition(
        "corrected-3stack", ans3.corrected, predicted_failure=int(ans3.needs.sum()),
        unreached=int((~ans3.reached).sum())))
    # 3d. online: cube by cube, with the executed history
    plan_on, ontop_on, stages = _online(args, model3, table3, plan, base, resim, tables)
    finish(ONLINE, ontop_on, _changed_rows(plan, plan_on), {"stages": stages})
    t = lap("corrections_and_resimulation", t)

    # 4. report
    conf = confusion(base_ok, ~ans3.needs)
    conf1 = confusion(base_ok, predicted1_ok)
    paths = {"model3": model3_path, "model1": model1_path, "table3": table3_path,
             "table1": table1_path}
    examples = _examples(args, paths, datasets, console)
    t = lap("examples", t)
    figures, figures_reused = _plots(args, {MODEL1: model1, MODEL3: model3}, results)
    lap("figures", t)
    prevented = conditions[MODEL3]["failures_prevented"]
    false_alarm = conf["false_alarm_rate"]
    cmd = argv if argv is not None else sys.argv[1:]
    r: dict[str, Any] = {
        "experiment": "e2",
        "command": "PYTHONPATH=. python benchmarks/e2_three_stack.py " + shlex.join(cmd),
        "seeds": {"train": args.train_seed, "test": args.test_seed},
        "sizes": {"train_n": args.train_n, "one_stack_n": args.one_stack_n,
                  "test_n": args.test_n, "test_outcome_unknown": unknown},
        "epsilon": args.epsilon, "alpha": args.alpha, "backend": args.backend,
        "batch": args.batch, "workers": args.workers,
        "conditions": conditions,
        "confusion": conf,
        "confusion_1stack": conf1,
        "targets": {
            "failures_prevented": {
                "description": f"at least {pct(TARGET_PREVENTED, 0)} of failures prevented by "
                               f"{MODEL3} (paper 75%)",
                "value": prevented, "met": bool(prevented >= TARGET_PREVENTED),
                "value_text": f"ours {pct(prevented)}; {MODEL1} "
                              f"{pct(conditions[MODEL1]['failures_prevented'])}; online "
                              f"{pct(conditions[ONLINE]['failures_prevented'])}"},
            "false_alarms": {
                "description": f"fewer false alarms than the paper "
                               f"({pct(PAPER['false_alarm_rate'])} of successful towers)",
                "value": false_alarm, "met": bool(false_alarm < PAPER["false_alarm_rate"]),
                "value_text": f"ours {pct(false_alarm)}"},
        },
        "models": {MODEL3: _model_record(model3, MODEL3), MODEL1: _model_record(model1, MODEL1)},
        "tables": tables,
        "examples": examples,
        "figures": figures,
        "reused": {"model3": model3_reused, "model1": model1_reused, "table3": table3_reused,
                   "table1": table1_reused, "figures": figures_reused,
                   **{k: v["reused"] for k, v in tables.items() if k.startswith("online")}},
        "datasets": datasets,
        "paper": PAPER,
        "versions": versions(),
        "timings_s": timings,
        "wall_s": time.perf_counter() - t0,
    }
    r["notes"] = _notes(r)
    write_results(results, "e2", r, render_markdown(r))
    print_table(r, Console())
    return r


def main(argv: list[str] | None = None) -> dict[str, Any]:
    args = parse_args(argv)
    return run(args, argv)


if __name__ == "__main__":
    main()
