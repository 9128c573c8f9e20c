"""Experiment 2's results page: the paper's figures (Tables 4-6, Fig. 5) beside ours.

The driver (``benchmarks/e2_three_stack.py``) makes the record; this module holds what the
paper reports, the targets and aims our figures are held to, and the Markdown page and console
table made from a record.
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
from stackfix.variables import treatment_names

MODEL3 = "3-Stack-Model_g"
MODEL1 = "1-Stack-Model_g"
ONLINE = "3-Stack-Model_g online"
CONDITIONS = (MODEL1, MODEL3, ONLINE)
OURS3 = "3-Stack-Model_g (ours)"
OURS1 = "1-Stack-Model_g (ours)"
OURS_ONLINE = "3-Stack-Model_g (ours) online"
OURS = (OURS1, OURS3, OURS_ONLINE)
REFERENCE = "reference: gradient boosting (offsets + overhang)"
#: What our 3-stack model aims at: on the whole plan; online within a point of it.
AIM = {
    "prevented": 0.995,
    "false_alarm_rate": 0.10,
    "false_alarm_stretch": 0.05,
    "new_failures": 10,
    "online_gap": 0.01,
    "online_new_failures": 20,
    "sharper_than_reference": 1.25,
    "small_n": 80_000,
    "small_prevented": 0.99,
    "small_false_alarm_rate": 0.20,
}
#: The paper's 3-Stack-Model_g learned from the first 100,000 training towers of seed 3, on the
#: same 40,000 test towers (benchmarks/README.md, "The closed loop in the package").
PAPER_MODEL_100K = {"prevented": 0.984, "false_alarm_rate": 0.947, "new_failures": 55}
N_EXAMPLES = 3
N_CUBES = 3
TREATMENTS = treatment_names(N_CUBES)

# The paper's figures (Tables 4-6), fractions. Stage shares are of the failures.
PAPER = {
    "no_correction": {
        "failure_rate": 0.81,
        "failures_prevented": 0.0,
        "share_by_stage": [0.21, 0.42, 0.36],
    },
    MODEL1: {
        "failure_rate": 0.18,
        "failures_prevented": 0.78,
        "share_by_stage": [0.04, 0.12, 0.83],
    },
    MODEL3: {
        "failure_rate": 0.20,
        "failures_prevented": 0.75,
        "share_by_stage": [0.115, 0.055, 0.83],
    },
    ONLINE: None,
    "confusion": {
        "actually_success": {"predicted_success": 0.018, "predicted_failure": 0.173},
        "actually_failure": {"predicted_success": 0.003, "predicted_failure": 0.806},
    },
    "false_alarm_rate": 0.173 / 0.191,
    "intervals": {
        "dropOff": ["[0.005,0.019]", "(0.019,0.036]", "(0.036,0.1]"],
        "x/yOff_1,2": [
            "[-0.03,-0.014]",
            "(-0.014,-0.004]",
            "(-0.004,0.004]",
            "(0.004,0.014]",
            "(0.014,0.03]",
        ],
        "x/yOff_3": ["[-0.03,-0.007]", "(-0.007,0.007]", "(0.007,0.03]"],
    },
    "examples": {
        "example_1": {
            "p_current": 0.36,
            "p_solution": 0.97,
            "changed": {"xOff_1": "x5 -> x4", "yOff_1": "y3 -> y4 (as printed)"},
            "explanation": "The first cube was stacked too far to the right.",
        },
        "example_2": {
            "p_current": 0.40,
            "p_solution": 0.88,
            "changed": {"xOff_1": "x4 -> x3"},
            "explanation": "The first cube was stacked too far to the right.",
        },
    },
}
TARGET_PREVENTED = 0.90


FIGURE_CAPTIONS = {
    MODEL1: "Figure: 1-Stack-Model_g, learned from the first stacking action of 40,000 "
    "training towers. Top: its DAG; below: P(onTop_1 = 1) over cube 1's offsets, the same "
    "for every cube it is asked about (it knows no history).",
    MODEL3: "Figure: 3-Stack-Model_g, learned from the 800,000 training towers. Top: its "
    "DAG in layers (treatments cube by cube, outcomes below, the onTop chain in red, the goal "
    "onTop_3 highlighted). Below: P(onTop_3 = 1) over each cube's offsets with the other cubes "
    "centred, as the lookup table reads it: cube 1's panel is the history effect, where the "
    "first cube is placed decides whether the third stands.",
}


def aim(evaluations: dict[str, Any]) -> dict[str, Any] | None:
    if OURS3 not in evaluations:
        return None
    plan, online = evaluations[OURS3], evaluations[OURS_ONLINE]
    out = {
        OURS3: {
            "prevented": plan["prevented"],
            "false_alarm_rate": plan["false_alarm_rate"],
            "new_failures": plan["new_failures"],
            "met": {
                "prevented": plan["prevented"] >= AIM["prevented"],
                "false_alarms": plan["false_alarm_rate"] <= AIM["false_alarm_rate"],
                "false_alarms_stretch": plan["false_alarm_rate"] <= AIM["false_alarm_stretch"],
                "new_failures": plan["new_failures"] <= AIM["new_failures"],
            },
        },
        OURS_ONLINE: {
            "prevented": online["prevented"],
            "false_alarm_rate": online["false_alarm_rate"],
            "new_failures": online["new_failures"],
            "met": {
                "prevented": online["prevented"] >= plan["prevented"] - AIM["online_gap"],
                "false_alarms": online["false_alarm_rate"] <= AIM["false_alarm_rate"],
                "false_alarms_stretch": online["false_alarm_rate"] <= AIM["false_alarm_stretch"],
                "new_failures": online["new_failures"] <= AIM["online_new_failures"],
            },
        },
    }
    return out


def notes(r: dict[str, Any]) -> list[str]:
    ev = r["evaluations"]
    base = ev[MODEL3]["baseline"]["failure_rate"]
    fa = ev[MODEL3]["false_alarm_rate"]
    notes = [
        f"Baseline failure rate: ours {pct(base)} vs the paper's 81%. Our towers are simulated "
        "in MuJoCo with cubes released at rest and axis-aligned (docs/design.md); the paper's "
        "Unity/PhysX set-up is not reproduced exactly.",
        "Only the towers whose plan changed are re-simulated; the others keep their parameters "
        "and hence their baseline outcome (a tower's outcome is a deterministic function of its "
        "parameters), so all conditions cover the same test towers.",
        "1-Stack-Model_g (no history) looks up cube k's offsets as if they were cube 1's: its "
        "intervals are the quantile breaks of cube 1's training offsets.",
        "The online row is not in the paper: before cube k is dropped, the 3-stack model is "
        "queried with cubes < k fixed at their executed values and evidence onTop_j = 1 "
        "(j < k); a flagged plan's correction moves cubes k..N, cube k is executed and the "
        "corrected rest is the plan from then on, re-planned when what was observed flags it "
        "again (without an error of the hand it executes exactly the whole plan's correction). "
        "Towers that fell before cube k are not corrected further.",
        f"False alarms: {pct(fa)} of the successful towers are predicted to fail (paper "
        f"{pct(PAPER['false_alarm_rate'])}). With epsilon = {r['epsilon']} and the paper's "
        f"intervals only {pct(r['tables']['3stack']['share_above_epsilon'], 2)} of the treatment "
        "states have p > epsilon: the model flags a tower whenever any offset lies in an outer "
        "interval, a fixed box rule rather than a prediction.",
    ]
    if OURS3 in ev:
        o3, oo, o1 = ev[OURS3], ev[OURS_ONLINE], ev[OURS1]
        notes += [
            f"Our whole-plan model leaves {o3['failures']:,} failures: {o3['missed_failures']:,} "
            f"towers it let through ({pct(o3['missed_failure_rate'], 2)} of the failures) and "
            f"{o3['failures_after_correction']:,} corrected towers that fell anyway "
            f"({o3['new_failures']} of them stood uncorrected). Its success probability is a "
            "product of sigmoids of each level's centre-of-mass overhang, computed from the "
            "action itself: no interval of an offset blurs the edge of balance, which runs "
            "diagonally through the offsets (x1 + 2 x2/3 + x3/3 and x2 + x3/2 along x).",
            f"Online, re-planned before each cube (the cubes placed are fixed, their outcomes "
            f"are evidence): {pct(oo['prevented'], 2)} prevented against "
            f"{pct(o3['prevented'], 2)} for the whole plan, {oo['new_failures']} new failures.",
            f"{OURS1}, each cube alone as if it were the first, lets "
            f"{pct(o1['missed_failure_rate'])} of the failures through: it sees each cube on the "
            "one below, not the tower, whose balance depends on the cubes below.",
        ]
    if r["sizes"]["train_n"] != 800_000:
        notes.append(
            f"This run used {r['sizes']['train_n']:,} training towers, not the paper's 800,000."
        )
    if r["sizes"]["test_n"] != 40_000 or r["sizes"]["one_stack_n"] != 40_000:
        notes.append(
            f"Test towers: {r['sizes']['test_n']:,}; 1-stack training rows: "
            f"{r['sizes']['one_stack_n']:,} (paper: 40,000 each)."
        )
    notes += backend_note(r["backend"])
    return notes


def render_markdown(r: dict[str, Any]) -> str:
    sizes, ev = r["sizes"], r["evaluations"]
    base = ev[MODEL3]["baseline"]
    lines = [
        "# Experiment 2: three-cube tower, predict and prevent (paper Sec. 4, Tables 4-6, Fig. 5)",
        "",
        f"Scale: {sizes['train_n']:,} training towers (paper 800,000), 1-stack model from the "
        f"first {sizes['one_stack_n']:,} (paper 40,000), {sizes['test_n']:,} test towers "
        f"(paper 40,000); seeds train={r['seeds']['train']}, test={r['seeds']['test']}; "
        f"epsilon={r['epsilon']}; backend `{r['backend']}`; wall time of this run "
        f"{r['wall_s']:.1f} s; simulating its data sets took "
        f"{simulation_seconds(r['datasets']):.0f} s when they were made.",
        "",
        f"Command: `{r['command']}`; the closed loop is `search.evaluate` (`stackfix evaluate "
        "MODEL_OR_TABLE TEST_DATA [--online]` gives the same figures).",
        "",
        stack_note(r),
        "",
        "## Table 4: failed towers and failures by stage",
        "",
        "Stage columns are the shares of the failures that happened at stage 1 / 2 / 3.",
        "",
        "| case | failure % (paper) | failure % (ours) | prevented (paper) | prevented (ours) "
        "| by stage (paper) | by stage (ours) |",
        "|---|---|---|---|---|---|---|",
        f"| no correction | 81% | {pct(base['failure_rate'])} | 0% | 0.0% | "
        f"{' / '.join(pct(s) for s in PAPER['no_correction']['share_by_stage'])} | "
        f"{' / '.join(pct(s) for s in base['share_by_stage'])} |",
    ]
    for name in CONDITIONS:
        paper, ours = PAPER[name], ev[name]
        pf = pct(paper["failure_rate"], 0) if paper else "-"
        pp = pct(paper["failures_prevented"], 0) if paper else "-"
        ps = " / ".join(pct(s) for s in paper["share_by_stage"]) if paper else "-"
        lines.append(
            f"| {name} | {pf} | {pct(ours['failure_rate'])} | {pp} | "
            f"{pct(ours['prevented'])} | {ps} | "
            f"{' / '.join(pct(s) for s in ours['share_by_stage'])} |"
        )
    lines += [
        "",
        "Towers re-simulated (plan changed): "
        + "; ".join(f"{name}: {ev[name]['changed']:,}" for name in CONDITIONS)
        + "; new failures "
        "(baseline success, failure after correction): "
        + "; ".join(f"{name}: {ev[name]['new_failures']:,}" for name in CONDITIONS)
        + "; false alarms "
        "(successful towers flagged): "
        + "; ".join(f"{name}: {pct(ev[name]['false_alarm_rate'])}" for name in CONDITIONS)
        + ".",
        "",
    ]
    lines += [
        "Online variant per stage: "
        + "; ".join(
            f"cube {s['cube']}: {s['standing']:,} standing, {s['flagged']:,} predicted to fail, "
            f"{s['changed']:,} corrected"
            for s in ev[ONLINE]["stages"]
        )
        + ".",
        "",
    ]
    cf, pc = ev[MODEL3]["confusion"]["fractions"], PAPER["confusion"]
    cc = ev[MODEL3]["confusion"]["counts"]
    count = {
        "actually_success": ("success_predicted_success", "success_predicted_failure"),
        "actually_failure": ("failure_predicted_success", "failure_predicted_failure"),
    }
    lines += [
        f"## Table 5: confusion matrix of {MODEL3} on the no-correction test towers",
        "",
        "| | predicted correct (paper) | predicted correct (ours) | predicted failure (paper) "
        "| predicted failure (ours) |",
        "|---|---|---|---|---|",
    ]
    for row, label in (
        ("actually_success", "actually correct"),
        ("actually_failure", "actually a failure"),
    ):
        ok_key, fail_key = count[row]
        lines.append(
            f"| {label} | {pct(pc[row]['predicted_success'])} | "
            f"{pct(cf[row]['predicted_success'])} ({cc[ok_key]:,}) | "
            f"{pct(pc[row]['predicted_failure'])} | {pct(cf[row]['predicted_failure'])}"
            f" ({cc[fail_key]:,}) |"
        )
    lines += [
        "",
        f"False alarms (successful towers predicted to fail): paper "
        f"{pct(PAPER['false_alarm_rate'])}, ours {pct(ev[MODEL3]['false_alarm_rate'])}; "
        f"missed failures (failures predicted to succeed): ours "
        f"{pct(ev[MODEL3]['missed_failure_rate'])}. For comparison, {MODEL1} applied to each "
        f"cube (a tower flagged if any cube is): false alarms "
        f"{pct(ev[MODEL1]['false_alarm_rate'])}, missed failures "
        f"{pct(ev[MODEL1]['missed_failure_rate'])}.",
        "",
        "## Targets",
        "",
    ]
    for t in r["targets"].values():
        lines.append(
            f"- {t['description']}: {'met' if t['met'] else '**not met**'} ({t['value_text']})."
        )
    if r.get("ours"):
        lines += ["", *ours_section(r)]
    lines += ["", "## Fig. 5: the DAGs", ""]
    for name in (MODEL1, MODEL3):
        m = r["models"][name]
        lines.append(f"{name}: arcs " + ", ".join(f"{a} -> {b}" for a, b in m["arcs"]) + ".")
        lines.append("")
        if r["figures"].get(name):
            lines += [f"![{name}]({r['figures'][name]})", "", FIGURE_CAPTIONS[name], ""]
    lines += ["| variable | paper intervals | our intervals |", "|---|---|---|"]
    m3 = r["models"][MODEL3]["intervals"]
    for t in TREATMENTS:
        key = (
            "dropOff"
            if t.startswith("dropOff")
            else ("x/yOff_3" if t.endswith("3") else "x/yOff_1,2")
        )
        lines.append(f"| {t} | {' '.join(PAPER['intervals'][key])} | {' '.join(m3[t])} |")
    lines += ["", "## Table 6: the paper's examples through `stackfix correct`", ""]
    for name, ex in (r.get("examples") or {}).items():
        s, p = ex["stackfix"], PAPER["examples"][name]
        sol = s["solution_intervals"] or {}
        lines += [
            f"### {name.replace('_', ' ')}",
            "",
            f"`{ex['command']}`",
            "",
            "| variable | input | input interval | solution interval | corrected |",
            "|---|---|---|---|---|",
        ]
        for t in TREATMENTS:
            lines.append(
                f"| {t} | {s['input'][t]:g} | {s['input_intervals'][t]} | "
                f"{sol.get(t, s['input_intervals'][t])} | {s['corrected'][t]:.4g} |"
            )
        p_sol = "n/a" if s["p_solution"] is None else f"{s['p_solution']:.3f}"
        p_cur = "n/a" if s["p_current"] is None else f"{s['p_current']:.3f}"
        so, sc = ex["simulated_original"], ex["simulated_corrected"]
        lines += [
            "",
            f"- p(current): paper {p['p_current']}, ours {p_cur}; p(solution): paper "
            f"{p['p_solution']}, ours {p_sol}.",
            f'- Explanation: paper "{p["explanation"]}"; ours "{s["explanation"]}"',
            f"- {MODEL1} on each cube alone: "
            + ", ".join(
                f"cube {q['cube']} p = {q['p_current']:.3f}"
                + (" (fail)" if q["needs_correction"] else " (ok)")
                for q in ex["one_stack_per_cube"]
            )
            + ".",
            "- Simulated onTop_1..3: original "
            + "/".join(str(so[f"onTop_{k}"]) for k in (1, 2, 3))
            + ", corrected "
            + "/".join(str(sc[f"onTop_{k}"]) for k in (1, 2, 3))
            + ".",
            "",
        ]
    return "\n".join([*lines, *closing_sections(r, timed=True)])


def ours_section(r: dict[str, Any]) -> list[str]:
    ev, g = r["evaluations"], r["goal"]
    plan = ev[OURS3]

    def cell(name, key, fmt):
        value = g[name][key]
        met = g[name]["met"]
        mark = {
            "prevented": met["prevented"],
            "false_alarm_rate": met["false_alarms"],
            "new_failures": met["new_failures"],
        }[key]
        return f"**{fmt(value)}** ({'met' if mark else 'not met'})"

    paper3 = ev[MODEL3]
    h = r["history"]["all towers where they differ"]
    lines = [
        "## Beyond the paper: our tower model",
        "",
        f"What our tower model aims at, on the same {plan['n']:,} test towers (seed "
        f"{r['seeds']['test']}), every correction re-simulated with `{r['backend']}`. Online "
        f"aims at the whole plan's prevention within {pct(AIM['online_gap'], 0)} and at most "
        f"{AIM['online_new_failures']} new failures.",
        "",
        "| | paper | paper's model | goal | ours, whole plan | ours, online |",
        "|---|---|---|---|---|---|",
        f"| failures prevented | 75% | {pct(paper3['prevented'])} "
        f"| >= {pct(AIM['prevented'], 1)} | {cell(OURS3, 'prevented', pct)} | "
        f"{cell(OURS_ONLINE, 'prevented', pct)} |",
        f"| false alarms | 90.6% | {pct(paper3['false_alarm_rate'])} | <= "
        f"{pct(AIM['false_alarm_rate'], 0)} (moonshot {pct(AIM['false_alarm_stretch'], 0)}) | "
        f"{cell(OURS3, 'false_alarm_rate', pct)} | {cell(OURS_ONLINE, 'false_alarm_rate', pct)} |",
        f"| new failures caused by a correction | ? | {paper3['new_failures']} | <= "
        f"{AIM['new_failures']} | {cell(OURS3, 'new_failures', str)} | "
        f"{cell(OURS_ONLINE, 'new_failures', str)} |",
        f"| history effect | Example 2 | - | shown on many towers, confirmed by simulation | "
        f"{h['towers']:,} towers decided differently from the 1-stack model; 3-stack right on "
        f"{h['3-stack right']:,}, 1-stack on {h['1-stack right']:,} | - |",
        "",
        "| model | failure % | prevented | false alarms | missed failures | new failures | "
        "flagged | re-simulated |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for name in (*CONDITIONS, *OURS):
        e = ev[name]
        lines.append(
            f"| {name} | {pct(e['failure_rate'], 2)} | {pct(e['prevented'], 2)} | "
            f"{pct(e['false_alarm_rate'])} | {pct(e['missed_failure_rate'], 2)} | "
            f"{e['new_failures']:,} | {e['flagged']:,} | {e['changed']:,} |"
        )
    sharp = r.get("sharpness") or {}
    lines += [
        "",
        "### How sharply it predicts: beside a black box trained on the same towers",
        "",
        "On the test towers, with no threshold chosen: the false alarms needed to catch 99% "
        "and 99.5% of the failures (the towers flagged in order of increasing P(onTop_3)), and "
        "the ROC-AUC. The reference is scikit-learn's HistGradientBoostingClassifier with its "
        "default settings on the nine offsets and every level's centre-of-mass overhang, "
        "trained on the same training towers (`benchmarks/reference.py`).",
        "",
        *sharpness_table(sharp, "towers"),
    ]
    if REFERENCE in sharp and OURS3 in sharp:
        ratio = sharp[OURS3]["false_alarms_at_99%"] / max(
            sharp[REFERENCE]["false_alarms_at_99%"], 1e-12
        )
        met = ratio <= AIM["sharper_than_reference"]
        lines += [
            "",
            f"At 99% of the failures caught ours needs {ratio:.2f}x the reference's false "
            f"alarms (goal <= {AIM['sharper_than_reference']:g}x: "
            f"{'met' if met else '**not met**'}).",
        ]
    elif OURS3 in sharp:
        lines += ["", "(the reference needs scikit-learn: `pip install -e '.[bench]'`)"]
    if r.get("curve"):
        lines += [
            "",
            "### Fewer training towers",
            "",
            "Our model (the same configuration) and the reference learned from the first "
            "towers of the training seed, scored on the test towers as above:",
            "",
            "| training towers | ours: false alarms at 99% | at 99.5% | AUC | reference: at 99% "
            "| at 99.5% | AUC |",
            "|---|---|---|---|---|---|---|",
        ]
        for row in r["curve"]:
            o, f = row["ours"], row.get("reference")
            ref = (
                f"{pct(f['false_alarms_at_99%'])} | {pct(f['false_alarms_at_99.5%'])} | "
                f"{f['auc']:.4f}"
                if f
                else "- | - | -"
            )
            lines.append(
                f"| {row['rows']:,} | {pct(o['false_alarms_at_99%'])} | "
                f"{pct(o['false_alarms_at_99.5%'])} | {o['auc']:.4f} | {ref} |"
            )
    small = r.get("small")
    if small:
        e, c = small["evaluation"], small["thresholds"]
        met = (
            e["prevented"] >= AIM["small_prevented"]
            and e["false_alarm_rate"] <= AIM["small_false_alarm_rate"]
        )
        lines += [
            "",
            f"From the first {small['rows']:,} training towers alone (its thresholds chosen on "
            f"its own held-out fifth: epsilon {c['epsilon']:g}, target {c['target']:g}), in the "
            f"closed loop on the test towers: {pct(e['prevented'], 2)} of the failures "
            f"prevented, {pct(e['false_alarm_rate'])} false alarms, {e['new_failures']} new "
            f"failures (goal >= {pct(AIM['small_prevented'], 0)} at <= "
            f"{pct(AIM['small_false_alarm_rate'], 0)}: {'met' if met else '**not met**'}).",
        ]
    lines += ["", "### How it was chosen, and what it learned", ""]
    lines += [*ours_markdown(r["ours"], "towers"), ""]
    if r["ours"].get("figure"):
        lines += [
            f"![our tower model]({r['ours']['figure']})",
            "",
            "Figure: our tower model. Top: its network: the treatments, the derived nodes "
            "PC-stable kept as parents (the overhang of the centre of mass of cubes l..k over "
            "cube l-1, |xOver_k_l|, and where cube k lands, xLand_k_l), the latent balance "
            "causes (level l balances along x or y after cube k) and the outcomes (onTop_k = "
            "onTop_(k-1) AND its stage's causes). Below: P(onTop_3 = 1) computed from the "
            "action, over two offsets with the others 0 and every drop 10 mm: the diagonal "
            "edges are the centre of mass of the cubes above a level reaching the edge of the "
            "face below.",
            "",
        ]
    lines += [
        "### The history effect, on the test towers",
        "",
        f"Both {OURS3} (the whole plan, history included) and {OURS1} (each cube alone, "
        "as if it were the first) decided every test tower, and both decisions were "
        "simulated. Where they decide differently, whose tower stood:",
        "",
        "| case | towers | 3-stack's tower stood | 1-stack's tower stood | stood without "
        "correction |",
        "|---|---|---|---|---|",
    ]
    for name, c in r["history"].items():
        lines.append(
            f"| {name} | {c['towers']:,} | {c['3-stack right']:,} | "
            f"{c['1-stack right']:,} | {c['stood without correction']:,} |"
        )
    lines += [
        "",
        "Worked examples (rule fixed before looking: towers the 1-stack model lets "
        "through cube by cube, that the 3-stack model flags, that fall uncorrected and "
        f"stand corrected; the {N_EXAMPLES} lowest sample indices):",
        "",
    ]
    for ex in r["history_examples"] or []:
        ps = ", ".join(f"cube {q['cube']} {q['p']:.2f}" for q in ex["one_stack_p"])
        lines += [
            f"- sample {ex['sample']}: "
            + ", ".join(f"{t} = {v:.4f}" for t, v in ex["values"].items())
            + ".",
            f"  1-stack p per cube: {ps} (all above epsilon); 3-stack p = "
            f"{ex['p_current']:.3f} -> {ex['p_solution']:.3f} after correction.",
            f'  `stackfix explain`: "{ex["explanation"]}"',
            "  Simulated onTop_1..3: original "
            + "/".join(map(str, ex["original_onTop"]))
            + ", corrected "
            + "/".join(map(str, ex["corrected_onTop"]))
            + ".",
        ]
        if ex.get("picture"):
            gif = ex["picture"].removesuffix(".png") + ".gif"
            lines += [
                "",
                f"  ![sample {ex['sample']}: the original tower and its correction]"
                f"({ex['picture']}) ([animation]({gif}); rendered with `mjxstack.render`, "
                "re-simulated in native MuJoCo, whose outcome is printed above each tower)",
                "",
            ]
    return lines


def print_table(r: dict[str, Any], console) -> None:
    from rich.table import Table

    t = Table(title=f"Experiment 2 (test n = {r['sizes']['test_n']:,})")
    for col in ("case", "failure % paper", "ours", "prevented paper", "ours ", "false alarms"):
        t.add_column(col)
    base = r["evaluations"][MODEL3]["baseline"]
    t.add_row("no correction", "81%", pct(base["failure_rate"]), "0%", "0%", "-")
    for name in CONDITIONS:
        p, o = PAPER[name], r["evaluations"][name]
        t.add_row(
            name,
            pct(p["failure_rate"], 0) if p else "-",
            pct(o["failure_rate"]),
            pct(p["failures_prevented"], 0) if p else "-",
            pct(o["prevented"]),
            pct(o["false_alarm_rate"]),
        )
    console.print(t)


# ----------------------------------------------------------------------------- main


def history(d) -> dict[str, Any]:
    """The history effect's table from ``search.disagreement(ours3, ours1)``: per case, the
    towers and whose tower stood (every decision was simulated)."""
    cases = {
        "3-stack flags, 1-stack does not (every cube fine alone)": d.first_only,
        "1-stack flags, 3-stack does not": d.second_only,
        "both flag, different corrections": d.both_differ,
        "all towers where they differ": d.total,
    }
    return {
        name: {
            "towers": c.towers,
            "3-stack right": c.first_stood,
            "1-stack right": c.second_stood,
            "stood without correction": c.stood_uncorrected,
        }
        for name, c in cases.items()
    }


def targets(ev: dict[str, Any]) -> dict[str, Any]:
    """The paper-model targets: failures prevented by the 3-stack model, fewer false alarms."""
    prevented = ev[MODEL3]["prevented"]
    false_alarm = ev[MODEL3]["false_alarm_rate"]
    return {
        "failures_prevented": {
            "description": f"at least {pct(TARGET_PREVENTED, 0)} of failures prevented by "
            f"{MODEL3} (paper 75%)",
            "value": prevented,
            "met": bool(prevented >= TARGET_PREVENTED),
            "value_text": f"ours {pct(prevented)}; {MODEL1} "
            f"{pct(ev[MODEL1]['prevented'])}; online {pct(ev[ONLINE]['prevented'])}",
        },
        "false_alarms": {
            "description": f"fewer false alarms than the paper "
            f"({pct(PAPER['false_alarm_rate'])} of successful towers)",
            "value": false_alarm,
            "met": bool(false_alarm < PAPER["false_alarm_rate"]),
            "value_text": f"ours {pct(false_alarm)}",
        },
    }
