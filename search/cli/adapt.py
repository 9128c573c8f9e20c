"""``stackfix adapt``: a balance model adapted to new towers (another height, another cube, another
physics) with the model as the prior (:func:`search.balance.adapt.choose_prior_sd`)."""

from __future__ import annotations

import json
from typing import Annotated

import typer

from search.cli import _options as o

__all__ = ["app"]


def _prior_sd(value: float | None) -> float | None:
    import math

    from search.core.errors import InputError

    if value is not None and not (math.isfinite(value) and value > 0):
        msg = f"--prior-sd {value!r}: expected a positive number"
        raise InputError(msg)
    return value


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
    as_json: o.JSON = False,
) -> None:
    """Adapt a balance model to new towers: their height and cubes, the model as the prior.

    The model is taken to the new towers' height and cube size, then every cause is fitted
    again on them with a Gaussian prior centred on its weights: a few towers move the weights
    only as far as they show. The flag threshold and target are the model's.
    """
    import mjxstack
    from search.balance.adapt import PRIOR_SDS, adapt_balance, choose_prior_sd
    from search.cli._output import steps
    from search.cli.learn import _scene_of
    from search.core.errors import InputError
    from search.core.sources import require_model

    model = require_model(model_path)
    if getattr(model, "kind", None) != "balance":
        msg = (
            f"{str(model_path)!r} is the paper's model; adapt takes a balance model "
            "(stackfix learn --kind balance)"
        )
        raise InputError(msg)
    scene = _scene_of(data)
    with steps(3 if prior_sd is not None else 3 + len(PRIOR_SDS), as_json) as step:
        step("reading the new towers")
        frame = mjxstack.read_dataset(data)
        if prior_sd is None:
            adapted, done = choose_prior_sd(model, frame, scene=scene, progress=step)
        else:
            adapted, done = adapt_balance(
                model, frame, scene=scene, prior_sd=prior_sd, progress=step
            )
        adapted.save(out)
    summary = {
        "model": str(out),
        "from": str(model_path),
        "from_cubes": done.from_cubes,
        "cubes": done.n_cubes,
        "scene": scene.to_json(),
        "rows": done.n_rows,
        "dropped_rows": done.n_dropped,
        "prior_sd": done.prior_sd,
        "held_out": done.held_out,
        "fingerprint": adapted.fingerprint,
    }
    if as_json:
        typer.echo(json.dumps(summary))
        return
    chosen = (
        f"chosen on {done.held_out['held_out']:,} held-out towers" if done.held_out else "as given"
    )
    if done.prior_sd == 0:
        typer.echo(
            f"the {done.from_cubes}-cube model, transferred to {done.n_cubes}-cube towers of "
            f"{scene.label()}, predicts the held-out new towers best: kept unchanged -> {out}"
        )
    else:
        typer.echo(
            f"adapted the {done.from_cubes}-cube model to {done.n_cubes}-cube towers of "
            f"{scene.label()} from {done.n_rows:,} rows (prior sd {done.prior_sd:g}, {chosen}) "
            f"-> {out}"
        )
    if done.held_out:
        losses = ", ".join(f"{k} {v:.4f}" for k, v in done.held_out["log_loss"].items())
        typer.echo(f"held-out log loss by prior sd: {losses}")
    typer.echo(f"goal: {adapted.goal}; fingerprint {adapted.fingerprint[:12]}")


app = o.command(adapt)
