"""The lookup table's two file formats, recognised by their content (never by the file's name):

* **JSON** (schema 3; schemas 1 and 2 are still read): versioned JSON whose arrays are
  little-endian binary in base64 with a SHA-256 each, and a SHA-256 of the whole document
  (``sha256``: its canonical JSON without that field). Small tables (E1, the paper's E2 model).
* **binary**, for large tables (tens of millions of states)::

      magic  b"STACKFIX-TABLE\\n\\x00"                         16 bytes
      header length H (uint64, little-endian)                8 bytes
      SHA-256 of the header                                  32 bytes
      header: JSON (the same fields as the JSON table, and each array's offset and dtype)
      zero padding; each array 64-byte aligned: p <f8, solution <i4, distance <i2,
      reached |u1, support <i8, then blocks |u1: the SHA-256 of each block of
      BLOCK_STATES states (the bytes of the five arrays' values of those states, in that
      order), 32 bytes a block
      SHA-256 of every byte before it                        32 bytes

  :meth:`LookupTable.open` checks the magic, the header checksum and the file size and
  memory-maps the arrays (O(1) in the table's size); :meth:`LookupTable.verify` checks the
  whole-file checksum and every array's values, as every ``stackfix`` command and
  ``LookupTable.load`` do.

Every header field is validated when a table is read (a model-order state space with
increasing edges and midpoints inside their intervals, options in range, a goal and evidence
among the tower's outcomes, fixed variables among its treatments), and the arrays' values too
(``p`` in [0, 1] or NaN, solutions inside the grid, distances >= 0, ``reached`` 0/1, support
>= -1): a JSON table on reading, a binary table by :meth:`LookupTable.verify`.

Reading and writing both are functions of the table (:func:`save`, :func:`from_json`,
:func:`open_table`, :func:`check_file`), which :class:`search.paper.table.memory.LookupTable`'s
methods call.
"""

from __future__ import annotations

import base64
import contextlib
import hashlib
import json
import os
import struct
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from search.core.errors import InputError, TableError
from search.core.goal import Goal
from search.core.options import SearchOptions
from search.paper.space import StateSpace
from stackfix.files import DuplicateKeyError, atomic_write, atomic_write_text, unique_keys

if TYPE_CHECKING:
    from search.paper.table.memory import LookupTable

__all__ = [
    "BINARY_ABOVE",
    "BLOCK_STATES",
    "FORMAT",
    "FORMATS",
    "MAGIC",
    "SCHEMA_VERSION",
    "ARRAYS",
    "from_json",
    "header",
    "open_table",
    "check_file",
    "save",
]

FORMAT = "stackfix.table"
SCHEMA_VERSION = 3
FORMATS = ("json", "binary")
MAGIC = b"STACKFIX-TABLE\n\x00"
#: Tables with more states than this are written in the binary format unless told otherwise.
BINARY_ABOVE = 250_000
ARRAYS = {"p": "<f8", "solution": "<i4", "distance": "<i2", "reached": "|u1", "support": "<i8"}
_ALIGN = 64
#: States per checksummed block of a binary table (about 6 KB of its arrays: one block is
#: hashed in some 10 us, and a query reads at most two blocks).
BLOCK_STATES = 256
_DIGEST = 32


def header(table: LookupTable) -> dict:
    """Every field of ``table`` but its arrays."""
    return {
        "format": FORMAT,
        "schema_version": SCHEMA_VERSION,
        "fingerprint": table.fingerprint,
        "goal": table.goal.to_json(),
        "options": table.options.to_json(),
        "epsilon": table.epsilon,
        "tie_break": table.tie_break.value,
        "fixed": list(table.fixed),
        "evidence": dict(table.evidence),
        "method": table.method,
        "n_states": table.n_states,
        "space": table.space.to_json(),
    }


