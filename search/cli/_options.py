"""The option vocabulary of ``stackfix``: every option written once, checked by the library.

Each option's type, choices and default come from the library (``search``, ``mjxstack``), and
its value is checked by the library's own rule (:meth:`search.SearchOptions.check`,
:meth:`search.LearnConfig.check`), so a command line and a Python call refuse the same values
with the same words. Choices are enums made from the library's tuples (:func:`choice`); the
query options reach a command as one :class:`search.Query` (:func:`with_query`).
"""

from __future__ import annotations

import functools
import inspect
import os
from collections.abc import Callable, Iterable
from enum import StrEnum
from pathlib import Path
from typing import Annotated, Any

import typer

from search.core.errors import InputError
from search.core.options import SearchOptions, TieBreak
from search.core.query import METHODS, Query
from stackfix.assignments import parse_assignments, parse_names
from stackfix.cli import declare_output, one_command
from stackfix.errors import StackfixError
from stackfix.files import STDOUT, not_regular

__all__ = [
    "bundle",
    "checked",
    "choice",
    "command",
    "output",
    "query",
    "values_of",
    "with_options",
    "with_query",
    "writable",
]

#: A typer app of one command under the contract (:func:`stackfix.cli.one_command`).
command = one_command


def choice(name: str, values: Iterable[str]) -> type[StrEnum]:
    """An enum of the library's choices (typer lists and checks them).

    Examples
    --------
    >>> [m.value for m in choice("Method", ("exact", "logic"))]
    ['exact', 'logic']
    """
    return StrEnum(name, {v.upper().replace("-", "_"): v for v in values})


def checked(check: Callable[[Any], Any]):
    """A typer callback that checks a value with a library rule (a refusal names the option)."""

    def callback(ctx: typer.Context, param: typer.CallbackParam, value):
        if value is None:
            return None
        try:
            return check(value)
        except StackfixError as exc:
            raise typer.BadParameter(str(exc), ctx=ctx, param=param) from None

    return callback


def _writable(path: Path, stream: bool = False) -> Path:
    """A path a command can write a file to, or an :class:`InputError` saying why not
    (``-``, standard output, where ``stream``)."""
    if str(path) == STDOUT:
        if stream:
            return path
        msg = "this output cannot be standard output ('-'); give a file path"
        raise InputError(msg)
    kind = not_regular(path)
    if kind == "a folder":
        msg = f"{str(path)!r} is a folder, not a file"
        raise InputError(msg)
    if kind is not None:
        dash = " (or - for standard output)" if stream else ""
        msg = f"{str(path)!r} is {kind}, not a regular file; give a file path{dash}"
        raise InputError(msg)
    if len(os.fsencode(path.name)) > 255:
        msg = f"{str(path)!r}: the file name is longer than 255 bytes"
        raise InputError(msg)
    folder = path.parent
    while not folder.exists() and folder != folder.parent:
        folder = folder.parent
    if folder.exists() and not folder.is_dir():
        msg = f"{str(folder)!r} is a file, so {str(path)!r} cannot be written"
        raise InputError(msg)
    if not os.access(folder, os.W_OK | os.X_OK):
        msg = f"cannot write in {str(folder)!r} (permission denied)"
        raise InputError(msg)
    return path


def _output_callback(stream: bool, beside: Callable[[Path], list[Path]] | None):
    def callback(ctx: typer.Context, param: typer.CallbackParam, value):
        if value is None:
            return None
        try:
            path = _writable(value, stream)
        except StackfixError as exc:
            raise typer.BadParameter(str(exc), ctx=ctx, param=param) from None
        declare_output(ctx, param.name, path, *(beside(path) if beside else ()))
        return path

    return callback


#: The callback of every output path: refused before any work when it cannot be written, and
#: recorded for the check that no output is an input (:func:`stackfix.cli.check_paths`).
writable = _output_callback(False, None)


def output(
    text: str,
    *names: str,
    required: bool = False,
    stream: bool = False,
    beside: Callable[[Path], list[Path]] | None = None,
):
    """An output file option (``--out``/``-o`` unless ``names``), checked to be writable and
    not to be an input; ``stream``: ``-`` writes standard output; ``beside``: the files
    written next to it."""
    kind = Path if required else Path | None
    flags = names or ("--out", "-o")
    if stream:
        text += " '-': standard output."
    callback = _output_callback(stream, beside)
    return Annotated[kind, typer.Option(*flags, callback=callback, help=text)]


