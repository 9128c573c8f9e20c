"""The command-line contract of every command of the project, written once.

Every refusal is one ``error:`` line on stderr with exit code 2, never a traceback:

* a value typer refuses (``--n 1.5``, an unknown option, a choice not offered), with the
  ``--help`` to try; typer prints these in a boxed panel of several lines, the command classes
  here print them as one line::

      error: Invalid value for '--n': '1.5' is not a valid integer. (try 'stackfix learn --help')

* an option given twice (single-valued options take one value: the last one is not silently
  kept); a name given twice in a list is refused where the list is read
  (:mod:`stackfix.assignments`);
* a domain error of the library, recognised by its type (:class:`stackfix.StackfixError`): its
  first line; an error that names the parameter that would accept the value (its ``option``
  attribute, e.g. ``"clip"``) gets its ``remedy`` added when the running command has that
  parameter, so no command suggests an option it does not have;
* a file-system failure (:class:`OSError`: a read-only folder, a file where a folder should
  be, a full disk), naming the path and what is wrong.

Anything else is a bug and keeps its traceback. Use ``cls=OneLineErrorsGroup`` for an app of
several commands (``LazyCommands`` loads each command's module when it is run) and
``cls=OneLineErrorsCommand`` for each command. Unlike the rest of :mod:`stackfix`, this module
imports typer (only the command lines import it), through its public API only.
"""

from __future__ import annotations

import errno
import os
import sys
from importlib import import_module
from pathlib import Path
from typing import Any

import typer
from typer.core import TyperCommand, TyperGroup

from stackfix.errors import StackfixError

try:  # typer >= 0.22 carries its own click; its command-line errors derive from this
    from typer import TyperException as _CommandLineError
except ImportError:  # pragma: no cover - older typer raises click's own
    from click import ClickException as _CommandLineError

__all__ = [
    "LazyCommands",
    "OneLineErrorsCommand",
    "OneLineErrorsGroup",
    "OUTPUTS",
    "PathClashError",
    "check_paths",
    "declare_output",
    "error_line",
    "one_command",
    "typer_app",
    "usage_line",
]

#: What a file-system failure means, by errno, in the words of a one-line error.
_OS_WORDS = {
    errno.ENOENT: "does not exist",
    errno.ENOTDIR: "a part of the path is a file, not a folder",
    errno.EISDIR: "is a folder, not a file",
    errno.EEXIST: "already exists",
    errno.EACCES: "permission denied",
    errno.EPERM: "operation not permitted",
    errno.EROFS: "the file system is read-only",
    errno.ENOSPC: "no space left on the device",
    errno.EDQUOT: "disk quota exceeded",
    errno.ENAMETOOLONG: "the name is too long",
}


#: ``ctx.meta`` key of the running command's output paths: parameter name -> paths.
OUTPUTS = "stackfix.outputs"


class PathClashError(StackfixError):
    """An output path of a command is one of its inputs, or another of its outputs."""


def declare_output(ctx, name: str, *paths) -> None:
    """Record ``paths`` as what the parameter ``name`` of the running command writes (its
    file and any written beside it), for the check that no output is an input."""
    ctx.meta.setdefault(OUTPUTS, {}).setdefault(name, []).extend(Path(p) for p in paths)


def _flag(command, name: str) -> str:
    for p in command.params:
        if p.name == name:
            option = getattr(p, "param_type_name", "") == "option"
            return p.opts[0] if option else (getattr(p, "metavar", None) or p.name.upper())
    return name  # pragma: no cover - every declared name is a parameter


def _real(path: Path) -> str:
    return os.path.realpath(os.path.expanduser(path))


def _inputs(ctx, outputs) -> list[tuple[str, Path]]:
    """The existing files and folders the running command was given, by parameter."""
    out = []
    for name, value in ctx.params.items():
        if name in outputs:
            continue
        values = value if isinstance(value, list | tuple) else [value]
        out += [(name, v) for v in values if isinstance(v, Path) and os.path.exists(v)]
    return out


