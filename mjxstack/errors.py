"""Exceptions of the simulator package.

Every message names the offending value and what was expected, so the CLI can print it as a
one-line error without a traceback.
"""

from __future__ import annotations

from stackfix.errors import StackfixError


class SimError(StackfixError):
    """Base class of all errors raised by :mod:`mjxstack` for bad input or bad state."""


class ConfigError(SimError, ValueError):
    """An option, distribution or experiment name is invalid."""


class ParamsError(SimError, ValueError):
    """A parameter table (``--params``) is malformed or holds values outside their range."""


class DatasetError(SimError):
    """A data set directory is missing, damaged, or belongs to a different command."""


class DatasetBusyError(DatasetError):
    """Another run holds the data set's lock.

    Attributes
    ----------
    path : str
        The data set directory.
    holder : str
        Who holds it, as the lock file says (process, host, since when).
    """

    def __init__(self, path: str, holder: str, advice: str) -> None:
        self.path, self.holder = path, holder
        super().__init__(f"{path!r} is being written by another run ({holder}); {advice}")