def data_set(metavar: str, text: str):
    """A data set argument: a ``mjxstack.rollout`` directory, or a CSV or Parquet file."""
    return Annotated[Path, typer.Argument(metavar=metavar, help=text)]


def values_of(assignments: list[str] | None) -> dict[str, str]:
    """An action from ``NAME=VALUE`` arguments (each name once)."""
    vals = parse_assignments(assignments, what="value", error=InputError)
    if not vals:
        msg = "give the action as NAME=VALUE pairs, e.g. xOff_1=0.02 yOff_1=0 dropOff_1=0.01"
        raise InputError(msg)
    return vals


def query(
    *,
    fixed: list[str] | None = None,
    evidence: list[str] | None = None,
    method: str = Query.method,
    cube_size=None,
    **options,
) -> Query:
    """The :class:`search.Query` of a command's query options (``options``: the search
    options, the sampling options, ``clip`` and ``noise``; ``cube_size`` its scene, the
    :class:`search.Scene` its callback made)."""
    if cube_size is not None:
        options["scene"] = cube_size
    return Query(
        fixed=tuple(parse_names(fixed, what="fixed variable", error=InputError)),
        evidence=parse_assignments(
            evidence, what="evidence", example="onTop_1=1", error=InputError
        ),
        method=Method(method).value,
        **options,
    )


def bundle(options: dict[str, tuple[Any, Any]], into: str, make: Callable[..., Any]):
    """A decorator factory: ``pick(*names)`` gives a command the options ``names`` of
    ``options`` (name -> (option, default)) and passes it ``make(**their values)`` as its
    keyword ``into``, so that a set of options shared by several commands is declared once."""

    def pick(*names: str):
        def decorate(fn):
            sig = inspect.signature(fn, eval_str=True)
            own = [p for p in sig.parameters.values() if p.name != into]
            kind = inspect.Parameter.POSITIONAL_OR_KEYWORD
            added = [
                inspect.Parameter(n, kind, default=options[n][1], annotation=options[n][0])
                for n in names
            ]
            required = [p for p in own if p.default is inspect.Parameter.empty]
            rest = [p for p in own if p.default is not inspect.Parameter.empty]

            @functools.wraps(fn)
            def run(*a, **kw):
                return fn(*a, **{into: make(**{n: kw.pop(n) for n in names})}, **kw)

            run.__signature__ = sig.replace(parameters=[*required, *added, *rest])
            return run

        return decorate

    return pick


Method = choice("Method", METHODS)
#: Logic sampling holds its samples in memory: a bound keeps a query to seconds and GBs.
MAX_SAMPLES = 10_000_000


def _search_option(name: str, kind: type, text: str, *flags: str):
    """A search option (``--epsilon``, ...) checked by :meth:`search.SearchOptions.check`."""
    check = checked(functools.partial(SearchOptions.check, name))
    return Annotated[kind | None, typer.Option(*flags, callback=check, help=text)]


