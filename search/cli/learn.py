"""``stackfix learn`` and ``stackfix choose``: a model from a training data set.

``learn`` builds one :class:`search.LearnConfig` from its options (the paper's model by
default) and learns it; ``choose`` runs the held-out choice of ``search.select`` (learner,
thresholds, final model) with the training data's physics for the trade-off's corrections.
Both write the model with its search options, the defaults of its tables. ``--kind`` picks the
model kind (:data:`search.kinds.KINDS`; ``paper`` by default, ``table`` its old name): the
options a kind does not take are refused by its registry entry, and its configuration, learner
and held-out choice come from it.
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
from search.core.options import SearchOptions
from search.paper.config import DISCRETIZATIONS, LearnConfig

__all__ = ["choose_app", "learn_app"]

Experiment = o.choice("Experiment", EXPERIMENTS)
Discretization = o.choice("Discretization", DISCRETIZATIONS)
#: The kinds of model (:data:`search.kinds.KINDS`: the paper's, a discrete network and its
#: lookup table; the balance model, derived geometry nodes and logistic balance causes, no
#: table), and the paper's old name, ``table``.
Kind = o.choice("Kind", kinds.CHOICES)
KIND = Annotated[
    Kind,
    typer.Option(
        "--kind",
        help=" or ".join(f"{k.name} ({k.summary})" for k in kinds.KINDS.values())
        + "".join(f"; {a} is {k.name}" for k in kinds.KINDS.values() for a in k.aliases)
        + ".",
    ),
]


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
        max=10,
        help="--kind balance: the towers' height when it is not the experiment's (e.g. "
        "--experiment e2 --cubes 4).",
    ),
]


def _learn_check(name: str):
    return o.checked(lambda v: LearnConfig.check(name, v))


@o.with_options("epsilon", "target", "min_support", "tie_break")
def learn(
    data: DATA,
    out: OUT,
    experiment: EXPERIMENT = Experiment(LearnConfig.experiment),
    intervals: Annotated[
        str | None,
        typer.Option(
            "--intervals", help="Interval counts, e.g. 'xOff=5,yOff=5,dropOff=3,xOff_3=3'."
        ),
    ] = None,
    alpha: Annotated[
        float,
        typer.Option(
            "--alpha", callback=_learn_check("alpha"), help="PC-stable significance level."
        ),
    ] = LearnConfig.alpha,
    iss: Annotated[
        float,
        typer.Option("--iss", callback=_learn_check("iss"), help="BDeu imaginary sample size."),
    ] = LearnConfig.iss,
    goal: Annotated[
        str | None,
        typer.Option("--goal", help="Success, e.g. onTop_3=1; default: the last cube on top."),
    ] = None,
    discretize: Annotated[
        Discretization,
        typer.Option(
            "--discretize",
            help="quantile (bnlearn's, the paper's), interval (equal widths) or supervised "
            "(breaks that tell the most about the stage at which a tower falls).",
        ),
    ] = Discretization(LearnConfig.discretization),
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
            "--max-sx", callback=_learn_check("max_sx"), help="PC-stable: largest conditioning set."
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
    kind: KIND = Kind("paper"),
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
    exp = Experiment(experiment).value
    model_kind = kinds.get(Kind(kind).value)
    model_kind.refuse(
        "learn",
        {
            "--intervals": intervals,
            "--iss": iss != LearnConfig.iss,
            "--discretize": Discretization(discretize).value != LearnConfig.discretization,
            "--candidates": candidates is not None,
            "--structure-intervals": structure_intervals,
            "--stage-aware": stage_aware,
            "--balance": balance,
            "--min-support": options.min_support,
            "--tie-break": options.tie_break.value != "first",
            "--cubes": cubes is not None,
        },
    )
    _LEARN[model_kind.name](
        model_kind,
        data,
        out,
        exp,
        options,
        as_json,
        intervals=intervals,
        alpha=alpha,
        iss=iss,
        goal=goal,
        discretize=discretize,
        candidates=candidates,
        structure_intervals=structure_intervals,
        max_sx=max_sx,
        stage_aware=stage_aware,
        balance=balance,
        cubes=cubes,
    )


def _learn_paper(
    kind,
    data,
    out,
    exp,
    options,
    as_json,
    *,
    intervals,
    alpha,
    iss,
    goal,
    discretize,
    candidates,
    structure_intervals,
    max_sx,
    stage_aware,
    balance,
    **_,
) -> None:
    """The paper's network: one :class:`search.LearnConfig` of the options, learned."""
    import mjxstack
    from search.core.goal import parse_goal
    from search.paper.config import parse_intervals

    coarse = None
    if structure_intervals:
        text = "" if structure_intervals == "paper" else structure_intervals
        coarse = parse_intervals(text, exp)
    config = kind.config(
        exp,
        parse_intervals(intervals, exp),
        discretization=Discretization(discretize).value,
        candidates=candidates,
        structure_intervals=coarse,
        alpha=alpha,
        max_sx=max_sx,
        iss=iss,
        goal=parse_goal(goal) if goal else None,
        stage_aware=stage_aware,
        balance=balance,
    )
    with steps(5, as_json) as step:
        step("reading data set")
        frame = mjxstack.read_dataset(data)
        model, report = kind.learner(frame, config, options=options, progress=step)
        model.save(out)
    summary = _summary(
        out,
        exp,
        report,
        model,
        intervals=report.intervals,
        arcs=[list(a) for a in report.arcs],
        latent=list(model.latent),
    )
    if as_json:
        typer.echo(json.dumps(summary))
        return
    typer.echo(
        f"learned {exp} model from {report.n_rows} rows "
        f"({report.dropped.get('outcomes', 0)} dropped for non-finite simulations (<NA> "
        f"outcomes), {report.dropped.get('treatments', 0)} for missing offsets) -> {out}"
    )
    typer.echo(f"arcs ({len(report.arcs)}): " + ", ".join(f"{u} -> {v}" for u, v in report.arcs))
    typer.echo(f"goal: {model.goal}; fingerprint {model.fingerprint[:12]}")


