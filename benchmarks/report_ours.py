"""The results-page section of our model, in both experiments: its choices and its figure.

Our model is chosen on held-out *training* towers by ``search.select``'s steps (the learner, the
thresholds, the final model); this module words what was chosen and how, and draws the
trade-off of failures prevented against false alarms.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from benchmarks.experiment_common import cached, pct

__all__ = ["markdown", "tradeoff_figure"]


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
            f"{pct(row['false_alarm_rate'])} | {pct(row['missed_failure_rate'], 2)} | "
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
            f"| {p['target']:g}{mark} | {p['min_support']} | {pct(p['prevented'], 2)} "
            f"| {pct(p['false_alarm_rate'])} | {pct(p['missed_failure_rate'], 2)} | "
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


def tradeoff_figure(thr: dict[str, Any], path: Path, title: str) -> str:
    """Draw the trade-off of ``search.choose_thresholds`` (cached by its points)."""
    from search import ThresholdChoice
    from search.plots import plot_tradeoff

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
