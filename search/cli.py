"""``stackfix``: predict, correct and explain cube-stacking actions from a learned model.

Thin commands: each parses and validates its arguments and hands the work to the library.
The command must start fast, so this module imports only the standard library, typer and
the light parts of :mod:`search`; numpy, pandas, bn and matplotlib load inside the commands
that need them, and JAX/MuJoCo never load. A query answered from a lookup table touches
nothing heavier than ``json``. Every user mistake is a one-line ``error: ...`` on stderr with
exit code 2 and no traceback.
"""

from __future__ import annotations

import csv
import functools
import io
import json
import math
import sys
from contextlib import contextmanager
from pathlib import Path
from typing import Annotated

import typer

from search.errors import InputError, is_domain_error
from search.goal import parse_assignments, parse_goal
from search.jsonfile import read_json
from search.options import DEFAULT_EPSILON, TieBreak, check_epsilon
from search.table import LookupTable, atomic_write_text


class _App(typer.Typer):
    """The typer app, with a fast lane for queries: typer's parsing alone costs more than the
    0.3 s budget of ``stackfix correct TABLE ...`` (it imports pydantic), so a plain
    predict/correct/explain command line is parsed here and runs the same implementation;
    anything else (help, unknown options, logic sampling) goes through typer."""

    def __call__(self, *args, **kwargs):
        if not args and not kwargs:
            code = _fast(sys.argv[1:])
            if code is not None:
                sys.exit(code)
        return super().__call__(*args, **kwargs)


app = _App(
    name="stackfix",
    help="Predict, explain and correct cube-stacking actions with a causal Bayesian network.",
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
)
table_app = typer.Typer(help="Build and export lookup tables.", no_args_is_help=True)
app.add_typer(table_app, name="table")

_USER_OS_ERRORS = (FileNotFoundError, IsADirectoryError, NotADirectoryError, PermissionError)


def _guard(fn):
    """Turn domain errors (ours, bn's, mjxstack's) into one line on stderr and exit code 2."""

    @functools.wraps(fn)
    def run(*args, **kwargs):
        try:
            return fn(*args, **kwargs)
        except typer.Exit:
            raise
        except Exception as exc:
            if is_domain_error(exc) or isinstance(exc, _USER_OS_ERRORS):
                text = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
                typer.echo(f"error: {text}", err=True)
                raise typer.Exit(2) from None
            raise

    return run


# ---------------------------------------------------------------- helpers
def _names(items: list[str] | None) -> list[str]:
    return [n.strip() for item in items or () for n in item.split(",") if n.strip()]


def _read_json_head(path: Path) -> dict:
    d = read_json(path, "file", InputError)
    if not isinstance(d, dict):
        msg = f"{str(path)!r} is neither a model nor a table file"
        raise InputError(msg)
    return d


def _load_source(path: Path):
    """A model file gives a CorrectionModel, a table file a LookupTable."""
    d = _read_json_head(path)
    fmt = d.get("format")
    if fmt == "stackfix.table":
        return LookupTable.from_json(d, repr(str(path)))
    if fmt == "bn.DiscreteBN":
        return _load_model(path)
    msg = f"{str(path)!r} is neither a model nor a table file (format {fmt!r})"
    raise InputError(msg)


def _load_model(path: Path):
    from search.model import load_model

    return load_model(path)


def _require_model(path: Path):
    src = _load_source(path)
    if isinstance(src, LookupTable):
        msg = f"{str(path)!r} is a lookup table; this command needs a model file"
        raise InputError(msg)
    return src


def _values(assignments: list[str] | None) -> dict[str, str]:
    vals = parse_assignments(assignments, what="value")
    if not vals:
        msg = "give the action as NAME=VALUE pairs, e.g. xOff_1=0.02 yOff_1=0 dropOff_1=0.01"
        raise InputError(msg)
    return vals


