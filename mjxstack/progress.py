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

    Parameters
    ----------
    label : str
        The bar's description.
    console : rich.console.Console, optional
        Where the bar is drawn; default: a console on stderr.
    enabled : bool
        Whether to draw a bar at all.

    Yields
    ------
    (progress, log) : tuple of callables
        ``progress(done, added)``, to pass as the ``progress`` of :func:`mjxstack.simulate`,
        :func:`mjxstack.resimulate` or :func:`mjxstack.run.execute`: ``added`` rollouts
        joined the total, ``done`` rollouts were decided. ``log(text)`` prints a line above
        the bar. The bar stays on the console when the block ends.

    Examples
    --------
    >>> import io
    >>> from rich.console import Console
    >>> out = io.StringIO()
    >>> with rollout_progress("towers", Console(file=out, width=80)) as (progress, log):
    ...     progress(0, 3)  # a stage of 3 rollouts starts
    ...     progress(2, 0)  # 2 of them are decided
    ...     log("stage 1: 2 of 3 decided")
    ...     progress(1, 0)
    >>> lines = out.getvalue().splitlines()
    >>> lines[0], lines[1].startswith("towers"), "3/3" in lines[1]
    ('stage 1: 2 of 3 decided', True, True)
    >>> with rollout_progress(enabled=False) as (progress, log):
    ...     progress(0, 3)  # draws nothing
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
