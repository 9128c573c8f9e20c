"""``stackfix``: learn, choose, predict, correct, explain and evaluate cube-stacking actions.

One module per command group, each a thin typer layer over the library: ``learn`` (learn,
choose), ``adapt``, ``show``, ``query`` (predict, correct, explain), ``table`` (build, export)
and ``evaluate``; the option vocabulary is ``_options`` and what is printed ``_output``. A
command's module is imported only when it runs (:class:`stackfix.cli.LazyCommands`), so a
table query loads neither JAX, MuJoCo nor pandas. The command-line contract (one ``error:``
line with exit code 2 for every refusal, domain and file-system errors included) is
:mod:`stackfix.cli`'s, written once for every command of the project.
"""

from __future__ import annotations

from stackfix.cli import LazyCommands, typer_app

__all__ = ["app", "main"]


class _Commands(LazyCommands):
    commands_from = {
        "learn": "search.cli.learn:learn_app",
        "choose": "search.cli.learn:choose_app",
        "show": "search.cli.show:app",
        "predict": "search.cli.query:predict_app",
        "correct": "search.cli.query:correct_app",
        "explain": "search.cli.query:explain_app",
        "table": "search.cli.table:app",
        "evaluate": "search.cli.evaluate:app",
        "adapt": "search.cli.adapt:app",
    }


app = typer_app(cls=_Commands, name="stackfix", no_args_is_help=True)


@app.callback()
def _stackfix() -> None:
    """Predict, explain and correct cube-stacking actions with a causal Bayesian network."""


def main() -> None:  # pragma: no cover - console entry for `python -m search.cli`
    app()
