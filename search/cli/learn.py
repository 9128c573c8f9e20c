"""``stackfix learn`` and ``stackfix choose``: a model from a training data set.

``--kind`` picks the model kind (:data:`search.kinds.KINDS`; ``paper`` by default, ``table``
its old name). Both commands read the options given into one :class:`search.core.plugin.Flags`
(an option not given is absent, whatever its default), refuse in one line those the kind's
registry entry does not take, and call the kind's plugin: ``learn`` its
:meth:`~search.core.plugin.ModelKind.learn`, ``choose`` its held-out choice
(:meth:`~search.core.plugin.ModelKind.choose`) with the training data's physics for the
trade-off's corrections. Both write the model with its search options and print what the
plugin said of it; nothing here names a kind.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from mjxstack.experiments import EXPERIMENTS
from search import kinds
from search.cli import _options as o
from search.cli import _simulation as sim
from search.cli._output import steps
from search.core.experiments import DEFAULT_EXPERIMENT
from search.core.options import SearchOptions
from search.core.plugin import Flags
from search.core.structure import check_alpha, check_max_sx
from stackfix.limits import MAX_CUBES

__all__ = ["choose_app", "learn_app"]

Experiment = o.choice("Experiment", EXPERIMENTS)


def _kind(name: str) -> str:
    return kinds.get(name).name


#: The kind of model, any the registry holds when the command runs (:data:`search.kinds.KINDS`:
#: the paper's, a discrete network and its lookup table; the balance model, derived geometry
#: nodes and logistic balance causes, no table), and the paper's old name, ``table``.
KIND = Annotated[
    str,
    typer.Option(
        "--kind",
        callback=o.checked(_kind),
        help=" or ".join(f"{k.name} ({k.summary})" for k in kinds.KINDS.values())
        + "".join(f"; {a} is {k.name}" for k in kinds.KINDS.values() for a in k.aliases)
        + ".",
    ),
]


#: The fewest held-out towers that stood, and that failed, a choice may rest on.
MIN_EACH_OPTION = Annotated[
    int | None,
    typer.Option(
        "--min-each",
        min=0,
        help="The fewest held-out towers that stood, and that failed, a choice of thresholds "
        "may rest on (30; 0 forces a choice on any number).",
    ),
]


def _kind_check(command: str, option: str):
    """A callback: the option's value checked by the kinds that take it."""
    return o.checked(lambda v: kinds.check_option(command, option, v))


def _given(values: dict) -> dict:
    """The options given: those whose value is not None (nor False, for a flag)."""
    return {k: v for k, v in values.items() if v is not None and v is not False}


DATA = o.data_set("DATA", "Data set: mjxstack.rollout directory, .csv(.gz) or .parquet.")
OUT = o.output("Model file to write (JSON).", required=True)
EXPERIMENT = Annotated[
    Experiment, typer.Option("--experiment", help="e1 (single stack) or e2 (three-cube tower).")
]


CUBES = Annotated[
    int | None,
    typer.Option(
        "--cubes",
        min=1,
        max=MAX_CUBES,
        help=kinds.takers("learn", "--cubes")
        + "the towers' height when it is not the experiment's (e.g. "
        "--experiment e2 --cubes 4).",
    ),
]


