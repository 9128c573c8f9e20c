"""Algorithm 1: the closest successful interval state, by breadth-first search over states.

A move changes one free treatment variable by one interval; moves are tried in a fixed
order (variables in treatment order, each first down then up), which defines the paper's
"first found" answer among equally close successes. :func:`closest_success` is the paper's
per-state BFS, with its probability query passed in (exact lookup or logic sampling).

:func:`nearest_success_grid` answers every state at once: a multi-source BFS from all
successful states, one wave of array shifts per distance. On an unobstructed grid the BFS
distance is the L1 distance over the free axes, and the first-found target is the one whose
move counts ``(down_0, up_0, down_1, up_1, ...)`` are lexicographically largest (BFS discovers
states in lexicographic order of their sorted move sequences). Because every nearest target of
a state is a nearest target of a neighbour one step closer, and a shared step shifts all of a
neighbour's targets' move counts equally, each wave only compares its neighbours' choices.
The tests check this against the per-state BFS on every state of small models.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from search.options import TieBreak

__all__ = ["BFSResult", "TieBreak", "closest_success", "moves", "nearest_success_grid"]


def moves(n_axes: int, fixed_axes: Sequence[int] = ()) -> list[tuple[int, int]]:
    """The transition order: ``(axis, step)`` for free axes in order, step -1 before +1."""
    fixed = set(fixed_axes)
    return [(a, s) for a in range(n_axes) if a not in fixed for s in (-1, 1)]


@dataclass(frozen=True)
class BFSResult:
    """The answer of Algorithm 1 for one start state.

    ``reached`` is False when no reachable state beats epsilon: ``state`` is then the best
    reachable one (highest p, then closest, then first found). ``n_queries`` counts the
    probability queries the search made (the cost that logic sampling makes expensive).
    """

    state: tuple[int, ...]
    p: float
    distance: int
    reached: bool
    n_queries: int


def _succeeds(p: float, epsilon: float) -> bool:
    # Paper: success iff p > epsilon. NaN (undefined p) is never a success.
    return bool(p > epsilon)


def closest_success(
    p_of: Callable[[tuple[int, ...]], float],
    shape: Sequence[int],
    start: Sequence[int],
    epsilon: float,
    *,
    fixed_axes: Sequence[int] = (),
    tie_break: TieBreak | str = TieBreak.FIRST,
) -> BFSResult:
    """Algorithm 1 (GetClosestSuccIntervals) from ``start``.

    The start itself counts when it already succeeds (distance 0): Algorithm 2 asks before
    calling this, and an explanation for a state that needs no change is "nothing".
    """
    tie_break = TieBreak.parse(tie_break)
    shape = tuple(int(n) for n in shape)
    start = tuple(int(k) for k in start)
    order = moves(len(shape), fixed_axes)
    p0 = float(p_of(start))
    n_queries = 1
    if _succeeds(p0, epsilon):
        return BFSResult(start, p0, 0, True, n_queries)
    best_reach = (start, p0, 0)
    found: tuple[tuple[int, ...], float, int] | None = None
    queue = deque([(start, 0)])
    visited = {start}  # the paper's "child not in q, v"
    while queue:
        node, depth = queue.popleft()
        if found is not None and depth >= found[2]:
            break  # every state at the answer's distance has been generated
        for a, step in order:
            k = node[a] + step
            if not 0 <= k < shape[a]:
                continue
            child = (*node[:a], k, *node[a + 1 :])
            if child in visited:
                continue
            visited.add(child)
            p = float(p_of(child))
            n_queries += 1
            if _succeeds(p, epsilon):
                if tie_break is TieBreak.FIRST:
                    return BFSResult(child, p, depth + 1, True, n_queries)
                if found is None or p > found[1]:
                    found = (child, p, depth + 1)
            elif p > best_reach[1] or (np.isnan(best_reach[1]) and not np.isnan(p)):
                best_reach = (child, p, depth + 1)
            # The paper's line 15 appends x_current here; the evident intent (and BFS) is child.
            queue.append((child, depth + 1))
    if found is not None:
        return BFSResult(found[0], found[1], found[2], True, n_queries)
    return BFSResult(best_reach[0], best_reach[1], best_reach[2], False, n_queries)


def _counts(coords: np.ndarray, s: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Move counts ``(down_0, up_0, down_1, up_1, ...)`` from states s to t, shape (m, 2k)."""
    d = coords[t] - coords[s]
    out = np.empty((len(s), 2 * coords.shape[1]), dtype=np.int64)
    out[:, 0::2] = np.maximum(-d, 0)
    out[:, 1::2] = np.maximum(d, 0)
    return out


