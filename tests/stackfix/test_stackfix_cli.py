"""The command-line contract of stackfix.cli, for every command of the project.

One ``error:`` line with exit code 2 for a refusal (typer's, a domain error, a file-system
failure); an option given twice is refused, not silently replaced by the last value; only
typer's public API is used, so an unexpected exception keeps its own type (with typer 0.29.3,
whose ``typer._click.exceptions`` has no ``Abort``, every one ended as AttributeError).
"""

from __future__ import annotations

import errno
import re
from pathlib import Path

import pytest
import typer
from typer.testing import CliRunner

from stackfix.cli import OneLineErrorsCommand, error_line
from stackfix.errors import StackfixError
from tests.helpers import one_line

ROOT = Path(__file__).resolve().parents[2]
runner = CliRunner()


def _app(fn):
    app = typer.Typer(add_completion=False, pretty_exceptions_enable=False)
    app.command(cls=OneLineErrorsCommand)(fn)
    return app


def test_no_module_of_the_project_imports_a_private_typer_module():
    private = re.compile(r"^\s*(from|import)\s+typer\._", re.MULTILINE)
    offenders = [
        str(p.relative_to(ROOT))
        for d in ("bn", "mjxstack", "search", "stackfix", "benchmarks", "scripts")
        for p in (ROOT / d).rglob("*.py")
        if private.search(p.read_text(encoding="utf-8"))
    ]
    assert offenders == []


def test_an_unexpected_exception_keeps_its_type():
    def boom() -> None:
        msg = "a bug"
        raise RuntimeError(msg)

    r = runner.invoke(_app(boom), [])
    assert r.exit_code == 1
    assert isinstance(r.exception, RuntimeError) and str(r.exception) == "a bug"


def test_domain_and_file_system_errors_are_one_line():
    class Bad(StackfixError):
        pass

    def domain() -> None:
        msg = "x=3 is not in its range\nsecond line"
        raise Bad(msg)

    def disk() -> None:
        raise OSError(errno.ENOSPC, "No space left on device", "out/part-00001.parquet")

    one_line(runner.invoke(_app(domain), []), "x=3 is not in its range")
    one_line(
        runner.invoke(_app(disk), []), "'out/part-00001.parquet'", "no space left on the device"
    )


def test_a_remedy_is_offered_only_by_a_command_that_has_its_option():
    class RangeError(StackfixError):
        option, remedy = "clip", "clip it (--clip) if that is meant"

    def without(x: int = 0) -> None:
        raise RangeError("x is outside its range")

    def with_clip(clip: bool = False) -> None:
        raise RangeError("x is outside its range")

    assert "--clip" not in one_line(runner.invoke(_app(without), []))
    one_line(runner.invoke(_app(with_clip), []), "x is outside its range; clip it (--clip)")


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (["--n", "1", "--n", "2"], ["'--n'", "given more than once ('1' and '2')"]),
        (["--n=1", "--n", "2"], ["'--n'", "('1' and '2')"]),
        (["--flag", "--flag"], ["'--flag'", "given more than once"]),
    ],
)
def test_an_option_given_twice_is_refused(args, words):
    seen = []

    def cmd(
        n: int = 0,
        flag: bool = False,
        many: list[str] | None = typer.Option(None, "--many"),  # noqa: B008
    ) -> None:
        seen.append((n, flag, many))

    one_line(runner.invoke(_app(cmd), args), "Invalid value for", *words)
    assert seen == []
    assert runner.invoke(_app(cmd), ["--many", "a", "--many", "b"]).exit_code == 0
    assert seen == [(0, False, ["a", "b"])]


def test_os_errors_name_both_paths_of_a_rename():
    exc = IsADirectoryError(errno.EISDIR, "Is a directory", "a.tmp", None, "out")
    assert error_line(exc) == "error: 'a.tmp' -> 'out': is a folder, not a file"


# ------------------------------------------------------------- rollout and render, too
def test_rollout_and_render_refuse_a_repeated_option_or_name(tmp_path):
    from mjxstack.render import _app as render_app
    from mjxstack.rollout import app as rollout

    out = tmp_path / "d"
    r = runner.invoke(rollout, ["--n", "4", "--n", "5", "--backend", "native", "--out", str(out)])
    one_line(r, "'--n'", "('4' and '5')")
    r = runner.invoke(
        rollout,
        [
            *("--dist", "xOff=uniform(-0.01,0.01)", "--dist", "xOff=uniform(-0.02,0.02)"),
            *("--n", "4", "--backend", "native", "--out", str(out)),
        ],
    )
    one_line(r, "distribution for 'xOff' given twice")
    assert not out.exists()
    gif = tmp_path / "t.gif"
    r = runner.invoke(
        render_app(),
        ["xOff_1=0", "xOff_1=0.01", "yOff_1=0", "dropOff_1=0.01", "--out", str(gif)],
    )
    one_line(r, "value for 'xOff_1' given twice ('0' and '0.01')")
    r = runner.invoke(render_app(), ["--fps", "10", "--fps", "20", "xOff_1=0", "--out", str(gif)])
    one_line(r, "'--fps'", "given more than once")
    assert not gif.exists()