def _int_option(name: str, value, minimum: int) -> int:
    try:
        k = int(str(value))
    except ValueError:
        msg = f"{name} must be an integer, got {value!r}"
        raise InputError(msg) from None
    if k < minimum:
        msg = f"{name} must be at least {minimum}, got {k}"
        raise InputError(msg)
    return k


def _float_option(name: str, value) -> float:
    try:
        x = float(str(value))
    except ValueError:
        msg = f"{name} must be a number, got {value!r}"
        raise InputError(msg) from None
    if not math.isfinite(x):
        msg = f"{name} must be a finite number, got {value!r}"
        raise InputError(msg)
    return x


def _fmt_p(p) -> str:
    return "undefined" if p is None or (isinstance(p, float) and math.isnan(p)) else f"{p:.3f}"


@contextmanager
def _progress(total: int, quiet: bool):
    """A rich progress bar on stderr; yields ``step(description)``."""
    if quiet:
        yield lambda _name: None
        return
    from rich.console import Console
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    console = Console(stderr=True)
    with Progress(TextColumn("{task.description}"), BarColumn(), TimeElapsedColumn(),
                  console=console, transient=True, disable=not console.is_terminal) as prog:
        task = prog.add_task("starting", total=total)
        started = [False]

        def step(name: str) -> None:
            if started[0]:
                prog.advance(task)
            started[0] = True
            prog.update(task, description=name)

        yield step
        prog.update(task, completed=total)


def _text_table(title: str, headers: list[str], rows: list[list[str]], right: set[int] = frozenset()) -> str:
    """A plain box table. Query output avoids rich: importing it costs ~0.1 s of the 0.3 s
    that a table query may take in all (measured in benchmarks/README.search.md)."""
    widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(headers)]

    def line(cells):
        return "| " + " | ".join(c.rjust(w) if i in right else c.ljust(w)
                                 for i, (c, w) in enumerate(zip(cells, widths, strict=True))) + " |"

    rule = "+" + "+".join("-" * (w + 2) for w in widths) + "+"
    return "\n".join([title, rule, line(headers), rule, *(line(r) for r in rows), rule])


def _console():
    from rich.console import Console

    return Console(highlight=False, soft_wrap=True)


class _Query:
    """The options a correction query shares between predict, correct and explain."""

    def __init__(self, source, epsilon, fixed, evidence, tie_break, method, samples, seed, table):
        self.source = source
        self.method = method
        if method not in ("exact", "logic"):
            msg = f"unknown method {method!r}; known: ['exact', 'logic']"
            raise InputError(msg)
        self.epsilon = None if epsilon is None else check_epsilon(epsilon)
        self.fixed = _names(fixed) if fixed else None
        self.evidence = parse_assignments(evidence, what="evidence") if evidence else None
        self.tie_break = None if tie_break is None else TieBreak.parse(tie_break)
        self.samples = 100_000 if samples is None else _int_option("--samples", samples, 1)
        self.seed = _int_option("--seed", seed, 0)
        if table is not None:
            if isinstance(source, LookupTable):
                msg = "--table goes with a model file, not with a table"
                raise InputError(msg)
            tab = LookupTable.load(table)
            tab.check_model(source)
            self.source = tab
        if isinstance(self.source, LookupTable):
            if method != "exact":
                msg = "a lookup table holds exact answers; --method logic needs the model file"
                raise InputError(msg)
            self.source.check_options(epsilon=self.epsilon, fixed=self.fixed,
                                      evidence=self.evidence, tie_break=self.tie_break)

    @property
    def space(self):
        return self.source.space

    def correct(self, values):
        if isinstance(self.source, LookupTable):
            return self.source.lookup(values)
        import numpy as np

        from search.prevent import prevent

        return prevent(
            self.source,
            values,
            epsilon=DEFAULT_EPSILON if self.epsilon is None else self.epsilon,
            fixed=self.fixed or (),
            evidence=self.evidence,
            tie_break=self.tie_break or TieBreak.FIRST,
            method=self.method,
            n_samples=self.samples,
            rng=np.random.default_rng(self.seed),
        )