def check_paths(ctx) -> None:
    """Refuse, before any work, an output path that is an input of the same command (links
    followed; inside an input folder too) or another of its outputs: one line naming both.

    Examples
    --------
    >>> import click, tempfile
    >>> d = tempfile.mkdtemp()
    >>> model = Path(d, "m.json"); _ = model.write_text("{}")
    >>> cmd = click.Command("evaluate", params=[click.Argument(["model"]),
    ...                                         click.Option(["--out"])])
    >>> ctx = click.Context(cmd)
    >>> ctx.params = {"model": model, "out": model}
    >>> declare_output(ctx, "out", model)
    >>> check_paths(ctx)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    stackfix.cli.PathClashError: --out '...m.json' is the input MODEL ...; choose another path
    """
    outputs = ctx.meta.get(OUTPUTS, {})
    seen: dict[str, tuple[str, Path]] = {}
    inputs = [(n, v, _real(v)) for n, v in _inputs(ctx, outputs)]
    for name, paths in outputs.items():
        for p in paths:
            if str(p) == "-":
                continue
            real = _real(p)
            for in_name, q, rq in inputs:
                inside = os.path.isdir(rq) and real.startswith(rq.rstrip(os.sep) + os.sep)
                if real == rq or inside:
                    where = "is" if real == rq else "is inside"
                    msg = (
                        f"{_flag(ctx.command, name)} {str(p)!r} {where} the input "
                        f"{_flag(ctx.command, in_name)} {str(q)!r}; choose another path"
                    )
                    raise PathClashError(msg)
            if real in seen and seen[real][0] != name:
                other, q = seen[real]
                msg = (
                    f"{_flag(ctx.command, name)} {str(p)!r} and {_flag(ctx.command, other)} "
                    f"{str(q)!r} are the same file; give each output its own path"
                )
                raise PathClashError(msg)
            seen[real] = (name, p)


def usage_line(exc) -> str:
    """A refused command line as one line, naming what to try."""
    text = " ".join(exc.format_message().split())
    ctx = getattr(exc, "ctx", None)
    hint = f" (try '{ctx.command_path} --help')" if ctx is not None else ""
    return f"error: {text}{hint}"


def error_line(exc: BaseException, params: set[str] | frozenset[str] = frozenset()) -> str:
    """The one line a domain or file-system error is reported as.

    Parameters
    ----------
    exc
        A :class:`StackfixError` or an :class:`OSError`.
    params
        The parameter names of the running command: an error whose ``option`` is among them
        gets its ``remedy``.

    Examples
    --------
    >>> import errno
    >>> error_line(NotADirectoryError(errno.ENOTDIR, "Not a directory", "afile/out.json"))
    "error: 'afile/out.json': a part of the path is a file, not a folder"
    >>> class RangeError(StackfixError):
    ...     option, remedy = "clip", "clip it to the range explicitly (--clip) if that is meant"
    >>> error_line(RangeError("x=3 is outside its range"), {"clip"})
    'error: x=3 is outside its range; clip it to the range explicitly (--clip) if that is meant'
    >>> error_line(RangeError("x=3 is outside its range"))
    'error: x=3 is outside its range'
    """
    if isinstance(exc, OSError) and not isinstance(exc, StackfixError):
        words = _OS_WORDS.get(exc.errno, exc.strerror or type(exc).__name__)
        where = [str(f) for f in (exc.filename, exc.filename2) if f is not None]
        head = " -> ".join(repr(w) for w in where)
        return f"error: {head}: {words}" if head else f"error: {words}"
    text = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
    option = getattr(exc, "option", None)
    if option and option in params and getattr(exc, "remedy", ""):
        text = f"{text}; {exc.remedy}"
    return f"error: {text}"


def _given(args: list[str], opts: list[str], flag: bool) -> list[str]:
    """The values (or the spellings, for a flag) an option was given in ``args``."""
    out = []
    it = iter(range(len(args)))
    for i in it:
        tok = args[i]
        if tok == "--":
            break
        for o in opts:
            if tok == o:
                out.append(o if flag or i + 1 >= len(args) else args[i + 1])
                if not flag:
                    next(it, None)
            elif o.startswith("--") and tok.startswith(o + "="):
                out.append(tok[len(o) + 1 :])
            elif not o.startswith("--") and tok.startswith(o) and len(tok) > len(o):
                out.append(tok[len(o) :])
    return out


