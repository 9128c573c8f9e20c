"""Our model beside the paper's: every choice made on held-out *training* towers.

The recipe both experiment drivers follow for "ours":

1. hold out every fifth training tower (by sample index);
2. learn one model per candidate configuration (discretization method and interval count;
   stage-aware tests, structure on the paper's quantile intervals, latent balance causes) on
   the rest and keep the one with the lowest held-out log loss (a proper scoring rule: the
   best calibrated and sharpest probabilities, before any threshold is chosen);
3. with that model, the closed loop on the first ``tradeoff_n`` held-out towers for a grid of
   correction targets and least supports, every correction simulated; at the paper's flag
   threshold keep the setting that prevents the most failures (then fewest new failures);
4. learn the chosen configuration on every training tower, store the chosen thresholds in it,
   and write it to ``benchmarks/results/models/`` (small JSON: ``stackfix table build MODEL``
   with no options rebuilds the table used in the results).

Each step is cached by its inputs (``cached``), so a rerun does nothing.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from benchmarks.experiment_common import cached
from stackfix.files import atomic_write_text

#: Candidate breaks of the supervised discretization: one per 0.06 mm over a 6 cm range, so
#: that breaks can sit on the face edge, where the outcome changes within 0.2 mm.
SUPERVISED_CANDIDATES = 1000

__all__ = [
    "candidate_configs",
    "choose_learner",
    "choose_thresholds",
    "final_model",
    "markdown",
    "parse_floats",
    "parse_targets",
    "tradeoff_figure",
]


def candidate_configs(
    grid: str,
    experiment: str,
    drop: int,
    towers: bool,
    balance: tuple[bool, ...] = (True,),
    max_sx: int | None = 2,
) -> list:
    """Learning configurations from ``"interval:8,10;supervised:10"``.

    Every configuration learns the structure on the paper's quantile intervals with
    stage-aware tests (towers) and at most two conditioning variables, with ``drop``
    intervals for every dropOff; each is tried with and/or without latent balance causes
    (``balance``).
    """
    import search

    structure = search.default_intervals(experiment)
    out = []
    for part in grid.split(";"):
        method, _, counts = part.partition(":")
        for k in (int(c) for c in counts.split(",") if c.strip()):
            intervals = {t: (drop if t.startswith("dropOff") else k) for t in structure}
            for bal in balance:
                cfg = search.LearnConfig(
                    experiment,
                    intervals,
                    discretization=method.strip(),
                    candidates=SUPERVISED_CANDIDATES if method.strip() == "supervised" else None,
                    structure_intervals=structure,
                    stage_aware=towers,
                    max_sx=max_sx,
                    balance=bal,
                )
                out.append(cfg)
    return out


def _cached_json(path: Path, inputs: dict, build) -> dict[str, Any]:
    """A JSON record rebuilt only when its inputs changed."""
    rec, _ = cached(
        path,
        inputs,
        build,
        lambda r, p: atomic_write_text(p, json.dumps(r, indent=1) + "\n"),
        lambda p: json.loads(Path(p).read_text()),
    )
    return rec


def _describe(cfg: dict) -> str:
    k = max(v for t, v in cfg["intervals"].items() if not t.startswith("dropOff"))
    return f"{cfg['discretization']} {k}" + (", balance" if cfg["balance"] else "")


def choose_learner(
    out_dir: Path,
    train,
    experiment: str,
    configs: list[dict],
    identity: str,
    epsilon: float,
    console,
) -> dict[str, Any]:
    """Step 2: the configuration with the lowest held-out log loss (cached)."""
    import search

    def build():
        fit, held = search.holdout(train)
        scores = search.compare_learners(
            fit,
            held,
            configs,
            epsilons=[epsilon],
            progress=lambda s: console.print(s, highlight=False),
        )
        best = min(range(len(scores)), key=lambda i: (scores[i]["log_loss"], i))
        return {
            "rule": "lowest held-out log loss",
            "held_out": len(held),
            "fit": len(fit),
            "scores": [{"name": _describe(s["config"]), **s} for s in scores],
            "chosen": best,
            "chosen_name": _describe(scores[best]["config"]),
            "config": scores[best]["config"],
        }

    inputs = {
        "step": "choose learner",
        "train": identity,
        "configs": [c.to_json() for c in configs],
        "epsilon": epsilon,
        "experiment": experiment,
    }
    return _cached_json(out_dir / "ours-learner.json", inputs, build)


def choose_thresholds(
    out_dir: Path,
    train,
    experiment: str,
    config: dict,
    identity: str,
    *,
    epsilons: list[float],
    targets: list[float | None],
    min_supports: list[int],
    tradeoff_n: int,
    epsilon: float,
    simulate,
    console,
) -> dict[str, Any]:
    """Step 3: the closed-loop trade-off on held-out training towers and the chosen setting."""
    import search

    def build():
        fit, held = search.holdout(train)
        model, _ = search.learn(fit, search.LearnConfig.from_json(config))
        sample = held.sort_values("sample").head(tradeoff_n)
        points = search.tradeoff(
            model,
            sample,
            simulate,
            epsilons=epsilons,
            targets=targets,
            min_supports=min_supports,
            progress=lambda s: console.print(s, highlight=False),
        )
        chosen = search.choose(points, epsilon=epsilon)
        return {
            "rule": f"at epsilon {epsilon}: most failures prevented, then fewest new "
            "failures, fewest changed plans, lowest target",
            "held_out_towers": len(sample),
            "points": [p.to_json() for p in points],
            "chosen": chosen.to_json(),
        }

    inputs = {
        "step": "choose thresholds",
        "train": identity,
        "config": config,
        "epsilons": epsilons,
        "targets": targets,
        "min_supports": min_supports,
        "tradeoff_n": tradeoff_n,
        "epsilon": epsilon,
        "experiment": experiment,
    }
    return _cached_json(out_dir / "ours-thresholds.json", inputs, build)


def choose_and_fit(
    args, train, experiment: str, configs, identity: str, *, model_path, simulate, console
):
    """Steps 2-4 in order, each cached: the learner (held-out log loss), the thresholds (the
    closed-loop trade-off on held-out training rows) and the final model learned on every
    training row with them, published at ``model_path``.

    Returns ``(learner, thresholds, options, model, model_reused)``.
    """
    learner = choose_learner(
        args.out_dir, train, experiment, configs, identity, args.epsilon, console
    )
    thr = choose_thresholds(
        args.out_dir,
        train,
        experiment,
        learner["config"],
        identity,
        **grid(args),
        simulate=simulate,
        console=console,
    )
    options = chosen_options(thr)
    model, reused = final_model(model_path, train, experiment, learner["config"], options, identity)
    return learner, thr, options, model, reused


def grid(args) -> dict[str, Any]:
    """The trade-off grid and flag threshold of the drivers' shared options."""
    return {
        "epsilons": parse_floats(args.epsilons),
        "targets": parse_targets(args.targets),
        "min_supports": [int(v) for v in parse_floats(args.min_supports)],
        "tradeoff_n": args.tradeoff_n,
        "epsilon": args.epsilon,
    }