_EPSILON = Annotated[str | None, typer.Option("--epsilon", "-e", help="Success threshold in (0, 1); default 0.8, or the table's.", metavar="FLOAT")]
_FIXED = Annotated[list[str] | None, typer.Option("--fixed", help="Variables that may not change (already executed), comma-separated.")]
_EVIDENCE = Annotated[list[str] | None, typer.Option("--evidence", help="Observed outcomes, e.g. onTop_1=1.")]
_TIE = Annotated[str | None, typer.Option("--tie-break", help="Among equally close solutions: 'first' (paper) or 'best' (highest p).")]
_METHOD = Annotated[str, typer.Option("--method", help="'exact' (vectorised) or 'logic' (logic sampling, as the paper).")]
_SAMPLES = Annotated[str | None, typer.Option("--samples", help="Logic sampling: forward samples per query (default 100000).", metavar="INT")]
_SEED = Annotated[str, typer.Option("--seed", help="Logic sampling: seed of the random generator.", metavar="INT")]
_JSON = Annotated[bool, typer.Option("--json", help="Print one JSON object instead of a table.")]
_VALUES = Annotated[list[str] | None, typer.Argument(help="The action: NAME=VALUE pairs in metres, e.g. xOff_1=0.02.", show_default=False)]
_TABLE = Annotated[Path | None, typer.Option("--table", help="Answer from this lookup table (refused if built for another model).")]


# ---------------------------------------------------------------- learn
@app.command()
@_guard
def learn(
    data: Annotated[Path, typer.Argument(help="Data set: mjxstack.rollout directory, .csv(.gz) or .parquet.")],
    out: Annotated[Path, typer.Option("--out", "-o", help="Model file to write (JSON).")],
    experiment: Annotated[str, typer.Option("--experiment", help="e1 (single stack) or e2 (three-cube tower).")] = "e1",
    intervals: Annotated[str | None, typer.Option("--intervals", help="Interval counts, e.g. 'xOff=5,yOff=5,dropOff=3,xOff_3=3'.")] = None,
    alpha: Annotated[str, typer.Option("--alpha", help="PC-stable significance level in (0, 1).", metavar="FLOAT")] = "0.05",
    iss: Annotated[str, typer.Option("--iss", help="BDeu imaginary sample size (> 0).", metavar="FLOAT")] = "1.0",
    goal: Annotated[str | None, typer.Option("--goal", help="Success, e.g. onTop_3=1; default: the last cube on top.")] = None,
    as_json: _JSON = False,
) -> None:
    """Learn a correction model: discretize, PC-stable, extend to a DAG, fit the CPTs."""
    from search.model import learn as learn_model
    from search.model import parse_intervals

    per = parse_intervals(intervals, experiment)
    goal_obj = parse_goal(goal) if goal else None
    alpha_f, iss_f = _float_option("--alpha", alpha), _float_option("--iss", iss)
    if not 0 < alpha_f < 1:
        msg = f"--alpha must be in (0, 1), got {alpha}"
        raise InputError(msg)
    if not iss_f > 0:
        msg = f"--iss must be positive, got {iss}"
        raise InputError(msg)
    with _progress(5, as_json) as step:
        step("reading data set")
        import mjxstack

        frame = mjxstack.read_dataset(data)
        model, report = learn_model(frame, experiment, intervals=per, alpha=alpha_f, iss=iss_f,
                                    goal=goal_obj, progress=step)
        model.save(out)
    summary = {
        "model": str(out),
        "experiment": experiment,
        "rows": report.n_rows,
        "dropped_rows": report.n_dropped,
        "intervals": report.intervals,
        "arcs": [list(a) for a in report.arcs],
        "ntests": report.ntests,
        "goal": str(model.goal),
        "fingerprint": model.fingerprint,
    }
    if as_json:
        typer.echo(json.dumps(summary))
        return
    con = _console()
    con.print(f"learned {experiment} model from {report.n_rows} rows "
              f"({report.n_dropped} dropped: non-finite simulations) -> {out}")
    con.print(f"arcs ({len(report.arcs)}): " + ", ".join(f"{u} -> {v}" for u, v in report.arcs))
    con.print(f"goal: {model.goal}; fingerprint {model.fingerprint[:12]}")


