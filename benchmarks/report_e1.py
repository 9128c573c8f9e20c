"""Experiment 1's results page: the paper's figures (Tables 1-3, Fig. 4) beside ours.

The driver (``benchmarks/e1_single_stack.py``) makes the record; this module holds what the
paper reports, the targets our figures are held to, and the Markdown page and console table
made from a record.
"""

from __future__ import annotations

from typing import Any

from benchmarks.experiment_common import (
    backend_note,
    closing_sections,
    pct,
    simulation_seconds,
    stack_note,
)
from benchmarks.report_ours import markdown as ours_markdown
from benchmarks.report_ours import sharpness_table

MODEL_NAME = "1-Stack-Model_u"
OURS_NAME = "1-Stack-Model_u (ours)"
REFERENCE = "reference: gradient boosting (offsets + overhang)"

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
#: What our model aims at in E1: prevented >= 99.9%, false alarms <= 1%.
AIM = {"prevented": 0.999, "false_alarm_rate": 0.01}


def targets(ev: dict[str, Any]) -> dict[str, Any]:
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


def aim(ev: dict[str, Any] | None) -> dict[str, Any] | None:
    if ev is None:
        return None
    met = ev["prevented"] >= AIM["prevented"] and ev["false_alarm_rate"] <= AIM["false_alarm_rate"]
    return {
        **AIM,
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
        stack_note(r),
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
                f"| {OURS_NAME} | - | {pct(vev['failure_rate'], 2)} | - | "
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
            f"{pct(ev['false_alarm_rate'])} | >= {pct(AIM['prevented'], 1)} / <= "
            f"{pct(AIM['false_alarm_rate'], 0)} | **{pct(vev['prevented'], 2)} / "
            f"{pct(vev['false_alarm_rate'])}** ({'met' if g['met'] else 'not met'}) |",
            "",
            f"{OURS_NAME} on the {vev['n']:,} test drops: failure rate "
            f"{pct(vev['failure_rate'], 2)} ({vev['failures']:,} drops), {vev['flagged']:,} "
            f"flagged and {vev['changed']:,} corrected, {vev['missed_failures']:,} failures "
            f"let through, {vev['new_failures']:,} new failures caused by a correction.",
            "",
            "",
            "**How sharply it predicts**, beside the paper's model and a black box trained on the "
            "same training drops (`benchmarks/reference.py`: scikit-learn's "
            "HistGradientBoostingClassifier, default settings, on the offsets and the "
            "overhangs), on the test drops, with no threshold chosen:",
            "",
            *sharpness_table(r["sharpness"], "drops"),
            *(
                []
                if REFERENCE in r["sharpness"]
                else ["", "(the reference needs scikit-learn: `pip install -e '.[bench]'`)"]
            ),
            "",
            *ours_markdown(r["ours"], "drops"),
        ]
        if r["ours"].get("figure"):
            lines += [
                "",
                f"![our model]({r['ours']['figure']})",
                "",
                "Figure: our model. Top: its network (treatments, the derived overhang nodes, "
                "the latent balance causes, the goal; arcs from PC-stable and the definitions "
                "of the derived nodes). Below: P(onTop_1 = 1) over xOff_1 and yOff_1 at two "
                "drop heights, computed from the action itself.",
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
    return "\n".join([*lines, "", *closing_sections(r, timed=False)])


def notes(r: dict[str, Any]) -> list[str]:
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
        "our model computes the overhang from the action itself and follows the boundary with a "
        "logistic edge instead.",
        "Only the drops whose action was corrected are re-simulated; the others keep their "
        "parameters and therefore their simulated outcome (a sample's outcome depends only on its "
        "parameters), so the with-model condition covers the same test samples as the baseline.",
    ]
    if r["sizes"]["train_n"] != 40_000 or r["sizes"]["test_n"] != 40_000:
        notes.append(
            f"This run used {r['sizes']['train_n']:,} training and "
            f"{r['sizes']['test_n']:,} test drops, not the paper's 40,000 each."
        )
    notes += backend_note(r["backend"])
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