def chosen_options(thr: dict[str, Any]) -> dict[str, Any]:
    """The search options (``search.SearchOptions`` as JSON) of the chosen trade-off point."""
    ch = thr["chosen"]
    return {
        "epsilon": ch["epsilon"],
        "target": ch["target"],
        "min_support": ch["min_support"],
        "tie_break": "first",
    }


def final_model(path: Path, train, experiment: str, config: dict, options: dict, identity: str):
    """Step 4: the chosen configuration learned on every training tower, with its options."""
    import search

    def build():
        opts = search.SearchOptions.from_json(options)
        return search.learn(train, search.LearnConfig.from_json(config), options=opts)[0]

    inputs = {
        "step": "final model",
        "train": identity,
        "config": config,
        "options": options,
        "experiment": experiment,
    }
    return cached(path, inputs, build, lambda m, p: m.save(p), search.load_model)


def _pct(x, digits: int = 1) -> str:
    return "n/a" if x is None or x != x else f"{100 * x:.{digits}f}%"


def markdown(rec: dict[str, Any], unit: str) -> list[str]:
    """The results-page section of our model: the choices, how they were made, the figure."""
    learner, thr = rec["learner"], rec["thresholds"]
    eps = thr["chosen"]["epsilon"]
    lines = [
        f"Every choice below was made on held-out *training* {unit} (every fifth by sample "
        f"index: {learner['held_out']:,} held out, {learner['fit']:,} to learn from); the test "
        "seed was used once, for the figures above.",
        "",
        f"**1. The learner** (rule: {learner['rule']}). Every candidate learns the structure "
        "with PC-stable on the paper's quantile intervals (stage-aware x2 tests for towers, at "
        'most two conditioning variables) and fits the CPTs on its own intervals; "balance" '
        "marks latent x/y/drop balance causes fitted by EM (`stackfix learn --balance`), the "
        "others have BDeu CPTs as the paper:",
        "",
        f"| candidate | held-out log loss | false alarms at epsilon {eps:g} | missed failures "
        f"at {eps:g} | states |",
        "|---|---|---|---|---|",
    ]
    for i, s in enumerate(learner["scores"]):
        row = s["by_epsilon"][0]
        mark = " **(chosen)**" if i == learner["chosen"] else ""
        lines.append(
            f"| {s['name']}{mark} | {s['log_loss']:.4f} | "
            f"{_pct(row['false_alarm_rate'])} | {_pct(row['missed_failure_rate'], 2)} | "
            f"{s['states']:,} |"
        )
    ch = thr["chosen"]
    lines += [
        "",
        f"**2. The thresholds** (rule: {thr['rule']}): the closed loop on "
        f"{thr['held_out_towers']:,} held-out training {unit}, every correction simulated. "
        "The flag threshold stays the paper's epsilon = "
        f"{eps:g}; the correction target and the least support of the target's CPT cells "
        "are chosen:",
        "",
        "| target | least support | prevented | false alarms | missed | new failures | changed |",
        "|---|---|---|---|---|---|---|",
    ]
    for p in thr["points"]:
        if abs(p["epsilon"] - eps) > 1e-12:
            continue
        mark = (
            " **(chosen)**"
            if (p["target"], p["min_support"]) == (ch["target"], ch["min_support"])
            else ""
        )
        lines.append(
            f"| {p['target']:g}{mark} | {p['min_support']} | {_pct(p['prevented'], 2)} "
            f"| {_pct(p['false_alarm_rate'])} | {_pct(p['missed_failure_rate'], 2)} | "
            f"{p['new_failures']} | {p['changed']} |"
        )
    if rec.get("tradeoff_figure"):
        lines += [
            "",
            f"![trade-off]({rec['tradeoff_figure']})",
            "",
            "Figure: failures prevented against false alarms on the held-out training "
            f"{unit}, for each flag threshold epsilon (labels) and correction target "
            "(lines); the chosen point is circled.",
        ]
    lines += [
        "",
        f"**3. The model**: learned again on every training {unit} with the chosen "
        f"configuration and thresholds (epsilon {ch['epsilon']:g}, target "
        f"{ch['target']:g}, least support {ch['min_support']}), committed as "
        f"`{rec['model_path']}`: `stackfix table build {rec['model_path']} --out "
        "TABLE` rebuilds the table used here, with no further option.",
    ]
    return lines


def parse_floats(text: str) -> list[float]:
    return [float(v) for v in text.split(",") if v.strip()]


def parse_targets(text: str) -> list[float | None]:
    """``"eps,0.9"`` -> ``[None, 0.9]`` (None: the target follows the flag threshold)."""
    return [None if v.strip() == "eps" else float(v) for v in text.split(",") if v.strip()]


def tradeoff_figure(thr: dict[str, Any], path: Path, title: str) -> str:
    """Draw the trade-off of :func:`choose_thresholds` (cached by its points)."""
    from search.plots import plot_tradeoff
    from search.selection import Point

    points = [Point(**p) for p in thr["points"]]
    chosen = Point(**thr["chosen"])
    cached(
        path,
        {"step": "tradeoff figure", "points": thr["points"], "title": title},
        lambda: None,
        lambda _v, p: plot_tradeoff(points, chosen, p, title=title),
        lambda p: None,
    )
    return path.name
