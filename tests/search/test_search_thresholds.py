"""Two thresholds and a least support: flag at epsilon, correct to p > target on enough rows.

The table (vectorised BFS over every state) must give exactly what the per-state search
(Algorithm 1 from the one state) gives, and both must obey the rules; the support of a state
must be what a hand count over its CPT cells says.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from search.core.errors import InputError
from search.core.options import SearchOptions
from search.paper.config import LearnConfig
from search.paper.learning import learn
from search.paper.prevention import prevent
from search.paper.table.build import build_table
from tests.search.models import midpoint_values
from tests.search.synth import stack_frame


@pytest.fixture(scope="module")
def tower():
    """A learned three-cube model (it records its support) on a small grid."""
    frame = stack_frame(30_000, 3, np.random.default_rng(3))
    intervals = {
        f"{k}_{i}": (2 if k == "dropOff" or i == 3 else 3)
        for i in (1, 2, 3)
        for k in ("xOff", "yOff", "dropOff")
    }
    return learn(frame, LearnConfig("e2", intervals))[0]


def _hand_support(model, state):
    """Min over the goal's non-treatment ancestors of the rows behind the state's cell."""
    net = model.network
    value = dict(zip(model.treatments, state, strict=True))
    out = None
    for node in net.nodes:
        if node in model.treatments or net.support(node) is None:
            continue
        index = []
        for p in net.parents(node):
            index.append(value[p] if p in value else list(net.levels(p)).index("1"))
        n = int(net.support(node)[tuple(index)])
        out = n if out is None else min(out, n)
    return out


def test_support_of_every_state_is_the_hand_count(tower):
    grid = tower.support_grid()
    assert grid.shape == tower.space.shape and grid.dtype == np.int64
    for state in itertools.product(*map(range, tower.space.shape)):
        assert grid[state] == _hand_support(tower, state), state
    assert grid.min() < grid.max()  # the test sees both thin and thick cells


# The synthetic towers rarely stand (p <= 0.38 here): thresholds sit in that range.
@pytest.mark.parametrize(
    ("epsilon", "target", "quantile"),
    [(0.1, 0.1, 0.0), (0.1, 0.25, 0.0), (0.05, 0.2, 0.3), (0.15, 0.3, 0.5)],
)
def test_table_equals_the_search_and_obeys_both_thresholds(tower, epsilon, target, quantile):
    support = tower.support_grid()
    min_support = int(np.quantile(support, quantile))
    table = build_table(tower, epsilon=epsilon, target=target, min_support=min_support)
    assert (table.epsilon, table.target, table.min_support) == (epsilon, target, min_support)
    grid = tower.success_grid()
    flagged = reached = 0
    for i, state in enumerate(itertools.product(*map(range, tower.space.shape))):
        if i % 13:
            continue
        vals = midpoint_values(tower, state)
        got = table.lookup(vals)
        want = prevent(tower, vals, epsilon=epsilon, target=target, min_support=min_support)
        a, b = got.to_json(), want.to_json()
        a.pop("method"), b.pop("method")
        assert a == b, state
        if grid[state] > epsilon:
            assert not got.changed  # not flagged: the action runs as it is
            continue
        flagged += 1
        sol = got.solution_state or state
        if got.reached:
            reached += 1
            assert grid[sol] > target and support[sol] >= min_support
            assert got.support == support[sol]
    assert flagged and reached  # both branches were exercised


def test_unreachable_target_falls_back_to_the_best_supported_state(tower):
    support = tower.support_grid()
    grid = tower.success_grid()
    cap = int(np.quantile(support, 0.9))
    table = build_table(tower, epsilon=0.2, target=0.99, min_support=cap)  # p <= 0.38 here
    seen = 0
    ok = support >= cap
    for state in list(itertools.product(*map(range, tower.space.shape)))[::97]:
        c = table.lookup(midpoint_values(tower, state))
        if not c.needs_correction:
            continue
        assert not c.reached
        seen += 1
        sol = c.solution_state or state
        assert grid[sol] == grid[ok].max()
    assert seen


def test_options_are_checked_and_travel_with_the_model(tower, tmp_path):
    with pytest.raises(InputError, match="target must be in"):
        SearchOptions(epsilon=0.8, target=0.7)
    with pytest.raises(InputError, match="min_support"):
        SearchOptions(min_support=-1)
    chosen = tower.with_options(epsilon=0.7, target=0.9, min_support=25)
    assert chosen.fingerprint == tower.fingerprint  # options are not the model's content
    chosen.save(tmp_path / "m.json")
    from search.paper.model import load_model

    back = load_model(tmp_path / "m.json")
    assert back.options == chosen.options and back.fingerprint == tower.fingerprint
    table = build_table(back)  # no options given: the model's
    assert (table.epsilon, table.target, table.min_support) == (0.7, 0.9, 25)
    # epsilon alone moves a target that followed it, not one chosen on its own
    assert SearchOptions(epsilon=0.8).replace(epsilon=0.6).target == 0.6
    assert SearchOptions(epsilon=0.8, target=0.9).replace(epsilon=0.6).target == 0.9