def _summary(out, exp: str, report, model, **structure) -> dict:
    """What ``learn --json`` prints: the rows used and dropped, the structure found (the
    keyword arguments), the model's goal, options and fingerprint."""
    return {
        "model": str(out),
        "experiment": exp,
        "rows": report.n_rows,
        "dropped_rows": report.n_dropped,
        "dropped": report.dropped,
        **structure,
        "ntests": report.ntests,
        "goal": str(model.goal),
        "options": model.options.to_json(),
        "fingerprint": model.fingerprint,
    }


def _learn_balance(
    kind, data, out, exp, options, as_json, *, alpha, max_sx, goal, cubes, **_
) -> None:
    """A balance model: one :class:`search.BalanceConfig` of the options, learned."""
    import mjxstack
    from search.core.goal import parse_goal

    config = kind.config(
        exp,
        alpha=alpha,
        max_sx=2 if max_sx is None else max_sx,
        goal=parse_goal(goal) if goal else None,
        cubes=cubes,
    )
    with steps(4, as_json) as step:
        step("reading data set")
        frame = mjxstack.read_dataset(data)
        model, report = kind.learner(
            frame, config, options=options, progress=step, scene=_scene_of(data)
        )
        model.save(out)
    parents = {o_: list(ps) for o_, ps in report.parents.items()}
    summary = {"kind": "balance", **_summary(out, exp, report, model, parents=parents)}
    if as_json:
        typer.echo(json.dumps(summary))
        return
    height = f" ({model.n_cubes} cubes)" if cubes is not None else ""
    typer.echo(f"learned {exp}{height} balance model from {report.n_rows} rows -> {out}")
    for o_, ps in report.parents.items():
        typer.echo(f"  {o_} <- {', '.join(ps) or 'none'}")
    typer.echo(f"goal: {model.goal}; fingerprint {model.fingerprint[:12]}")


def _scene_of(data):
    """The cubes of a data set: its manifest's physics (a CSV or Parquet file: the default)."""
    import mjxstack
    from search.core.scene import Scene

    path = Path(data)
    if not path.is_dir():
        return Scene()
    physics = mjxstack.read_manifest(path).get("identity", {}).get("physics")
    return Scene.from_json(physics)


#: What ``learn`` runs for each kind (:data:`search.kinds.KINDS`).
_LEARN = {"paper": _learn_paper, "balance": _learn_balance}


