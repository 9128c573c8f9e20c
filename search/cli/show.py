"""``stackfix show``: a model's variables, intervals, DAG and options, and its figure."""

from __future__ import annotations

import json
from typing import Annotated

import typer

from search.cli import _options as o

__all__ = ["app"]


def show(
    model_path: o.MODEL,
    plot: o.output(
        "Write a PNG of the DAG and the success probability (paper Fig. 4).", "--plot"
    ) = None,
    counts: Annotated[
        bool,
        typer.Option("--counts", help="With --plot: the training rows behind each cell."),
    ] = False,
    as_json: o.JSON = False,
) -> None:
    """Variables and intervals, the DAG, and optionally a figure."""
    from search import kinds
    from search.core.sources import require_model

    model = require_model(model_path)
    kind = kinds.of_source(model)
    kind.refuse("show", {"--counts": counts})
    _SHOW[kind.name](model, kind, plot, counts, as_json)


def _show_paper(model, kind, plot, counts: bool, as_json: bool) -> None:
    """The paper's network: its variables and intervals, DAG and options, and its figure."""
    net = model.network
    info = {
        "goal": str(model.goal),
        "treatments": {t: list(model.space.labels[i]) for i, t in enumerate(model.treatments)},
        "outcomes": {o_: list(net.levels(o_)) for o_ in model.outcomes},
        "parents": {n: list(net.parents(n)) for n in net.nodes},
        "latent": list(model.latent),
        "options": model.options.to_json(),
        "fingerprint": model.fingerprint,
        "meta": model.meta,
    }
    con = _drawn_or_json(info, plot, lambda: kind.figure(model, plot, counts=counts), as_json)
    if con is None:
        return
    from rich.table import Table

    t = Table(title="variables")
    t.add_column("variable")
    t.add_column("intervals / levels")
    for n, labs in [*info["treatments"].items(), *info["outcomes"].items()]:
        t.add_row(n, "  ".join(labs))
    con.print(t)
    con.print("DAG:")
    for n, ps in info["parents"].items():
        if ps:
            con.print(f"  {n} <- {', '.join(ps)}")
    if model.latent:
        con.print(f"latent causes (never observed): {', '.join(model.latent)}")
    opts = model.options
    con.print(
        f"goal: {info['goal']}; flag at p <= {opts.epsilon:g}, correct to p > "
        f"{opts.target:g} on >= {opts.min_support} rows ({opts.tie_break.value} tie-break); "
        f"fingerprint {model.fingerprint[:12]}"
    )
    if plot is not None:
        con.print(f"figure -> {plot}")


def _drawn_or_json(info: dict, plot, draw, as_json: bool):
    """Draw the figure if one was asked for (recorded in ``info``), then print ``info`` as
    JSON (None returned) or return the console the words go to."""
    if plot is not None:
        info["plot"] = str(plot)
        info["plot_panels"] = draw().panels
    if as_json:
        typer.echo(json.dumps(info))
        return None
    from rich.console import Console

    return Console(highlight=False, soft_wrap=True, markup=False)


def _show_balance(model, kind, plot, counts: bool, as_json: bool) -> None:
    """A balance model: its structure, causes and options, and its figure (``--counts`` is
    refused by its kind)."""
    info = {
        "kind": "balance",
        "goal": str(model.goal),
        "treatments": {t: list(r) for t, r in model.ranges.items()},
        "parents": model.structure.get("parents", {}),
        "causes": [[c.to_json() for c in cs] for cs in model.stages],
        "options": model.options.to_json(),
        "fingerprint": model.fingerprint,
        "meta": model.meta,
    }
    con = _drawn_or_json(info, plot, lambda: kind.figure(model, plot), as_json)
    if con is None:
        return
    con.print("treatments (range, m): " + ", ".join(
        f"{t} [{lo:g}, {hi:g}]" for t, (lo, hi) in model.ranges.items()
    ))  # fmt: skip
    con.print("parents found by PC-stable:")
    for o_, ps in info["parents"].items():
        con.print(f"  {o_} <- {', '.join(ps) or 'none'}")
    con.print("balance causes (logistic CPDs; onTop_k = onTop_(k-1) AND its causes):")
    for cs in model.stages:
        for c in cs:
            w = ", ".join(f"{v:.4g}" for v in c.weights)
            con.print(f"  {c.name} <- {', '.join(c.parents) or '-'}  [{w}]")
    opts = model.options
    con.print(
        f"goal: {info['goal']}; flag at p <= {opts.epsilon:g}, correct to p > {opts.target:g} "
        f"by the least move; fingerprint {model.fingerprint[:12]}"
    )
    if plot is not None:
        con.print(f"figure -> {plot}")


#: What ``show`` prints for each kind (:data:`search.kinds.KINDS`).
_SHOW = {"paper": _show_paper, "balance": _show_balance}

app = o.command(show)
