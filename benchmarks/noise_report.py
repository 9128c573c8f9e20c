"""The results of ``benchmarks/noise.py`` as a section of an experiment's page and a figure.

:func:`render_section` writes the section from the record (``noise_<experiment>.json``);
:func:`splice` puts it into the page between its markers (replacing the one there, or before
"## Provenance"), so that a page written by the experiment's driver and the noise study agree;
the drivers' reports call :func:`section_for` to keep it when they write the page again.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from benchmarks.experiment_common import pct

__all__ = ["render_section", "section_for", "splice", "write_figure"]

START = "<!-- noise section: written by benchmarks/noise.py -->"
END = "<!-- end of the noise section -->"
POLICIES = ("paper", "ours, chosen without noise", "ours", "ours online")
TARGETS = {
    "e2": {
        "ours": ("0.002", 0.995, 0.45),
        "ours online": ("0.002", 0.998, 0.30),
        "ours@1mm": ("0.001", 0.997, 0.30),
    },
    "e1": {"ours": ("0.002", 0.999, 0.30)},
}


def _row(name: str, ev: dict[str, Any] | None) -> str:
    if ev is None:
        return f"| {name} | - | - | - | - | - | - |"
    cause = ev.get("failures_by_cause") or {
        "untouched": ev["failures"] - ev["failures_after_correction"],
        "corrected": ev["failures_after_correction"],
    }
    return (
        f"| {name} | {pct(ev['failure_rate'], 2)} | **{pct(ev['prevented'], 2)}** | "
        f"{pct(ev['false_alarm_rate'])} | {ev['new_failures']} | "
        f"{cause.get('untouched', '-')} / {cause.get('corrected', '-')} | {ev['changed']:,} |"
    )


def _met(value: float | None, goal: float, at_least: bool) -> str:
    if value is None:
        return "-"
    ok = value >= goal if at_least else value <= goal
    return "met" if ok else "**not met**"


def render_section(r: dict[str, Any]) -> str:
    """The Markdown section of the noise study (no markers)."""
    exp = r["experiment"]
    levels = r["levels"]
    lines = [
        "## Under the robot's execution noise",
        "",
        "A robot places a cube with an error of a millimetre or two. Every plan, corrected or "
        "not, is executed with the same draws of the hand's error (independent Gaussian errors "
        f"of every xOff/yOff of standard deviation sigma, and of every dropOff of "
        f"{1000 * r['drop_sd']:g} mm, never below the 5 mm floor; noise seed "
        f"{r['noise_seeds']['test']} for the test towers), so the policies are compared in "
        "pairs. *Prevented* counts against the noisy uncorrected towers; *false alarms* are the "
        "towers flagged among those that stood uncorrected under the same draws; *left* splits "
        "the failures after correction into towers left as planned and corrected ones.",
        "",
        "Ours under noise answers P(goal | planned action, noise), the expectation over the "
        "executed action (assumed-density filtering over the Gaussian of the executed action, "
        "`search.balance.noise_kernels`; its error against Monte Carlo is in "
        "`benchmarks/README.md`), and corrects a flagged plan until that P passes the target; "
        "its flag threshold and target for each sigma were chosen on held-out training towers "
        "executed with that noise (noise seed "
        f"{r['noise_seeds']['held_out']}), by the rule of the noise-free choice, and are stored "
        "in the committed model (`stackfix correct MODEL ... --noise xy=2mm,drop=1mm` uses them). "
        "Online, each cube is re-planned before its drop from where the cubes placed really "
        "landed, with the noise for the cubes still to come.",
        "",
    ]
    for label, level in levels.items():
        sigma = 1000 * level["xy"]
        lines += [
            f"### sigma {sigma:g} mm (xy), {1000 * level['drop']:g} mm (drop): "
            f"{level['n']:,} test towers",
            "",
            "| policy | failure % | prevented | false alarms | new failures | left: as planned / "
            "corrected | changed |",
            "|---|---|---|---|---|---|---|",
        ]
        base = next(iter(level["policies"].values()))["baseline"]
        lines.append(f"| no correction | {pct(base['failure_rate'], 2)} | 0% | - | - | - | 0 |")
        for name in POLICIES:
            if name in level["policies"]:
                lines.append(_row(name, level["policies"][name]))
        choice = r["choice"]["choices"].get(label)
        if choice:
            c = choice["chosen"]
            lines += [
                "",
                f"Chosen for this noise on {choice['held_out_towers']:,} held-out training "
                f"towers: epsilon {c['epsilon']:g}, target {c['target']:g} "
                f"({pct(c['prevented'], 2)} prevented, {pct(c['false_alarm_rate'])} false "
                "alarms there).",
            ]
        lines.append("")
    nf = r["noise_free"]
    lines += [
        f"### Without noise (the page above: its {nf['ours']['n']:,} test towers of the same seed)",
        "",
        "| policy | failure % | prevented | false alarms | new failures | left: as planned / "
        "corrected | changed |",
        "|---|---|---|---|---|---|---|",
        _row("paper", nf["paper"]),
        _row("ours", nf["ours"]),
        *([_row("ours online", nf["ours online"])] if nf.get("ours online") else []),
        "",
    ]
    lines += _targets(exp, r)
    if r.get("figure"):
        lines += [
            f"![prevented against sigma]({Path(r['figure']).name})",
            "",
            "Figure: failures prevented against the standard deviation of the executed offsets "
            "(drops 1 mm), for the paper's model, ours as chosen without noise, and ours under "
            "the noise (whole plan and online).",
            "",
        ]
    lines.append(f"Command: `{r['command']}`; wall time {r['wall_s']:.0f} s.")
    return "\n".join(lines) + "\n"


def _targets(exp: str, r: dict[str, Any]) -> list[str]:
    out = ["Targets (the issue's):", ""]
    for key, (xy, prevented, alarms) in TARGETS.get(exp, {}).items():
        policy = key.split("@")[0]
        level = next((lv for lv in r["levels"].values() if f"{lv['xy']:g}" == xy), None)
        ev = level["policies"].get(policy) if level else None
        got_p = ev["prevented"] if ev else None
        got_fa = ev["false_alarm_rate"] if ev else None
        out.append(
            f"- {policy} at sigma {1000 * float(xy):g} mm: >= {100 * prevented:g}% prevented "
            f"({pct(got_p, 2)}: {_met(got_p, prevented, True)}), <= {100 * alarms:g}% false "
            f"alarms ({pct(got_fa)}: {_met(got_fa, alarms, False)})"
        )
    return [*out, ""]


def splice(page: str, section: str) -> str:
    """``page`` with the noise section in it (replacing one there, else before Provenance)."""
    block = f"{START}\n{section.rstrip()}\n{END}\n"
    if START in page and END in page:
        head, rest = page.split(START, 1)
        return head + block + rest.split(END, 1)[1].lstrip("\n")
    marker = "## Provenance"
    if marker in page:
        head, tail = page.split(marker, 1)
        return head + block + "\n" + marker + tail
    return page.rstrip() + "\n\n" + block


def section_for(results: Path, experiment: str) -> str:
    """The noise section of an experiment's page with its markers, or "" without a record."""
    path = Path(results) / f"noise_{experiment}.json"
    if not path.exists():
        return ""
    r = json.loads(path.read_text(encoding="utf-8"))
    return f"{START}\n{render_section(r).rstrip()}\n{END}\n\n"


