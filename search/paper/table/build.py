"""Building the lookup table of a correction model: every state's p and support (exact, all
states at once) and one multi-source BFS for every state's correction."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence

import numpy as np

from search.core.options import SearchOptions, TieBreak
from search.paper.table.memory import LookupTable

__all__ = ["build_table"]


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
    options: SearchOptions | None = None,
) -> LookupTable:
    """Build the lookup table of a :class:`CorrectionModel` for every treatment state.

    The exact p and support of every state, then one multi-source BFS for every state's
    correction.

    Parameters
    ----------
    model
        The correction model.
    epsilon, target, min_support, tie_break
        Changes to ``options``; those left at None are kept.
    fixed
        Treatment variables that may not change.
    evidence
        Observed outcomes.
    progress
        Called with a short description before each step.
    options
        The search options as one value (default: the model's, the ones chosen for it).

    Returns
    -------
    LookupTable
        Every state's p, its correction, the correction's p and distance, and its support.

    Examples
    --------
    >>> from search.paper.synthetic import E1_SIZES, random_model
    >>> table = build_table(random_model(1, E1_SIZES, seed=11), epsilon=0.5)
    >>> table.n_states, table.epsilon
    (75, 0.5)
    """
    from search.core.noise import exact_only
    from search.paper.bfs import nearest_success_grid

    step = progress or (lambda _name: None)
    options = (options or model.options).replace(
        epsilon=epsilon, target=target, min_support=min_support, tie_break=tie_break
    )
    exact_only(options.noise, "the paper's model")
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
