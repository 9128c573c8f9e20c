"""The lookup table: every treatment state's p, its correction, the correction's p and distance.

Built once per model and search options (flag threshold epsilon, correction target, least
support, fixed variables, evidence, tie-break) by one vectorised pass (exact grid, support grid,
multi-source BFS), then queried in O(1): a query maps the continuous values to a state and reads
its row. It carries the model's fingerprint, so a table built for another model is refused.

Two file formats, recognised by their content (never by the file's name):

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

**No query returns a damaged value**, verified or not: :meth:`LookupTable.lookup` checks the
block checksum of every block it reads the first time it reads it (a 592 MB table of 27
million states is opened in a millisecond and pays for each block once, on its first query)
and the range of every value it reads on every query, so a damaged table raises
:class:`TableError` instead of answering. A binary table written without block checksums is
verified whole when opened, unless ``open(..., verify=False)`` says not to (then only the
ranges of the values read are checked).

Every header field is validated when a table is read (a model-order state space with
increasing edges and midpoints inside their intervals, options in range, a goal and evidence
among the tower's outcomes, fixed variables among its treatments), and the arrays' values too
(``p`` in [0, 1] or NaN, solutions inside the grid, distances >= 0, ``reached`` 0/1, support
>= -1): a JSON table on reading, a binary table by :meth:`LookupTable.verify`.

Export to CSV or to row-wise JSON for other tools.
"""

from __future__ import annotations

import base64
import hashlib
import json
import math
import os
import struct
from collections.abc import Callable, Iterator, Mapping, Sequence
from pathlib import Path

import numpy as np

from search.core.errors import FingerprintError, InputError, TableError
from search.core.goal import Goal
from search.core.options import SearchOptions, TieBreak
from search.correction import Correction, make_correction
from search.space import StateSpace
from stackfix.files import DuplicateKeyError, atomic_write, atomic_write_text, unique_keys
from stackfix.variables import cube_of

__all__ = ["EXPORT_FORMATS", "FORMAT", "FORMATS", "SCHEMA_VERSION", "LookupTable", "build_table"]

FORMAT = "stackfix.table"
SCHEMA_VERSION = 3
FORMATS = ("json", "binary")
#: The formats a table exports its rows to (:meth:`LookupTable.export`).
EXPORT_FORMATS = ("csv", "json")
MAGIC = b"STACKFIX-TABLE\n\x00"
#: Tables with more states than this are written in the binary format unless told otherwise.
BINARY_ABOVE = 250_000
_ARRAYS = {"p": "<f8", "solution": "<i4", "distance": "<i2", "reached": "|u1", "support": "<i8"}
_ALIGN = 64
#: States per checksummed block of a binary table (about 6 KB of its arrays: one block is
#: hashed in some 10 us, and a query reads at most two blocks).
BLOCK_STATES = 256
_DIGEST = 32


