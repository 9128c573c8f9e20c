"""PC-stable structure learning, matching bnlearn 5.2.1's ``pc.stable``.

PC-stable is the order-independent PC algorithm of D. Colombo and M. H. Maathuis,
"Order-independent constraint-based causal structure learning", *Journal of Machine Learning
Research* 15 (2014) 3741-3782: the adjacencies are frozen at the start of each conditioning
level, so the skeleton does not depend on the order in which the pairs are tested.

Skeleton (order-independent variant): start from the complete graph; at conditioning-set
size ``d = 0, 1, ...`` every still-adjacent pair ``(x, y)`` (x first in column order) is
tested against the adjacencies *frozen at the start of the level*:

* subsets of size d of adj(x) \\ {y} (column order, lexicographic), stopping at the first
  with ``p > alpha``;
* then, only if ``d > 0``, the subsets of adj(y) \\ {x}: for ``d == 1`` the neighbours of x
  are left out (those tests were just run), and y's side is skipped when both sides have
  the same neighbours;
* the first separating set found and its p-value are kept.

Pairs whose two endpoints have fewer than d neighbours drop out; the loop ends when no
pair has enough. ``ntests`` is bnlearn's test counter, which counts a test with an empty
conditioning set twice (``indep_test`` and ``allsubs_test`` both increment it); the reference
counts match only with that rule. ``ntests_run`` is the number of tests actually run.
Orientation (v-structures, then rule propagation) is in :mod:`bn.cpdag`.

The CI test is pluggable: ``"x2"``, ``"mi"``, or a callable ``f(x, y, z) -> p-value`` on
variable names, e.g. :func:`bn.dseparation_test` as an oracle.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from itertools import combinations

import networkx as nx

from bn.citest import TESTS, CountingTest
from bn.cpdag import SkippedVStructure, VStructure, apply_vstructures, propagate
from bn.data import DiscreteData
from bn.errors import BNError, DataError, StructureError

__all__ = ["PCResult", "Sepset", "pc_stable"]

CITestFn = Callable[[str, str, tuple[str, ...]], float]


@dataclass(frozen=True)
class Sepset:
    """The separating set found for a non-adjacent pair, and the p-value of that test."""

    x: str
    y: str
    z: tuple[str, ...]
    p_value: float


@dataclass
class PCResult:
    """Output of :func:`pc_stable`.

    ``cpdag`` has a directed arc once and an undirected edge as both directions.
    ``sepsets`` maps ``frozenset({x, y})`` of each separated pair to its :class:`Sepset`
    (pairs removed by the blacklist have none). ``ntests`` is bnlearn's count, in which a
    marginal test counts twice; ``ntests_run`` is the number of tests actually run.
    ``skipped`` lists the v-structures not applied because they conflicted with stronger ones.
    """

    nodes: tuple[str, ...]
    cpdag: nx.DiGraph
    skeleton: nx.Graph
    sepsets: dict[frozenset[str], Sepset]
    ntests: int
    ntests_run: int
    skipped: list[SkippedVStructure] = field(default_factory=list)
    alpha: float = 0.05
    test: str = "x2"

    def directed_arcs(self) -> list[tuple[str, str]]:
        g = self.cpdag
        return [(u, v) for u, v in g.edges if not g.has_edge(v, u)]

    def undirected_edges(self) -> list[tuple[str, str]]:
        """Each undirected edge once, as ``(u, v)`` with u before v in column order."""
        pos = {n: i for i, n in enumerate(self.nodes)}
        g = self.cpdag
        return [(u, v) for u, v in g.edges if g.has_edge(v, u) and pos[u] < pos[v]]


class _NamedTest:
    """Adapts a callable on names to the index-based protocol, counting its calls."""

    def __init__(self, fn: CITestFn, names: tuple[str, ...]) -> None:
        self.fn = fn
        self.names = names
        self.ntests = 0
        self.extra_count = 0

    def pvalues(self, tests) -> list[float]:
        return [self.pvalue(x, y, z) for x, y, z in tests]

    def pvalue(self, x: int, y: int, z: Sequence[int] = ()) -> float:
        self.ntests += 1
        n = self.names
        out = self.fn(n[x], n[y], tuple(n[k] for k in z))
        p = getattr(out, "p_value", out)
        try:
            return float(p)
        except (TypeError, ValueError):
            msg = (
                f"CI test returned {out!r} for ({n[x]}, {n[y]} | {[n[k] for k in z]}); expected "
                "a p-value"
            )
            raise BNError(msg) from None


def _arc_list(arcs, names: tuple[str, ...], what: str) -> set[tuple[int, int]]:
    if arcs is None:
        return set()
    pos = {n: i for i, n in enumerate(names)}
    out = set()
    for arc in arcs:
        try:
            u, v = arc
        except (TypeError, ValueError):
            msg = f"{what} entries must be (from, to) pairs, got {arc!r}"
            raise StructureError(msg) from None
        for node in (u, v):
            if node not in pos:
                msg = f"{what} arc {arc!r} names unknown node {node!r}; known: {list(names)}"
                raise StructureError(msg)
        if u == v:
            msg = f"{what} arc {arc!r} is a loop"
            raise StructureError(msg)
        out.add((pos[u], pos[v]))
    return out


@dataclass
class _Pair:
    x: int
    y: int
    p_value: float = 0.0
    dsep: tuple[int, ...] | None = None
    max_adjacent: int = 0


def _tests_of(sides, d: int):
    """All tests of one pair at level d, in bnlearn's order: x's side, then y's side."""
    for a, b, sx in sides:
        if d == 0:
            yield a, b, ()
        else:
            for z in combinations(sx, d):
                yield a, b, z


