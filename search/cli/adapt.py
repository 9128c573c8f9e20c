"""``stackfix adapt``: a balance model adapted to new towers (another height, another cube, another
physics) with the model as the prior (:func:`search.balance.adapt.choose_prior_sd`)."""

from __future__ import annotations

import json
from typing import Annotated

import typer

from search.cli import _options as o
from search.cli import _simulation as sim

__all__ = ["app"]


def _prior_sd(value: float | None) -> float | None:
    from search.balance.adapt import check_prior_sd

    return None if value is None else check_prior_sd(value)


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
    if thresholds and prior_sd is not None:
        msg = (
            "--thresholds chooses the prior's strength on the held-out towers too; omit --prior-sd"
        )
        raise InputError(msg)
    scene = _scene_of(data)
    choice = None
    with steps(3 if prior_sd is not None else 5 + len(PRIOR_SDS), as_json) as step:
        step("reading the new towers")
        frame = mjxstack.read_dataset(data)
        if thresholds:
            adapted, done, choice = _with_thresholds(model, frame, data, scene, simulation, step)
        elif prior_sd is None:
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
        "options": adapted.options.to_json(),
        "thresholds": None if choice is None else choice.to_json(),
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
            f"{scene.label()}, predicts the held-out new towers best: its causes kept -> {out}"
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
    if choice is not None:
        c = choice.chosen
        typer.echo(
            f"thresholds: epsilon {c.epsilon:g}, target {c.target:g} ({100 * c.prevented:.2f}% "
            f"prevented, {100 * c.false_alarm_rate:.1f}% false alarms on {c.n:,} held-out new "
            f"towers; rule: {choice.rule})"
        )
    typer.echo(f"goal: {adapted.goal}; fingerprint {adapted.fingerprint[:12]}")


def _with_thresholds(model, frame, data, scene, simulation: dict, step):
    """:func:`search.balance.adapt.adapt_and_choose`, corrections simulated in ``--work``
    (or a temporary folder) with the new data's physics."""
    import tempfile
    from pathlib import Path

    import search
    from search.balance.adapt import adapt_and_choose

    work = simulation.pop("work")
    with tempfile.TemporaryDirectory(prefix="stackfix-adapt-") as tmp:
        simulate = search.DataSetSimulator(
            data, Path(work) if work is not None else Path(tmp), **simulation,
            label="held-out new towers", quiet=True,
        )  # fmt: skip
        return adapt_and_choose(model, frame, simulate, scene=scene, progress=step)


app = o.command(adapt)