def write_figure(r: dict[str, Any], path: Path) -> str:
    """Prevented against sigma for each policy (sigma 0 from the noise-free evaluations)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from stackfix.files import atomic_write

    nf = r["noise_free"]
    zero = {
        "paper": nf["paper"],
        "ours, chosen without noise": nf["ours"],
        "ours": nf["ours"],
        "ours online": nf.get("ours online"),
    }
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    for name in POLICIES:
        xs, ys = [0.0], [zero[name]["prevented"] if zero.get(name) else None]
        for level in r["levels"].values():
            ev = level["policies"].get(name)
            if ev is not None:
                xs.append(1000 * level["xy"])
                ys.append(ev["prevented"])
        pts = [(x, 100 * y) for x, y in zip(xs, ys, strict=True) if y is not None]
        if len(pts) > 1:
            ax.plot(*zip(*pts, strict=True), marker="o", label=name)
    ax.set_xlabel("sigma of the executed xOff, yOff (mm); dropOff 1 mm")
    ax.set_ylabel("failures prevented (%)")
    ax.set_title(f"{r['experiment'].upper()}: prevention under execution noise")
    ax.grid(alpha=0.3)
    ax.legend(loc="lower left")
    fig.tight_layout()
    atomic_write(path, lambda tmp: fig.savefig(tmp, format="png", dpi=110))
    plt.close(fig)
    return str(path)
