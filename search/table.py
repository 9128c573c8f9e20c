"""The lookup table: every treatment state's p, its correction, the correction's p and distance.

Built once per model and search options (epsilon, fixed variables, evidence, tie-break) by
one vectorised pass (exact grid + multi-source BFS), then queried in O(1): a query maps the
continuous values to a state and reads its row, so the table-query path of ``stackfix``
imports only the standard library. The file is versioned JSON; its arrays are little-endian
binary in base64 (with a SHA-256 each), which parses in milliseconds even for the E2 tower's
151,875 states. It carries the model's fingerprint, so a table built for another model is
refused. Export to CSV or to row-wise JSON for other tools.
"""

from __future__ import annotations

import base64
import csv
import hashlib
import json
import math
import os
import sys
from array import array
from collections.abc import Callable, Iterator, Mapping, Sequence
from pathlib import Path

from search.correction import Correction, make_correction
from search.errors import FingerprintError, InputError, TableError
from search.goal import Goal
from search.options import DEFAULT_EPSILON, TieBreak, check_epsilon
from search.space import StateSpace
from stackfix.files import atomic_write_text, read_json

__all__ = ["FORMAT", "SCHEMA_VERSION", "LookupTable", "build_table"]

FORMAT = "stackfix.table"
SCHEMA_VERSION = 1
# name -> (array typecode, numpy dtype): numpy is not needed to read a table.
_ARRAYS = {
    "p": ("d", "<f8"),
    "solution": ("i", "<i4"),
    "distance": ("h", "<i2"),
    "reached": ("B", "|u1"),
}


def _encode(values, typecode: str) -> dict:
    arr = array(typecode, values) if not isinstance(values, array) else array(typecode, values)
    if sys.byteorder == "big":
        arr.byteswap()
    text = base64.b64encode(arr.tobytes()).decode("ascii")
    return {"data": text, "sha256": hashlib.sha256(text.encode("ascii")).hexdigest()}


