"""Exceptions raised by the search package.

One base class, :class:`SearchError`, so the CLI can turn every user mistake into a one-line
message; the subclasses say what was wrong. Messages name the bad value and what was expected.
"""

from __future__ import annotations

__all__ = [
    "FingerprintError",
    "InputError",
    "ModelError",
    "RangeError",
    "SearchError",
    "StoreBusyError",
    "StoreError",
    "TableError",
]

from stackfix.errors import StackfixError


class SearchError(StackfixError):
    """Base class of all errors raised by :mod:`search` (a :class:`stackfix.StackfixError`)."""


class InputError(SearchError, ValueError):
    """A query is malformed: a missing or unknown variable, a non-number, an option out of range."""


class RangeError(InputError):
    """A value lies outside its variable's range (the experiments' support).

    A call that takes ``clip=True`` (a command that takes ``--clip``) moves it to the nearest
    end of the range instead; the command line adds that remedy where the command has it.
    """

    option = "clip"
    remedy = "clip it to the range explicitly (--clip) if that is meant"


class StoreBusyError(SearchError):
    """The folder that keeps re-simulations is being written by another run."""

    option = "work"
    remedy = "or keep this run's re-simulations in another --work folder"


class StoreError(SearchError):
    """The folder that keeps re-simulations holds something this run cannot use (a damaged
    or foreign data set)."""

    option = "work"
    remedy = "it only keeps re-simulations: remove it, or give another --work folder"


class ModelError(SearchError, ValueError):
    """A model file is missing, damaged or not a correction model, or learning cannot proceed."""


class TableError(SearchError, ValueError):
    """A lookup-table file is missing, damaged or of an unsupported schema version."""


class FingerprintError(TableError):
    """A table was built for a different model (or for other search options) than the query's."""
