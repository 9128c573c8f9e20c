"""Success probability of every treatment state at once, exactly, by multiplying CPT arrays.

``P(goal | T = t, E = e)`` for all states ``t`` of the treatments ``T``: the CPTs of the
outcome nodes are arrays over their parents' and their own axes, so one ``einsum`` multiplies
them over the whole treatment grid and sums out the intermediate outcomes; normalising over
the goal's axis divides by ``P(E = e | T = t)``. CPTs of nodes whose parents are all
treatments (the randomised treatments themselves) only scale a state's row and cancel in that
normalisation, so they are left out. Nodes that are not ancestors of the goal, a treatment or
an evidence node are barren and sum to one, so they are left out too. No per-state variable
elimination is run.

The network is any object with ``nodes``, ``parents(node)``, ``cpt(node)`` (axes: parents in
order, then the node; sums to 1 over the last axis) and ``levels(node)``, e.g. ``bn.DiscreteBN``.
Logic sampling for one state (the paper's way) goes through ``bn.logic_sampling``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

import bn
from bn.dag import ancestral_nodes
from search.core.errors import InputError
from search.core.goal import Goal

__all__ = ["sampled_probability", "success_grid", "support_grid"]

_EINSUM_AXES = 52  # numpy's limit on distinct sublist labels


def _level_codes(network, node: str, labels: Sequence[str]) -> list[int]:
    levels = [str(v) for v in network.levels(node)]
    out = []
    for lab in labels:
        if str(lab) not in levels:
            msg = f"{node}={lab!r} is not a level of {node}; levels: {levels}"
            raise InputError(msg)
        out.append(levels.index(str(lab)))
    return out


def check_query(network, goal: Goal, over: Sequence[str], evidence: Mapping[str, str]) -> None:
    nodes = set(network.nodes)
    for name in [goal.variable, *over, *evidence]:
        if name not in nodes:
            msg = f"unknown variable {name!r}; model variables: {list(network.nodes)}"
            raise InputError(msg)
    if goal.variable in over or goal.variable in evidence:
        msg = f"the goal variable {goal.variable!r} cannot also be a treatment or evidence"
        raise InputError(msg)
    both = sorted(set(over) & set(evidence))
    if both:
        msg = f"variable(s) {both} are both treatments and evidence"
        raise InputError(msg)


def success_grid(
    network, goal: Goal, over: Sequence[str], evidence: Mapping[str, str] | None = None
) -> np.ndarray:
    """``P(goal | over = state, evidence)`` for every state of ``over``, exactly, at once.

    Variables of the network outside ``over`` and the evidence are marginalised.

    Parameters
    ----------
    network
        Any object with ``nodes``, ``parents``, ``cpt`` and ``levels`` (e.g. ``bn.DiscreteBN``).
    goal
        The success.
    over
        The treatment variables of the grid.
    evidence
        Observed outcomes (labels).

    Returns
    -------
    numpy.ndarray
        Float64, shape ``(levels of over[0], levels of over[1], ...)``; a state whose evidence
        has probability zero under the model has no answer: NaN.

    Examples
    --------
    >>> from search.paper.synthetic import E1_SIZES, random_model
    >>> model = random_model(1, E1_SIZES, seed=11)
    >>> grid = success_grid(model.network, model.goal, model.treatments)
    >>> grid.shape, round(float(grid[2, 2, 0]), 3)
    ((5, 5, 3), 0.55)
    """
    evidence = dict(evidence or {})
    over = list(over)
    check_query(network, goal, over, evidence)
    over_set = set(over)
    nodes = ancestral_nodes(network, [goal.variable, *over, *evidence])
    if len(nodes) > _EINSUM_AXES:
        msg = f"{len(nodes)} relevant variables exceed einsum's {_EINSUM_AXES} axes"
        raise InputError(msg)
    axis = {n: i for i, n in enumerate(nodes)}
    ev_code = {n: _level_codes(network, n, [v])[0] for n, v in evidence.items()}
    operands: list = []
    for node in nodes:
        parents = list(network.parents(node))
        if node in over_set and all(p in over_set for p in parents):
            continue
        table = np.asarray(network.cpt(node), dtype=np.float64)
        names = [*parents, node]
        # Evidence fixes an axis: slicing it away keeps the product over the grid small.
        index = tuple(ev_code.get(n, slice(None)) for n in names)
        table = table[index]
        operands += [table, [axis[n] for n in names if n not in ev_code]]
    present = {a for sub in operands[1::2] for a in sub}
    out_axes = [axis[n] for n in over if axis[n] in present] + [axis[goal.variable]]
    joint = np.einsum(*operands, out_axes, optimize="greedy")
    # Treatments that no relevant CPT mentions cannot change p: broadcast along them.
    shape = [len(network.levels(n)) for n in over]
    full_shape = [s if axis[n] in present else 1 for n, s in zip(over, shape, strict=True)]
    joint = joint.reshape([*full_shape, joint.shape[-1]])
    goal_codes = _level_codes(network, goal.variable, goal.levels)
    num = joint[..., goal_codes].sum(axis=-1)
    den = joint.sum(axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        p = np.where(den > 0, num / np.where(den > 0, den, 1.0), np.nan)
    return np.ascontiguousarray(np.broadcast_to(p, shape), dtype=np.float64)


def sampled_probability(
    network,
    goal: Goal,
    assignment: Mapping[str, str],
    *,
    n: int,
    rng: np.random.Generator,
) -> bn.LogicSamplingResult:
    """``P(goal | assignment)`` by logic sampling (``bn.logic_sampling``), as the paper did.

    Parameters
    ----------
    network
        The fitted network.
    goal
        The success (one level).
    assignment
        Treatment (and evidence) variables -> level labels.
    n
        Forward samples.
    rng
        The random generator.

    Returns
    -------
    bn.LogicSamplingResult

    Raises
    ------
    bn.InferenceError
        When no sample matches the evidence.

    Examples
    --------
    >>> import numpy as np
    >>> from search.paper.synthetic import E1_SIZES, random_model
    >>> model = random_model(1, E1_SIZES, seed=11)
    >>> state = model.assignment((2, 2, 0))
    >>> rng = np.random.default_rng(0)
    >>> res = sampled_probability(model.network, model.goal, state, n=20000, rng=rng)
    >>> round(res.p, 2)
    0.56
    """
    if len(goal.levels) != 1:
        msg = "logic sampling supports a goal with one level"
        raise InputError(msg)
    return bn.logic_sampling(
        network, {goal.variable: goal.levels[0]}, evidence=dict(assignment), n=n, rng=rng
    )


def support_grid(
    network, goal: Goal, over: Sequence[str], evidence: Mapping[str, str] | None = None
) -> np.ndarray | None:
    """The training rows behind each state's way to the goal, for every state of ``over``.

    For each node on the goal's side (the goal and its ancestors that are not treatments), a
    state selects one parent configuration of its CPT; the state's support is the smallest
    number of training rows behind those configurations (``network.support(node)``). An
    outcome parent is taken at its evidence level, else at its success level ``"1"`` (a tower
    reaches stage k only through onTop_{k-1} = 1), else at its least supported level.

    Parameters
    ----------
    network, goal, over, evidence
        As :func:`success_grid`.

    Returns
    -------
    numpy.ndarray or None
        Int64, shape (levels of over[0], ...); None when the network records no support.

    Examples
    --------
    >>> from search.evaluation.synthetic import stacks_and_physics
    >>> from search.paper.config import LearnConfig
    >>> from search.paper.learning import learn
    >>> model, _ = learn(stacks_and_physics(300, seed=0)[0], LearnConfig("e1"))  # 300 drops
    >>> grid = support_grid(model.network, model.goal, model.treatments)
    >>> grid.shape, int(grid.min()), int(grid.max())
    ((5, 5, 3), 7, 19)
    """
    evidence = dict(evidence or {})
    over = list(over)
    check_query(network, goal, over, evidence)
    get = getattr(network, "support", None)
    if get is None:
        return None
    axis = {n: i for i, n in enumerate(over)}
    shape = [len(network.levels(n)) for n in over]
    out = np.full(shape, np.iinfo(np.int64).max, dtype=np.int64)
    found = False
    for node in ancestral_nodes(network, [goal.variable]):
        if node in axis:
            continue
        s = get(node)
        if s is None:
            return None
        found = True
        s = np.asarray(s, dtype=np.int64)
        parents = list(network.parents(node))
        keep = []
        for k in range(len(parents) - 1, -1, -1):  # index from the last axis down
            par = parents[k]
            if par in axis:
                keep.append(par)
                continue
            levels = [str(v) for v in network.levels(par)]
            if par in evidence:
                s = np.take(s, levels.index(str(evidence[par])), axis=k)
            elif "1" in levels:
                s = np.take(s, levels.index("1"), axis=k)
            else:
                s = s.min(axis=k)
        keep.reverse()
        # s now has the treatment parents' axes in parents order; place them on the grid.
        order = sorted(range(len(keep)), key=lambda i: axis[keep[i]])
        s = np.transpose(s, order)
        view = [1] * len(over)
        for i in order:
            view[axis[keep[i]]] = shape[axis[keep[i]]]
        out = np.minimum(out, s.reshape(view))
    return out if found else None