# ---------------------------------------------------------------- predict
@app.command()
@_guard
def predict(
    source: Annotated[Path, typer.Argument(help="Model or table file.")],
    values: _VALUES = None,
    evidence: _EVIDENCE = None,
    method: _METHOD = "exact",
    samples: _SAMPLES = None,
    seed: _SEED = "0",
    table: _TABLE = None,
    as_json: _JSON = False,
) -> None:
    """Success probability of one action and the intervals it falls in."""
    _predict(source, values, evidence, method, samples, seed, table, as_json)


def _predict(source, values, evidence, method, samples, seed, table, as_json) -> None:
    q = _Query(_load_source(source), None, None, evidence, None, method, samples, seed, table)
    vals = q.space.parse_values(_values(values))
    state = q.space.state_of(vals)
    out = {"input": vals, "input_intervals": q.space.interval_labels(state), "method": method}
    if isinstance(q.source, LookupTable):
        p = float(q.source.p[q.space.flat(state)])
        out |= {"goal": str(q.source.goal), "p": None if math.isnan(p) else p, "evidence": q.source.evidence}
    elif method == "logic":
        import numpy as np

        res = q.source.sampled_p(state, q.evidence, n=q.samples, rng=np.random.default_rng(q.seed))
        out |= {"goal": str(q.source.goal), "p": res.p, "n_samples": res.n_samples,
                "n_accepted": res.n_accepted, "standard_error": res.standard_error,
                "evidence": q.evidence or {}}
    else:
        p = float(q.source.success_grid(q.evidence)[state])
        out |= {"goal": str(q.source.goal), "p": None if math.isnan(p) else p, "evidence": q.evidence or {}}
    if as_json:
        typer.echo(json.dumps(out))
        return
    rows = [[n, f"{vals[n]:g}", out["input_intervals"][n]] for n in q.space.names]
    typer.echo(_text_table(f"P({out['goal']})", ["variable", "value", "interval"], rows, {1}))
    extra = f" ({out['n_accepted']} of {out['n_samples']} samples accepted)" if method == "logic" else ""
    typer.echo(f"P({out['goal']}) = {_fmt_p(out['p'])} [{method}]{extra}")


# ---------------------------------------------------------------- correct / explain
def _print_correction(c, title: str) -> None:
    rows = []
    for n in c.input:
        sol = c.solution_intervals[n] if c.solution_intervals else c.input_intervals[n]
        mark = "*" if n in c.changed else ""
        rows.append([f"{n}{mark}", f"{c.input[n]:g}", c.input_intervals[n], sol, f"{c.corrected[n]:.6g}"])
    headers = ["variable", "input", "input interval", "solution interval", "corrected"]
    typer.echo(_text_table(title, headers, rows, {1, 4}))
    moves = f"{c.distance} interval move(s){'' if c.reached else ', epsilon not reached'}"
    typer.echo(f"current p = {_fmt_p(c.p_current)}; expected p = {_fmt_p(c.p_solution)} "
               f"(epsilon {c.epsilon:g}, {moves})")
    typer.echo("Explanation: " + " ".join(c.explanation))


