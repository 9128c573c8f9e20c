"""``python -m mjxstack.rollout``: simulate a data set of cube stacks or towers.

Examples::

    python -m mjxstack.rollout --experiment e1 --n 40000 --seed 1 --out data/e1-train
    python -m mjxstack.rollout --experiment e2 --n 800000 --seed 2 --out data/e2-train
    python -m mjxstack.rollout --params corrected.csv --out data/e1-corrected

Rerunning the same command continues an interrupted run; a different command onto an
existing data set is refused unless ``--force``.  Bad input is a one-line error, exit code 2
(the contract of :mod:`stackfix.cli`); the choices and defaults are the library's (``Job``,
``PhysicsConfig``, ``BACKENDS``, ``CLUSTERS``, ``FORMATS``, ``EXPERIMENTS``).
"""

from __future__ import annotations

import json
import math
import sys
from dataclasses import fields
from enum import StrEnum
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.table import Table
from rich.text import Text

from mjxstack.config import PhysicsConfig, default_physics, reference_physics
from mjxstack.dataset import FORMATS
from mjxstack.errors import ConfigError
from mjxstack.experiments import EXPERIMENTS
from mjxstack.progress import rollout_progress
from mjxstack.run import CLUSTERS, Job, execute, prepare
from mjxstack.simulate import BACKENDS
from stackfix.assignments import parse_assignments
from stackfix.cli import OneLineErrorsCommand
from stackfix.limits import CUBE_SIZES

app = typer.Typer(
    add_completion=False,
    pretty_exceptions_enable=False,
    help="Simulate cube-stacking data sets with MuJoCo MJX (or native MuJoCo).",
)
err = Console(stderr=True, markup=False)

#: The defaults of a job and of the physics, as the library defines them.
JOB = {f.name: f.default for f in fields(Job)}
PHYSICS = {f.name: f.default for f in fields(PhysicsConfig)}


def _choice(name: str, values) -> type[StrEnum]:
    return StrEnum(name, {v.upper(): v for v in values})


Experiment = _choice("Experiment", EXPERIMENTS)
Backend = _choice("Backend", BACKENDS)
Format = _choice("Format", FORMATS)
Cluster = _choice("Cluster", CLUSTERS)
#: The named physics: the measured default and the high-fidelity reference.
PRESETS = {"default": default_physics, "reference": reference_physics}
Preset = _choice("Preset", PRESETS)


def _cube_edge(value: float) -> float:
    """A cube edge in the range the simulation takes (a NaN named as such, not as too large)."""
    lo, hi = CUBE_SIZES
    if not (math.isfinite(value) and lo <= value <= hi):
        msg = f"{value!r}: expected a finite cube edge in [{lo:g}, {hi:g}] m"
        raise typer.BadParameter(msg)
    return value


