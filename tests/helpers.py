"""Assertions every command-line test shares."""

from __future__ import annotations

__all__ = ["one_line"]


def one_line(r, *words):
    """Exit 2, one ``error:`` line holding every word, no traceback; the line."""
    assert r.exit_code == 2, r.output
    lines = [ln for ln in r.output.strip().splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: "), r.output
    assert "Traceback" not in r.output
    for w in words:
        assert w in lines[0], lines[0]
    return lines[0]
