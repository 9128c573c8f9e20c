"""Algorithm 1: the closest successful interval state, by breadth-first search over states.

A move changes one free treatment variable by one interval; moves are tried in a fixed
order (variables in treatment order, each first down then up), which defines the paper's
"first found" answer among equally close successes. :func:`closest_success` is the paper's
per-state BFS, with its probability query passed in (exact lookup or logic sampling).

:func:`nearest_success_grid` answers every state at once: a multi-source BFS from all
successful states, one wave per distance over the frontier only. On an unobstructed grid the BFS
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

from search.core.options import TieBreak, reaches

__all__ = ["BFSResult", "TieBreak", "closest_success", "moves", "nearest_success_grid"]


def moves(n_axes: int, fixed_axes: Sequence[int] = ()) -> list[tuple[int, int]]:
    """The transition order: ``(axis, step)`` for free axes in order, step -1 before +1."""
    fixed = set(fixed_axes)
    return [(a, s) for a in range(n_axes) if a not in fixed for s in (-1, 1)]


@dataclass(frozen=True)
class BFSResult:
    """The answer of Algorithm 1 for one start state.

    ``reached`` is False when no reachable state is a success: ``state`` is then the best
    reachable one (highest p, then closest, then first found). ``n_queries`` counts the
    probability queries the search made (the cost that logic sampling makes expensive).
    """

    state: tuple[int, ...]
    p: float
    distance: int
    reached: bool
    n_queries: int


def closest_success(
    p_of: Callable[[tuple[int, ...]], float],
    shape: Sequence[int],
    start: Sequence[int],
    target: float,
    *,
    fixed_axes: Sequence[int] = (),
    tie_break: TieBreak | str = TieBreak.FIRST,
    eligible: Callable[[tuple[int, ...]], bool] | None = None,
) -> BFSResult:
    """Algorithm 1 (GetClosestSuccIntervals) from ``start``: breadth-first over one-interval moves.

    A state is a success when ``p > target`` (the paper's test with target = epsilon; NaN is
    never a success) and, if ``eligible`` is given, ``eligible(state)`` holds (e.g. its CPT
    cells rest on enough training rows). The start itself counts when it already succeeds
    (distance 0): Algorithm 2 asks before calling this. When no success is reachable, the
    answer is the best reachable state: the highest p among the eligible states (among all if
    none is eligible), then the closest, then the first found.

    Parameters
    ----------
    p_of
        ``p_of(state) -> float``, the success probability of a state.
    shape
        The number of intervals of each treatment.
    start
        The state to search from.
    target
        The success bar.
    fixed_axes
        Treatments that may not change.
    tie_break
        Among equally close successes: the first found, or the best p.
    eligible
        ``eligible(state) -> bool``; default every state.

    Returns
    -------
    BFSResult
        The state, its p, its distance and whether it is a success.

    Examples
    --------
    >>> import numpy as np
    >>> p = np.array([[0.1, 0.2, 0.9], [0.3, 0.95, 0.4]])
    >>> res = closest_success(lambda s: p[s], p.shape, (0, 0), 0.8)
    >>> res.state, res.distance, res.reached
    ((1, 1), 2, True)
    """
    tie_break = TieBreak.parse(tie_break)
    shape = tuple(int(n) for n in shape)
    start = tuple(int(k) for k in start)
    order = moves(len(shape), fixed_axes)
    allowed = eligible or (lambda _state: True)

    def succeeds(state, p: float) -> bool:
        return bool(reaches(p, target)) and bool(allowed(state))

    p0 = float(p_of(start))
    n_queries = 1
    if succeeds(start, p0):
        return BFSResult(start, p0, 0, True, n_queries)
    # Best reachable so far, among eligible states and among all: (state, p, depth).
    best_ok = (start, p0, 0) if allowed(start) else None
    best_any = (start, p0, 0)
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
            if succeeds(child, p):
                if tie_break is TieBreak.FIRST:
                    return BFSResult(child, p, depth + 1, True, n_queries)
                if found is None or p > found[1]:
                    found = (child, p, depth + 1)
            else:
                if _better(p, best_any[1]):
                    best_any = (child, p, depth + 1)
                if allowed(child) and (best_ok is None or _better(p, best_ok[1])):
                    best_ok = (child, p, depth + 1)
            # The paper's line 15 appends x_current here; the evident intent (and BFS) is child.
            queue.append((child, depth + 1))
    if found is not None:
        return BFSResult(found[0], found[1], found[2], True, n_queries)
    best = best_ok or best_any
    return BFSResult(best[0], best[1], best[2], False, n_queries)


def _better(p: float, than: float) -> bool:
    """A strictly higher p, or a defined p where the best so far is undefined (NaN)."""
    return p > than or (np.isnan(than) and not np.isnan(p))


def _grid_coords(shape: tuple[int, ...]) -> np.ndarray:
    """(n, k) coordinates of every state in C order, as small integers (one byte each)."""
    dtype = np.uint8 if max(shape) < 256 else np.int32
    out = np.empty((int(np.prod(shape)), len(shape)), dtype=dtype)
    for a, idx in enumerate(np.indices(shape, sparse=True)):
        out[:, a] = np.broadcast_to(idx, shape).reshape(-1)
    return out


def _counts(cs: np.ndarray, ct: np.ndarray) -> np.ndarray:
    """Move counts ``(down_0, up_0, down_1, up_1, ...)`` from coordinates cs to ct, (m, 2k)."""
    d = ct.astype(np.int32) - cs
    out = np.empty((len(cs), 2 * cs.shape[1]), dtype=np.int32)
    out[:, 0::2] = np.maximum(-d, 0)
    out[:, 1::2] = np.maximum(d, 0)
    return out


def _first_found_before(
    coords: np.ndarray, s: np.ndarray, t1: np.ndarray, t2: np.ndarray
) -> np.ndarray:
    """Whether BFS from s meets t1 before t2 (same distance): larger move counts first."""
    cs = coords[s].astype(np.int32)
    diff = _counts(cs, coords[t1]) - _counts(cs, coords[t2])
    nz = diff != 0
    j = np.argmax(nz, axis=1)
    return nz.any(axis=1) & (diff[np.arange(len(s)), j] > 0)


def _waves(
    target: np.ndarray,
    shape: tuple[int, ...],
    fixed_axes: Sequence[int],
    rank: np.ndarray | None,
) -> tuple[np.ndarray, np.ndarray]:
    """Multi-source BFS from the states where ``target`` is True; -1 where none is reachable.

    Works on the frontier only (each state enters it once), so the cost is about 2k
    neighbour visits per state over the whole search, whatever the distances. ``rank``
    (higher is better, e.g. p) breaks ties before the first-found order; None: only the
    first-found order.
    """
    n = target.size
    coords = _grid_coords(shape)
    strides = np.cumprod((1, *shape[::-1][:-1]))[::-1]  # C-order stride of each axis
    dist = np.full(n, -1, dtype=np.int32)
    choice = np.full(n, -1, dtype=np.int64)
    best = np.full(n, -1, dtype=np.int64)
    frontier = np.flatnonzero(target.reshape(-1))
    dist[frontier] = 0
    choice[frontier] = frontier
    d = 0
    while len(frontier):
        d += 1
        touched = []
        for a, step in moves(len(shape), fixed_axes):
            # s takes the choice of its neighbour u = s + step along axis a.
            ca = coords[frontier, a]
            ok = ca >= 1 if step > 0 else ca < shape[a] - 1
            u = frontier[ok]
            s = u - step * strides[a]
            free = dist[s] < 0
            if not free.any():
                continue
            s, cand = s[free], choice[u[free]]
            old = best[s]
            take = old < 0
            both = ~take & (cand != old)  # a neighbour with the same answer changes nothing
            if both.any():
                sb, cb, ob = s[both], cand[both], old[both]
                better = _first_found_before(coords, sb, cb, ob)
                if rank is not None:
                    rc, ro = rank[cb], rank[ob]
                    better = (rc > ro) | ((rc == ro) & better)
                take[both] = better
            best[s[take]] = cand[take]
            touched.append(s[old < 0])
        # Each state joins ``touched`` once (when its ``best`` is first set): no duplicates.
        frontier = np.concatenate(touched) if touched else frontier[:0]
        dist[frontier] = d
        choice[frontier] = best[frontier]
        best[frontier] = -1
    return choice, dist


def nearest_success_grid(
    p: np.ndarray,
    target: float,
    *,
    fixed_axes: Sequence[int] = (),
    tie_break: TieBreak | str = TieBreak.FIRST,
    eligible: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Algorithm 1 for every state of the grid ``p`` at once (a multi-source BFS).

    Unreached states (no success shares their fixed variables) get the best reachable state,
    exactly as :func:`closest_success` would.

    Parameters
    ----------
    p
        The success probability of every state (shape = the treatment grid).
    target
        The success bar (``p > target``).
    fixed_axes
        Treatments that may not change.
    tie_break
        Among equally close successes: the first found, or the best p.
    eligible
        A bool grid of the states that may be answers (default all).

    Returns
    -------
    (solution, distance, reached) : tuple of numpy.ndarray
        Flat arrays: each state's answer (flat index), its BFS distance, whether it is a success.

    Examples
    --------
    >>> import numpy as np
    >>> p = np.array([[0.1, 0.2, 0.9], [0.3, 0.95, 0.4]])
    >>> solution, distance, reached = nearest_success_grid(p, 0.8)
    >>> solution.tolist(), distance.tolist()
    ([4, 4, 2, 4, 4, 2], [2, 1, 0, 1, 0, 1])
    """
    tie_break = TieBreak.parse(tie_break)
    p = np.asarray(p, dtype=np.float64)
    shape = p.shape
    fixed_axes = tuple(sorted(set(fixed_axes)))
    flat_p = p.reshape(-1)
    ok = (
        np.ones(p.size, dtype=bool)
        if eligible is None
        else np.asarray(eligible, dtype=bool).reshape(-1)
    )
    success = reaches(np.nan_to_num(flat_p, nan=-np.inf), target) & ok
    rank = flat_p if tie_break is TieBreak.BEST else None
    choice, dist = _waves(success, shape, fixed_axes, rank)
    reached = dist >= 0
    if not reached.all():
        # Best reachable: the highest p among the eligible states sharing the fixed values
        # (the whole reachable set; all of them if none is eligible), then closest, then
        # first found -- a second BFS towards those maxima.
        free = tuple(a for a in range(len(shape)) if a not in fixed_axes)
        filled = np.nan_to_num(p, nan=-np.inf)
        masked = np.where(ok.reshape(shape), filled, -np.inf)
        any_ok = np.broadcast_to(ok.reshape(shape).any(axis=free, keepdims=True), shape)
        pool = np.where(any_ok, masked, filled)
        group_max = np.broadcast_to(pool.max(axis=free, keepdims=True), shape).reshape(-1)
        goal = (~reached) & (pool.reshape(-1) == group_max) & np.isfinite(group_max)
        c2, d2 = _waves(goal, shape, fixed_axes, None)
        lost = ~reached
        choice[lost], dist[lost] = c2[lost], d2[lost]
        # Every p undefined in the group: nothing to move to; answer the state itself.
        none = dist < 0
        choice[none] = np.flatnonzero(none)
        dist[none] = 0
    return choice, dist, reached
