"""A rich progress bar for simulations, shared by every command that simulates.

:func:`rollout_progress` yields the ``progress(done, added)`` callback that
:func:`mjxstack.run.execute` and :func:`mjxstack.resimulate` report to: ``added`` rollouts joined
the work (a stage started), ``done`` rollouts were decided. The bar shows rollouts done of the
total so far, the rate and the time left; it writes to stderr, so ``--json`` output on stdout
stays clean.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager

__all__ = ["rollout_progress"]


@contextmanager
def rollout_progress(
    label: str = "rollouts", console=None, *, enabled: bool = True
) -> Iterator[tuple[Callable[[int, int], None], Callable[[str], None]]]:
    """``(progress, log)``: the callback for the simulator and a way to print above the bar.

    With ``enabled=False`` both do nothing (quiet runs, JSON output).
    """
    if not enabled:
        yield (lambda _done, _added: None), (lambda _text: None)
        return
    from rich.console import Console
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    console = console or Console(stderr=True)
    with Progress(
        TextColumn("{task.description}", style="bold", markup=False),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("{task.fields[rate]}"),
        TimeElapsedColumn(),
        TimeRemainingColumn(),
        console=console,
        transient=False,
    ) as bar:
        task = bar.add_task(label, total=0, rate="")

        def progress(done: int, added: int) -> None:
            if added:
                bar.update(task, total=(bar.tasks[task].total or 0) + added)
            if done:
                bar.advance(task, done)
                speed = bar.tasks[task].speed
                bar.update(task, rate=f"{speed:,.0f}/s" if speed else "")

        yield progress, (lambda text: bar.console.print(text, highlight=False, markup=False))