def save(table: LookupTable, path: str | os.PathLike, fmt: str | None = None) -> str:
    """Write ``table`` atomically; ``fmt`` "json" or "binary" (default: by its size).

    Returns the format written.
    """
    fmt = fmt or ("binary" if table.n_states > BINARY_ABOVE else "json")
    if fmt == "json":
        d = header(table) | {
            "arrays": {k: _encode(np.asarray(getattr(table, k)), dt) for k, dt in ARRAYS.items()}
        }
        d["sha256"] = _document_sha256(d)
        atomic_write_text(path, json.dumps(d, allow_nan=True) + "\n")
    elif fmt == "binary":
        atomic_write(path, lambda tmp: _write_binary(table, tmp))
    else:
        msg = f"unknown table format {fmt!r}; known: {list(FORMATS)}"
        raise InputError(msg)
    return fmt


def _write_binary(table: LookupTable, tmp: str) -> None:
    arrays = {k: np.ascontiguousarray(getattr(table, k), dtype=dt) for k, dt in ARRAYS.items()}
    arrays["blocks"] = _block_digests(arrays, table.n_states, BLOCK_STATES)
    head = header(table)
    layout = {}
    # The header holds the offsets, which depend on its own length: fix a length first.
    for _ in range(3):
        text = json.dumps(head | {"arrays": layout}, allow_nan=True).encode("utf-8")
        offset = _aligned(len(MAGIC) + 8 + 32 + len(text))
        new = {}
        for k, arr in arrays.items():
            new[k] = {"offset": offset, "dtype": ARRAYS.get(k, "|u1"), "count": int(arr.size)}
            offset = _aligned(offset + arr.nbytes)
        new["blocks"]["states"] = BLOCK_STATES
        if new == layout:
            break
        layout = new
    text = json.dumps(head | {"arrays": layout}, allow_nan=True).encode("utf-8")
    h = hashlib.sha256()
    with open(tmp, "wb") as fh:

        def put(b: bytes) -> None:
            fh.write(b)
            h.update(b)

        put(MAGIC + struct.pack("<Q", len(text)) + hashlib.sha256(text).digest() + text)
        pos = len(MAGIC) + 8 + 32 + len(text)
        for k, arr in arrays.items():
            put(b"\0" * (layout[k]["offset"] - pos))
            put(memoryview(arr).cast("B"))
            pos = layout[k]["offset"] + arr.nbytes
        fh.write(h.digest())


def from_json(cls, d, source: str = "<table>") -> LookupTable:
    """A table of class ``cls`` from the parsed JSON format (schemas 1 to 3)."""
    _check_head(d, source)
    if d.get("schema_version", 0) >= 3 or "sha256" in d:
        if d.get("sha256") != _document_sha256(d):
            msg = f"{source}: table content does not match its checksum (damaged file)"
            raise TableError(msg)
    with _damage_named(source, "table"):
        space = StateSpace.from_json(d["space"])
        arrays = {
            k: _decode(d["arrays"][k], dt, space.size, k, source)
            for k, dt in ARRAYS.items()
            if k in d["arrays"] or k != "support"
        }
        table = cls(space=space, **_head_fields(d), **arrays)
        table.check_arrays()
        return table


