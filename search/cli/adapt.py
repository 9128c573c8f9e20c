"""``stackfix adapt``: a model adapted to new towers (another height, another cube, another
physics) with the model as the prior, by its kind's plugin
(:meth:`search.core.plugin.ModelKind.adapt`; the balance model's is
:func:`search.balance.adapt.choose_prior_sd`, a kind that cannot adapt refuses)."""

from __future__ import annotations

import json
from typing import Annotated

import typer

from search.cli import _options as o
from search.cli import _simulation as sim
from search.cli.learn import MIN_EACH_OPTION

__all__ = ["app"]


def _prior_sd(value: float | None) -> float | None:
    from search import kinds

    return None if value is None else kinds.check_option("adapt", "--prior-sd", value)


@sim.with_simulation(*sim.SIMULATION_OPTIONS)
def adapt(
    model_path: o.MODEL,
    data: o.data_set(
        "NEW_DATA",
        "New towers: mjxstack.rollout directory (its cubes are the scene), .csv or .parquet.",
    ),
    out: o.output("Adapted model file to write (JSON).", required=True),
    prior_sd: Annotated[
        float | None,
        typer.Option(
            "--prior-sd",
            callback=o.checked(_prior_sd),
            help="How far the new towers may move each weight (in units of its parent's "
            "spread); default: chosen on a held-out fifth of them (0.1, 0.3, 1, 3, 10).",
        ),
    ] = None,
    thresholds: Annotated[
        bool,
        typer.Option(
            "--thresholds",
            help="Choose the flag threshold and target again on the held-out fifth of the new "
            "towers (the closed loop, every correction simulated with NEW_DATA's physics).",
        ),
    ] = False,
    min_each: MIN_EACH_OPTION = None,
    as_json: o.JSON = False,
    *,
    simulation: dict,
) -> None:
    """Adapt a balance model to new towers: their height and cubes, the model as the prior.

    The model is taken to the new towers' height and cube size, then every cause is fitted
    again on them with a Gaussian prior centred on its weights: a few towers move the weights
    only as far as they show. The flag threshold and target are the model's, or with
    --thresholds chosen again on the held-out new towers.
    """
    import tempfile
    from pathlib import Path

    import mjxstack
    import search
    from search import kinds
    from search.cli._output import steps
    from search.cli.learn import _scene_of
    from search.core.errors import InputError
    from search.core.plugin import Flags
    from search.core.sources import require_model

    model = require_model(model_path)
    if thresholds and prior_sd is not None:
        msg = (
            "--thresholds chooses the prior's strength on the held-out towers too; omit --prior-sd"
        )
        raise InputError(msg)
    if min_each is not None and not thresholds:
        msg = "--min-each bounds the choice of --thresholds; give --thresholds too"
        raise InputError(msg)
    given = {"--prior-sd": prior_sd, "--thresholds": thresholds or None, "--min-each": min_each}
    flags = Flags({k: v for k, v in given.items() if v is not None}, scene=_scene_of(data))
    kind = kinds.of_source(model)
    if not kind.adapts:
        takers = " or ".join(k.name for k in kinds.KINDS.values() if k.adapts)
        msg = f"{str(model_path)!r} is a {kind.name} model; adapt takes a {takers} model"
        raise InputError(msg)
    plugin = kind.plugin
    work = simulation.pop("work")
    with tempfile.TemporaryDirectory(prefix="stackfix-adapt-") as tmp:
        simulate = search.DataSetSimulator(
            data, Path(work) if work is not None else Path(tmp), **simulation,
            label="held-out new towers", quiet=True,
        )  # fmt: skip
        with steps(plugin.adapt_steps(flags), as_json) as step:
            step("reading the new towers")
            frame = mjxstack.read_dataset(data)
            adapted = plugin.adapt(model, frame, flags, simulate, step)
            adapted.model.save(out)
    if as_json:
        typer.echo(json.dumps({"model": str(out), "from": str(model_path), **adapted.record}))
        return
    first, *rest = adapted.lines
    typer.echo(f"{first} -> {out}")
    for line in rest:
        typer.echo(line)


app = o.command(adapt)