@o.with_options("epsilon", "target", "min_support", "tie_break")
def learn(
    data: DATA,
    out: OUT,
    experiment: EXPERIMENT = Experiment(DEFAULT_EXPERIMENT),
    intervals: Annotated[
        str | None,
        typer.Option(
            "--intervals", help="Interval counts, e.g. 'xOff=5,yOff=5,dropOff=3,xOff_3=3'."
        ),
    ] = None,
    alpha: Annotated[
        float | None,
        typer.Option(
            "--alpha",
            callback=o.checked(check_alpha),
            help="PC-stable significance level (0.05).",
        ),
    ] = None,
    iss: Annotated[
        float | None,
        typer.Option(
            "--iss",
            callback=_kind_check("learn", "--iss"),
            help="BDeu imaginary sample size (1).",
        ),
    ] = None,
    goal: Annotated[
        str | None,
        typer.Option("--goal", help="Success, e.g. onTop_3=1; default: the last cube on top."),
    ] = None,
    discretize: Annotated[
        str | None,
        typer.Option(
            "--discretize",
            callback=_kind_check("learn", "--discretize"),
            help="quantile (bnlearn's, the paper's; the default), interval (equal widths) or "
            "supervised (breaks that tell the most about the stage at which a tower falls).",
        ),
    ] = None,
    candidates: Annotated[
        int | None,
        typer.Option("--candidates", help="Supervised: candidate breaks per variable (100)."),
    ] = None,
    structure_intervals: Annotated[
        str | None,
        typer.Option(
            "--structure-intervals",
            help="Learn the structure on these (coarser) quantile interval counts ('paper': the "
            "paper's), fit the CPTs on --intervals.",
        ),
    ] = None,
    max_sx: Annotated[
        int | None,
        typer.Option(
            "--max-sx",
            callback=o.checked(check_max_sx),
            help="PC-stable: largest conditioning set (the table models: none; balance: 2).",
        ),
    ] = None,
    stage_aware: Annotated[
        bool,
        typer.Option(
            "--stage-aware", help="Test onTop_k's dependencies on the towers that reached stage k."
        ),
    ] = False,
    balance: Annotated[
        bool,
        typer.Option(
            "--balance", help="onTop_k = onTop_(k-1) AND latent x/y/drop causes, fitted by EM."
        ),
    ] = False,
    kind: KIND = kinds.DEFAULT,
    cubes: CUBES = None,
    as_json: o.JSON = False,
    *,
    options: SearchOptions,
) -> None:
    """Learn a correction model: discretize, PC-stable, extend to a DAG, fit the CPTs.

    --epsilon, --target, --min-support and --tie-break are stored in the model as the
    defaults of its tables and queries. --kind balance learns a balance model instead
    (PC-stable on the derived geometry nodes, logistic balance causes): --alpha, --max-sx
    (default 2), --goal, --epsilon and --target apply to it.
    """
    import mjxstack

    model_kind = kinds.get(kind)
    given = _given(
        {
            "--intervals": intervals,
            "--alpha": alpha,
            "--iss": iss,
            "--goal": goal,
            "--discretize": discretize,
            "--candidates": candidates,
            "--structure-intervals": structure_intervals,
            "--max-sx": max_sx,
            "--stage-aware": stage_aware,
            "--balance": balance,
            "--min-support": options.min_support or None,
            "--tie-break": None if options.tie_break.value == "first" else options.tie_break,
            "--cubes": cubes,
        }
    )
    model_kind.refuse("learn", given)
    plugin = model_kind.plugin
    exp = Experiment(experiment).value
    flags = Flags(given, exp, options, _scene_of(data))
    with steps(plugin.learn_steps, as_json) as step:
        step("reading data set")
        learned = plugin.learn(mjxstack.read_dataset(data), flags, step)
        learned.model.save(out)
    if as_json:
        typer.echo(json.dumps({"model": str(out), **learned.record}))
        return
    first, *rest = learned.lines or ("learned",)
    typer.echo(f"{first} -> {out}")
    for line in rest:
        typer.echo(line)


def _scene_of(data):
    """The cubes of a data set: its manifest's physics (a CSV or Parquet file: the default)."""
    import mjxstack
    from search.core.scene import Scene

    path = Path(data)
    if not path.is_dir():
        return Scene()
    physics = mjxstack.read_manifest(path).get("identity", {}).get("physics")
    return Scene.from_json(physics)


def _values(text: str):
    from search.evaluation.tradeoff import parse_values

    return parse_values(text)


def _targets(text: str):
    from search.evaluation.tradeoff import parse_values

    return parse_values(text, targets=True)


def _noise_levels(texts: list[str]):
    from search.core.errors import InputError
    from search.core.options import SearchOptions

    levels = [SearchOptions.check("noise", t) for t in texts]
    if len(set(levels)) != len(levels):
        msg = f"--noise names the same noise level twice: {texts}"
        raise InputError(msg)
    return levels


def _grid_option(flag: str, parse, text: str):
    return Annotated[str | None, typer.Option(flag, callback=o.checked(parse), help=text)]


