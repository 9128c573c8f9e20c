"""One look for every command-line error of the project: one ``error:`` line, exit code 2.

typer prints a value it refuses (``--n 1.5``, an unknown option) in a boxed panel of several
lines, while the project's own errors are one line; the command classes here print typer's
refusals the same way as the project's, with the ``--help`` to try::

    error: Invalid value for '--n': '1.5' is not a valid integer. (try 'stackfix learn --help')

Use ``typer.Typer(cls=OneLineErrorsGroup)`` for an app of several commands and
``@app.command(cls=OneLineErrorsCommand)`` for an app of one. Unlike the rest of
:mod:`stackfix`, this module imports typer (only the command lines import it).
"""

from __future__ import annotations

import sys
from typing import Any

import typer
from typer._click import exceptions as _exceptions
from typer.core import TyperCommand, TyperGroup

__all__ = ["OneLineErrorsCommand", "OneLineErrorsGroup", "usage_line"]


def usage_line(exc: _exceptions.UsageError) -> str:
    """A refused command line as one line, naming what to try."""
    text = " ".join(exc.format_message().split())
    ctx = exc.ctx
    hint = f" (try '{ctx.command_path} --help')" if ctx is not None else ""
    return f"error: {text}{hint}"


class _OneLine:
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
        except _exceptions.NoArgsIsHelpError as exc:  # no arguments: typer printed its help
            sys.exit(exc.exit_code)
        except _exceptions.UsageError as exc:
            typer.echo(usage_line(exc), err=True)
            sys.exit(exc.exit_code)
        except _exceptions.ClickException as exc:
            typer.echo(f"error: {' '.join(exc.format_message().split())}", err=True)
            sys.exit(exc.exit_code)
        except _exceptions.Abort:
            typer.echo("aborted", err=True)
            sys.exit(1)
        sys.exit(rv if isinstance(rv, int) else 0)


class OneLineErrorsCommand(_OneLine, TyperCommand):
    """A typer command whose refused command lines are one ``error:`` line."""


class OneLineErrorsGroup(_OneLine, TyperGroup):
    """A typer app of several commands whose refused command lines are one ``error:`` line."""
