"""The core shared by the packages of the stackfix distribution (``bn``, ``mjxstack``, ``search``).

Standard library only, so that importing it costs nothing on the fast paths:

* :class:`StackfixError`: the base of every domain error (``bn.BNError``,
  ``mjxstack.SimError``, ``search.SearchError``); a command line catches this one type and
  prints one line, and anything else is a bug with a traceback.
* :mod:`stackfix.files`: files written atomically (a reader never sees half a file, a killed
  writer leaves no partial output) and JSON read with one-line errors.
* :mod:`stackfix.variables`: the names of a tower's treatments and outcomes, and the
  experiments' support.
* :mod:`stackfix.csvfile`: CSV tables read strictly (pandas on first use).
* :mod:`stackfix.cli`: one look for every command-line error (the only module that imports
  typer; the command lines import it).
"""

from stackfix.errors import StackfixError
from stackfix.files import (
    atomic_write,
    atomic_write_bytes,
    atomic_write_text,
    file_sha256,
    read_json,
)

__all__ = [
    "StackfixError",
    "atomic_write",
    "atomic_write_bytes",
    "atomic_write_text",
    "file_sha256",
    "read_json",
]
