"""The rollout command's test helpers: run it in-process, assert a one-line refusal."""

from __future__ import annotations

from typer.testing import CliRunner

from mjxstack.rollout import app

__all__ = ["assert_one_line_error", "invoke"]

runner = CliRunner()


def invoke(*args):
    return runner.invoke(app, [str(a) for a in args])


def assert_one_line_error(result, *needles):
    assert result.exit_code == 2, result.output
    assert "Traceback" not in result.output
    lines = [ln for ln in result.output.strip().splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error:"), result.output
    for needle in needles:
        assert needle in result.output, result.output
