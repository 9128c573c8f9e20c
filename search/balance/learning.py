"""Learning a balance model from simulated towers: PC-stable on the derived geometry nodes (the
physics as background knowledge), then the logistic balance causes of every stage."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from search.balance.config import BalanceConfig
from search.balance.data import Towers, prepare
from search.balance.derived import AXES, Derived
from search.balance.features import _abs_name, features, stage_features
from search.balance.model import BalanceModel
from search.core.errors import InputError, ModelError
from search.core.experiments import experiment_of
from search.core.options import SearchOptions

__all__ = ["BalanceReport", "learn_balance"]


@dataclass(frozen=True)
class BalanceReport:
    """What :func:`learn_balance` did: rows used and dropped, parents found, tests run."""

    n_rows: int
    n_dropped: int
    parents: dict[str, tuple[str, ...]]
    ntests: int
    dropped: dict[str, int] = field(default_factory=dict)


def learn_balance(
    frame,
    config: BalanceConfig | None = None,
    *,
    options: SearchOptions | None = None,
    progress: Callable[[str], None] | None = None,
    scene=None,
) -> tuple[BalanceModel, BalanceReport]:
    """Learn a balance model from a simulated data set (a pandas DataFrame).

    Parameters
    ----------
    frame
        ``xOff_i, yOff_i, dropOff_i, onTop_i`` for the experiment's cubes.
    config
        How to learn (:class:`BalanceConfig`; default: ``BalanceConfig()``, E1's single stack).
    options
        The flag threshold and target stored in the model.
    progress
        Called with a short description before each step.
    scene
        The cubes the towers were simulated with (:class:`search.Scene`, from the data set's
        physics; default the paper's 5 cm cubes): recorded in the model, which answers other
        cubes in their own units.

    Returns
    -------
    (BalanceModel, BalanceReport)

    Examples
    --------
    >>> from search.balance.synthetic import towers
    >>> model, report = learn_balance(towers(3000, 1, 0), BalanceConfig("e1"))
    >>> report.parents["onTop_1"]
    ('|xOver_1_1|', '|yOver_1_1|', 'dropOff_1')
    """
    config = config or BalanceConfig()
    if not isinstance(config, BalanceConfig):
        msg = f"config must be a search.BalanceConfig, got {type(config).__name__}"
        raise InputError(msg)
    step = progress or (lambda _s: None)
    exp = experiment_of(config.experiment, config.cubes)
    n_cubes, outcomes = exp.n_cubes, exp.outcomes
    step("reading")
    towers = prepare(frame, exp, config.goal)
    feats = features(towers.values, n_cubes, range(1, n_cubes + 1))
    step("learning structure (PC-stable)")
    parents, ntests = _structure(feats, towers.outcomes, n_cubes, config)
    step("fitting the balance causes")
    stages, fits = [], []
    for k, o in enumerate(outcomes, start=1):
        causes = _stage_causes(k, parents[o])
        fit = fit_stage(k, causes, feats, towers, config.prior_sd)
        stages.append(fit.causes)
        fits.append(fit_record(k, fit))
    structure = {
        "alpha": float(config.alpha),
        "max_sx": config.max_sx,
        "bins": config.bins,
        "ntests": ntests,
        "parents": {o: list(ps) for o, ps in parents.items()},
    }
    meta = {
        "experiment": config.experiment,
        "config": config.to_json(),
        "n_rows": towers.n,
        "n_dropped": towers.n_dropped,
        "fits": fits,
    }
    model = BalanceModel(
        n_cubes=n_cubes,
        stages=stages,
        goal=towers.goal,
        ranges=towers.ranges,
        options=options,
        structure=structure,
        meta=meta,
        scene=scene,
    )
    report = BalanceReport(towers.n, towers.n_dropped, parents, ntests, towers.dropped)
    return model, report


def _structure(feats, top, n_cubes: int, config: BalanceConfig):
    """PC-stable on the derived nodes of every stage and the outcomes, the physics as
    background knowledge: the parents each outcome keeps, and the tests run."""
    import bn
    from search.core.knowledge import StageAwareTest, chain

    outcomes = list(top)
    per_stage = {k: stage_features(n_cubes, k) for k in range(1, n_cubes + 1)}
    names = [f for k in per_stage for f in per_stage[k]]
    try:
        disc = bn.discretize(
            {f: feats[f] for f in names}, dict.fromkeys(names, config.bins), "quantile"
        )
    except bn.BNError as exc:
        msg = f"learning failed: {exc}"
        raise ModelError(msg) from None
    data_cols = {f: disc.interval_index(f, feats[f]) for f in names} | top
    levels = {f: disc.labels(f) for f in names} | dict.fromkeys(outcomes, ("0", "1"))
    data = bn.DiscreteData.from_columns(data_cols, levels)
    allowed = {(f, f"onTop_{k}") for k, fs in per_stage.items() for f in fs}
    white = chain(outcomes) + (
        [(f"dropOff_{k}", o) for k, o in enumerate(outcomes, 1)] if config.drops else []
    )
    every = [*names, *outcomes]
    black = [(u, v) for u in every for v in every if u != v and (u, v) not in allowed]
    black = [a for a in black if a not in white]
    pc = bn.pc_stable(
        data,
        alpha=config.alpha,
        test=StageAwareTest(data) if n_cubes > 1 else "x2",
        max_sx=config.max_sx,
        blacklist=black,
        whitelist=white,
    )
    adjacent = {frozenset(e) for e in pc.skeleton.edges}
    parents = {
        o: tuple(f for f in per_stage[k] if frozenset((f, o)) in adjacent)
        for k, o in enumerate(outcomes, start=1)
    }
    return parents, int(pc.ntests)


def _stage_causes(k: int, parents: tuple[str, ...]) -> dict[str, list[str]]:
    """Stage ``k``'s balance causes from the parents PC-stable kept: one per level and axis
    whose overhang or landing is a parent, with the drop when it is one."""
    causes: dict[str, list[str]] = {}
    drop = f"dropOff_{k}"
    for lev in range(1, k + 1):
        for axis in AXES:
            geometry = [_abs_name(Derived("over", axis, k, lev))]
            if lev < k:
                geometry.append(Derived("land", axis, k, lev).name)
            mine = [f for f in geometry if f in parents]
            if not mine:
                continue
            if drop in parents:
                mine.append(drop)
            causes[f"{axis}Bal_{k}_{lev}"] = mine
    return causes


def fit_stage(k: int, causes: dict[str, list[str]], feats, towers: Towers, prior_sd: float,
              prior=None):  # fmt: skip
    """Fit stage ``k``'s AND of ``causes`` (name -> parent features) on the towers that
    reached it; ``prior``: causes whose weights are the prior's mean
    (:func:`bn.fit_logistic_and`)."""
    import bn

    outcomes = list(towers.outcomes)
    y = towers.outcomes[outcomes[k - 1]]
    reach = np.ones(towers.n, bool) if k == 1 else towers.outcomes[outcomes[k - 2]] == 1
    values = {c: {f: feats[f][reach] for f in ps} for c, ps in causes.items()}
    if not values:
        values = {f"ok_{k}": {}}
    try:
        return bn.fit_logistic_and(values, y[reach], prior_sd=prior_sd, prior=prior)
    except bn.BNError as exc:
        msg = f"fitting stage {k} failed: {exc}"
        raise ModelError(msg) from None


def fit_record(k: int, fit) -> dict:
    """What a model records of a stage's fit."""
    return {
        "stage": k,
        "rows": fit.n,
        "failures": fit.failures,
        "log_likelihood": fit.log_likelihood,
        "iterations": fit.iterations,
        "converged": fit.converged,
    }