def _skeleton(tester, n: int, alpha: float, max_sx: int, white, black, bnlearn_sizes: bool):
    pairs = [_Pair(x, y) for x, y in combinations(range(n), 2)]
    adj = [set(range(n)) - {v} for v in range(n)]
    nbr_size = [n - 1] * len(pairs)
    for d in range(0, min(max_sx, n - 2) + 1):
        frozen = [sorted(s) for s in adj]
        active = []
        for k, pair in enumerate(pairs):
            if d > nbr_size[k]:
                continue
            x, y = pair.x, pair.y
            if (x, y) in white or (y, x) in white:
                pair.p_value, pair.dsep, pair.max_adjacent = 0.0, None, 0
                continue
            if (x, y) in black and (y, x) in black:
                pair.p_value, pair.dsep, pair.max_adjacent = 1.0, None, 0
                continue
            if pair.dsep is not None:
                continue
            nbr1 = [v for v in frozen[x] if v != y]
            nbr2 = [v for v in frozen[y] if v != x]
            if len(nbr1) < d and len(nbr2) < d:
                pair.max_adjacent = 0
                continue
            sides = []
            # bnlearn records max(|nbr1|, |nbr2|) *after* dropping y's neighbours shared with
            # x at level 1, and skips the pair at any later level larger than that; a separating
            # set on y's side only can then be missed (e.g. N1 -> N2 <- N0 -> N3, N2 -> N3:
            # N1, N3 are separated by {N0, N2} at level 2). ``bnlearn_sizes=False`` counts the
            # full neighbourhoods, as textbook PC-stable does.
            full_size = max(len(nbr1), len(nbr2))
            if len(nbr1) >= d:
                sides.append((x, y, nbr1))
            if d == 1:
                in1 = set(nbr1)
                nbr2 = [v for v in nbr2 if v not in in1]
            if len(nbr2) >= d and d > 0 and set(nbr1) != set(nbr2):
                sides.append((y, x, nbr2))
            pair.p_value, pair.dsep = 0.0, None
            pair.max_adjacent = max(len(nbr1), len(nbr2)) if bnlearn_sizes else full_size
            active.append((pair, _tests_of(sides, d)))
        # Adjacencies are frozen for the whole level, so pairs are independent of each
        # other: run them in lock-step rounds (the k-th test of every pair still searching)
        # and evaluate each round as one batch. Each pair still sees its tests in bnlearn's
        # order and stops at the first separating set, so results and counts are unchanged.
        while active:
            batch, owners = [], []
            for pair, tests in active:
                nxt = next(tests, None)
                if nxt is not None:
                    batch.append(nxt)
                    owners.append((pair, tests))
            if not batch:
                break
            pvals = tester.pvalues(batch)
            if d == 0:
                # bnlearn counts a test with an empty conditioning set twice (indep_test and
                # allsubs_test both bump the counter); mirror it so ntests compares.
                tester.extra_count += len(batch)
            active = []
            for (pair, tests), (_, _, z), p in zip(owners, batch, pvals, strict=True):
                if p > alpha:
                    pair.p_value, pair.dsep, pair.max_adjacent = float(p), tuple(z), 0
                else:
                    active.append((pair, tests))
        for pair in pairs:
            if not pair.p_value < alpha:
                adj[pair.x].discard(pair.y)
                adj[pair.y].discard(pair.x)
        nbr_size = [p.max_adjacent for p in pairs]
        if all(s <= d for s in nbr_size):
            break
    return pairs, adj