@app.command(cls=OneLineErrorsCommand)
def main(
    out: Annotated[Path, typer.Option(help="Output data set directory.")] = Path("data/e1"),
    experiment: Annotated[
        Experiment,
        typer.Option(help="Sampling design: e1 (single stack) or e2 (three-cube tower)."),
    ] = Experiment(JOB["experiment"]),
    n: Annotated[int, typer.Option(help="Number of samples (towers).")] = JOB["n"],
    seed: Annotated[int, typer.Option(help="Seed; sample i depends only on (seed, i).")] = JOB[
        "seed"
    ],
    cubes: Annotated[
        int | None,
        typer.Option(help="Upper cubes per tower (default: the experiment's, 1 for e1, 3 for e2)."),
    ] = None,
    dist: Annotated[
        list[str] | None,
        typer.Option(
            help="Override a distribution, e.g. 'xOff=normal(0,0.01)' or "
            "'dropOff_2=uniform(0.005,0.05)'. Repeatable, each name once."
        ),
    ] = None,
    params: Annotated[
        Path | None,
        typer.Option(
            help="CSV/Parquet of offsets to simulate (columns xOff_i, yOff_i, dropOff_i[, sample]) "
            "instead of sampling."
        ),
    ] = None,
    backend: Annotated[Backend, typer.Option(help="mjx or native.")] = Backend(JOB["backend"]),
    batch: Annotated[
        int, typer.Option(help="Lanes simulated together (the default measured fastest).")
    ] = JOB["batch"],
    part_size: Annotated[int, typer.Option(help="Rows per written part.")] = JOB["part_size"],
    fmt: Annotated[Format, typer.Option("--format", help="parquet or csv.")] = Format(JOB["fmt"]),
    workers: Annotated[int, typer.Option(help="Worker processes (0: one per core).")] = JOB[
        "workers"
    ],
    cluster: Annotated[
        Cluster,
        typer.Option(
            help="local (this machine's worker processes) or ray (one Ray task per part, on "
            "RAY_ADDRESS or a local Ray instance)."
        ),
    ] = Cluster(JOB["cluster"]),
    physics_preset: Annotated[
        Preset,
        typer.Option(
            "--physics",
            help="default (5 ms, Newton 6 iterations: the measured choice) or reference "
            "(1 ms, Newton 100 iterations: the high-fidelity check).",
        ),
    ] = Preset("default"),
    cube_size: Annotated[
        float,
        typer.Option(
            help=f"Edge of every cube (m), {CUBE_SIZES[0]:g} to {CUBE_SIZES[1]:g}.",
            callback=_cube_edge,
        ),
    ] = PHYSICS["cube_size"],
    cube_mass: Annotated[
        float, typer.Option(help="Mass of every cube (kg).", min=0.001, max=100.0)
    ] = PHYSICS["cube_mass"],
    friction: Annotated[float, typer.Option(help="Cube friction coefficient.")] = PHYSICS[
        "friction"
    ],
    time_limit: Annotated[
        float, typer.Option(help="Seconds per stage at most.", min=0.2, max=600.0)
    ] = PHYSICS["time_limit"],
    free_base: Annotated[
        bool, typer.Option(help="Make CubeDown a free body on the table.")
    ] = PHYSICS["free_base"],
    force: Annotated[
        bool, typer.Option(help="Replace an existing data set of another command.")
    ] = False,
    json_out: Annotated[bool, typer.Option("--json", help="Print the summary as JSON.")] = False,
) -> None:
    """Simulate a data set and print its summary."""
    parse_assignments(
        dist, what="distribution", example="xOff=normal(0,0.01)", split=False, error=ConfigError
    )
    physics = PRESETS[Preset(physics_preset).value]().replace(
        friction=friction,
        time_limit=time_limit,
        free_base=free_base,
        cube_size=cube_size,
        cube_mass=cube_mass,
    )
    job = Job(
        out=str(out),
        experiment=Experiment(experiment).value,
        n=None if params else n,
        seed=seed,
        cubes=cubes,
        dists=tuple(dist or ()),
        params_file=str(params) if params else None,
        physics=physics,
        backend=Backend(backend).value,
        batch=batch,
        part_size=part_size,
        fmt=Format(fmt).value,
        workers=workers,
        force=force,
        cluster=Cluster(cluster).value,
    )
    try:
        prepared = prepare(job)
        with rollout_progress("rollouts", err) as (progress, log):
            summary = execute(*prepared, progress=progress, log=log)
    except KeyboardInterrupt:
        err.print("interrupted: finished parts are kept; rerun the same command to resume")
        raise typer.Exit(130) from None
    if json_out:
        typer.echo(json.dumps(summary, indent=2))
    else:
        print_summary(summary, out)


def print_summary(s: dict, out: Path) -> None:
    console = Console(markup=False)
    table = Table(title=Text(f"{s['rows']} towers of {s['cubes']} cube(s) in {out}"))
    for col in (
        "stage",
        "reached",
        "onTop=1",
        "success rate",
        "conditional",
        "share of failures",
        "unsettled",
        "non-finite",
        "inside",
    ):
        table.add_column(col, justify="right")
    for st in s["stages"]:
        table.add_row(
            str(st["stage"]),
            str(st["reached"]),
            str(st["success"]),
            f"{st['success_rate']:.1%}",
            f"{st['conditional_success_rate']:.1%}",
            f"{st['share_of_failures']:.1%}",
            str(st["unsettled"]),
            str(st["nonfinite"]),
            str(st["interpenetrating"]),
        )
    console.print(table)
    console.print(f"failure rate (tower not complete): {s['failure_rate']:.1%}")
    if s["simulated_rows"]:
        console.print(
            f"simulated {s['simulated_rows']} towers in {s['wall_s']:.1f} s: "
            f"{s['rollouts_per_s']:,.0f} towers/s, {s['env_steps_per_s']:,.0f} "
            "env-steps/s (compilation included)"
        )
    else:
        console.print("nothing to simulate: the data set was already complete")


if __name__ == "__main__":
    app(prog_name=f"{Path(sys.executable).name} -m mjxstack.rollout")