def open_table(cls, path: str | os.PathLike, *, verify: bool | None = None) -> LookupTable:
    """Open a table file of either format (recognised by its content) as a ``cls``.

    A binary table is memory-mapped: the magic, the header checksum and the file size are
    checked; its arrays' bytes are checked block by block as queries read them (see
    :meth:`lookup`), and all at once with ``verify=True`` (see :meth:`verify`). A binary
    table written without block checksums is verified whole unless ``verify=False`` (the
    documented opt-out: queries then check the ranges of the values they read only). A
    JSON table is parsed and its arrays' checksums are always checked.
    """
    p = Path(path)
    source = repr(str(p))
    try:
        with open(p, "rb") as fh:
            start = fh.read(len(MAGIC))
            if start != MAGIC:
                text = start + fh.read()
                return from_json(cls, _parse_json(text, source), source)
            head_len, digest = struct.unpack("<Q32s", fh.read(40))
            if head_len > 1 << 30:
                msg = f"{source}: damaged binary table (header length {head_len})"
                raise TableError(msg)
            text = fh.read(head_len)
            size = os.fstat(fh.fileno()).st_size
    except FileNotFoundError:
        msg = f"{source}: table file does not exist"
        raise TableError(msg) from None
    except IsADirectoryError:
        msg = f"{source}: table file is a directory, not a file"
        raise TableError(msg) from None
    except OSError as exc:
        msg = f"{source}: cannot read table file ({exc})"
        raise TableError(msg) from None
    except struct.error:
        msg = f"{source}: damaged binary table (truncated header)"
        raise TableError(msg) from None
    if len(text) != head_len or hashlib.sha256(text).digest() != digest:
        msg = f"{source}: binary table header does not match its checksum (damaged file)"
        raise TableError(msg)
    d = _parse_json(text, source)
    _check_head(d, source)
    with _damage_named(source, "table header"):
        space = StateSpace.from_json(d["space"])
        layout = d["arrays"]
        end = max(v["offset"] + v["count"] * np.dtype(v["dtype"]).itemsize for v in layout.values())
        if size != end + 32:
            msg = f"{source}: binary table has {size} bytes, expected {end + 32} (truncated?)"
            raise TableError(msg)
        arrays = {}
        for k, dt in ARRAYS.items():
            v = layout[k]
            if v["dtype"] != dt or v["count"] != space.size:
                msg = f"{source}: array {k!r} is {v['count']} x {v['dtype']}, expected {dt}"
                raise TableError(msg)
            arrays[k] = np.memmap(p, dtype=dt, mode="r", offset=v["offset"], shape=(space.size,))
        blocks, states = None, BLOCK_STATES
        if "blocks" in layout:
            v = layout["blocks"]
            states = v.get("states")
            if not isinstance(states, int) or states < 1:
                msg = f"{source}: block size {states!r}: expected a whole number >= 1"
                raise TableError(msg)
            count = -(-space.size // states)
            if v["dtype"] != "|u1" or v["count"] != count * _DIGEST:
                msg = f"{source}: block checksums are {v['count']} x {v['dtype']}"
                raise TableError(msg)
            blocks = np.memmap(
                p, dtype=np.uint8, mode="r", offset=v["offset"], shape=(count, _DIGEST)
            )
        table = cls(space=space, **_head_fields(d), **arrays)
    table.attach(p, None if blocks is None else np.asarray(blocks), states)
    if verify or (verify is None and blocks is None):
        table.verify()
    return table


def check_file(path: str | os.PathLike) -> None:
    """Check a binary table file's whole-file SHA-256 (its last 32 bytes); a damaged file
    raises :class:`TableError`."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        size = os.fstat(fh.fileno()).st_size
        left = size - 32
        while left > 0:
            block = fh.read(min(left, 1 << 22))
            if not block:
                break
            h.update(block)
            left -= len(block)
        if h.digest() != fh.read(32):
            msg = f"{str(path)!r}: table content does not match its checksum (damaged)"
            raise TableError(msg)


@contextlib.contextmanager
def _damage_named(source: str, what: str):
    """Every error reading a table's content as one :class:`TableError` naming ``source`` (a
    malformed field named by its kind)."""
    try:
        yield
    except TableError as exc:
        if str(exc).startswith(source):
            raise
        msg = f"{source}: {exc}"
        raise TableError(msg) from None
    except (KeyError, TypeError, ValueError, AttributeError, InputError) as exc:
        msg = f"{source}: malformed {what} ({type(exc).__name__}: {exc})"
        raise TableError(msg) from None


def _block_digests(arrays: Mapping[str, np.ndarray], n: int, states: int) -> np.ndarray:
    """The SHA-256 of each block of ``states`` states: (blocks * 32,) bytes."""
    count = -(-n // states)
    out = np.empty((count, _DIGEST), dtype=np.uint8)
    parts = [arrays[k] for k in ARRAYS]
    for b in range(count):
        lo, hi = b * states, min(n, (b + 1) * states)
        h = hashlib.sha256()
        for arr in parts:
            h.update(arr[lo:hi])
        out[b] = np.frombuffer(h.digest(), dtype=np.uint8)
    return out.reshape(-1)


def _aligned(n: int) -> int:
    return -(-n // _ALIGN) * _ALIGN


def _parse_json(raw: bytes, source: str):
    try:
        return json.loads(raw.decode("utf-8"), object_pairs_hook=unique_keys)
    except DuplicateKeyError as exc:
        msg = f"{source}: {exc}; damaged table file?"
        raise TableError(msg) from None
    except UnicodeDecodeError:
        msg = f"{source}: neither a JSON nor a binary table (not UTF-8 text, no table magic)"
        raise TableError(msg) from None
    except json.JSONDecodeError as exc:
        msg = f"{source}: not valid JSON ({exc.msg} at line {exc.lineno}); damaged table file?"
        raise TableError(msg) from None
    except RecursionError:
        msg = f"{source}: JSON nested too deeply; damaged table file?"
        raise TableError(msg) from None


def _check_head(d, source: str) -> None:
    if not isinstance(d, dict) or d.get("format") != FORMAT:
        got = d.get("format") if isinstance(d, dict) else type(d).__name__
        msg = f"{source}: not a stackfix table (format {got!r}, expected {FORMAT!r})"
        raise TableError(msg)
    if d.get("schema_version") not in range(1, SCHEMA_VERSION + 1):
        msg = (
            f"{source}: unsupported table schema_version {d.get('schema_version')!r}; this "
            f"version reads 1 to {SCHEMA_VERSION}"
        )
        raise TableError(msg)


def _document_sha256(d: dict) -> str:
    """SHA-256 of a JSON table's canonical text without its ``sha256`` field."""
    body = {k: v for k, v in d.items() if k != "sha256"}
    text = json.dumps(body, sort_keys=True, separators=(",", ":"), allow_nan=True)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def _head_fields(d) -> dict:
    """Constructor arguments from a header (schema 1 had epsilon and tie_break only)."""
    opts = d.get("options") or {"epsilon": d["epsilon"], "tie_break": d["tie_break"]}
    if "epsilon" in d and d["epsilon"] != opts.get("epsilon"):
        msg = f"header epsilon {d['epsilon']!r} differs from the options' {opts.get('epsilon')!r}"
        raise TableError(msg)
    return {
        "fingerprint": str(d["fingerprint"]),
        "goal": Goal.from_json(d["goal"]),
        "options": SearchOptions.from_json(opts),
        "fixed": tuple(str(v) for v in d["fixed"]),
        "evidence": {str(k): str(v) for k, v in d["evidence"].items()},
        "method": str(d.get("method", "exact")),
    }


