"""The results-page section of our model, in both experiments: how it was chosen, what it is.

Our model is the balance model (``search.BalanceModel``): derived nodes of the tower's geometry,
latent balance causes with logistic CPDs, PC-stable for the structure. Its flag threshold and
correction target are chosen on held-out *training* towers by ``search.select_balance``'s
steps; this module words what was chosen and how, lists the causes it learned, compares how
sharply the predictors on the page predict, and draws the trade-off.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from benchmarks.experiment_common import cached, pct

__all__ = ["causes_table", "markdown", "sharpness_table", "tradeoff_figure"]


def markdown(rec: dict[str, Any], unit: str) -> list[str]:
    """The results-page section of our model: the choices, how they were made, the model."""
    held, thr = rec["held_out"], rec["thresholds"]
    ch = thr["chosen"]
    lines = [
        f"Every choice below was made on held-out *training* {unit} (every fifth by sample "
        f"index: {held['held_out']:,} held out, {held['fit']:,} to learn from); the test "
        "seed was used once, for the figures above.",
        "",
        "**1. The structure** (PC-stable, stage-aware x2 tests on the quantile intervals of "
        "each derived node, the physics as background knowledge): the parents of each outcome "
        f"({held['ntests']:,} tests):",
        "",
    ]
    for outcome, parents in held["parents"].items():
        lines.append(f"- {outcome} <- {', '.join(parents) or 'none'}")
    lines += [
        "",
        f"Held-out log loss of the model learned on the {held['fit']:,}: "
        f"{held['scores']['log_loss']:.4f}.",
        "",
        f"**2. The flag threshold and the target** (rule, written before the test was run: "
        f"{thr['rule']}): the closed loop on {thr['held_out_towers']:,} held-out training "
        f"{unit}, every correction simulated. At the chosen target {ch['target']:g}:",
        "",
        "| epsilon | prevented | false alarms | missed | new failures | changed |",
        "|---|---|---|---|---|---|",
    ]
    for p in thr["points"]:
        if abs(p["target"] - ch["target"]) > 1e-12:
            continue
        mark = " **(chosen)**" if abs(p["epsilon"] - ch["epsilon"]) < 1e-12 else ""
        lines.append(
            f"| {p['epsilon']:g}{mark} | {pct(p['prevented'], 2)} | "
            f"{pct(p['false_alarm_rate'])} | {pct(p['missed_failure_rate'], 2)} | "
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
        f"thresholds (epsilon {ch['epsilon']:g}, target {ch['target']:g}), committed as "
        f"`{rec['model_path']}`: `stackfix correct {rec['model_path']} NAME=VALUE ...` answers "
        "from it directly (no table: the derived nodes are computed from the action).",
        "",
        *causes_table(rec["model"]),
    ]
    return lines


def causes_table(model: dict[str, Any]) -> list[str]:
    """Each balance cause: its parents and where it tips (P = 1/2) at the lowest drop, the
    dropped cube landing at the level's centre of mass."""
    lines = [
        "| cause | parents | weights (intercept, per parent) | tips at overhang (drop 5 mm, "
        "cube landing at the centre of mass) |",
        "|---|---|---|---|",
    ]
    for causes in model["causes"]:
        for c in causes:
            w = dict(zip(c["parents"], c["weights"][1:], strict=True))
            over = next((p for p in c["parents"] if p.startswith("|")), None)
            tip = "-"
            if over is not None and w[over] < 0:
                drop = next((p for p in c["parents"] if p.startswith("dropOff")), None)
                land = next((p for p in c["parents"] if "Land" in p), None)
                t0 = c["weights"][0] + (w[drop] * 0.005 if drop else 0.0)
                # a landing at the overhang itself (cube k placed at the centre of mass)
                slope = w[over] + (w[land] if land else 0.0)
                tip = f"{-1000 * t0 / slope:.1f} mm" if slope < 0 else "-"
            weights = ", ".join(f"{v:.4g}" for v in c["weights"])
            lines.append(f"| {c['name']} | {', '.join(c['parents']) or '-'} | {weights} | {tip} |")
    return lines


def sharpness_table(rows: dict[str, dict[str, Any]], unit: str) -> list[str]:
    """The predictors side by side: false alarms at 99% and 99.5% of failures caught, AUC."""
    lines = [
        f"| predictor | false alarms at 99% of failures caught | at 99.5% | ROC-AUC | "
        f"test {unit} |",
        "|---|---|---|---|---|",
    ]
    for name, s in rows.items():
        lines.append(
            f"| {name} | {pct(s['false_alarms_at_99%'])} | {pct(s['false_alarms_at_99.5%'])} | "
            f"{s['auc']:.4f} | {s['n']:,} |"
        )
    return lines


def tradeoff_figure(thr: dict[str, Any], path: Path, title: str) -> str:
    """Draw the held-out trade-off (cached by its points)."""
    from search import ThresholdChoice
    from search.evaluation.figure import plot_tradeoff

    choice = ThresholdChoice.from_json(thr)
    points, chosen = list(choice.points), choice.chosen
    cached(
        path,
        {"step": "tradeoff figure", "points": thr["points"], "title": title},
        lambda: None,
        lambda _v, p: plot_tradeoff(points, chosen, p, title=title),
        lambda p: None,
    )
    return path.name