def _grid(text: str):
    from search.paper.selection import parse_grid

    return parse_grid(text)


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
    experiment: EXPERIMENT = Experiment(LearnConfig.experiment),
    grid: _grid_option(
        "--grid",
        _grid,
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
            callback=_learn_check("max_sx"),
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
    kind: KIND = Kind("paper"),
    prevented: Annotated[
        float | None,
        typer.Option(
            "--prevented",
            help="--kind balance: the share of held-out failures to prevent (0.995 for "
            "towers, 0.999 for one cube); the flag threshold is the one with the fewest false "
            "alarms that does.",
        ),
    ] = None,
    noise: Annotated[
        list[str] | None,
        typer.Option(
            "--noise",
            callback=o.checked(_noise_levels),
            help="--kind balance: also choose the flag threshold and target for a robot's hand "
            "of this execution noise (e.g. 'xy=2mm,drop=1mm'; repeat for several levels), each "
            "on the held-out towers executed with it; stored in the model, and used by a query "
            "given --noise.",
        ),
    ] = None,
    noise_seed: Annotated[
        int,
        typer.Option(
            "--noise-seed",
            min=0,
            max=2**63 - 1,
            help="Seed of the hand's error on held-out towers.",
        ),
    ] = 0,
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
    exp = Experiment(experiment).value
    model_kind = kinds.get(Kind(kind).value)
    model_kind.refuse(
        "choose",
        {
            "--grid": grid,
            "--drop-intervals": drop_intervals,
            "--epsilon": epsilon is not None,
            "--min-supports": min_supports,
            "--prevented": prevented is not None,
            "--noise": bool(noise),
            "--noise-seed": noise_seed != 0,
            "--cubes": cubes is not None,
        },
    )
    _CHOOSE[model_kind.name](
        model_kind,
        data,
        out,
        exp,
        as_json,
        record,
        simulation,
        grid=grid,
        drop_intervals=drop_intervals,
        max_sx=max_sx,
        epsilon=epsilon,
        epsilons=epsilons,
        targets=targets,
        min_supports=min_supports,
        tradeoff_n=tradeoff_n,
        prevented=prevented,
        noises=tuple(noise or ()),
        noise_seed=noise_seed,
        cubes=cubes,
    )


def _choose_paper(
    kind, data, out, exp, as_json, record, simulation, *, grid, drop_intervals, max_sx, epsilon,
    epsilons, targets, min_supports, tradeoff_n, **_,
) -> None:  # fmt: skip
    """The paper's held-out choice (:func:`search.select`): learner, thresholds, model."""
    given = {
        "grid": grid,
        "drop_intervals": drop_intervals,
        "max_sx": max_sx,
        "epsilon": epsilon,
        "epsilons": epsilons,
        "targets": targets,
        "min_supports": min_supports,
        "tradeoff_n": tradeoff_n,
    }
    selection = kind.selection.for_experiment(
        exp, **{k: v for k, v in given.items() if v is not None}
    )
    chosen = _held_out(
        data,
        simulation,
        as_json,
        lambda train, simulate, say: kind.select(train, selection, simulate, progress=say),
    )
    if _saved(chosen, out, {"selection": selection.to_json()}, record, as_json):
        return
    point, learner = chosen.thresholds.chosen, chosen.learner
    typer.echo(
        f"learner: {learner.chosen_name} (held-out log loss "
        f"{learner.scores[learner.chosen]['log_loss']:.4f}, {len(learner.scores)} candidates)"
    )
    typer.echo(
        f"thresholds: epsilon {point.epsilon:g}, target {point.target:g}, least support "
        f"{point.min_support} ({100 * point.prevented:.2f}% prevented, "
        f"{100 * point.false_alarm_rate:.1f}% false alarms on {point.n:,} held-out towers)"
    )
    typer.echo(f"model -> {out} (fingerprint {chosen.model.fingerprint[:12]})")


def _choose_balance(
    kind, data, out, exp, as_json, record, simulation, *, max_sx, epsilons, targets, tradeoff_n,
    prevented, noises, noise_seed, cubes, **_,
) -> None:  # fmt: skip
    """A balance model's held-out choice (:func:`search.select_balance`)."""
    given = {"epsilons": epsilons, "targets": targets, "tradeoff_n": tradeoff_n}
    given |= {"prevented": prevented, "noises": noises or None, "noise_seed": noise_seed}
    selection = kind.selection.for_experiment(
        exp, **{k: v for k, v in given.items() if v is not None}
    )
    config = kind.config(exp, max_sx=2 if max_sx is None else max_sx, cubes=cubes)
    chosen = _held_out(
        data,
        simulation,
        as_json,
        lambda train, simulate, say: kind.select(train, config, selection, simulate, progress=say),
    )
    if _saved(chosen, out, {}, record, as_json):
        return
    for noise, choice in (
        (None, chosen.thresholds),
        *zip(selection.noises, chosen.noise_thresholds, strict=True),
    ):
        point = choice.chosen
        under = "" if noise is None else f" under noise {noise.label()}"
        typer.echo(
            f"thresholds{under}: epsilon {point.epsilon:g}, target {point.target:g} "
            f"({100 * point.prevented:.2f}% prevented, {100 * point.false_alarm_rate:.1f}% false "
            f"alarms on {point.n:,} held-out towers; rule: {choice.rule})"
        )
    typer.echo(f"model -> {out} (fingerprint {chosen.model.fingerprint[:12]})")


#: What ``choose`` runs for each kind (:data:`search.kinds.KINDS`).
_CHOOSE = {"paper": _choose_paper, "balance": _choose_balance}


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


def _saved(chosen, out, extra: dict, record, as_json: bool) -> bool:
    """Save the chosen model and its record; True when the record was printed as JSON."""
    from stackfix.files import atomic_write_text

    chosen.model.save(out)
    rec = {"model": str(out), **extra, **chosen.to_json()}
    if record is not None:
        atomic_write_text(record, json.dumps(rec, indent=1) + "\n")
    if as_json:
        typer.echo(json.dumps(rec))
    return as_json


learn_app = o.command(learn)
choose_app = o.command(choose)
