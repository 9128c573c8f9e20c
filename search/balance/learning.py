"""Learning a balance model from simulated towers: PC-stable on the derived geometry nodes (the
physics as background knowledge), then the logistic balance causes of every stage."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from search.balance.config import BalanceConfig, _experiment
from search.balance.derived import AXES, Derived
from search.balance.features import _abs_name, features, stage_features
from search.balance.model import BalanceModel
from search.core.errors import InputError, ModelError
from search.core.goal import Goal
from search.core.options import SearchOptions
from search.core.towers import check_towers
from stackfix.variables import SUPPORT, kind_of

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
        How to learn (:class:`BalanceConfig`; default: E2's).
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
    >>> from tests.search.test_balance import towers
    >>> model, report = learn_balance(towers(3000, 1, 0), BalanceConfig("e1"))
    >>> report.parents["onTop_1"]
    ('|xOver_1_1|', '|yOver_1_1|', 'dropOff_1')
    """
    import bn
    from search.paper.learning import StageAwareTest

    config = config or BalanceConfig()
    if not isinstance(config, BalanceConfig):
        msg = f"config must be a search.BalanceConfig, got {type(config).__name__}"
        raise InputError(msg)
    step = progress or (lambda _s: None)
    experiment, alpha, max_sx, bins = config.experiment, config.alpha, config.max_sx, config.bins
    prior_sd, goal = config.prior_sd, config.goal
    exp = _experiment(experiment)
    n_cubes = exp.n_cubes
    treatments, outcomes = exp.treatments, exp.outcomes
    missing = [c for c in (*treatments, *outcomes) if c not in frame.columns]
    if missing:
        msg = f"data set lacks column(s) {missing} needed for experiment {experiment!r}"
        raise ModelError(msg)
    check_towers(frame, n_cubes, "data set", ModelError)
    step("reading")
    import pandas as pd

    cols = {}
    for c in (*treatments, *outcomes):
        raw = frame[c]
        v = pd.to_numeric(raw, errors="coerce")
        text = v.isna() & raw.notna()
        if text.any():
            row = int(np.flatnonzero(text.to_numpy())[0])
            msg = f"column {c} in row {row + 1} is {raw.iloc[row]!r}; expected a number"
            raise ModelError(msg)
        cols[c] = v.to_numpy(dtype=np.float64, na_value=np.nan)
    ok_t = np.logical_and.reduce([np.isfinite(cols[t]) for t in treatments])
    ok_o = np.logical_and.reduce([~np.isnan(cols[o]) for o in outcomes])
    keep = ok_t & ok_o
    dropped = {"outcomes": int((~ok_o).sum()), "treatments": int((ok_o & ~ok_t).sum())}
    for o in outcomes:
        bad = keep & (cols[o] != 0) & (cols[o] != 1)
        if bad.any():
            msg = f"column {o} must hold 0/1, found {cols[o][bad][0]!r}"
            raise ModelError(msg)
    n = int(keep.sum())
    goal = goal or Goal(outcomes[-1], ("1",))
    if n < 2 or len(np.unique(cols[goal.variable][keep])) < 2:
        msg = (
            f"{n} usable row(s), and a model needs towers that stood and towers that fell "
            f"({goal.variable})"
        )
        raise ModelError(msg)
    vals = {t: cols[t][keep] for t in treatments}
    top = {o: cols[o][keep].astype(np.int8) for o in outcomes}
    feats = features(vals, n_cubes, range(1, n_cubes + 1))
    per_stage = {k: stage_features(n_cubes, k) for k in range(1, n_cubes + 1)}
    names = [f for k in per_stage for f in per_stage[k]]

    step("learning structure (PC-stable)")
    try:
        disc = bn.discretize({f: feats[f] for f in names}, dict.fromkeys(names, bins), "quantile")
    except bn.BNError as exc:
        msg = f"learning failed: {exc}"
        raise ModelError(msg) from None
    data_cols = {f: disc.interval_index(f, feats[f]) for f in names} | top
    levels = {f: disc.labels(f) for f in names} | dict.fromkeys(outcomes, ("0", "1"))
    data = bn.DiscreteData.from_columns(data_cols, levels)
    allowed = {(f, f"onTop_{k}") for k, fs in per_stage.items() for f in fs}
    chain = [(a, b) for a, b in zip(outcomes, outcomes[1:], strict=False)]
    white = chain + (
        [(f"dropOff_{k}", o) for k, o in enumerate(outcomes, 1)] if config.drops else []
    )
    every = [*names, *outcomes]
    black = [(u, v) for u in every for v in every if u != v and (u, v) not in allowed]
    black = [a for a in black if a not in white]
    pc = bn.pc_stable(
        data,
        alpha=alpha,
        test=StageAwareTest(data) if n_cubes > 1 else "x2",
        max_sx=max_sx,
        blacklist=black,
        whitelist=white,
    )
    adjacent = {frozenset(e) for e in pc.skeleton.edges}
    parents = {
        o: tuple(f for f in per_stage[k] if frozenset((f, o)) in adjacent)
        for k, o in enumerate(outcomes, start=1)
    }

    step("fitting the balance causes")
    stages = []
    fits = []
    for k, o in enumerate(outcomes, start=1):
        reach = np.ones(n, bool) if k == 1 else top[outcomes[k - 2]] == 1
        causes: dict[str, dict[str, np.ndarray]] = {}
        drop = f"dropOff_{k}"
        for lev in range(1, k + 1):
            for axis in AXES:
                over = Derived("over", axis, k, lev)
                geometry = [_abs_name(over)]
                if lev < k:
                    geometry.append(Derived("land", axis, k, lev).name)
                mine = [f for f in geometry if f in parents[o]]
                if not mine:
                    continue
                if drop in parents[o]:
                    mine.append(drop)
                causes[f"{axis}Bal_{k}_{lev}"] = {f: feats[f][reach] for f in mine}
        if not causes:
            causes[f"ok_{k}"] = {}
        try:
            fit = bn.fit_logistic_and(causes, top[o][reach], prior_sd=prior_sd)
        except bn.BNError as exc:
            msg = f"fitting stage {k} failed: {exc}"
            raise ModelError(msg) from None
        stages.append(fit.causes)
        fits.append(
            {
                "stage": k,
                "rows": fit.n,
                "failures": fit.failures,
                "log_likelihood": fit.log_likelihood,
                "iterations": fit.iterations,
                "converged": fit.converged,
            }
        )
    ranges = {}
    for t in treatments:
        lo, hi = SUPPORT[kind_of(t)]
        ranges[t] = (min(lo, float(vals[t].min())), max(hi, float(vals[t].max())))
    structure = {
        "alpha": float(alpha),
        "max_sx": max_sx,
        "bins": bins,
        "ntests": int(pc.ntests),
        "parents": {o: list(ps) for o, ps in parents.items()},
    }
    meta = {
        "experiment": experiment,
        "config": config.to_json(),
        "n_rows": n,
        "n_dropped": int((~keep).sum()),
        "fits": fits,
    }
    model = BalanceModel(n_cubes, stages, goal, ranges, options, structure, meta, (), scene)
    return model, BalanceReport(n, int((~keep).sum()), parents, int(pc.ntests), dropped)