def _blacklisted_vstructure(tester, y, x, z, adj, alpha, max_sx):
    """bnlearn's fallback when (y, z) has no separating set because it was blacklisted:
    test y, z given x plus subsets of the smaller neighbourhood; a collider iff all fail."""
    sy = [v for v in sorted(adj[y]) if v not in (x, z)]
    sz = [v for v in sorted(adj[z]) if v not in (x, y)]
    sx = sy if len(sy) <= len(sz) else sz
    max_p = p = tester.pvalue(y, z, (x,))
    tester.extra_count += 1
    if p > alpha:
        return None
    for size in range(1, min(max_sx, len(sx)) + 1):
        for sub in combinations(sx, size):
            p = tester.pvalue(y, z, (x, *sub))
            max_p = max(max_p, p)
            if p > alpha:
                return None
    return max_p


def pc_stable(
    data: DiscreteData | Sequence[str],
    alpha: float = 0.05,
    test: str | CITestFn = "x2",
    max_sx: int | None = None,
    blacklist: Iterable[tuple[str, str]] | None = None,
    whitelist: Iterable[tuple[str, str]] | None = None,
    bnlearn_sizes: bool = True,
) -> PCResult:
    """Learn a CPDAG with bnlearn's PC-stable.

    Parameters
    ----------
    data
        A :class:`DiscreteData`; with a callable ``test`` it may instead be the sequence of
        variable names (an oracle needs no data).
    alpha
        Significance level; a pair is independent iff ``p > alpha``.
    test
        ``"x2"``, ``"mi"`` or a callable ``f(x, y, z) -> p`` on names (it may also return
        an object with a ``p_value`` attribute).
    max_sx
        Largest conditioning set tried (``None``: no limit).
    blacklist, whitelist
        ``(from, to)`` arcs. A pair blacklisted in both directions is never adjacent; a
        pair whitelisted in either direction always is. A blacklisted arc is never in the
        result and a whitelisted directed arc keeps its direction.
    bnlearn_sizes
        Reproduce bnlearn 5.2.1 exactly (the default), including its neighbourhood-size
        bookkeeping, which can keep an edge whose separating set lies only on the second
        endpoint's side; ``False`` gives textbook PC-stable (the same tests, plus those
        bnlearn skips), which returns the true CPDAG under a d-separation oracle.

    Returns
    -------
    PCResult
        The CPDAG (undirected edges stored both ways), the separating sets, the test count.

    Examples
    --------
    >>> from bn.data import read_csv
    >>> levels = dict.fromkeys("ASTLBEXD", ("no", "yes"))
    >>> data = read_csv("tests/bn/data/asia.codes.csv.gz", levels=levels, codes=True)
    >>> res = pc_stable(data, alpha=0.05, test="x2")
    >>> res.ntests, sorted(res.cpdag.edges)[:2]
    (128, [('B', 'D'), ('B', 'S')])
    >>> from bn.oracle import dseparation_test
    >>> from bn.dag import parse_modelstring
    >>> true = parse_modelstring("[A][C][B|A:C]")
    >>> sorted(pc_stable(list(true.nodes), test=dseparation_test(true)).cpdag.edges)
    [('A', 'B'), ('C', 'B')]
    """
    if isinstance(data, DiscreteData):
        names = data.names
    elif callable(test) and not isinstance(data, str | bytes):
        names = tuple(str(v) for v in data)
    else:
        msg = (
            "data must be a DiscreteData (or variable names with a callable test), got "
            f"{type(data).__name__}"
        )
        raise DataError(msg)
    if len(set(names)) != len(names):
        msg = f"duplicate variable names in {list(names)}"
        raise DataError(msg)
    if not (isinstance(alpha, float | int) and 0 < alpha < 1):
        msg = f"alpha must be in (0, 1), got {alpha!r}"
        raise DataError(msg)
    if max_sx is None:
        max_sx = len(names)
    elif not isinstance(max_sx, int) or max_sx < 0:
        msg = f"max_sx must be a non-negative integer or None, got {max_sx!r}"
        raise DataError(msg)
    if callable(test):
        tester = _NamedTest(test, names)
        test_name = getattr(test, "__name__", type(test).__name__)
    else:
        if test not in TESTS:
            msg = f"unknown test {test!r}; known: {list(TESTS)} or a callable"
            raise DataError(msg)
        if not isinstance(data, DiscreteData):
            msg = f"test {test!r} needs a DiscreteData, got {type(data).__name__}"
            raise DataError(msg)
        tester = CountingTest(data, test)
        tester.extra_count = 0
        test_name = test
    n = len(names)
    white = _arc_list(whitelist, names, "whitelist")
    black = _arc_list(blacklist, names, "blacklist")
    clash = white & black
    if clash:
        arc = sorted(clash)[0]
        msg = f"arc {names[arc[0]]} -> {names[arc[1]]} is both whitelisted and blacklisted"
        raise StructureError(msg)

    pairs, adj = _skeleton(tester, n, alpha, max_sx, white, black, bnlearn_sizes)

    arcs = {(u, v) for u in range(n) for v in adj[u]}
    # A blacklisted direction (or the reverse of a whitelisted directed arc) is dropped, so
    # the edge starts out directed and everything downstream respects it.
    arcs -= black
    arcs -= {(v, u) for (u, v) in white if (v, u) not in white}
    sep = {(p.x, p.y): p for p in pairs}

    candidates: list[VStructure] = []
    for x in range(n):
        tos = [u for u in range(n) if (u, x) in arcs]
        for y, z in combinations(tos, 2):
            if (y, z) in arcs or (z, y) in arcs:
                continue
            pair = sep[(min(y, z), max(y, z))]
            if pair.dsep is not None and not ((y, z) in black and (z, y) in black):
                if x not in pair.dsep:
                    candidates.append(VStructure(y, x, z, pair.p_value))
            elif pair.dsep is None:
                max_p = _blacklisted_vstructure(tester, y, x, z, adj, alpha, max_sx)
                if max_p is not None:
                    candidates.append(VStructure(y, x, z, max_p))
    arcs, skipped = apply_vstructures(arcs, candidates, names)
    arcs = propagate(arcs, n)

    cpdag = nx.DiGraph()
    cpdag.add_nodes_from(names)
    cpdag.add_edges_from((names[u], names[v]) for u, v in sorted(arcs))
    skeleton = nx.Graph()
    skeleton.add_nodes_from(names)
    skeleton.add_edges_from((names[u], names[v]) for u in range(n) for v in adj[u] if u < v)
    sepsets = {
        frozenset((names[p.x], names[p.y])): Sepset(
            names[p.x], names[p.y], tuple(names[k] for k in p.dsep), float(p.p_value)
        )
        for p in pairs
        if p.dsep is not None
    }
    return PCResult(
        nodes=names,
        cpdag=cpdag,
        skeleton=skeleton,
        sepsets=sepsets,
        ntests=tester.ntests + tester.extra_count,
        ntests_run=tester.ntests,
        skipped=skipped,
        alpha=float(alpha),
        test=test_name,
    )
