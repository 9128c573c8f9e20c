"""From a skeleton with separating sets to a CPDAG, the way bnlearn 5.2.1 orients arcs.

1. *v-structures*: for every unshielded triple ``y - x - z`` (x visited in column order,
   ``(y, z)`` in lexicographic order of the nodes adjacent to x) with x outside the
   separating set of (y, z), record ``y -> x <- z`` with that set's p-value. They are
   applied in ascending p-value order (ties in detection order); one whose arcs were
   already set the other way, or which would close a directed cycle, is skipped and
   reported instead of overriding an earlier, stronger one.
2. *propagation*: every arc directed so far is fixed, then four rules run in sweeps until
   a sweep changes nothing: cycles (Meek R2), new v-structures (R1), conflicts (R3) and
   chains (R4). The rules follow bnlearn's ``cpdag.c`` including its corner cases: an
   edge that can be oriented neither way without a cycle or a new v-structure is fixed
   as undirected and no longer touched. The state matrix ``a[i, j]`` is 0 (absent),
   1 (present, free) or 2 (present, fixed) for the arc ``i -> j``.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

__all__ = ["SkippedVStructure", "VStructure", "apply_vstructures", "propagate"]

ABSENT, PRESENT, FIXED = 0, 1, 2


@dataclass(frozen=True)
class VStructure:
    """A candidate collider ``y -> x <- z`` (column indices) with the p-value that ranks it."""

    y: int
    x: int
    z: int
    p_value: float


@dataclass(frozen=True)
class SkippedVStructure:
    """A v-structure that was not applied, and why (bnlearn warns with the same text)."""

    y: str
    x: str
    z: str
    p_value: float
    reason: str

    @property
    def message(self) -> str:
        return (
            f"vstructure {self.y} -> {self.x} <- {self.z} is not applicable, because {self.reason}."
        )


REASON_OPPOSITE = "one or both arcs are oriented in the opposite direction"
REASON_CYCLES = "one or both arcs introduce cycles in the graph"


def _has_directed_cycle(arcs: set[tuple[int, int]], n: int) -> bool:
    directed = [(i, j) for (i, j) in arcs if (j, i) not in arcs]
    children: list[list[int]] = [[] for _ in range(n)]
    indeg = [0] * n
    for i, j in directed:
        children[i].append(j)
        indeg[j] += 1
    stack = [v for v in range(n) if indeg[v] == 0]
    seen = 0
    while stack:
        v = stack.pop()
        seen += 1
        for c in children[v]:
            indeg[c] -= 1
            if indeg[c] == 0:
                stack.append(c)
    return seen < n


def apply_vstructures(
    arcs: set[tuple[int, int]], vs: Iterable[VStructure], names: tuple[str, ...]
) -> tuple[set[tuple[int, int]], list[SkippedVStructure]]:
    """Apply candidate v-structures in ascending p-value order (stable for ties).

    ``arcs`` holds both directions of an undirected edge. Returns the new arc set and the
    skipped candidates.
    """
    arcs = set(arcs)
    skipped: list[SkippedVStructure] = []
    for v in sorted(vs, key=lambda v: v.p_value):
        if (v.y, v.x) not in arcs or (v.z, v.x) not in arcs:
            skipped.append(
                SkippedVStructure(names[v.y], names[v.x], names[v.z], v.p_value, REASON_OPPOSITE)
            )
            continue
        temp = arcs - {(v.x, v.y), (v.x, v.z)}
        if _has_directed_cycle(temp, len(names)):
            skipped.append(
                SkippedVStructure(names[v.y], names[v.x], names[v.z], v.p_value, REASON_CYCLES)
            )
            continue
        arcs = temp
    return arcs, skipped


class _State:
    """The arc-state matrix plus the few graph queries the rules need."""

    def __init__(self, a: np.ndarray) -> None:
        self.a = a
        self.n = a.shape[0]

    def directed(self) -> np.ndarray:
        return (self.a != ABSENT) & (self.a.T == ABSENT)

    def adjacent(self) -> np.ndarray:
        return (self.a != ABSENT) | (self.a.T != ABSENT)

    def free(self, i: int, j: int) -> bool:
        return self.a[i, j] == PRESENT and self.a[j, i] == PRESENT

    def path(self, start: int, stop: int) -> bool:
        """A directed path start -> ... -> stop (directed arcs only)."""
        d = self.directed()
        seen = np.zeros(self.n, dtype=bool)
        seen[start] = True
        frontier = [start]
        while frontier:
            nxt = np.flatnonzero(d[frontier].any(axis=0) & ~seen)
            seen[nxt] = True
            if seen[stop]:
                return True
            frontier = nxt.tolist()
        return False

    def collider_with(self, i: int, j: int) -> bool:
        """Would ``i -> j`` make an unshielded collider ``k -> j <- i``?"""
        d, adj = self.directed(), self.adjacent()
        cand = d[:, j] & ~adj[:, i]
        cand[i] = cand[j] = False
        return bool(cand.any())

    def free_pairs(self) -> list[tuple[int, int]]:
        i, j = np.nonzero((self.a == PRESENT) & (self.a.T == PRESENT))
        return list(zip(i.tolist(), j.tolist(), strict=True))


def _rule_cycles(s: _State) -> bool:
    changed = False
    for i, j in sorted(s.free_pairs(), key=lambda p: (p[1], p[0])):
        if not s.free(i, j) or not s.path(i, j):
            continue
        if s.collider_with(i, j):
            s.a[i, j] = s.a[j, i] = FIXED
        else:
            s.a[i, j], s.a[j, i] = FIXED, ABSENT
        changed = True
    return changed


def _rule_vstructures(s: _State) -> bool:
    a = s.a
    # Computed once per sweep, as bnlearn does; a fixed undirected edge counts as a parent.
    has_parent = ((a != ABSENT) & (a.T != PRESENT)).any(axis=0)
    has_neighbour = ((a != ABSENT) & (a.T == PRESENT)).any(axis=0)
    changed = False
    for i, j in sorted(s.free_pairs(), key=lambda p: (p[1], p[0])):
        if not (has_parent[j] and has_neighbour[j]):
            continue
        if not (a[i, j] != ABSENT and a[j, i] == PRESENT):
            continue
        if has_parent[i]:
            unshielded_i = s.collider_with(j, i)
            unshielded_j = s.collider_with(i, j)
            if unshielded_j and not unshielded_i:
                if s.path(i, j):
                    a[i, j] = a[j, i] = FIXED
                else:
                    a[i, j], a[j, i] = ABSENT, FIXED
                changed = True
            elif unshielded_i and unshielded_j:
                a[i, j] = a[j, i] = FIXED
                changed = True
            # bnlearn 5.2.1 leaves the case "only j -> i makes a collider" alone here (its
            # second branch repeats the first condition); the mirrored visit handles it.
        elif s.collider_with(i, j):
            if s.path(i, j):
                a[i, j] = a[j, i] = FIXED
            else:
                a[i, j], a[j, i] = ABSENT, FIXED
            changed = True
    return changed


def _orient_where(s: _State, holds) -> bool:
    """Orient free pairs ``i - j`` as ``i -> j`` where ``holds(i, j, directed, adjacent)``.

    Pairs are visited in sorted order with the graph re-read before each test, and, as in
    bnlearn's cpdag.c, at most one pair per row ``i`` is oriented per pass.
    """
    changed = False
    done_i = -1
    for i, j in sorted(s.free_pairs()):
        if i == done_i or not s.free(i, j):
            continue
        if holds(i, j, s.directed(), s.adjacent()):
            s.a[i, j], s.a[j, i] = FIXED, ABSENT
            changed = True
            done_i = i
    return changed


def _rule_conflicts(s: _State) -> bool:
    """i -> j when two non-adjacent k with i - k and k -> j exist."""
    a = s.a

    def holds(i, j, d, adj) -> bool:
        k = (a[i] == PRESENT) & (a[:, i] == PRESENT) & d[:, j]
        k[i] = k[j] = False
        ks = np.flatnonzero(k)
        return len(ks) >= 2 and not adj[np.ix_(ks, ks)][np.triu_indices(len(ks), 1)].all()

    return _orient_where(s, holds)


def _rule_chains(s: _State) -> bool:
    """i -> j when some k with i - k, k not adjacent to j, and l with i - l, k -> l, l -> j."""
    a = s.a

    def holds(i, j, d, adj) -> bool:
        und_i = (a[i] != ABSENT) & (a[:, i] != ABSENT)  # i - k, free or fixed
        ks = np.flatnonzero(und_i & ~adj[:, j])
        ls = und_i & d[:, j]
        return bool(ks.size) and bool((d[ks][:, ls]).any())

    return _orient_where(s, holds)


def propagate(arcs: set[tuple[int, int]], n: int) -> set[tuple[int, int]]:
    """Orient more arcs of a partially directed graph (arc set on ``n`` nodes) as bnlearn does.

    Arcs directed in the input stay directed. Returns the arc set of the CPDAG (both
    directions for an undirected edge).
    """
    a = np.zeros((n, n), dtype=np.int8)
    for i, j in arcs:
        a[i, j] = PRESENT
    directed = (a == PRESENT) & (a.T == ABSENT)
    a[directed] = FIXED
    s = _State(a)
    for _ in range(n * n):
        changed = _rule_cycles(s)
        changed |= _rule_vstructures(s)
        changed |= _rule_conflicts(s)
        changed |= _rule_chains(s)
        if not changed:
            break
    i, j = np.nonzero(a != ABSENT)
    return set(zip(i.tolist(), j.tolist(), strict=True))