class _Base64Array:
    """A read-only little-endian array kept as base64 text: an element is decoded on access.

    A query reads one element of each array, so decoding the whole table (tens of ms for
    the E2 tower) would dominate the command's run time; base64 maps every 3 bytes to 4
    characters, so element i comes from a short aligned slice of the text.
    """

    _DECODE_ALL_AFTER = 32  # many queries (batch correction): decode once instead

    def __init__(self, text: str, typecode: str, n: int) -> None:
        self._text, self._typecode, self._n = text, typecode, n
        self._size = array(typecode).itemsize
        self._hits = 0
        self._full: array | None = None

    def __len__(self) -> int:
        return self._n

    def __getitem__(self, i: int):
        i = int(i)
        if not 0 <= i < self._n:
            raise IndexError(i)
        if self._full is not None:
            return self._full[i]
        self._hits += 1
        if self._hits > self._DECODE_ALL_AFTER:
            self._full = self.materialize()
            return self._full[i]
        start, stop = i * self._size, (i + 1) * self._size
        a, b = start // 3 * 4, -(-stop // 3) * 4
        raw = base64.b64decode(self._text[a:b])[start - start // 3 * 3 :][: self._size]
        out = array(self._typecode, raw)
        if sys.byteorder == "big":
            out.byteswap()
        return out[0]

    def __iter__(self):
        return iter(self.materialize())

    def materialize(self) -> array:
        out = array(self._typecode, base64.b64decode(self._text))
        if sys.byteorder == "big":
            out.byteswap()
        return out


def _decode(obj, typecode: str, n: int, name: str, source: str) -> _Base64Array:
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
    size = array(typecode).itemsize
    if len(text) != -(-n * size // 3) * 4:
        msg = f"{source}: array {name!r} has {len(text)} base64 characters, expected {n} values"
        raise TableError(msg)
    return _Base64Array(text, typecode, n)


class LookupTable:
    """Answers of Algorithm 2 for every state of one model under fixed search options.

    Arrays are flat over the state grid (C order of ``space.names``): ``p`` (success
    probability, NaN where undefined), ``solution`` (flat index of the closest successful or
    best reachable state), ``distance`` (interval moves to it) and ``reached`` (1 if it beats
    epsilon).
    """

    def __init__(
        self,
        *,
        fingerprint: str,
        goal: Goal,
        epsilon: float,
        tie_break: TieBreak,
        fixed: Sequence[str],
        evidence: Mapping[str, str],
        space: StateSpace,
        p: Sequence[float],
        solution: Sequence[int],
        distance: Sequence[int],
        reached: Sequence[int],
        method: str = "exact",
    ) -> None:
        self.fingerprint = fingerprint
        self.goal = goal
        self.epsilon = float(epsilon)
        self.tie_break = TieBreak(tie_break)
        self.fixed = tuple(fixed)
        self.evidence = dict(evidence)
        self.space = space
        self.p, self.solution, self.distance, self.reached = p, solution, distance, reached
        self.method = method
        n = space.size
        for name in _ARRAYS:
            if len(getattr(self, name)) != n:
                msg = (
                    f"table array {name!r} has {len(getattr(self, name))} entries, expected {n} "
                    "states"
                )
                raise TableError(msg)

    @property
    def n_states(self) -> int:
        return self.space.size

    def _full(self, name: str):
        arr = getattr(self, name)
        return arr.materialize() if isinstance(arr, _Base64Array) else arr

    # ------------------------------------------------------------------ query
    def lookup(self, values: Mapping[str, object]) -> Correction:
        """The :class:`Correction` for one continuous parametrization, in O(1)."""
        space = self.space
        vals = space.parse_values(values)
        i = space.flat(space.state_of(vals))
        j = int(self.solution[i])
        return make_correction(
            space,
            vals,
            float(self.p[i]),
            space.unflat(j),
            float(self.p[j]),
            int(self.distance[i]),
            bool(self.reached[i]),
            epsilon=self.epsilon,
            goal=str(self.goal),
            fixed=self.fixed,
            evidence=self.evidence,
            method="table",
        )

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
        fixed: Sequence[str] | None = None,
        evidence: Mapping[str, str] | None = None,
        tie_break: TieBreak | str | None = None,
    ) -> None:
        """Refuse a query whose search options differ from those the table was built with."""
        diffs = []
        if epsilon is not None and not math.isclose(float(epsilon), self.epsilon, abs_tol=1e-12):
            diffs.append(f"epsilon {epsilon} (table: {self.epsilon})")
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
                + "; rebuild it or query the model"
            )
            raise FingerprintError(msg)

    # -------------------------------------------------------------------- I/O
    def to_json(self) -> dict:
        return {
            "format": FORMAT,
            "schema_version": SCHEMA_VERSION,
            "fingerprint": self.fingerprint,
            "goal": self.goal.to_json(),
            "epsilon": self.epsilon,
            "tie_break": self.tie_break.value,
            "fixed": list(self.fixed),
            "evidence": dict(self.evidence),
            "method": self.method,
            "n_states": self.n_states,
            "space": self.space.to_json(),
            "arrays": {k: _encode(self._full(k), tc) for k, (tc, _) in _ARRAYS.items()},
        }

    def save(self, path: str | os.PathLike) -> None:
        atomic_write_text(path, json.dumps(self.to_json(), allow_nan=True) + "\n")

    @classmethod
    def from_json(cls, d, source: str = "<table>") -> LookupTable:
        if not isinstance(d, dict) or d.get("format") != FORMAT:
            got = d.get("format") if isinstance(d, dict) else type(d).__name__
            msg = f"{source}: not a stackfix table (format {got!r}, expected {FORMAT!r})"
            raise TableError(msg)
        if d.get("schema_version") != SCHEMA_VERSION:
            msg = (
                f"{source}: unsupported table schema_version {d.get('schema_version')!r}; this "
                f"version reads {SCHEMA_VERSION}"
            )
            raise TableError(msg)
        try:
            space = StateSpace.from_json(d["space"])
            arrays = {
                k: _decode(d["arrays"][k], tc, space.size, k, source)
                for k, (tc, _) in _ARRAYS.items()
            }
            return cls(
                fingerprint=str(d["fingerprint"]),
                goal=Goal.from_json(d["goal"]),
                epsilon=float(d["epsilon"]),
                tie_break=TieBreak(d["tie_break"]),
                fixed=tuple(str(v) for v in d["fixed"]),
                evidence={str(k): str(v) for k, v in d["evidence"].items()},
                space=space,
                method=str(d.get("method", "exact")),
                **arrays,
            )
        except TableError:
            raise
        except (KeyError, TypeError, ValueError, AttributeError) as exc:
            msg = f"{source}: malformed table ({type(exc).__name__}: {exc})"
            raise TableError(msg) from None

    @classmethod
    def load(cls, path: str | os.PathLike) -> LookupTable:
        p = Path(path)
        d = read_json(p, "table file", TableError)
        return cls.from_json(d, repr(str(p)))

    # ----------------------------------------------------------------- export
    def rows(self) -> Iterator[dict]:
        """One dict per state: its intervals, p, the solution's intervals, p and distance."""
        names = self.space.names
        p, solution = self._full("p"), self._full("solution")
        distance, reached = self._full("distance"), self._full("reached")
        for i in range(self.n_states):
            state = self.space.unflat(i)
            j = int(solution[i])
            sol = self.space.unflat(j)
            row: dict = {"state": i}
            row |= {
                n: self.space.labels[a][k]
                for a, (n, k) in enumerate(zip(names, state, strict=True))
            }
            row["p"] = _nan_none(p[i])
            row |= {
                f"solution_{n}": self.space.labels[a][k]
                for a, (n, k) in enumerate(zip(names, sol, strict=True))
            }
            row["p_solution"] = _nan_none(p[j])
            row["distance"] = int(distance[i])
            row["reached"] = bool(reached[i])
            yield row

    def export(self, path: str | os.PathLike, fmt: str) -> None:
        """Write the rows as CSV or as a JSON object (header fields + ``rows``), atomically."""
        if fmt == "csv":
            import io

            buf = io.StringIO()
            rows = self.rows()
            first = next(rows)
            w = csv.DictWriter(buf, fieldnames=list(first), lineterminator="\n")
            w.writeheader()
            w.writerow(first)
            w.writerows(rows)
            atomic_write_text(path, buf.getvalue())
        elif fmt == "json":
            head = {k: v for k, v in self.to_json().items() if k not in ("arrays", "format")}
            head["format"] = FORMAT + ".rows"
            head["rows"] = list(self.rows())
            atomic_write_text(path, json.dumps(head, indent=None) + "\n")
        else:
            msg = f"unknown export format {fmt!r}; known: ['csv', 'json']"
            raise InputError(msg)


