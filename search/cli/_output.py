"""What ``stackfix`` prints: plain text tables, progress on stderr, rendered corrections.

Query output is a plain box table (greppable, the same at any terminal width); the closed
loop's and a model's summaries are rich tables. Progress bars go to stderr and only to a
terminal. CSV files are written by :func:`search.core.frames.write_csv`, the one CSV writer.
"""

from __future__ import annotations

import math
from contextlib import contextmanager
from pathlib import Path

import typer

__all__ = [
    "fmt_p",
    "pct",
    "print_correction",
    "print_evaluation",
    "render_correction",
    "stderr_console",
    "steps",
    "text_table",
]


def fmt_p(p) -> str:
    """A probability with its magnitude (:func:`stackfix.values.format_p`)."""
    from stackfix.values import format_p

    return format_p(p)


def pct(x) -> str:
    """A rate as a percentage with two decimals; ``n/a`` for None or NaN."""
    return "n/a" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{100 * x:.2f}%"


def stderr_console():
    from rich.console import Console

    return Console(stderr=True)


@contextmanager
def steps(total: int, quiet: bool):
    """A rich progress bar of named steps on stderr; yields ``step(description)``."""
    if quiet:
        yield lambda _name: None
        return
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    console = stderr_console()
    with Progress(
        TextColumn("{task.description}"),
        BarColumn(),
        TimeElapsedColumn(),
        console=console,
        transient=True,
        disable=not console.is_terminal,
    ) as prog:
        task = prog.add_task("starting", total=total)
        started = [False]

        def step(name: str) -> None:
            if started[0]:
                prog.advance(task)
            started[0] = True
            prog.update(task, description=name)

        yield step
        prog.update(task, completed=total)


def text_table(
    title: str, headers: list[str], rows: list[list[str]], right: frozenset[int] = frozenset()
) -> str:
    """A plain box table: query output stays greppable and the same at any terminal width."""
    widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(headers)]

    def line(cells):
        return (
            "| "
            + " | ".join(
                c.rjust(w) if i in right else c.ljust(w)
                for i, (c, w) in enumerate(zip(cells, widths, strict=True))
            )
            + " |"
        )

    rule = "+" + "+".join("-" * (w + 2) for w in widths) + "+"
    return "\n".join([title, rule, line(headers), rule, *(line(r) for r in rows), rule])


def print_correction(c, title: str, err: bool = False) -> None:
    """The paper's Table 6 row of one correction, its p and its explanation (on stderr with
    ``err``: when standard output carries a file)."""
    headers, rows = c.table_rows()
    typer.echo(text_table(title, headers, rows, frozenset({1, len(headers) - 1})), err=err)
    typer.echo(c.summary(), err=err)
    typer.echo("Explanation: " + " ".join(c.explanation), err=err)


def render_correction(c, path: Path) -> None:
    """The action and its correction, simulated and rendered side by side (mjxstack.render)."""
    import numpy as np

    from mjxstack.render import record, write_comparison
    from stackfix.variables import CUBE_TREATMENTS

    n = len(c.input) // 3
    tower = [
        [[v[f"{k}_{i}"] for k in CUBE_TREATMENTS] for i in range(1, n + 1)]
        for v in (c.input, c.corrected)
    ]
    labels = (
        f"original, P = {c.p_current:.2f}",
        f"corrected, P = {c.p_solution:.2f}" if c.changed else "no correction needed",
    )
    written = write_comparison(
        record(np.array(tower[0])),
        record(np.array(tower[1])),
        path,
        labels=labels,
        caption=" ".join(c.explanation),
    )
    typer.echo(f"rendered: {', '.join(written.values())}", err=True)


def print_evaluation(ev, record) -> None:
    """The closed loop's figures: failure rates without and with correction, and the rest."""
    from rich.console import Console
    from rich.table import Table
    from rich.text import Text

    t = Table(title=Text(f"{record['source']['kind']} on {ev.n:,} test towers ({ev.mode})"))
    t.add_column("")
    t.add_column("without correction", justify="right")
    t.add_column("with correction", justify="right")
    stages = " / ".join(str(c) for c in ev.baseline_failures_by_stage)
    t.add_row("failure rate", pct(ev.baseline_failure_rate), pct(ev.failure_rate))
    t.add_row("failures", f"{ev.baseline_failures:,}", f"{ev.failures:,}")
    t.add_row("failures by stage", stages, " / ".join(str(c) for c in ev.failures_by_stage))
    con = Console(highlight=False, soft_wrap=True, markup=False)
    con.print(t)
    con.print(
        f"failures prevented: {pct(ev.prevented)}; flagged {ev.flagged:,} towers, "
        f"re-simulated {ev.changed:,}; false alarms {ev.false_alarms:,} "
        f"({pct(ev.false_alarm_rate)} of the towers that stood); missed failures "
        f"{ev.missed_failures:,} ({pct(ev.missed_failure_rate)}); new failures "
        f"{ev.new_failures:,}; unreached {ev.unreached:,}"
    )
    if ev.conditions:
        from search.core.noise import Noise

        hand = Noise.from_json(ev.conditions["execution_noise"]).label()
        policy = Noise.from_json(ev.conditions["noise"]).label()
        con.print(
            f"every plan executed with noise {hand} (seed {ev.conditions['noise_seed']}), the "
            f"policy answering under noise {policy}; failures left: "
            f"{ev.untouched_failures:,} of towers left as planned, "
            f"{ev.failures_after_correction:,} of corrected ones"
        )