def _encode(values: np.ndarray, dtype: str) -> dict:
    text = base64.b64encode(np.ascontiguousarray(values, dtype=dtype).tobytes()).decode("ascii")
    return {"data": text, "sha256": hashlib.sha256(text.encode("ascii")).hexdigest()}


def _decode(obj, dtype: str, n: int, name: str, source: str) -> np.ndarray:
    try:
        text, digest = obj["data"], obj["sha256"]
        if not isinstance(text, str):
            msg = "data is not a string"
            raise TypeError(msg)
        raw_text = text.encode("ascii")
    except (KeyError, TypeError, ValueError) as exc:
        msg = f"{source}: array {name!r} is damaged ({exc})"
        raise TableError(msg) from None
    # The checksum covers the base64 text, so verifying it needs no decoding.
    if hashlib.sha256(raw_text).hexdigest() != digest:
        msg = f"{source}: array {name!r} does not match its checksum (damaged file)"
        raise TableError(msg)
    raw = base64.b64decode(raw_text)
    if len(raw) != n * np.dtype(dtype).itemsize:
        msg = f"{source}: array {name!r} has {len(raw)} bytes, expected {n} values of {dtype}"
        raise TableError(msg)
    arr = np.frombuffer(raw, dtype=dtype)
    arr.flags.writeable = False
    return arr
