"""Files written atomically and JSON read with one-line errors.

A file is written to a temporary file in the destination's folder, flushed to disk and renamed
over the destination (``os.replace`` is atomic on POSIX), so a reader sees the old file or the
new one, never a mixture, and a writer killed midway leaves no partial output (at most a hidden
``.NAME.*.tmp`` that the next successful write of the same folder does not depend on; NAME is
cut to its first 64 characters, so any legal file name has a legal temporary name). A new file
gets ordinary permissions (``0666`` less the umask; ``mkstemp`` would leave it owner-only); a
file written over keeps its permissions.
"""

from __future__ import annotations

import errno
import hashlib
import json
import os
import stat
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

__all__ = [
    "MAX_INPUT_BYTES",
    "STDOUT",
    "DuplicateKeyError",
    "atomic_write",
    "atomic_write_bytes",
    "atomic_write_text",
    "file_sha256",
    "not_regular",
    "read_json",
    "readable_size",
    "unique_keys",
]

#: The output path that means standard output (where a command's output suits a stream).
STDOUT = "-"
#: The largest input file a command reads whole (a JSON model, a CSV of actions).
MAX_INPUT_BYTES = 2 << 30


def not_regular(path: str | os.PathLike) -> str | None:
    """What ``path`` is when it exists and is not a regular file (after following links):
    ``"a character device"``, ``"a FIFO"``, ...; None for a regular file or nothing.

    Examples
    --------
    >>> not_regular("/dev/null")
    'a character device'
    >>> not_regular("/no/such/file") is None
    True
    """
    try:
        mode = os.stat(path).st_mode
    except OSError:
        return None
    for test, words in (
        (stat.S_ISREG, None),
        (stat.S_ISDIR, "a folder"),
        (stat.S_ISCHR, "a character device"),
        (stat.S_ISBLK, "a block device"),
        (stat.S_ISFIFO, "a FIFO"),
        (stat.S_ISSOCK, "a socket"),
    ):
        if test(mode):
            return words
    return "not a regular file"


def readable_size(path: str | os.PathLike, what: str, error: type[Exception]) -> int:
    """The size of the input file ``path``, refused (``error``, one line) when it is not a
    regular file or larger than :data:`MAX_INPUT_BYTES`; a missing file is left to the reader.
    """
    kind = not_regular(path)
    if kind is not None and kind != "a folder":
        msg = f"{str(path)!r}: {what} is {kind}, not a regular file"
        raise error(msg)
    try:
        size = os.stat(path).st_size
    except OSError:
        return 0
    if size > MAX_INPUT_BYTES:
        msg = f"{str(path)!r}: {what} is {size / 2**30:.1f} GiB, more than the 2 GiB read whole"
        raise error(msg)
    return size


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_write(path: str | os.PathLike, write: Callable[[str], None]) -> None:
    """Publish the file that ``write(tmp)`` writes at the temporary path ``tmp`` as ``path``.

    ``write`` may write the file any way it likes (``frame.to_parquet(tmp)``,
    ``fig.savefig(tmp)``); if it raises, ``path`` is untouched and the temporary file removed.
    The parent folder is created if needed. A file-system failure is an :class:`OSError` that
    names ``path`` (a file where a folder of the path should be: :class:`NotADirectoryError`).
    """
    if str(path) == STDOUT:
        _to_stdout(write)
        return
    p = Path(path)
    if p.is_symlink() and not_regular(p) is None and p.exists():
        p = p.resolve()  # a link to a regular file: write its target, keep the link
    kind = not_regular(p)
    if kind is not None:
        msg = f"is {kind}, not a regular file; it is not replaced"
        raise OSError(None, msg, str(path))
    folder = p.parent if str(p.parent) else Path(".")
    try:
        folder.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{p.name[:64]}.", suffix=".tmp", dir=folder)
    except FileExistsError:  # a file stands where a folder of the path should be
        raise NotADirectoryError(errno.ENOTDIR, os.strerror(errno.ENOTDIR), str(p)) from None
    except OSError as exc:
        raise _naming(exc, p) from None
    os.close(fd)
    try:
        mode = p.stat().st_mode & 0o7777 if p.is_file() else 0o666 & ~_umask()
        write(tmp)
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        os.chmod(tmp, mode)
        os.replace(tmp, p)
    except BaseException as exc:
        Path(tmp).unlink(missing_ok=True)
        if isinstance(exc, OSError) and tmp in (exc.filename, exc.filename2):
            raise _naming(exc, p) from None
        raise


def _to_stdout(write: Callable[[str], None]) -> None:
    """``write`` a temporary file, then copy it whole to standard output."""
    fd, tmp = tempfile.mkstemp(prefix=".stackfix-stdout.", suffix=".tmp")
    os.close(fd)
    try:
        write(tmp)
        out = sys.stdout.buffer
        with open(tmp, "rb") as fh:
            for block in iter(lambda: fh.read(1 << 20), b""):
                out.write(block)
        out.flush()
    finally:
        Path(tmp).unlink(missing_ok=True)


def _naming(exc: OSError, path: Path) -> OSError:
    """The same failure, naming the file being written rather than its temporary file."""
    return type(exc)(exc.errno, exc.strerror or str(exc), str(path))


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically."""

    def write(tmp: str) -> None:
        with open(tmp, "wb") as fh:
            fh.write(data)

    atomic_write(path, write)


def atomic_write_text(path: str | os.PathLike, text: str) -> None:
    """Write ``text`` (UTF-8, newlines as given) to ``path`` atomically."""
    atomic_write_bytes(path, text.encode("utf-8"))


def file_sha256(path: str | os.PathLike) -> str:
    """Hex SHA-256 of a file's bytes, read in 1 MiB blocks."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


class DuplicateKeyError(ValueError):
    """A JSON object names one key twice (``json.loads`` would keep the last value)."""

    def __init__(self, key: str) -> None:
        super().__init__(f"the key {key!r} appears twice in one object")
        self.key = key


def unique_keys(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    """``object_pairs_hook`` for :func:`json.loads` that refuses a repeated key."""
    out: dict[str, Any] = {}
    for key, value in pairs:
        if key in out:
            raise DuplicateKeyError(key)
        out[key] = value
    return out


def read_json(path: str | os.PathLike, what: str, error: type[Exception]) -> Any:
    """Parse ``path`` as JSON.

    A missing, unreadable or damaged file raises ``error`` with one line naming the file and
    the problem; ``what`` names the kind of file ("model file", "table file", ...). An object
    that names a key twice is damage too (``json.loads`` alone keeps the last value).
    """
    p = Path(path)
    readable_size(p, what, error)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        msg = f"{str(p)!r}: {what} does not exist"
        raise error(msg) from None
    except IsADirectoryError:
        msg = f"{str(p)!r}: {what} is a directory, not a file"
        raise error(msg) from None
    except (OSError, UnicodeDecodeError) as exc:
        msg = f"{str(p)!r}: cannot read {what} ({exc})"
        raise error(msg) from None
    try:
        return json.loads(text, object_pairs_hook=unique_keys)
    except DuplicateKeyError as exc:
        msg = f"{str(p)!r}: the key {exc.key!r} appears twice in one object; damaged {what}?"
        raise error(msg) from None
    except RecursionError:
        msg = f"{str(p)!r}: JSON nested too deeply; damaged or not a {what}"
        raise error(msg) from None
    except json.JSONDecodeError as exc:
        msg = (
            f"{str(p)!r}: not valid JSON ({exc.msg} at line {exc.lineno}, column "
            f"{exc.colno}); damaged or not a {what}"
        )
        raise error(msg) from None
