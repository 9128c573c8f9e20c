"""Algorithm 2 (predict and prevent): predict an action's success and correct it if needed.

The continuous parametrization is mapped to its intervals and ``p = P(goal | state)`` is
queried; at ``p > epsilon`` the action goes ahead unchanged. Otherwise Algorithm 1 finds the
closest state that succeeds with ``p > target`` on enough training rows (the two thresholds of
:class:`search.SearchOptions`) and the changed variables move to the middle of their new
intervals, while the others keep their continuous values. The paper's pseudo-code returns
``x_current``; its evident intent, implemented here, is to return the corrected ``x_success``.

History-aware (online) correction: the variables of cubes already placed are *fixed* (the
search never moves them) and the outcomes observed so far are *evidence*, e.g. for cube 2 of
a tower: cube 1's variables fixed and ``onTop_1 = 1``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from search.core.errors import InputError
from search.core.noise import exact_only
from search.core.options import SearchOptions, TieBreak
from search.core.query import METHODS
from search.paper.bfs import closest_success
from search.paper.correction import Correction, make_correction

__all__ = ["prevent"]


def prevent(
    model,
    values: Mapping[str, object],
    *,
    epsilon: float | None = None,
    target: float | None = None,
    min_support: int | None = None,
    tie_break: TieBreak | str | None = None,
    fixed: Sequence[str] = (),
    evidence: Mapping[str, str] | None = None,
    method: str = "exact",
    n_samples: int = 100_000,
    rng: np.random.Generator | None = None,
    clip: bool = False,
    options: SearchOptions | None = None,
) -> Correction:
    """Predict and prevent the failure of one parametrization with a :class:`CorrectionModel`.

    The plan is flagged when ``p <= epsilon`` (:meth:`search.SearchOptions.flags`) and then
    corrected to the closest state with ``p > target`` on at least ``min_support`` training
    rows.

    Parameters
    ----------
    model
        The correction model.
    values
        Every treatment variable -> metres (strings are parsed).
    epsilon, target, min_support, tie_break
        Changes to ``options``, for a call by hand; those left at None are kept.
    fixed
        Treatment variables that may not change (cubes already placed).
    evidence
        Observed outcomes, e.g. ``{"onTop_1": "1"}``.
    method
        ``"exact"`` reads the vectorised exact grid; ``"logic"`` queries every state the BFS
        visits by logic sampling with ``n_samples`` forward samples each (the paper's way;
        needs ``rng``).
    n_samples, rng
        Logic sampling's samples per query and generator.
    clip
        Move a value outside its variable's range to the nearest end of the range (else an
        :class:`InputError`).
    options
        The search options as one value (default: the model's).

    Returns
    -------
    Correction

    Examples
    --------
    >>> from search.paper.synthetic import E1_SIZES, random_model
    >>> model = random_model(1, E1_SIZES, seed=11)
    >>> c = prevent(model, {"xOff_1": 0.0, "yOff_1": 0.0, "dropOff_1": 0.01}, epsilon=0.6)
    >>> c.needs_correction, c.changed, round(c.p_solution, 3)
    (True, ('xOff_1',), 0.916)
    """
    options = (options or model.options).replace(
        epsilon=epsilon, target=target, min_support=min_support, tie_break=tie_break
    )
    exact_only(options.noise, "the paper's model")
    space = model.space
    vals = space.parse_values(values, clip)
    fixed_axes = space.axes(fixed)
    evidence = model.check_evidence(evidence)
    start = space.state_of(vals)
    if method == "exact":
        grid = model.success_grid(evidence)

        def p_of(state):
            return float(grid[state])

        n_used = None
    elif method == "logic":
        if rng is None:
            msg = "logic sampling needs an explicit rng (np.random.Generator)"
            raise InputError(msg)
        cache: dict[tuple[int, ...], float] = {}

        def p_of(state):
            if state not in cache:
                cache[state] = model.sampled_p(state, evidence, n=n_samples, rng=rng).p
            return cache[state]

        n_used = int(n_samples)
    else:
        msg = f"unknown method {method!r}; known: {list(METHODS)}"
        raise InputError(msg)
    support = model.support_grid(evidence)
    mask = model.eligible_grid(options.min_support, evidence)
    eligible = None if mask is None else (lambda state: bool(mask[state]))

    p0 = p_of(start)
    if not options.flags(p0):  # not flagged: no search (the answer is the action itself)
        res_state, res_p, res_d, res_reached = start, p0, 0, True
    else:
        res = closest_success(
            p_of,
            space.shape,
            start,
            options.target,
            fixed_axes=fixed_axes,
            tie_break=options.tie_break,
            eligible=eligible,
        )
        res_state, res_p, res_d, res_reached = res.state, res.p, res.distance, res.reached
    return make_correction(
        space,
        vals,
        p0,
        res_state,
        res_p,
        res_d,
        res_reached,
        options=options,
        goal=str(model.goal),
        fixed=tuple(space.names[a] for a in fixed_axes),
        evidence=evidence,
        method=method,
        n_samples=n_used,
        support=None if support is None else int(support[res_state]),
    )
