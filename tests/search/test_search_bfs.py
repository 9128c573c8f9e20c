"""Algorithm 1: per-state BFS against brute force, and the multi-source grid BFS against both."""

from __future__ import annotations

import itertools
from collections import deque

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from search.paper.bfs import TieBreak, closest_success, moves, nearest_success_grid


def bfs_order(shape, start, fixed_axes=()):
    """Every reachable state in the order a full BFS (no early exit) discovers it, with depth."""
    order, seen, queue = [(start, 0)], {start}, deque([(start, 0)])
    while queue:
        node, d = queue.popleft()
        for a, step in moves(len(shape), fixed_axes):
            k = node[a] + step
            if 0 <= k < shape[a]:
                child = (*node[:a], k, *node[a + 1 :])
                if child not in seen:
                    seen.add(child)
                    order.append((child, d + 1))
                    queue.append((child, d + 1))
    return order


def brute_force(p, start, eps, fixed_axes, tie):
    """(state, distance, reached) by scanning all states: min L1 distance over free axes."""
    shape = p.shape
    cands = []
    for s in itertools.product(*map(range, shape)):
        if any(s[a] != start[a] for a in fixed_axes):
            continue
        cands.append((s, sum(abs(x - y) for x, y in zip(s, start, strict=True))))
    rank = {s: i for i, (s, _) in enumerate(bfs_order(shape, start, fixed_axes))}
    good = [(s, d) for s, d in cands if p[s] > eps]
    if good:
        dmin = min(d for _, d in good)
        ties = [s for s, d in good if d == dmin]
        if tie is TieBreak.BEST:
            best_p = max(p[s] for s in ties)
            ties = [s for s in ties if p[s] == best_p]
        return min(ties, key=rank.__getitem__), dmin, True
    pmax = max(p[s] for s, _ in cands)
    best = [(s, d) for s, d in cands if p[s] == pmax]
    dmin = min(d for _, d in best)
    return min((s for s, d in best if d == dmin), key=rank.__getitem__), dmin, False


def check_all(p, eps, fixed_axes, tie, brute_every=1):
    """Grid BFS == per-state BFS on every state; both == brute force on every k-th state."""
    shape = p.shape
    sol, dist, reached = nearest_success_grid(p, eps, fixed_axes=fixed_axes, tie_break=tie)
    for i, start in enumerate(itertools.product(*map(range, shape))):
        res = closest_success(
            lambda s: p[s], shape, start, eps, fixed_axes=fixed_axes, tie_break=tie
        )
        got = (res.state, res.distance, res.reached)
        assert (tuple(np.unravel_index(sol[i], shape)), dist[i], bool(reached[i])) == got, start
        if i % brute_every == 0:
            assert got == brute_force(p, start, eps, fixed_axes, tie), start
        if res.reached:
            assert p[res.state] > eps
        assert all(res.state[a] == start[a] for a in fixed_axes)


@pytest.mark.parametrize("tie", list(TieBreak))
@pytest.mark.parametrize("eps", [0.5, 0.8, 0.95])
def test_e1_model_every_state(e1_model, eps, tie):
    check_all(e1_model.success_grid(), eps, (), tie)


@pytest.mark.parametrize("tie", list(TieBreak))
def test_tower_model_every_state_with_fixed_cube(tower_model, tie):
    p = tower_model.success_grid()
    eps = float(np.quantile(p, 0.9))
    check_all(p, eps, (), tie, brute_every=37)
    check_all(p, eps, (0, 1, 2), tie, brute_every=37)  # cube 1 already placed


def test_unreachable_epsilon_returns_best_reachable(e1_model):
    p = e1_model.success_grid()
    eps = float(p.max())  # success needs p > epsilon: nothing qualifies
    res = closest_success(lambda s: p[s], p.shape, (0, 0, 0), eps)
    assert not res.reached
    assert p[res.state] == p.max()
    check_all(p, eps, (), TieBreak.FIRST)


def test_first_found_order_is_the_move_order():
    # Two successes at distance 1 from the centre: down along axis 0 is tried first.
    p = np.zeros((3, 3))
    p[0, 1] = 0.9
    p[1, 2] = 0.99
    res = closest_success(lambda s: p[s], p.shape, (1, 1), 0.8)
    assert res.state == (0, 1)
    best = closest_success(lambda s: p[s], p.shape, (1, 1), 0.8, tie_break="best")
    assert best.state == (1, 2)
    sol, _, _ = nearest_success_grid(p, 0.8)
    assert np.unravel_index(sol[4], p.shape) == (0, 1)


def test_paper_slip_fixed_search_leaves_the_start():
    # With the paper's line 15 (append x_current) the queue never grows past the start's
    # children, so a success two moves away would never be found.
    p = np.zeros((5,))
    p[4] = 0.9
    res = closest_success(lambda s: p[s], p.shape, (1,), 0.8)
    assert res.state == (4,) and res.distance == 3


@settings(max_examples=60, deadline=None)
@given(
    shape=st.lists(st.integers(2, 4), min_size=1, max_size=4),
    seed=st.integers(0, 2**31),
    eps=st.sampled_from([0.3, 0.7, 0.9, 0.99]),
    tie=st.sampled_from(list(TieBreak)),
    data=st.data(),
)
def test_grid_bfs_equals_per_state_bfs(shape, seed, eps, tie, data):
    rng = np.random.default_rng(seed)
    # Rounded values make exact ties in p, which exercise the tie-break.
    p = np.round(rng.random(shape), 1)
    fixed = data.draw(st.sets(st.integers(0, len(shape) - 1), max_size=len(shape) - 1))
    check_all(p, eps, tuple(sorted(fixed)), tie)
