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

# Exceptions of the packages we build on that mean "bad input", not "bug"; matched by class
# name so that catching them does not force importing bn or mjxstack on the fast CLI path.
_FOREIGN_DOMAIN_ERRORS = frozenset({"BNError", "SimError"})


class SearchError(Exception):
    """Base class of all errors raised by :mod:`search`."""


class InputError(SearchError, ValueError):
    """A query is malformed: a missing or unknown variable, a non-number, an option out of range."""


class ModelError(SearchError, ValueError):
    """A model file is missing, damaged or not a correction model, or learning cannot proceed."""


class TableError(SearchError, ValueError):
    """A lookup-table file is missing, damaged or of an unsupported schema version."""


class FingerprintError(TableError):
    """A table was built for a different model (or for other search options) than the query's."""


def is_domain_error(exc: BaseException) -> bool:
    """Whether ``exc`` reports bad input (ours, bn's or mjxstack's) rather than a bug."""
    if isinstance(exc, SearchError):
        return True
    return any(cls.__name__ in _FOREIGN_DOMAIN_ERRORS for cls in type(exc).__mro__)
