"""The lookup table in memory: every treatment state's p, its correction, the correction's p
and distance.

Built once per model and search options (flag threshold epsilon, correction target, least
support, fixed variables, evidence, tie-break) by one vectorised pass (exact grid, support grid,
multi-source BFS), then queried in O(1): a query maps the continuous values to a state and reads
its row. It carries the model's fingerprint, so a table built for another model is refused.

**No query returns a damaged value**, verified or not: :meth:`LookupTable.lookup` checks the
block checksum of every block it reads the first time it reads it (a 592 MB table of 27
million states is opened in a millisecond and pays for each block once, on its first query)
and the range of every value it reads on every query, so a damaged table raises
:class:`TableError` instead of answering. A binary table written without block checksums is
verified whole when opened, unless ``open(..., verify=False)`` says not to (then only the
ranges of the values read are checked).

Its file formats are :mod:`search.paper.table.formats` and its export to other tools
:mod:`search.paper.table.export`, functions of the table its methods call; it is built by
:func:`search.paper.table.build.build_table`.
"""

from __future__ import annotations

import hashlib
import math
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from search.core.errors import FingerprintError, InputError, TableError
from search.core.goal import Goal
from search.core.options import HoldsOptions, SearchOptions, TieBreak
from search.paper.correction import Correction, make_correction
from search.paper.space import StateSpace
from search.paper.table import export as _export
from search.paper.table import formats
from search.paper.table.formats import ARRAYS, BLOCK_STATES
from stackfix.variables import cube_of

__all__ = ["LookupTable"]


class LookupTable(HoldsOptions):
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
        self._view = {k: np.asarray(getattr(self, k)) for k in ARRAYS}
        self._bytes = [
            (memoryview(self._view[k]).cast("B"), self._view[k].itemsize) for k in ARRAYS
        ]
        for name in ARRAYS:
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
        solution = np.asarray(self.solution)
        bad_solution = bool(np.any((solution < 0) | (solution >= n)))
        reached = np.asarray(self.reached) == 1
        if not bad_solution:  # a reached correction reaches the target: its solution's p does
            flagged = self.options.flags(p) & reached
            reached_ok = self.options.reaches(p[solution[flagged]])
        problems = {
            # NaN (undefined) only where evidence can have probability zero
            "p": bool(np.any((p < 0) | (p > 1) | (np.isnan(p) & (not self.evidence)))),
            "solution": bad_solution,
            "distance": bool(np.any(np.asarray(self.distance) < 0)),
            "reached": bool(np.any(np.asarray(self.reached) > 1))
            or (not bad_solution and not bool(np.all(reached_ok))),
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

    # ------------------------------------------------------------------ files
    def header(self) -> dict:
        """Every field of the table but its arrays (:func:`search.paper.table.formats.header`)."""
        return formats.header(self)

    def save(self, path, fmt: str | None = None) -> str:
        """Write the table atomically, ``fmt`` "json" or "binary" (default: by its size);
        returns the format written (:func:`search.paper.table.formats.save`)."""
        return formats.save(self, path, fmt)

    @classmethod
    def from_json(cls, d, source: str = "<table>") -> LookupTable:
        """A table from the parsed JSON format (:func:`search.paper.table.formats.from_json`)."""
        return formats.from_json(cls, d, source)

    @classmethod
    def open(cls, path, *, verify: bool | None = None) -> LookupTable:
        """Open a table file of either format, a binary one memory-mapped
        (:func:`search.paper.table.formats.open_table`: what is checked when)."""
        return formats.open_table(cls, path, verify=verify)

    @classmethod
    def load(cls, path) -> LookupTable:
        """:meth:`open` with the whole-file checksum verified (what the CLI uses)."""
        return cls.open(path, verify=True)

    def attach(self, path, blocks: np.ndarray | None = None, states: int = BLOCK_STATES) -> None:
        """The file this table reads (memory-mapped), with its per-block checksums
        (``blocks``, one row of 32 bytes per ``states`` states; None: none written)."""
        self._path = Path(path)
        if blocks is not None:
            self._blocks, self._block_states = blocks, states
            self._checked = np.zeros(len(blocks), dtype=bool)

    def verify(self) -> None:
        """Check a binary table's whole-file SHA-256 (a JSON table's arrays are checked on
        reading) and its arrays' values; a damaged file raises :class:`TableError`."""
        if self._path is None:
            return
        formats.check_file(self._path)
        self.check_arrays()
        if self._checked is not None:  # the whole file is the one written: so is every block
            self._checked[:] = True

    def rows(self):
        """One dict per state (:func:`search.paper.table.export.rows`)."""
        return _export.rows(self)

    def export(self, path, fmt: str) -> None:
        """Write the rows as CSV or row-wise JSON, atomically
        (:func:`search.paper.table.export.export`)."""
        _export.export(self, path, fmt)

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
        if reached and self.options.flags(p_i) and not self.options.reaches(p_j):
            self._damaged(i, f"solution {j}, 'reached' at p {p_j!r}, not above the target")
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
        if not (0.0 <= p <= 1.0 or (math.isnan(p) and self.evidence)):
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
            bad = (out < 0) | (out > 1) | (np.isnan(out) & (not self.evidence))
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

    def policy(
        self, options=None, *, fixed=None, evidence=None, build=None, progress=None,
        observation=None,
    ) -> LookupTable:  # fmt: skip
        """This table, when the options, fixed variables and evidence asked are its own.

        Anything else needs the model (:class:`FingerprintError` says what differs);
        ``build`` and ``progress`` are not used (a table is never rebuilt from itself).
        """
        from search.core.noise import exact_only

        exact_only(observation, "a lookup table", "--observation-noise")
        asked = {} if options is None else {
            "epsilon": options.epsilon, "target": options.target,
            "min_support": options.min_support, "tie_break": options.tie_break,
            "noise": options.noise,
        }  # fmt: skip
        self.check_options(fixed=fixed or None, evidence=evidence or None, **asked)
        return self

    def options_for(self, noise) -> SearchOptions:
        """The table's options; execution noise is refused (it holds exact answers)."""
        from search.core.noise import exact_only

        exact_only(noise, "a lookup table")
        return self.options

    def query_options(self, query) -> SearchOptions:
        """The query's options in place of the table's (noise refused)."""
        return query.options(self.options_for(query.noise))

    def answers(self, values, clip: bool = False, *, fixed=None, evidence=None):
        """:meth:`lookup` for many actions at once (:func:`search.table_answers`)."""
        from search.paper.batch import table_answers

        return table_answers(self.policy(fixed=fixed, evidence=evidence), values, clip)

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

    def at(self, names=None, scene=None):
        """This source for the tower whose treatments are ``names`` and the cubes of ``scene``:
        itself, for its own cubes (its checks refuse names of another tower; other cubes are
        refused here, :func:`search.core.scene.own_cubes_only`)."""
        from search.core.scene import own_cubes_only

        own_cubes_only(self.kind, scene)
        return self

    def outside(self, names=None, scene=None, noise=None) -> list:
        """Nothing: this source answers for its own tower and cubes only (it refuses others)."""
        return []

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
        noise=None,
    ) -> None:
        """Refuse a query whose search options differ from those the table was built with
        (a table answers for the exact action: no execution noise)."""
        from search.core.noise import exact_only

        exact_only(noise, "a lookup table")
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