def _params_csv(names, rows) -> str:
    """CSV for ``python -m mjxstack.rollout --params``: sample, offsets, then diagnostics."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["sample", *names, "p_current", "p_solution", "changed", "reached"])
    for sample, c in rows:
        w.writerow([sample, *(repr(c.corrected[n]) for n in names),
                    _fmt_p(c.p_current), _fmt_p(c.p_solution), ";".join(c.changed), int(c.reached)])
    return buf.getvalue()


def _read_batch(path: Path, names) -> list[tuple[int, dict[str, str]]]:
    try:
        with path.open(newline="", encoding="utf-8") as fh:
            reader = csv.DictReader(fh)
            header = reader.fieldnames or []
            missing = [n for n in names if n not in header]
            if missing:
                msg = f"{str(path)!r}: missing column(s) {missing}"
                raise InputError(msg)
            rows = []
            for i, row in enumerate(reader):
                raw = row.get("sample")
                try:
                    sample = int(raw) if raw not in (None, "") else i
                except ValueError:
                    msg = f"{str(path)!r}: sample {raw!r} in row {i + 1} is not an integer"
                    raise InputError(msg) from None
                rows.append((sample, {n: row[n] for n in names}))
    except FileNotFoundError:
        msg = f"input file {str(path)!r} does not exist"
        raise InputError(msg) from None
    except (UnicodeDecodeError, csv.Error) as exc:
        msg = f"cannot read {str(path)!r} as CSV ({exc})"
        raise InputError(msg) from None
    if not rows:
        msg = f"{str(path)!r} has no rows"
        raise InputError(msg)
    return rows


@app.command()
@_guard
def correct(
    source: Annotated[Path, typer.Argument(help="Model or table file.")],
    values: _VALUES = None,
    epsilon: _EPSILON = None,
    fixed: _FIXED = None,
    evidence: _EVIDENCE = None,
    tie_break: _TIE = None,
    method: _METHOD = "exact",
    samples: _SAMPLES = None,
    seed: _SEED = "0",
    table: _TABLE = None,
    input_csv: Annotated[Path | None, typer.Option("--input", help="CSV of many actions (xOff_i, yOff_i, dropOff_i[, sample]).")] = None,
    out: Annotated[Path | None, typer.Option("--out", "-o", help="Write corrected actions as a CSV for `mjxstack.rollout --params`.")] = None,
    as_json: _JSON = False,
) -> None:
    """Predict and prevent (Algorithm 2): the closest correction that makes the action succeed."""
    _correct(source, values, epsilon, fixed, evidence, tie_break, method, samples, seed, table,
             input_csv, out, as_json)


def _correct(source, values, epsilon, fixed, evidence, tie_break, method, samples, seed, table,
             input_csv, out, as_json) -> None:
    q = _Query(_load_source(source), epsilon, fixed, evidence, tie_break, method, samples, seed, table)
    names = q.space.names
    if input_csv is not None:
        if values:
            msg = "give either NAME=VALUE pairs or --input FILE.csv, not both"
            raise InputError(msg)
        if out is None:
            msg = "--input needs --out FILE.csv for the corrected actions"
            raise InputError(msg)
        rows = []
        for i, (sample, raw) in enumerate(_read_batch(input_csv, names)):
            try:
                rows.append((sample, q.correct(raw)))
            except InputError as exc:
                msg = f"{str(input_csv)!r} row {i + 1}: {exc}"
                raise InputError(msg) from None
        atomic_write_text(out, _params_csv(names, rows))
        n_fix = sum(1 for _, c in rows if c.changed)
        summary = {"rows": len(rows), "corrected": n_fix,
                   "unreached": sum(1 for _, c in rows if not c.reached), "out": str(out)}
        typer.echo(json.dumps(summary) if as_json else
                   f"{len(rows)} actions, {n_fix} corrected, {summary['unreached']} cannot reach epsilon -> {out}")
        return
    c = q.correct(_values(values))
    if out is not None:
        atomic_write_text(out, _params_csv(names, [(0, c)]))
    if as_json:
        typer.echo(json.dumps(c.to_json()))
    else:
        _print_correction(c, f"Correction for {c.goal}")


@app.command()
@_guard
def explain(
    source: Annotated[Path, typer.Argument(help="Model or table file.")],
    values: _VALUES = None,
    epsilon: _EPSILON = None,
    fixed: _FIXED = None,
    evidence: _EVIDENCE = None,
    tie_break: _TIE = None,
    table: _TABLE = None,
    as_json: _JSON = False,
) -> None:
    """Contrastive explanation of a failed action: what differs from the closest success."""
    _explain(source, values, epsilon, fixed, evidence, tie_break, table, as_json)


def _explain(source, values, epsilon, fixed, evidence, tie_break, table, as_json) -> None:
    q = _Query(_load_source(source), epsilon, fixed, evidence, tie_break, "exact", None, "0", table)
    c = q.correct(_values(values))
    keys = ("input", "input_intervals", "p_current", "solution_intervals", "p_solution", "changed", "explanation")
    obj = {k: v for k, v in c.to_json().items() if k in keys}
    if not c.needs_correction:
        # A failure the model predicted to succeed: there is no contrast to draw.
        obj["explanation"] = (f"The model expected this action to succeed (P({c.goal}) = "
                              f"{_fmt_p(c.p_current)} > {c.epsilon:g}); it cannot explain the failure.")
    if as_json:
        typer.echo(json.dumps(obj))
    else:
        typer.echo(obj["explanation"])


# ---------------------------------------------------------------- tables
@table_app.command("build")
@_guard
def table_build(
    model_path: Annotated[Path, typer.Argument(metavar="MODEL", help="Model file.")],
    out: Annotated[Path, typer.Option("--out", "-o", help="Table file to write (JSON).")],
    epsilon: Annotated[str, typer.Option("--epsilon", "-e", help="Success threshold in (0, 1).", metavar="FLOAT")] = str(DEFAULT_EPSILON),
    fixed: _FIXED = None,
    evidence: _EVIDENCE = None,
    tie_break: Annotated[str, typer.Option("--tie-break", help="'first' (paper) or 'best'.")] = "first",
    as_json: _JSON = False,
) -> None:
    """Build the lookup table: p, correction, its p and distance for every treatment state."""
    from search.table import build_table

    eps = check_epsilon(epsilon)
    tie = TieBreak.parse(tie_break)
    ev = parse_assignments(evidence, what="evidence")
    with _progress(4, as_json) as step:
        step("loading model")
        model = _require_model(model_path)
        tab = build_table(model, epsilon=eps, fixed=_names(fixed), evidence=ev, tie_break=tie, progress=step)
        step("writing table")
        tab.save(out)
    n_ok = sum(1 for i in range(tab.n_states) if tab.distance[i] == 0 and tab.reached[i])
    n_unreached = tab.n_states - sum(tab.reached)
    summary = {"table": str(out), "states": tab.n_states, "successful": n_ok,
               "unreached": n_unreached, "epsilon": eps, "fixed": list(tab.fixed),
               "evidence": tab.evidence, "tie_break": tie.value}
    if as_json:
        typer.echo(json.dumps(summary))
    else:
        typer.echo(f"{tab.n_states} states ({n_ok} above epsilon {eps:g}, {n_unreached} cannot reach it) -> {out}")


@table_app.command("export")
@_guard
def table_export(
    table_path: Annotated[Path, typer.Argument(metavar="TABLE", help="Table file.")],
    fmt: Annotated[str, typer.Option("--format", "-f", help="csv or json (one object per state).")] = "csv",
    out: Annotated[Path | None, typer.Option("--out", "-o", help="Output file; default: TABLE with .csv / .rows.json.")] = None,
) -> None:
    """Export a table as CSV or row-wise JSON."""
    if fmt not in ("csv", "json"):
        msg = f"unknown format {fmt!r}; known: ['csv', 'json']"
        raise InputError(msg)
    tab = LookupTable.load(table_path)
    dest = out or table_path.with_suffix(".csv" if fmt == "csv" else ".rows.json")
    tab.export(dest, fmt)
    typer.echo(f"{tab.n_states} states -> {dest}")


# ---------------------------------------------------------------- show
@app.command()
@_guard
def show(
    model_path: Annotated[Path, typer.Argument(metavar="MODEL", help="Model file.")],
    plot: Annotated[Path | None, typer.Option("--plot", help="Write a PNG of the DAG and the success CPT (paper Fig. 4).")] = None,
    as_json: _JSON = False,
) -> None:
    """Variables and intervals, the DAG, and optionally a figure."""
    model = _require_model(model_path)
    net = model.network
    info = {
        "goal": str(model.goal),
        "treatments": {t: list(model.space.labels[i]) for i, t in enumerate(model.treatments)},
        "outcomes": {o: list(net.levels(o)) for o in model.outcomes},
        "parents": {n: list(net.parents(n)) for n in net.nodes},
        "fingerprint": model.fingerprint,
        "meta": model.meta,
    }
    if plot is not None:
        from search.plots import plot_model

        plot_model(model, plot)
        info["plot"] = str(plot)
    if as_json:
        typer.echo(json.dumps(info))
        return
    from rich.table import Table

    con = _console()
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
    con.print(f"goal: {info['goal']}; fingerprint {model.fingerprint[:12]}")
    if plot is not None:
        con.print(f"figure -> {plot}")


# ---------------------------------------------------------------- fast lane
_FAST_VALUE_OPTS = {
    "predict": {"--evidence": "evidence", "--table": "table"},
    "correct": {"--epsilon": "epsilon", "-e": "epsilon", "--fixed": "fixed", "--evidence": "evidence",
                "--tie-break": "tie_break", "--table": "table", "--input": "input_csv",
                "--out": "out", "-o": "out"},
    "explain": {"--epsilon": "epsilon", "-e": "epsilon", "--fixed": "fixed", "--evidence": "evidence",
                "--tie-break": "tie_break", "--table": "table"},
}
_LIST_OPTS = {"fixed", "evidence"}
_PATH_OPTS = {"table", "input_csv", "out"}


def _fast_args(argv: list[str]) -> tuple[str, dict] | None:
    """Parse a plain query command line; None for anything the fast lane does not handle."""
    if len(argv) < 2 or argv[0] not in _FAST_VALUE_OPTS or argv[1].startswith("-"):
        return None
    allowed = _FAST_VALUE_OPTS[argv[0]]
    kw: dict = {"source": Path(argv[1]), "values": [], "as_json": False}
    i = 2
    while i < len(argv):
        arg = argv[i]
        if arg == "--json":
            kw["as_json"] = True
        elif arg.startswith("-"):
            name, eq, value = arg.partition("=")
            if name not in allowed:
                return None
            if not eq:
                i += 1
                if i >= len(argv):
                    return None
                value = argv[i]
            key = allowed[name]
            if key in _LIST_OPTS:
                kw.setdefault(key, []).append(value)
            elif key in kw:
                return None
            else:
                kw[key] = Path(value) if key in _PATH_OPTS else value
        else:
            kw["values"].append(arg)
        i += 1
    return argv[0], kw


def _fast(argv: list[str]) -> int | None:
    parsed = _fast_args(argv)
    if parsed is None:
        return None
    command, kw = parsed
    defaults = {"epsilon": None, "fixed": None, "evidence": None, "tie_break": None, "table": None}
    try:
        if command == "predict":
            _guard(_predict)(kw["source"], kw["values"], kw.get("evidence"), "exact", None, "0",
                             kw.get("table"), kw["as_json"])
        elif command == "correct":
            args = defaults | {"input_csv": None, "out": None} | kw
            _guard(_correct)(args["source"], args["values"], args["epsilon"], args["fixed"],
                             args["evidence"], args["tie_break"], "exact", None, "0", args["table"],
                             args["input_csv"], args["out"], args["as_json"])
        else:
            args = defaults | kw
            _guard(_explain)(args["source"], args["values"], args["epsilon"], args["fixed"],
                             args["evidence"], args["tie_break"], args["table"], args["as_json"])
    except typer.Exit as exc:
        return exc.exit_code
    return 0


def main() -> None:  # pragma: no cover - console entry for `python -m search.cli`
    app()


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
