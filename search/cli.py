"""``stackfix``: learn, predict, correct, explain and evaluate cube-stacking actions.

Thin typer commands: each declares and bounds its options in its signature, then hands the work
to the library. Options typer can check (types, ranges, choices) are typer's errors, with its
usage line and exit code 2; a domain error of the library (a bad variable name, a damaged file)
is one ``error: ...`` line on stderr with exit code 2, never a traceback. JAX and MuJoCo load
only in ``evaluate``, the one command that simulates; the fast query path for a robot is the
Python API (:class:`search.LookupTable`), not this command line.
"""

from __future__ import annotations

import functools
import json
import math
import sys
from contextlib import contextmanager
from enum import StrEnum
from pathlib import Path
from typing import Annotated

import typer

from search.errors import InputError
from search.goal import parse_goal
from search.options import TieBreak
from search.sources import load_source, require_model
from search.table import LookupTable
from stackfix.assignments import parse_assignments as _parse_assignments
from stackfix.cli import OneLineErrorsGroup
from stackfix.errors import StackfixError
from stackfix.files import atomic_write_text

app = typer.Typer(
    cls=OneLineErrorsGroup,
    name="stackfix",
    help="Predict, explain and correct cube-stacking actions with a causal Bayesian network.",
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
)
table_app = typer.Typer(help="Build and export lookup tables.", no_args_is_help=True)
app.add_typer(table_app, name="table")

_USER_OS_ERRORS = (FileNotFoundError, IsADirectoryError, NotADirectoryError, PermissionError)


class Method(StrEnum):
    EXACT = "exact"  # the vectorised exact grid
    LOGIC = "logic"  # logic sampling per query, as the paper


class Experiment(StrEnum):
    E1 = "e1"
    E2 = "e2"


class ExportFormat(StrEnum):
    CSV = "csv"
    JSON = "json"


class Discretization(StrEnum):
    QUANTILE = "quantile"
    INTERVAL = "interval"
    SUPERVISED = "supervised"


class TableFormat(StrEnum):
    JSON = "json"
    BINARY = "binary"


class Cluster(StrEnum):
    LOCAL = "local"
    RAY = "ray"


class Backend(StrEnum):
    MJX = "mjx"
    NATIVE = "native"


def _guard(fn):
    """Turn domain errors (any :class:`stackfix.StackfixError`) into one line, exit code 2."""

    @functools.wraps(fn)
    def run(*args, **kwargs):
        try:
            return fn(*args, **kwargs)
        except (StackfixError, *_USER_OS_ERRORS) as exc:
            text = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            typer.echo(f"error: {text}", err=True)
            raise typer.Exit(2) from None

    return run


def _open_unit(ctx: typer.Context, param: typer.CallbackParam, value: float | None):
    """Refuse a value outside the open interval (0, 1) (typer has closed ranges only)."""
    if value is not None and not (math.isfinite(value) and 0 < value < 1):
        msg = f"{value} is not in the open interval (0, 1)"
        raise typer.BadParameter(msg, ctx=ctx, param=param)
    return value


def _positive(ctx: typer.Context, param: typer.CallbackParam, value: float):
    if not (math.isfinite(value) and value > 0):
        msg = f"{value} is not a positive number"
        raise typer.BadParameter(msg, ctx=ctx, param=param)
    return value


