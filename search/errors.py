"""Exceptions raised by the search package.

One base class, :class:`SearchError`, so the CLI can turn every user mistake into a one-line
message; the subclasses say what was wrong. Messages name the bad value and what was expected.
"""

from __future__ import annotations

__all__ = [
    "FingerprintError",
    "InputError",
    "ModelError",
    "SearchError",
    "TableError",
]

from stackfix.errors import StackfixError


class SearchError(StackfixError):
    """Base class of all errors raised by :mod:`search` (a :class:`stackfix.StackfixError`)."""


class InputError(SearchError, ValueError):
    """A query is malformed: a missing or unknown variable, a non-number, an option out of range."""


class ModelError(SearchError, ValueError):
    """A model file is missing, damaged or not a correction model, or learning cannot proceed."""


class TableError(SearchError, ValueError):
    """A lookup-table file is missing, damaged or of an unsupported schema version."""


class FingerprintError(TableError):
    """A table was built for a different model (or for other search options) than the query's."""