class LookupTable:
    """Answers of Algorithm 2 for every state of one model under fixed search options.

    Arrays are flat over the state grid (C order of ``space.names``): ``p`` (success
    probability, NaN where undefined), ``solution`` (flat index of the closest successful or
    best reachable state), ``distance`` (interval moves to it), ``reached`` (1 if it is a
    success: ``p > target`` on at least ``min_support`` rows) and ``support`` (training rows
    behind the state's CPT cells; -1 where the model records none).
    """

    def __init__(
        self,
        *,
        fingerprint: str,
        goal: Goal,
        options: SearchOptions,
        fixed: Sequence[str],
        evidence: Mapping[str, str],
        space: StateSpace,
        p,
        solution,
        distance,
        reached,
        support=None,
        method: str = "exact",
    ) -> None:
        self.fingerprint = fingerprint
        self.goal = goal
        self.options = options
        self.fixed = tuple(fixed)
        self.evidence = dict(evidence)
        self.space = space
        n = space.size
        if support is None:
            support = np.full(n, -1, dtype=np.int64)
        self.p, self.solution, self.distance = p, solution, distance
        self.reached, self.support = reached, support
        self.method = method
        self._path: Path | None = None
        # per-block checksums of a binary table, and which blocks were verified
        self._blocks: np.ndarray | None = None
        self._block_states = BLOCK_STATES
        self._checked: np.ndarray | None = None
        # plain views of the arrays (a memory map's own indexing costs a Python call) and of
        # their bytes, for the checks of the values a query reads
        self._view = {k: np.asarray(getattr(self, k)) for k in _ARRAYS}
        self._bytes = [
            (memoryview(self._view[k]).cast("B"), self._view[k].itemsize) for k in _ARRAYS
        ]
        for name in _ARRAYS:
            if len(getattr(self, name)) != n:
                msg = (
                    f"table array {name!r} has {len(getattr(self, name))} entries, expected "
                    f"{n} states"
                )
                raise TableError(msg)
        self._check_fields()

    def _check_fields(self) -> None:
        """Refuse header fields that cannot describe a table of this state space."""
        names = self.space.names
        cubes = max((cube_of(n) for n in names), default=0)
        outcomes = {f"onTop_{i}" for i in range(1, cubes + 1)}
        if outcomes and self.goal.variable not in outcomes:
            msg = f"goal {self.goal} is not an outcome of these towers ({sorted(outcomes)})"
            raise TableError(msg)
        stray = [n for n in self.fixed if n not in names]
        if stray:
            msg = f"fixed variable(s) {stray} are not treatments of the table"
            raise TableError(msg)
        bad = {k: v for k, v in self.evidence.items() if outcomes and k not in outcomes}
        if bad:
            msg = f"evidence {bad} is not about outcomes of these towers"
            raise TableError(msg)
        if self.method not in ("exact", "logic"):
            msg = f"unknown table method {self.method!r}"
            raise TableError(msg)

    def check_arrays(self) -> None:
        """Refuse array values no table can hold (one pass over every array)."""
        n = self.n_states
        p = np.asarray(self.p)
        problems = {
            "p": bool(np.any((p < 0) | (p > 1))),  # NaN (undefined) compares False: allowed
            "solution": bool(np.any((np.asarray(self.solution) < 0) | (self.solution >= n))),
            "distance": bool(np.any(np.asarray(self.distance) < 0)),
            "reached": bool(np.any(np.asarray(self.reached) > 1)),
            "support": bool(np.any(np.asarray(self.support) < -1)),
        }
        wrong = [k for k, v in problems.items() if v]
        if wrong:
            where = f"{str(self._path)!r}: " if self._path is not None else ""
            msg = f"{where}table array(s) {wrong} hold impossible values (damaged table)"
            raise TableError(msg)

    @property
    def n_states(self) -> int:
        return self.space.size

    @property
    def epsilon(self) -> float:
        return self.options.epsilon

    @property
    def target(self) -> float:
        return self.options.target

    @property
    def min_support(self) -> int:
        return self.options.min_support

    @property
    def tie_break(self) -> TieBreak:
        return self.options.tie_break

    def with_options(self, *, epsilon: float | None = None) -> LookupTable:
        """The same table with another flag threshold (its arrays are shared).

        A table's corrections do not depend on epsilon (every state's closest success is
        computed for the target), so only the decision which plans to correct changes; the
        new epsilon may not exceed the target.
        """
        table = LookupTable(
            fingerprint=self.fingerprint,
            goal=self.goal,
            options=self.options.replace(epsilon=epsilon, target=self.target),
            fixed=self.fixed,
            evidence=self.evidence,
            space=self.space,
            p=self.p,
            solution=self.solution,
            distance=self.distance,
            reached=self.reached,
            support=self.support,
            method=self.method,
        )
        table._path = self._path
        table._blocks, table._block_states = self._blocks, self._block_states
        table._checked = self._checked
        return table

    # ------------------------------------------------------------------ query
    def lookup(self, values: Mapping[str, object], clip: bool = False) -> Correction:
        """The :class:`Correction` for one continuous parametrization, in O(1).

        A value outside its variable's range is an :class:`InputError`, or with ``clip``
        moved to the nearest end of the range. Every value read from the table is checked
        (its block's checksum on the first read of a binary table's block, its range on
        every read), so a damaged table raises :class:`TableError`, never a wrong answer.
        """
        space = self.space
        vals = space.parse_values(values, clip)
        state = space.state_of(vals)
        i = space.flat(state)
        j = self._solution(i)
        p_i = self._p(i)
        p_j = self._p(j)
        distance = int(self._read("distance", i))
        reached = int(self._read("reached", i))
        sup = int(self._read("support", j if self.options.flags(p_i) else i))  # what will run
        if distance < 0 or reached > 1 or sup < -1:
            self._damaged(i, f"distance {distance}, reached {reached}, support {sup}")
        return make_correction(
            space,
            vals,
            p_i,
            space.unflat(j),
            p_j,
            distance,
            bool(reached),
            options=self.options,
            goal=str(self.goal),
            fixed=self.fixed,
            evidence=self.evidence,
            method="table",
            support=None if sup < 0 else sup,
            state=state,
        )

    def _read(self, name: str, i: int):
        """Entry ``i`` of array ``name``, its block's checksum verified on its first read."""
        checked = self._checked
        if checked is not None and not checked[i // self._block_states]:
            self._check_block(i // self._block_states)
        return self._view[name][i]

    def _p(self, i: int) -> float:
        p = float(self._read("p", i))
        if not (0.0 <= p <= 1.0 or math.isnan(p)):
            self._damaged(i, f"p {p!r}")
        return p

    def _solution(self, i: int) -> int:
        j = int(self._read("solution", i))
        if not 0 <= j < self.n_states:
            self._damaged(i, f"solution {j} (the table has {self.n_states} states)")
        return j

    def _damaged(self, i: int, what: str):
        where = f"{str(self._path)!r}: " if self._path is not None else ""
        msg = f"{where}state {i} of the table holds an impossible {what} (damaged table)"
        raise TableError(msg)

    def _check_block(self, b: int) -> None:
        """Verify the checksum of block ``b`` (states ``b * BLOCK_STATES ...``) or raise."""
        lo = b * self._block_states
        hi = min(self.n_states, lo + self._block_states)
        h = hashlib.sha256()
        for raw, size in self._bytes:
            h.update(raw[lo * size : hi * size])
        if h.digest() != self._blocks[b].tobytes():
            where = f"{str(self._path)!r}: " if self._path is not None else ""
            msg = (
                f"{where}states {lo} to {hi - 1} of the table do not match their checksum "
                "(damaged table)"
            )
            raise TableError(msg)
        self._checked[b] = True

    def _read_many(self, name: str, index: np.ndarray) -> np.ndarray:
        """Entries ``index`` of array ``name``, checked as :meth:`_read` checks one."""
        checked = self._checked
        if checked is not None:
            for b in np.unique(np.asarray(index).ravel() // self._block_states):
                if not checked[b]:
                    self._check_block(int(b))
        out = self._view[name][index]
        if name == "p":
            bad = (out < 0) | (out > 1)
            if np.any(bad):
                i = int(np.asarray(index)[bad].ravel()[0])
                self._damaged(i, f"p {float(self._view['p'][i])!r}")
        return out

    # ------------------------------------------------------- the query interface
    #: What :class:`search.core.query.Source` calls this kind of source.
    kind = "table"

    def p_of(self, states, evidence: Mapping[str, str] | None = None) -> np.ndarray:
        """P(goal) of many states at once, as the table holds it.

        ``evidence``, if given, must be the table's own.
        """
        self.check_options(evidence=evidence or None)
        flat = np.asarray(self.space.flat_of(states))
        return self._read_many("p", flat)

    def table(self, *, fixed=None, evidence=None, build=None, **options) -> LookupTable:
        """This table, when the fixed variables, evidence and options asked are its own.

        Anything else needs the model (:class:`FingerprintError` says what differs);
        ``build`` is not used (a table is never rebuilt from itself).
        """
        self.check_options(fixed=fixed or None, evidence=evidence or None, **options)
        return self

    def answers(self, values, clip: bool = False, *, fixed=None, evidence=None):
        """:meth:`lookup` for many actions at once (:func:`search.table_answers`)."""
        from search.batch import table_answers

        return table_answers(self.table(fixed=fixed, evidence=evidence), values, clip)

    def check(self, query) -> None:
        """Refuse a query this table cannot answer: other options, or logic sampling."""
        if query.method != "exact":
            msg = "a lookup table holds exact answers; --method logic needs the model file"
            raise InputError(msg)
        self.check_options(
            fixed=query.fixed or None, evidence=query.evidence or None, **query.overrides()
        )

    def predict(self, state: tuple[int, ...], query) -> dict:
        """P(goal) of one state, as the table holds it."""
        return {"p": self._p(self.space.flat(state)), "evidence": self.evidence}

    def correct(self, values, query) -> Correction:
        """:meth:`lookup`, once the query is known to ask for this table's options."""
        self.check(query)
        return self.lookup(values, query.clip)

    def with_table(self, table) -> LookupTable:
        """Refused: a table answers for itself; another table goes with its model file."""
        msg = "a lookup table answers for itself; give another table with its model file"
        raise InputError(msg)

    def check_model(self, model) -> None:
        """Refuse a model other than the one this table was built for."""
        if model.fingerprint != self.fingerprint:
            msg = (
                f"table was built for model {self.fingerprint[:12]}, not for this model "
                f"({model.fingerprint[:12]}); rebuild it with `stackfix table build`"
            )
            raise FingerprintError(msg)

    def check_options(
        self,
        *,
        epsilon: float | None = None,
        target: float | None = None,
        min_support: int | None = None,
        fixed: Sequence[str] | None = None,
        evidence: Mapping[str, str] | None = None,
        tie_break: TieBreak | str | None = None,
    ) -> None:
        """Refuse a query whose search options differ from those the table was built with."""
        diffs = []
        if epsilon is not None and not math.isclose(float(epsilon), self.epsilon, abs_tol=1e-12):
            diffs.append(f"epsilon {epsilon} (table: {self.epsilon})")
        if target is not None and not math.isclose(float(target), self.target, abs_tol=1e-12):
            diffs.append(f"target {target} (table: {self.target})")
        if min_support is not None and int(min_support) != self.min_support:
            diffs.append(f"min-support {min_support} (table: {self.min_support})")
        if fixed is not None and set(fixed) != set(self.fixed):
            diffs.append(f"fixed {sorted(fixed)} (table: {sorted(self.fixed)})")
        if evidence is not None and dict(evidence) != self.evidence:
            diffs.append(f"evidence {dict(evidence)} (table: {self.evidence})")
        if tie_break is not None and TieBreak.parse(tie_break) is not self.tie_break:
            diffs.append(
                f"tie-break {TieBreak.parse(tie_break).value} (table: {self.tie_break.value})"
            )
        if diffs:
            msg = (
                "table was built with other options: "
                + "; ".join(diffs)
                + "; rebuild it, or answer from the model file"
            )
            raise FingerprintError(msg)

    # -------------------------------------------------------------------- I/O
    def header(self) -> dict:
        """Every field of the table but its arrays."""
        return {
            "format": FORMAT,
            "schema_version": SCHEMA_VERSION,
            "fingerprint": self.fingerprint,
            "goal": self.goal.to_json(),
            "options": self.options.to_json(),
            "epsilon": self.epsilon,
            "tie_break": self.tie_break.value,
            "fixed": list(self.fixed),
            "evidence": dict(self.evidence),
            "method": self.method,
            "n_states": self.n_states,
            "space": self.space.to_json(),
        }

    def save(self, path: str | os.PathLike, fmt: str | None = None) -> str:
        """Write the table atomically; ``fmt`` "json" or "binary" (default: by its size).

        Returns the format written.
        """
        fmt = fmt or ("binary" if self.n_states > BINARY_ABOVE else "json")
        if fmt == "json":
            d = self.header() | {
                "arrays": {
                    k: _encode(np.asarray(getattr(self, k)), dt) for k, dt in _ARRAYS.items()
                }
            }
            d["sha256"] = _document_sha256(d)
            atomic_write_text(path, json.dumps(d, allow_nan=True) + "\n")
        elif fmt == "binary":
            atomic_write(path, self._write_binary)
        else:
            msg = f"unknown table format {fmt!r}; known: {list(FORMATS)}"
            raise InputError(msg)
        return fmt

    def _write_binary(self, tmp: str) -> None:
        arrays = {k: np.ascontiguousarray(getattr(self, k), dtype=dt) for k, dt in _ARRAYS.items()}
        arrays["blocks"] = _block_digests(arrays, self.n_states, BLOCK_STATES)
        head = self.header()
        layout = {}
        # The header holds the offsets, which depend on its own length: fix a length first.
        for _ in range(3):
            text = json.dumps(head | {"arrays": layout}, allow_nan=True).encode("utf-8")
            offset = _aligned(len(MAGIC) + 8 + 32 + len(text))
            new = {}
            for k, arr in arrays.items():
                new[k] = {"offset": offset, "dtype": _ARRAYS.get(k, "|u1"), "count": int(arr.size)}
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

    @classmethod
    def from_json(cls, d, source: str = "<table>") -> LookupTable:
        """A table from the parsed JSON format (schemas 1 to 3)."""
        _check_head(d, source)
        if d.get("schema_version", 0) >= 3 or "sha256" in d:
            if d.get("sha256") != _document_sha256(d):
                msg = f"{source}: table content does not match its checksum (damaged file)"
                raise TableError(msg)
        try:
            space = StateSpace.from_json(d["space"])
            arrays = {
                k: _decode(d["arrays"][k], dt, space.size, k, source)
                for k, dt in _ARRAYS.items()
                if k in d["arrays"] or k != "support"
            }
            table = cls(space=space, **_head_fields(d), **arrays)
            table.check_arrays()
            return table
        except TableError as exc:
            if str(exc).startswith(source):
                raise
            msg = f"{source}: {exc}"
            raise TableError(msg) from None
        except (KeyError, TypeError, ValueError, AttributeError, InputError) as exc:
            msg = f"{source}: malformed table ({type(exc).__name__}: {exc})"
            raise TableError(msg) from None

    @classmethod
    def open(cls, path: str | os.PathLike, *, verify: bool | None = None) -> LookupTable:
        """Open a table file of either format (recognised by its content).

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
                    return cls.from_json(_parse_json(text, source), source)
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
        try:
            space = StateSpace.from_json(d["space"])
            layout = d["arrays"]
            end = max(
                v["offset"] + v["count"] * np.dtype(v["dtype"]).itemsize for v in layout.values()
            )
            if size != end + 32:
                msg = f"{source}: binary table has {size} bytes, expected {end + 32} (truncated?)"
                raise TableError(msg)
            arrays = {}
            for k, dt in _ARRAYS.items():
                v = layout[k]
                if v["dtype"] != dt or v["count"] != space.size:
                    msg = f"{source}: array {k!r} is {v['count']} x {v['dtype']}, expected {dt}"
                    raise TableError(msg)
                arrays[k] = np.memmap(
                    p, dtype=dt, mode="r", offset=v["offset"], shape=(space.size,)
                )
            blocks = None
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
            if blocks is not None:
                table._blocks, table._block_states = np.asarray(blocks), states
                table._checked = np.zeros(len(blocks), dtype=bool)
        except TableError as exc:
            if str(exc).startswith(source):
                raise
            msg = f"{source}: {exc}"
            raise TableError(msg) from None
        except (KeyError, TypeError, ValueError, AttributeError, InputError) as exc:
            msg = f"{source}: malformed table header ({type(exc).__name__}: {exc})"
            raise TableError(msg) from None
        table._path = p
        if verify or (verify is None and table._blocks is None):
            table.verify()
        return table

    @classmethod
    def load(cls, path: str | os.PathLike) -> LookupTable:
        """:meth:`open` with the whole-file checksum verified (what the CLI uses)."""
        return cls.open(path, verify=True)

    def verify(self) -> None:
        """Check a binary table's whole-file SHA-256 (a JSON table's arrays are checked on
        reading); a damaged file raises :class:`TableError`."""
        if self._path is None:
            return
        h = hashlib.sha256()
        with open(self._path, "rb") as fh:
            size = os.fstat(fh.fileno()).st_size
            left = size - 32
            while left > 0:
                block = fh.read(min(left, 1 << 22))
                if not block:
                    break
                h.update(block)
                left -= len(block)
            if h.digest() != fh.read(32):
                msg = f"{str(self._path)!r}: table content does not match its checksum (damaged)"
                raise TableError(msg)
        self.check_arrays()
        if self._checked is not None:  # the whole file is the one written: so is every block
            self._checked[:] = True

    # ----------------------------------------------------------------- export
    def _write_csv(self, tmp: str) -> None:
        import pyarrow as pa
        import pyarrow.csv as pcsv

        writer = None
        try:
            for cols in _csv_chunks(self):
                batch = pa.table({k: pa.array(v, from_pandas=True) for k, v in cols.items()})
                if writer is None:
                    writer = pcsv.CSVWriter(tmp, batch.schema)
                writer.write_table(batch)
        finally:
            if writer is not None:
                writer.close()

    def rows(self) -> Iterator[dict]:
        """One dict per state: its intervals, p, support, the solution's intervals, p and
        distance."""
        names = self.space.names
        for i in range(self.n_states):
            state = self.space.unflat(i)
            j = int(self.solution[i])
            sol = self.space.unflat(j)
            row: dict = {"state": i}
            row |= {
                n: self.space.labels[a][k]
                for a, (n, k) in enumerate(zip(names, state, strict=True))
            }
            row["p"] = _nan_none(self.p[i])
            row["support"] = _support_none(self.support[i])
            row |= {
                f"solution_{n}": self.space.labels[a][k]
                for a, (n, k) in enumerate(zip(names, sol, strict=True))
            }
            row["p_solution"] = _nan_none(self.p[j])
            row["distance"] = int(self.distance[i])
            row["reached"] = bool(self.reached[i])
            yield row

    def export(self, path: str | os.PathLike, fmt: str) -> None:
        """Write the rows as CSV or as a JSON object (header fields + ``rows``), atomically.

        CSV is written in chunks of states (any size of table); row-wise JSON is for tables of
        at most ``JSON_ROWS_LIMIT`` states.
        """
        if fmt == "csv":
            atomic_write(path, self._write_csv)
        elif fmt == "json":
            if self.n_states > JSON_ROWS_LIMIT:
                msg = (
                    f"a table of {self.n_states:,} states is too large for row-wise JSON "
                    f"(at most {JSON_ROWS_LIMIT:,}); export it as CSV"
                )
                raise InputError(msg)
            head = self.header()
            head["format"] = FORMAT + ".rows"
            head["rows"] = list(self.rows())
            atomic_write_text(path, json.dumps(head, indent=None) + "\n")
        else:
            msg = f"unknown export format {fmt!r}; known: ['csv', 'json']"
            raise InputError(msg)


JSON_ROWS_LIMIT = 1_000_000


def _csv_chunks(table: LookupTable, chunk: int = 1 << 20):
    """The rows of :meth:`LookupTable.rows` as column arrays, ``chunk`` states at a time."""
    space = table.space
    labels = [np.asarray(lab, dtype=object) for lab in space.labels]
    p, sol = np.asarray(table.p), np.asarray(table.solution)
    for start in range(0, table.n_states, chunk):
        idx = np.arange(start, min(start + chunk, table.n_states))
        cols: dict[str, np.ndarray] = {"state": idx}
        state = np.unravel_index(idx, space.shape)
        j = sol[idx].astype(np.int64)
        target = np.unravel_index(j, space.shape)
        for a, n in enumerate(space.names):
            cols[n] = labels[a][state[a]]
        cols["p"] = p[idx]
        sup = np.asarray(table.support)[idx]
        cols["support"] = np.where(sup < 0, None, sup).astype(object)
        for a, n in enumerate(space.names):
            cols[f"solution_{n}"] = labels[a][target[a]]
        cols["p_solution"] = p[j]
        cols["distance"] = np.asarray(table.distance)[idx].astype(np.int64)
        cols["reached"] = np.asarray(table.reached)[idx].astype(np.int64)
        yield cols


def _block_digests(arrays: Mapping[str, np.ndarray], n: int, states: int) -> np.ndarray:
    """The SHA-256 of each block of ``states`` states: (blocks * 32,) bytes."""
    count = -(-n // states)
    out = np.empty((count, _DIGEST), dtype=np.uint8)
    parts = [arrays[k] for k in _ARRAYS]
    for b in range(count):
        lo, hi = b * states, min(n, (b + 1) * states)
        h = hashlib.sha256()
        for arr in parts:
            h.update(arr[lo:hi])
        out[b] = np.frombuffer(h.digest(), dtype=np.uint8)
    return out.reshape(-1)


def _aligned(n: int) -> int:
    return -(-n // _ALIGN) * _ALIGN


def _nan_none(x) -> float | None:
    x = float(x)
    return None if math.isnan(x) else x


def _support_none(x) -> int | None:
    x = int(x)
    return None if x < 0 else x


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


def build_table(
    model,
    *,
    epsilon: float | None = None,
    target: float | None = None,
    min_support: int | None = None,
    tie_break: TieBreak | str | None = None,
    fixed: Sequence[str] = (),
    evidence: Mapping[str, str] | None = None,
    progress: Callable[[str], None] | None = None,
) -> LookupTable:
    """Build the lookup table of a :class:`CorrectionModel` for every treatment state.

    The exact p and support of every state, then one multi-source BFS for every state's
    correction.

    Parameters
    ----------
    model
        The correction model.
    epsilon, target, min_support, tie_break
        Search options; those left at None are the model's (the ones chosen for it).
    fixed
        Treatment variables that may not change.
    evidence
        Observed outcomes.
    progress
        Called with a short description before each step.

    Returns
    -------
    LookupTable
        Every state's p, its correction, the correction's p and distance, and its support.

    Examples
    --------
    >>> from search.model import load_model
    >>> table = build_table(load_model("benchmarks/results/models/e1_paper.json"), epsilon=0.5)
    >>> table.n_states, table.epsilon
    (75, 0.5)
    """
    from search.bfs import nearest_success_grid

    step = progress or (lambda _name: None)
    options = model.options.replace(
        epsilon=epsilon, target=target, min_support=min_support, tie_break=tie_break
    )
    space = model.space
    fixed_axes = space.axes(fixed)
    evidence = model.check_evidence(evidence)
    step("exact inference over all states")
    grid = model.success_grid(evidence)
    support = model.support_grid(evidence)
    eligible = model.eligible_grid(options.min_support, evidence)
    step("multi-source BFS")
    solution, distance, reached = nearest_success_grid(
        grid, options.target, fixed_axes=fixed_axes, tie_break=options.tie_break, eligible=eligible
    )
    sup = (
        np.full(space.size, -1, dtype=np.int64)
        if support is None
        else np.ascontiguousarray(support, dtype=np.int64).reshape(-1)
    )
    return LookupTable(
        fingerprint=model.fingerprint,
        goal=model.goal,
        options=options,
        fixed=tuple(space.names[a] for a in fixed_axes),
        evidence=evidence,
        space=space,
        p=np.ascontiguousarray(grid, dtype=np.float64).reshape(-1),
        solution=solution.astype(np.int32),
        distance=distance.astype(np.int16),
        reached=reached.astype(np.uint8),
        support=sup,
    )