# ---------------------------------------------------------------- shared options
_EPSILON = Annotated[
    float | None,
    typer.Option(
        "--epsilon",
        "-e",
        callback=_open_unit,
        help="Success threshold in (0, 1): a plan with P(goal) <= epsilon is corrected; "
        "default 0.8, or the table's.",
    ),
]
_TARGET = Annotated[
    float | None,
    typer.Option(
        "--target",
        callback=_open_unit,
        help="Correct a flagged plan to the closest state with P(goal) > target (>= epsilon); "
        "default: the model's, or epsilon.",
    ),
]
_MIN_SUPPORT = Annotated[
    int | None,
    typer.Option(
        "--min-support",
        min=0,
        help="Correct only to states whose CPT cells rest on at least this many training "
        "rows; default: the model's, or 0.",
    ),
]
_FIXED = Annotated[
    list[str] | None,
    typer.Option(
        "--fixed", help="Variables that may not change (already executed), comma-separated."
    ),
]
_EVIDENCE = Annotated[
    list[str] | None, typer.Option("--evidence", help="Observed outcomes, e.g. onTop_1=1.")
]
_TIE = Annotated[
    TieBreak | None,
    typer.Option(
        "--tie-break", help="Among equally close solutions: 'first' (paper) or 'best' (highest p)."
    ),
]
_METHOD = Annotated[
    Method,
    typer.Option(
        "--method", help="'exact' (vectorised) or 'logic' (logic sampling, as the paper)."
    ),
]
#: Logic sampling holds its samples in memory: a bound keeps a query to seconds and GBs.
MAX_SAMPLES = 10_000_000
_SAMPLES = Annotated[
    int,
    typer.Option(
        "--samples",
        min=1,
        max=MAX_SAMPLES,
        help=f"Logic sampling: forward samples per query (at most {MAX_SAMPLES:,}).",
    ),
]
_RENDER = Annotated[
    Path | None,
    typer.Option(
        "--render",
        help="Simulate (native MuJoCo) and render the action and its correction side by side: "
        "a GIF, with a PNG of their final states beside it.",
    ),
]
_CLIP = Annotated[
    bool,
    typer.Option(
        "--clip",
        help="Move values outside their variable's range to its nearest end (default: refuse).",
    ),
]
_SEED = Annotated[
    int, typer.Option("--seed", min=0, max=2**64 - 1, help="Logic sampling: seed of the generator.")
]
_JSON = Annotated[bool, typer.Option("--json", help="Print one JSON object instead of a table.")]
_VALUES = Annotated[
    list[str] | None,
    typer.Argument(
        help="The action: NAME=VALUE pairs in metres, e.g. xOff_1=0.02.", show_default=False
    ),
]
_TABLE = Annotated[
    Path | None,
    typer.Option(
        "--table", help="Answer from this lookup table (refused if built for another model)."
    ),
]
_SOURCE = Annotated[Path, typer.Argument(metavar="SOURCE", help="Model or table file.")]


# ---------------------------------------------------------------- helpers
def parse_assignments(items, *, what: str):
    return _parse_assignments(items, what=what, error=InputError)


def _names(items: list[str] | None) -> list[str]:
    return [n.strip() for item in items or () for n in item.split(",") if n.strip()]


def _values(assignments: list[str] | None) -> dict[str, str]:
    vals = parse_assignments(assignments, what="value")
    if not vals:
        msg = "give the action as NAME=VALUE pairs, e.g. xOff_1=0.02 yOff_1=0 dropOff_1=0.01"
        raise InputError(msg)
    return vals


def _fmt_p(p) -> str:
    return "undefined" if p is None or (isinstance(p, float) and math.isnan(p)) else f"{p:.3f}"


def _pct(x) -> str:
    return "n/a" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{100 * x:.2f}%"


def _stderr_console():
    from rich.console import Console

    return Console(stderr=True)


@contextmanager
def _steps(total: int, quiet: bool):
    """A rich progress bar of named steps on stderr; yields ``step(description)``."""
    if quiet:
        yield lambda _name: None
        return
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    console = _stderr_console()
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


