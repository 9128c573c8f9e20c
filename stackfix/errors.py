"""The one base class of the distribution's domain errors.

A domain error reports bad input or bad state (an unknown variable, a damaged file, an option
out of range) with a message that names the value and what was expected. Each package derives
its own hierarchy from :class:`StackfixError`, so callers recognise them by type.
"""

from __future__ import annotations

__all__ = ["StackfixError"]


class StackfixError(Exception):
    """Base class of every error that reports bad input or bad state, not a bug.

    A subclass may name, as ``option``, the parameter of the call (the option of a command)
    that would accept the refused value, and say how in ``remedy``; a command line adds the
    remedy only when the command has that option (:mod:`stackfix.cli`).
    """

    option: str | None = None
    remedy: str = ""