@sim.with_simulation(*sim.SIMULATION_OPTIONS)
def choose(
    data: o.data_set(
        "TRAIN_DATA",
        "Training towers: mjxstack.rollout directory (its physics simulates the trade-off's "
        "corrections), .csv or .parquet (default physics).",
    ),
    out: OUT,
    experiment: EXPERIMENT = Experiment(DEFAULT_EXPERIMENT),
    grid: _grid_option(
        "--grid",
        lambda v: kinds.check_option("choose", "--grid", v),
        "Candidate learners, e.g. 'interval:8,10;supervised:10'; default: the "
        "experiment's (benchmarks/README.md).",
    ) = None,
    drop_intervals: Annotated[
        int | None, typer.Option("--drop-intervals", help="Intervals of every dropOff (3).")
    ] = None,
    max_sx: Annotated[
        int | None,
        typer.Option(
            "--max-sx",
            callback=o.checked(check_max_sx),
            help="PC-stable's largest conditioning set in every candidate (2).",
        ),
    ] = None,
    epsilon: o.EPSILON = None,
    epsilons: _grid_option("--epsilons", _values, "Flag thresholds of the trade-off.") = None,
    targets: _grid_option(
        "--targets", _targets, "Correction targets ('eps': the flag threshold itself)."
    ) = None,
    min_supports: _grid_option(
        "--min-supports", _values, "Least supports of the trade-off."
    ) = None,
    tradeoff_n: Annotated[
        int | None,
        typer.Option("--tradeoff-n", min=1, help="Held-out towers simulated for the trade-off."),
    ] = None,
    min_each: MIN_EACH_OPTION = None,
    kind: KIND = kinds.DEFAULT,
    prevented: Annotated[
        float | None,
        typer.Option(
            "--prevented",
            help=kinds.takers("choose", "--prevented")
            + "the share of held-out failures to prevent (0.995 for "
            "towers, 0.999 for one cube); the flag threshold is the one with the fewest false "
            "alarms that does.",
        ),
    ] = None,
    noise: Annotated[
        list[str] | None,
        typer.Option(
            "--noise",
            callback=o.checked(_noise_levels),
            help=kinds.takers("choose", "--noise")
            + "also choose the flag threshold and target for a robot's hand "
            "of this execution noise (e.g. 'xy=2mm,drop=1mm'; repeat for several levels), each "
            "on the held-out towers executed with it; stored in the model, and used by a query "
            "given --noise.",
        ),
    ] = None,
    noise_seed: Annotated[
        int | None,
        typer.Option(
            "--noise-seed",
            min=0,
            max=2**63 - 1,
            help="Seed of the hand's error on held-out towers (0).",
        ),
    ] = None,
    cubes: CUBES = None,
    as_json: o.JSON = False,
    record: o.output(
        "Write the choices (every candidate's scores, the trade-off) as JSON.", "--record"
    ) = None,
    *,
    simulation: dict,
) -> None:
    """Choose a model on held-out training towers: the learner, its thresholds, the model.

    The learner with the lowest held-out log loss among the candidates; then the closed loop
    on held-out towers, every correction simulated, for the grid of flag thresholds, targets
    and least supports, keeping the setting that prevents the most failures at --epsilon;
    then that learner on every training tower, with those thresholds stored in the model.
    """
    model_kind = kinds.get(kind)
    given = _given(
        {
            "--grid": grid,
            "--drop-intervals": drop_intervals,
            "--max-sx": max_sx,
            "--epsilon": epsilon,
            "--epsilons": epsilons,
            "--targets": targets,
            "--min-supports": min_supports,
            "--tradeoff-n": tradeoff_n,
            "--min-each": min_each,
            "--prevented": prevented,
            "--noise": tuple(noise) if noise else None,
            "--noise-seed": noise_seed,
            "--cubes": cubes,
        }
    )
    model_kind.refuse("choose", given)
    flags = Flags(given, Experiment(experiment).value)
    chosen = _held_out(
        data,
        simulation,
        as_json,
        lambda train, simulate, say: model_kind.plugin.choose(train, flags, simulate, say),
    )
    if _saved(chosen, out, record, as_json):
        return
    for line in chosen.lines:
        typer.echo(line)
    typer.echo(f"model -> {out} (fingerprint {chosen.model.fingerprint[:12]})")


def _held_out(data, simulation: dict, as_json: bool, choose):
    """Run ``choose(train, simulate, say)`` over the training data set, corrected plans
    simulated in ``--work`` (or a temporary folder) with the data set's physics."""
    import tempfile

    import mjxstack
    import search
    from search.cli._output import stderr_console

    console = None if as_json else stderr_console()
    say = (lambda s: console.print(s, highlight=False, markup=False)) if console else None
    train = mjxstack.read_dataset(data)
    work = simulation.pop("work")
    with tempfile.TemporaryDirectory(prefix="stackfix-choose-") as tmp:
        simulate = search.DataSetSimulator(
            data,
            Path(work) if work is not None else Path(tmp),
            **simulation,
            label="held-out training towers",
            console=console,
            quiet=as_json,
        )
        return choose(train, simulate, say)


def _saved(chosen, out, record, as_json: bool) -> bool:
    """Save the chosen model (:class:`search.core.plugin.Learned`) and its record; True when
    the record was printed as JSON."""
    from stackfix.files import atomic_write_text

    chosen.model.save(out)
    rec = {"model": str(out), **chosen.record}
    if record is not None:
        atomic_write_text(record, json.dumps(rec, indent=1) + "\n")
    if as_json:
        typer.echo(json.dumps(rec))
    return as_json


learn_app = o.command(learn)
choose_app = o.command(choose)