def _nan_none(x: float) -> float | None:
    x = float(x)
    return None if math.isnan(x) else x


def build_table(
    model,
    *,
    epsilon: float = DEFAULT_EPSILON,
    fixed: Sequence[str] = (),
    evidence: Mapping[str, str] | None = None,
    tie_break: TieBreak | str = TieBreak.FIRST,
    progress: Callable[[str], None] | None = None,
) -> LookupTable:
    """Build the table of a :class:`CorrectionModel`: exact p of every state, then one
    multi-source BFS for every state's correction."""
    import numpy as np

    from search.bfs import nearest_success_grid

    step = progress or (lambda _name: None)
    eps = check_epsilon(epsilon)
    tie = TieBreak.parse(tie_break)
    space = model.space
    fixed_axes = space.axes(fixed)
    evidence = model.check_evidence(evidence)
    step("exact inference over all states")
    grid = model.success_grid(evidence)
    step("multi-source BFS")
    solution, distance, reached = nearest_success_grid(
        grid, eps, fixed_axes=fixed_axes, tie_break=tie
    )
    return LookupTable(
        fingerprint=model.fingerprint,
        goal=model.goal,
        epsilon=eps,
        tie_break=tie,
        fixed=tuple(space.names[a] for a in fixed_axes),
        evidence=evidence,
        space=space,
        p=array("d", np.ascontiguousarray(grid, dtype=np.float64).reshape(-1).tobytes()),
        solution=array("i", solution.astype(np.int32).tobytes()),
        distance=array("h", distance.astype(np.int16).tobytes()),
        reached=array("B", reached.astype(np.uint8).tobytes()),
    )