def _text_table(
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


class _Query:
    """The options a query shares between predict, correct and explain."""

    def __init__(
        self,
        source: Path,
        *,
        epsilon=None,
        target=None,
        min_support=None,
        fixed=None,
        evidence=None,
        tie_break=None,
        method=Method.EXACT,
        samples=100_000,
        seed=0,
        table: Path | None = None,
        clip: bool = False,
    ) -> None:
        self.source = load_source(source)
        self.clip = clip
        self.method = Method(method)
        self.epsilon, self.target, self.min_support = epsilon, target, min_support
        self.fixed = _names(fixed) if fixed else None
        self.evidence = parse_assignments(evidence, what="evidence") if evidence else None
        self.tie_break = tie_break
        self.samples, self.seed = samples, seed
        if table is not None:
            if isinstance(self.source, LookupTable):
                msg = "--table goes with a model file, not with a table"
                raise InputError(msg)
            tab = LookupTable.load(table)
            tab.check_model(self.source)
            self.source = tab
        if isinstance(self.source, LookupTable):
            if self.method is not Method.EXACT:
                msg = "a lookup table holds exact answers; --method logic needs the model file"
                raise InputError(msg)
            self.source.check_options(
                epsilon=self.epsilon,
                target=self.target,
                min_support=self.min_support,
                fixed=self.fixed,
                evidence=self.evidence,
                tie_break=self.tie_break,
            )

    @property
    def space(self):
        return self.source.space

    def batch_table(self) -> LookupTable:
        """The lookup table that answers this query's options (built when given a model)."""
        if isinstance(self.source, LookupTable):
            return self.source
        if self.method is not Method.EXACT:
            msg = "batch correction reads exact answers; --method logic takes one action"
            raise InputError(msg)
        from search.table import build_table

        return build_table(
            self.source,
            epsilon=self.epsilon,
            target=self.target,
            min_support=self.min_support,
            tie_break=self.tie_break,
            fixed=self.fixed or (),
            evidence=self.evidence,
        )

    def correct(self, values):
        if isinstance(self.source, LookupTable):
            return self.source.lookup(values, self.clip)
        import numpy as np

        from search.prevention import prevent

        return prevent(
            self.source,
            values,
            epsilon=self.epsilon,
            target=self.target,
            min_support=self.min_support,
            fixed=self.fixed or (),
            evidence=self.evidence,
            tie_break=self.tie_break,
            method=self.method.value,
            n_samples=self.samples,
            rng=np.random.default_rng(self.seed),
            clip=self.clip,
        )


# ---------------------------------------------------------------- learn
@app.command()
@_guard
def learn(
    data: Annotated[
        Path,
        typer.Argument(
            metavar="DATA", help="Data set: mjxstack.rollout directory, .csv(.gz) or .parquet."
        ),
    ],
    out: Annotated[Path, typer.Option("--out", "-o", help="Model file to write (JSON).")],
    experiment: Annotated[
        Experiment, typer.Option("--experiment", help="e1 (single stack) or e2 (three-cube tower).")
    ] = Experiment.E1,
    intervals: Annotated[
        str | None,
        typer.Option(
            "--intervals", help="Interval counts, e.g. 'xOff=5,yOff=5,dropOff=3,xOff_3=3'."
        ),
    ] = None,
    alpha: Annotated[
        float,
        typer.Option(
            "--alpha", callback=_open_unit, help="PC-stable significance level in (0, 1)."
        ),
    ] = 0.05,
    iss: Annotated[
        float, typer.Option("--iss", callback=_positive, help="BDeu imaginary sample size (> 0).")
    ] = 1.0,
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
    ] = Discretization.QUANTILE,
    candidates: Annotated[
        int | None,
        typer.Option(
            "--candidates", min=2, help="Supervised: candidate breaks per variable (default 100)."
        ),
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
        typer.Option("--max-sx", min=0, help="PC-stable: largest conditioning set tried."),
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
            "--balance",
            help="onTop_k = onTop_(k-1) AND latent x/y/drop causes, fitted by EM.",
        ),
    ] = False,
    epsilon: _EPSILON = None,
    target: _TARGET = None,
    min_support: _MIN_SUPPORT = None,
    tie_break: _TIE = None,
    as_json: _JSON = False,
) -> None:
    """Learn a correction model: discretize, PC-stable, extend to a DAG, fit the CPTs.

    --epsilon, --target, --min-support and --tie-break are stored in the model as the
    defaults of its tables and queries.
    """
    import mjxstack
    from search.learn_config import LearnConfig, parse_intervals
    from search.learning import learn as learn_model
    from search.options import SearchOptions

    coarse = None
    if structure_intervals:
        text = "" if structure_intervals == "paper" else structure_intervals
        coarse = parse_intervals(text, experiment.value)
    config = LearnConfig(
        experiment.value,
        parse_intervals(intervals, experiment.value),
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
    options = SearchOptions().replace(
        epsilon=epsilon, target=target, min_support=min_support, tie_break=tie_break
    )
    with _steps(5, as_json) as step:
        step("reading data set")
        frame = mjxstack.read_dataset(data)
        model, report = learn_model(frame, config, options=options, progress=step)
        model.save(out)
    summary = {
        "model": str(out),
        "experiment": experiment.value,
        "rows": report.n_rows,
        "dropped_rows": report.n_dropped,
        "dropped": report.dropped,
        "intervals": report.intervals,
        "arcs": [list(a) for a in report.arcs],
        "ntests": report.ntests,
        "goal": str(model.goal),
        "latent": list(model.latent),
        "options": model.options.to_json(),
        "fingerprint": model.fingerprint,
    }
    if as_json:
        typer.echo(json.dumps(summary))
        return
    typer.echo(
        f"learned {experiment.value} model from {report.n_rows} rows "
        f"({report.dropped.get('outcomes', 0)} dropped for non-finite simulations (<NA> "
        f"outcomes), {report.dropped.get('treatments', 0)} for missing offsets) -> {out}"
    )
    typer.echo(f"arcs ({len(report.arcs)}): " + ", ".join(f"{u} -> {v}" for u, v in report.arcs))
    typer.echo(f"goal: {model.goal}; fingerprint {model.fingerprint[:12]}")


# ---------------------------------------------------------------- predict
@app.command()
@_guard
def predict(
    source: _SOURCE,
    values: _VALUES = None,
    evidence: _EVIDENCE = None,
    method: _METHOD = Method.EXACT,
    samples: _SAMPLES = 100_000,
    seed: _SEED = 0,
    table: _TABLE = None,
    clip: _CLIP = False,
    as_json: _JSON = False,
) -> None:
    """Success probability of one action and the intervals it falls in."""
    q = _Query(source, evidence=evidence, method=method, samples=samples, seed=seed, table=table)
    vals = q.space.parse_values(_values(values), clip)
    state = q.space.state_of(vals)
    out = {
        "input": vals,
        "input_intervals": q.space.interval_labels(state),
        "method": q.method.value,
        "goal": str(q.source.goal),
    }
    if isinstance(q.source, LookupTable):
        p = float(q.source.p[q.space.flat(state)])
        out |= {"p": None if math.isnan(p) else p, "evidence": q.source.evidence}
    elif q.method is Method.LOGIC:
        import numpy as np

        res = q.source.sampled_p(state, q.evidence, n=samples, rng=np.random.default_rng(seed))
        out |= {
            "p": res.p,
            "n_samples": res.n,
            "n_accepted": res.n_accepted,
            "standard_error": res.standard_error,
            "evidence": q.evidence or {},
        }
    else:
        p = float(q.source.success_grid(q.evidence)[state])
        out |= {"p": None if math.isnan(p) else p, "evidence": q.evidence or {}}
    if as_json:
        typer.echo(json.dumps(out))
        return
    rows = [[n, f"{vals[n]:g}", out["input_intervals"][n]] for n in q.space.names]
    typer.echo(
        _text_table(f"P({out['goal']})", ["variable", "value", "interval"], rows, frozenset({1}))
    )
    extra = (
        f" ({out['n_accepted']} of {out['n_samples']} samples accepted)"
        if q.method is Method.LOGIC
        else ""
    )
    typer.echo(f"P({out['goal']}) = {_fmt_p(out['p'])} [{q.method.value}]{extra}")


# ---------------------------------------------------------------- correct / explain
def _print_correction(c, title: str) -> None:
    rows = []
    for n in c.input:
        sol = c.solution_intervals[n] if c.solution_intervals else c.input_intervals[n]
        mark = "*" if n in c.changed else ""
        rows.append(
            [f"{n}{mark}", f"{c.input[n]:g}", c.input_intervals[n], sol, f"{c.corrected[n]:.6g}"]
        )
    headers = ["variable", "input", "input interval", "solution interval", "corrected"]
    typer.echo(_text_table(title, headers, rows, frozenset({1, 4})))
    moves = f"{c.distance} interval move(s){'' if c.reached else ', epsilon not reached'}"
    typer.echo(
        f"current p = {_fmt_p(c.p_current)}; expected p = {_fmt_p(c.p_solution)} "
        f"(epsilon {c.epsilon:g}, {moves})"
    )
    typer.echo("Explanation: " + " ".join(c.explanation))


def _read_csv(path: Path):
    """A CSV of actions as a pandas frame (one-line errors for missing or unreadable files)."""
    from stackfix.csvfile import read_csv

    return read_csv(path, "input file", InputError)


def _render_correction(c, path: Path) -> None:
    """The action and its correction, simulated and rendered side by side (mjxstack.render)."""
    import numpy as np

    from mjxstack.render import record, write_comparison
    from stackfix.variables import KINDS

    n = len(c.input) // 3
    tower = [
        [[v[f"{k}_{i}"] for k in KINDS] for i in range(1, n + 1)] for v in (c.input, c.corrected)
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


def _frame_of(row: dict):
    import pandas as pd

    return pd.DataFrame([row])


@app.command()
@_guard
def correct(
    source: _SOURCE,
    values: _VALUES = None,
    epsilon: _EPSILON = None,
    target: _TARGET = None,
    min_support: _MIN_SUPPORT = None,
    fixed: _FIXED = None,
    evidence: _EVIDENCE = None,
    tie_break: _TIE = None,
    method: _METHOD = Method.EXACT,
    samples: _SAMPLES = 100_000,
    seed: _SEED = 0,
    table: _TABLE = None,
    input_csv: Annotated[
        Path | None,
        typer.Option("--input", help="CSV of many actions (xOff_i, yOff_i, dropOff_i[, sample])."),
    ] = None,
    out: Annotated[
        Path | None,
        typer.Option(
            "--out", "-o", help="Write corrected actions as a CSV for `mjxstack.rollout --params`."
        ),
    ] = None,
    clip: _CLIP = False,
    render: _RENDER = None,
    as_json: _JSON = False,
) -> None:
    """Predict and prevent (Algorithm 2): the closest correction that makes the action succeed."""
    q = _Query(
        source,
        epsilon=epsilon,
        target=target,
        min_support=min_support,
        fixed=fixed,
        evidence=evidence,
        tie_break=tie_break,
        method=method,
        samples=samples,
        seed=seed,
        table=table,
        clip=clip,
    )
    if input_csv is not None:
        if values:
            msg = "give either NAME=VALUE pairs or --input FILE.csv, not both"
            raise InputError(msg)
        if out is None:
            msg = "--input needs --out FILE.csv for the corrected actions"
            raise InputError(msg)
        from search.batch import correct_frame, write_csv

        try:
            fixed_frame = correct_frame(q.batch_table(), _read_csv(input_csv), clip)
        except InputError as exc:
            msg = f"{str(input_csv)!r}: {exc}"
            raise InputError(msg) from None
        write_csv(fixed_frame, out)
        summary = {
            "rows": len(fixed_frame),
            "corrected": int((fixed_frame["changed"] != "").sum()),
            "unreached": int((fixed_frame["reached"] == 0).sum()),
            "out": str(out),
        }
        typer.echo(
            json.dumps(summary)
            if as_json
            else f"{summary['rows']} actions, {summary['corrected']} corrected, "
            f"{summary['unreached']} cannot reach the target -> {out}"
        )
        return
    c = q.correct(_values(values))
    if render is not None:
        _render_correction(c, render)
    if out is not None:
        row = {
            "sample": 0,
            **c.corrected,
            "p_current": c.p_current,
            "p_solution": c.p_solution,
            "changed": ";".join(c.changed),
            "reached": int(c.reached),
        }
        atomic_write_text(out, _frame_of(row).to_csv(index=False, float_format="%.17g"))
    if as_json:
        typer.echo(json.dumps(c.to_json()))
    else:
        _print_correction(c, f"Correction for {c.goal}")


@app.command()
@_guard
def explain(
    source: _SOURCE,
    values: _VALUES = None,
    epsilon: _EPSILON = None,
    target: _TARGET = None,
    min_support: _MIN_SUPPORT = None,
    fixed: _FIXED = None,
    evidence: _EVIDENCE = None,
    tie_break: _TIE = None,
    table: _TABLE = None,
    clip: _CLIP = False,
    render: _RENDER = None,
    as_json: _JSON = False,
) -> None:
    """Contrastive explanation of a failed action: what differs from the closest success."""
    q = _Query(
        source,
        epsilon=epsilon,
        target=target,
        min_support=min_support,
        fixed=fixed,
        evidence=evidence,
        tie_break=tie_break,
        table=table,
        clip=clip,
    )
    c = q.correct(_values(values))
    if render is not None:
        _render_correction(c, render)
    keys = (
        "input",
        "input_intervals",
        "p_current",
        "solution_intervals",
        "p_solution",
        "changed",
        "explanation",
    )
    obj = {k: v for k, v in c.to_json().items() if k in keys}
    if not c.needs_correction:
        # A failure the model predicted to succeed: there is no contrast to draw.
        obj["explanation"] = (
            f"The model expected this action to succeed (P({c.goal}) = "
            f"{_fmt_p(c.p_current)} > {c.epsilon:g}); it cannot explain the "
            "failure."
        )
    typer.echo(json.dumps(obj) if as_json else obj["explanation"])


# ---------------------------------------------------------------- tables
@table_app.command("build")
@_guard
def table_build(
    model_path: Annotated[Path, typer.Argument(metavar="MODEL", help="Model file.")],
    out: Annotated[Path, typer.Option("--out", "-o", help="Table file to write.")],
    epsilon: _EPSILON = None,
    target: _TARGET = None,
    min_support: _MIN_SUPPORT = None,
    fixed: _FIXED = None,
    evidence: _EVIDENCE = None,
    tie_break: _TIE = None,
    fmt: Annotated[
        TableFormat | None,
        typer.Option(
            "--format",
            help="json or binary (memory-mapped); default: binary above 250,000 states.",
        ),
    ] = None,
    as_json: _JSON = False,
) -> None:
    """Build the lookup table: p, correction, its p and distance for every treatment state.

    Options left out are the model's own (the ones chosen for it when it was learned).
    """
    from search.table import build_table

    ev = parse_assignments(evidence, what="evidence")
    with _steps(4, as_json) as step:
        step("loading model")
        model = require_model(model_path)
        tab = build_table(
            model,
            epsilon=epsilon,
            target=target,
            min_support=min_support,
            fixed=_names(fixed),
            evidence=ev,
            tie_break=tie_break,
            progress=step,
        )
        step("writing table")
        written = tab.save(out, fmt.value if fmt else None)
    import numpy as np

    n_ok = int(np.sum(np.asarray(tab.p) > tab.epsilon))
    n_unreached = int(tab.n_states - np.count_nonzero(tab.reached))
    summary = {
        "table": str(out),
        "format": written,
        "states": tab.n_states,
        "above_epsilon": n_ok,
        "unreached": n_unreached,
        "options": tab.options.to_json(),
        "fixed": list(tab.fixed),
        "evidence": tab.evidence,
    }
    typer.echo(
        json.dumps(summary)
        if as_json
        else f"{tab.n_states:,} states ({n_ok:,} above epsilon {tab.epsilon:g}, {n_unreached:,} "
        f"cannot reach target {tab.target:g}) -> {out} ({written})"
    )


@table_app.command("export")
@_guard
def table_export(
    table_path: Annotated[Path, typer.Argument(metavar="TABLE", help="Table file.")],
    fmt: Annotated[
        ExportFormat, typer.Option("--format", "-f", help="csv or json (one object per state).")
    ] = ExportFormat.CSV,
    out: Annotated[
        Path | None,
        typer.Option("--out", "-o", help="Output file; default: TABLE with .csv / .rows.json."),
    ] = None,
) -> None:
    """Export a table as CSV or row-wise JSON."""
    tab = LookupTable.load(table_path)
    dest = out or table_path.with_suffix(".csv" if fmt is ExportFormat.CSV else ".rows.json")
    tab.export(dest, fmt.value)
    typer.echo(f"{tab.n_states} states -> {dest}")


# ---------------------------------------------------------------- show
@app.command()
@_guard
def show(
    model_path: Annotated[Path, typer.Argument(metavar="MODEL", help="Model file.")],
    plot: Annotated[
        Path | None,
        typer.Option(
            "--plot", help="Write a PNG of the DAG and the success probability (paper Fig. 4)."
        ),
    ] = None,
    counts: Annotated[
        bool,
        typer.Option("--counts", help="With --plot: the training rows behind each cell."),
    ] = False,
    as_json: _JSON = False,
) -> None:
    """Variables and intervals, the DAG, and optionally a figure."""
    model = require_model(model_path)
    net = model.network
    info = {
        "goal": str(model.goal),
        "treatments": {t: list(model.space.labels[i]) for i, t in enumerate(model.treatments)},
        "outcomes": {o: list(net.levels(o)) for o in model.outcomes},
        "parents": {n: list(net.parents(n)) for n in net.nodes},
        "latent": list(model.latent),
        "options": model.options.to_json(),
        "fingerprint": model.fingerprint,
        "meta": model.meta,
    }
    if plot is not None:
        from search.plots import plot_model

        drawn = plot_model(model, plot, counts=counts)
        info["plot"] = str(plot)
        info["plot_panels"] = drawn.panels
    if as_json:
        typer.echo(json.dumps(info))
        return
    from rich.console import Console
    from rich.table import Table

    con = Console(highlight=False, soft_wrap=True, markup=False)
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


# ---------------------------------------------------------------- evaluate
@app.command()
@_guard
def evaluate(
    source: _SOURCE,
    test_data: Annotated[
        Path,
        typer.Argument(
            metavar="TEST_DATA", help="Test towers: mjxstack.rollout directory, .csv or .parquet."
        ),
    ],
    online: Annotated[
        bool,
        typer.Option(
            "--online",
            help="Correct cube by cube, given the cubes placed and their outcomes "
            "(needs the model file).",
        ),
    ] = False,
    backend: Annotated[
        Backend | None,
        typer.Option("--backend", help="Simulator of the corrections; default: the test data's."),
    ] = None,
    workers: Annotated[
        int, typer.Option("--workers", min=0, help="Simulation processes (0: one per core).")
    ] = 0,
    batch: Annotated[int, typer.Option("--batch", min=1, help="Lanes simulated together.")] = 256,
    cluster: Annotated[
        Cluster,
        typer.Option("--cluster", help="Where corrections are simulated: local or ray tasks."),
    ] = "local",
    work: Annotated[
        Path | None,
        typer.Option(
            "--work",
            help="Keep the re-simulated data sets here (resumable); default: a temporary folder.",
        ),
    ] = None,
    out: Annotated[
        Path | None, typer.Option("--out", "-o", help="Write the results as JSON.")
    ] = None,
    towers: Annotated[
        Path | None,
        typer.Option(
            "--towers", help="Write one row per test tower (flag, corrected plan, outcomes) as CSV."
        ),
    ] = None,
    as_json: _JSON = False,
) -> None:
    """Closed loop: predict every test tower, correct, re-simulate the corrections, score."""
    from search.closed_loop import evaluate_files

    ev, record = evaluate_files(
        source,
        test_data,
        online=online,
        backend=backend.value if backend else None,
        workers=workers,
        batch=batch,
        work=work,
        cluster=Cluster(cluster).value,
        console=None if as_json else _stderr_console(),
        quiet=as_json,
    )
    if out is not None:
        atomic_write_text(out, json.dumps(record, indent=2) + "\n")
    if towers is not None:
        atomic_write_text(towers, ev.towers.to_csv(index=False, float_format="%.17g"))
    if as_json:
        typer.echo(json.dumps(record))
        return
    _print_evaluation(ev, record)


def _print_evaluation(ev, record) -> None:
    from rich.console import Console
    from rich.table import Table
    from rich.text import Text

    t = Table(title=Text(f"{record['source']['kind']} on {ev.n:,} test towers ({ev.mode})"))
    t.add_column("")
    t.add_column("without correction", justify="right")
    t.add_column("with correction", justify="right")
    stages = " / ".join(str(c) for c in ev.baseline_failures_by_stage)
    t.add_row("failure rate", _pct(ev.baseline_failure_rate), _pct(ev.failure_rate))
    t.add_row("failures", f"{ev.baseline_failures:,}", f"{ev.failures:,}")
    t.add_row("failures by stage", stages, " / ".join(str(c) for c in ev.failures_by_stage))
    con = Console(highlight=False, soft_wrap=True, markup=False)
    con.print(t)
    con.print(
        f"failures prevented: {_pct(ev.prevented)}; flagged {ev.flagged:,} towers, "
        f"re-simulated {ev.changed:,}; false alarms {ev.false_alarms:,} "
        f"({_pct(ev.false_alarm_rate)} of the towers that stood); missed failures "
        f"{ev.missed_failures:,} ({_pct(ev.missed_failure_rate)}); new failures "
        f"{ev.new_failures:,}; unreached {ev.unreached:,}"
    )


def main() -> None:  # pragma: no cover - console entry for `python -m search.cli`
    app()


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