def _refuse_repeats(command, ctx, args: list[str]) -> None:
    """Refuse a single-valued option given more than once (the one rule of every command)."""
    parser = command.make_parser(ctx)
    _, _, order = parser.parse_args(args=list(args))
    seen: dict[str, int] = {}
    for param in order:
        if getattr(param, "param_type_name", "") != "option" or getattr(param, "multiple", False):
            continue
        seen[param.name] = seen.get(param.name, 0) + 1
        if seen[param.name] == 2:
            opts = [*param.opts, *param.secondary_opts]
            values = _given(args, opts, bool(getattr(param, "is_flag", False)))
            shown = " and ".join(repr(v) for v in values[:2]) or "twice"
            msg = f"given more than once ({shown}); give it once"
            raise typer.BadParameter(msg, ctx=ctx, param=param)


class _OneLine:
    """``main`` for one-line usage errors; ``parse_args`` for the rule on repeated options."""

    def main(  # noqa: PLR0913 - click's signature
        self,
        args=None,
        prog_name=None,
        complete_var=None,
        standalone_mode: bool = True,
        **extra: Any,
    ):
        call = super().main  # type: ignore[misc]
        if not standalone_mode:
            return call(args, prog_name, complete_var, standalone_mode=False, **extra)
        try:
            rv = call(args, prog_name, complete_var, standalone_mode=False, **extra)
        except _CommandLineError as exc:
            if type(exc).__name__ == "NoArgsIsHelpError":  # typer printed the help already
                sys.exit(exc.exit_code)
            line = usage_line(exc) if hasattr(exc, "ctx") else error_line(exc)
            typer.echo(line, err=True)
            sys.exit(getattr(exc, "exit_code", 2))
        except typer.Abort:
            typer.echo("aborted", err=True)
            sys.exit(1)
        sys.exit(rv if isinstance(rv, int) else 0)

    def parse_args(self, ctx, args):
        if args:
            _refuse_repeats(self, ctx, args)
        return super().parse_args(ctx, args)  # type: ignore[misc]


class OneLineErrorsCommand(_OneLine, TyperCommand):
    """A typer command whose refusals and failures are one ``error:`` line, exit code 2."""

    def invoke(self, ctx):
        try:
            check_paths(ctx)
            return super().invoke(ctx)
        except (StackfixError, OSError) as exc:
            typer.echo(error_line(exc, {p.name for p in self.params}), err=True)
            raise typer.Exit(2) from None


class OneLineErrorsGroup(_OneLine, TyperGroup):
    """A typer app of several commands whose refused command lines are one ``error:`` line."""


def typer_app(**settings) -> typer.Typer:
    """A typer app with the contract's settings: no shell completion, no rich tracebacks."""
    return typer.Typer(add_completion=False, pretty_exceptions_enable=False, **settings)


def one_command(fn, **settings) -> typer.Typer:
    """A typer app of the one command ``fn``, under the contract."""
    app = typer_app(**settings)
    app.command(cls=OneLineErrorsCommand)(fn)
    return app


class LazyCommands(OneLineErrorsGroup):
    """A group that imports a command's module only when the command is asked for.

    ``commands_from`` maps each command name to ``"package.module:attribute"``, a
    :class:`typer.Typer` of that one command (or of a group of them), so that a fast command
    never loads the modules (and their dependencies) of a slow one.
    """

    commands_from: dict[str, str] = {}

    def list_commands(self, ctx) -> list[str]:
        return [*super().list_commands(ctx), *self.commands_from]

    def get_command(self, ctx, cmd_name: str):
        if cmd_name in self.commands_from:
            module, _, attr = self.commands_from[cmd_name].partition(":")
            return typer.main.get_command(getattr(import_module(module), attr))
        return super().get_command(ctx, cmd_name)