# ---------------------------------------------------------------- the shared options
EPSILON = _search_option(
    "epsilon",
    float,
    "Flag threshold in (0, 1): a plan with P(goal) <= epsilon is corrected; default: the "
    "model's (0.8, the paper's), or the table's.",
    "--epsilon",
    "-e",
)
TARGET = _search_option(
    "target",
    float,
    "Correct a flagged plan to the closest state with P(goal) > target (>= epsilon); default: "
    "the model's, or epsilon.",
    "--target",
)
MIN_SUPPORT = _search_option(
    "min_support",
    int,
    "Correct only to states whose CPT cells rest on at least this many training rows; "
    "default: the model's, or 0.",
    "--min-support",
)
TIE = Annotated[
    TieBreak | None,
    typer.Option(
        "--tie-break", help="Among equally close solutions: 'first' (paper) or 'best' (highest p)."
    ),
]
FIXED = Annotated[
    list[str] | None,
    typer.Option(
        "--fixed", help="Variables that may not change (already executed), comma-separated."
    ),
]
EVIDENCE = Annotated[
    list[str] | None, typer.Option("--evidence", help="Observed outcomes, e.g. onTop_1=1.")
]
METHOD = Annotated[
    Method,
    typer.Option(
        "--method", help="'exact' (vectorised) or 'logic' (logic sampling, as the paper)."
    ),
]
SAMPLES = Annotated[
    int,
    typer.Option(
        "--samples",
        min=1,
        max=MAX_SAMPLES,
        help=f"Logic sampling: forward samples per query (at most {MAX_SAMPLES:,}).",
    ),
]
SEED = Annotated[
    int, typer.Option("--seed", min=0, max=2**64 - 1, help="Logic sampling: seed of the generator.")
]
CLIP = Annotated[
    bool,
    typer.Option(
        "--clip",
        help="Move values outside their variable's range to its nearest end (default: refuse).",
    ),
]
NOISE = Annotated[
    str | None,
    typer.Option(
        "--noise",
        callback=checked(functools.partial(SearchOptions.check, "noise")),
        help="The robot's execution noise, e.g. 'xy=2mm,drop=1mm' (standard deviations of "
        "every executed xOff/yOff and dropOff): P(goal) over the executed action, corrections "
        "that reach the target under it, with the thresholds the model chose for it (a balance "
        "model); default: none.",
    ),
]


def _cube_size(value: float):
    """The scene of cubes of that edge (:class:`search.Scene`), made once."""
    from search.core.scene import Scene

    return Scene(cube_size=value)


CUBE_SIZE = Annotated[
    float | None,
    typer.Option(
        "--cube-size",
        callback=checked(_cube_size),
        help="Edge of the cubes (m) the action is for; default: the model's (5 cm). A balance "
        "model answers any cube in its own units.",
    ),
]
FORCE = Annotated[
    bool,
    typer.Option(
        "--force",
        help="Answer a tower the model was measured to answer wrongly (outside its domain, "
        "e.g. 9-10 cubes for the committed tower model) instead of refusing it.",
    ),
]
#: The query options a command may take: name -> (option, default).
QUERY_OPTIONS: dict[str, tuple[Any, Any]] = {
    "epsilon": (EPSILON, None),
    "target": (TARGET, None),
    "min_support": (MIN_SUPPORT, None),
    "fixed": (FIXED, None),
    "evidence": (EVIDENCE, None),
    "tie_break": (TIE, None),
    "method": (METHOD, Method(Query.method)),
    "samples": (SAMPLES, Query.samples),
    "seed": (SEED, Query.seed),
    "clip": (CLIP, False),
    "noise": (NOISE, None),
    "cube_size": (CUBE_SIZE, None),
    "force": (FORCE, False),
}
#: ``@with_query(*names)``: a command takes those query options as one :class:`search.Query`,
#: its keyword ``q``.
with_query = bundle(QUERY_OPTIONS, "q", query)
#: ``@with_options(*names)``: a command takes those search options as one
#: :class:`search.SearchOptions` (the defaults and any given), its keyword ``options``.
with_options = bundle(QUERY_OPTIONS, "options", lambda **kw: SearchOptions().replace(**kw))


def _png_beside(path: Path) -> list[Path]:
    return [] if path.suffix.lower() == ".png" else [path.with_suffix(".png")]


RENDER = output(
    "Simulate (native MuJoCo) and render the action and its correction side by side: a GIF, "
    "with a PNG of their final states beside it.",
    "--render",
    beside=_png_beside,
)
JSON = Annotated[bool, typer.Option("--json", help="Print one JSON object instead of a table.")]
VALUES = Annotated[
    list[str] | None,
    typer.Argument(
        help="The action: NAME=VALUE pairs in metres, or with a unit: xOff_1=0.02, xOff_1=20mm, "
        "xOff_1=2cm.",
        show_default=False,
    ),
]
TABLE = Annotated[
    Path | None,
    typer.Option(
        "--table", help="Answer from this lookup table (refused if built for another model)."
    ),
]
SOURCE = Annotated[Path, typer.Argument(metavar="SOURCE", help="Model or table file.")]
MODEL = Annotated[Path, typer.Argument(metavar="MODEL", help="Model file.")]