def _first_found_before(
    coords: np.ndarray, s: np.ndarray, t1: np.ndarray, t2: np.ndarray
) -> np.ndarray:
    """Whether BFS from s meets t1 before t2 (same distance): larger move counts first."""
    diff = _counts(coords, s, t1) - _counts(coords, s, t2)
    nz = diff != 0
    j = np.argmax(nz, axis=1)
    return nz.any(axis=1) & (diff[np.arange(len(s)), j] > 0)


def _waves(
    target: np.ndarray,
    shape: tuple[int, ...],
    fixed_axes: Sequence[int],
    rank: np.ndarray | None,
    coords: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Multi-source BFS from the states where ``target`` is True; -1 where none is reachable.

    ``rank`` (higher is better, e.g. p) breaks ties before the first-found order; None: only
    the first-found order.
    """
    n = target.size
    dist = np.full(n, -1, dtype=np.int64)
    choice = np.full(n, -1, dtype=np.int64)
    src = np.flatnonzero(target)
    dist[src] = 0
    choice[src] = src
    flat = np.arange(n).reshape(shape)
    frontier = target.reshape(shape).copy()
    d = 0
    while frontier.any():
        d += 1
        unassigned = (dist < 0).reshape(shape)
        best = np.full(n, -1, dtype=np.int64)
        for a, step in moves(len(shape), fixed_axes):
            # s takes the choice of its neighbour u = s + step along axis a.
            s_sl = [slice(None)] * len(shape)
            u_sl = [slice(None)] * len(shape)
            if step > 0:
                s_sl[a], u_sl[a] = slice(0, -1), slice(1, None)
            else:
                s_sl[a], u_sl[a] = slice(1, None), slice(0, -1)
            s_sl, u_sl = tuple(s_sl), tuple(u_sl)
            hit = frontier[u_sl] & unassigned[s_sl]
            if not hit.any():
                continue
            s = flat[s_sl][hit]
            cand = choice[flat[u_sl][hit]]
            old = best[s]
            take = old < 0
            both = ~take
            if both.any():
                sb, cb, ob = s[both], cand[both], old[both]
                better = _first_found_before(coords, sb, cb, ob)
                if rank is not None:
                    rc, ro = rank[cb], rank[ob]
                    better = (rc > ro) | ((rc == ro) & better)
                take[both] = better
            best[s[take]] = cand[take]
        new = best >= 0
        dist[new] = d
        choice[new] = best[new]
        frontier = new.reshape(shape)
    return choice, dist


def nearest_success_grid(
    p: np.ndarray,
    epsilon: float,
    *,
    fixed_axes: Sequence[int] = (),
    tie_break: TieBreak | str = TieBreak.FIRST,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Algorithm 1 for every state of the grid ``p`` (shape = the treatment grid).

    Returns flat arrays ``(solution, distance, reached)``: the flat index of each state's
    answer, its BFS distance, and whether it beats epsilon. Unreached states (no success
    shares their fixed variables) get the best reachable state, exactly as
    :func:`closest_success` would.
    """
    tie_break = TieBreak.parse(tie_break)
    p = np.asarray(p, dtype=np.float64)
    shape = p.shape
    fixed_axes = tuple(sorted(set(fixed_axes)))
    coords = np.indices(shape).reshape(len(shape), -1).T
    flat_p = p.reshape(-1)
    success = np.nan_to_num(flat_p, nan=-np.inf) > epsilon
    rank = flat_p if tie_break is TieBreak.BEST else None
    choice, dist = _waves(success, shape, fixed_axes, rank, coords)
    reached = dist >= 0
    if not reached.all():
        # Best reachable: the highest p among the states sharing the fixed values (the whole
        # reachable set), then closest, then first found -- a second BFS towards those maxima.
        free = tuple(a for a in range(len(shape)) if a not in fixed_axes)
        filled = np.nan_to_num(p, nan=-np.inf)
        group_max = np.broadcast_to(filled.max(axis=free, keepdims=True), shape).reshape(-1)
        target = (~reached) & (filled.reshape(-1) == group_max) & np.isfinite(group_max)
        c2, d2 = _waves(target, shape, fixed_axes, None, coords)
        lost = ~reached
        choice[lost], dist[lost] = c2[lost], d2[lost]
        # Every p undefined in the group: nothing to move to; answer the state itself.
        none = dist < 0
        choice[none] = np.flatnonzero(none)
        dist[none] = 0
    return choice, dist, reached
