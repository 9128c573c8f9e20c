"""Exceptions raised by the bn package.

One base class, :class:`BNError`, so callers can catch every domain error at once;
the subclasses say which stage failed. Messages name the offending value and what
was expected instead.
"""

from __future__ import annotations

from stackfix.errors import StackfixError

__all__ = [
    "BNError",
    "DataError",
    "DiscretizationError",
    "InferenceError",
    "ModelFileError",
    "StructureError",
]


class BNError(StackfixError):
    """Base class of all errors raised by :mod:`bn` (a :class:`stackfix.StackfixError`)."""


class DataError(BNError, ValueError):
    """A data set is malformed: missing values, bad codes, too few levels, unknown names."""


class DiscretizationError(BNError, ValueError):
    """Quantile breaks cannot be computed or applied (e.g. zero-length intervals)."""


class StructureError(BNError, ValueError):
    """A graph is not what the operation needs (cyclic, partially directed, unknown nodes)."""


class InferenceError(BNError, ValueError):
    """A query is malformed or has no answer (e.g. no sample matched the evidence)."""


class ModelFileError(BNError, ValueError):
    """A model file (JSON or BIF) is damaged, foreign or of an unsupported version."""
