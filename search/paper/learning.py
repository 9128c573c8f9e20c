"""Learning a correction model from a simulated data set: discretize, PC-stable, fit.

:func:`learn` follows the paper: discretize the offsets (bnlearn's quantile breaks with the
paper's interval counts by default), learn a CPDAG with PC-stable and x2 tests, extend it to a
DAG and fit BDeu CPTs. Background knowledge enters as a blacklist: the treatments are
randomised, so no arc points into one; and time runs forward, so no outcome or treatment of a
later cube points into an outcome of an earlier one. What is learned, and how, is one
:class:`search.LearnConfig` (its options beyond the paper are described there), recorded in the
model from itself.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from search.core.errors import InputError, ModelError
from search.core.experiments import experiment_of
from search.core.knowledge import StageAwareTest, blacklist, chain
from search.core.options import SearchOptions
from search.core.towers import check_data_set, numbers
from search.paper.config import LearnConfig
from search.paper.model import CorrectionModel
from stackfix.values import outcomes as outcome_values
from stackfix.variables import cube_of

__all__ = [
    "LearnReport",
    "StageAwareTest",
    "blacklist",
    "learn",
]

#: The name of the latent cause of kind ``k`` of stage ``i``: xOff -> ``xOk_i``, ...
LATENT = {"xOff": "xOk", "yOff": "yOk", "dropOff": "dropOk"}


@dataclass(frozen=True)
class LearnReport:
    """What :func:`learn` did: rows used and dropped, the arcs found and the tests run.

    ``dropped`` says why rows were dropped: ``"outcomes"`` (a missing outcome: the simulation
    went non-finite), ``"treatments"`` (a missing or non-finite offset, outcomes present).
    """

    n_rows: int
    n_dropped: int
    arcs: tuple[tuple[str, str], ...]
    ntests: int
    intervals: dict[str, int]
    dropped: dict[str, int] = field(default_factory=dict)


def _numbers(frame, column: str) -> np.ndarray:
    """A column as float64 (missing values NaN); text that is not a number is an error."""
    return numbers(frame, column, ModelError)


def _usable(frame, treatments, outcomes, goal):
    """The rows a model learns from: numbers, rows with a missing value dropped and counted,
    both outcomes of the goal present. Returns ``(columns of the kept rows, dropped by reason,
    rows dropped, rows kept)``."""
    cols = {c: _numbers(frame, c) for c in treatments}
    cols |= {o: outcome_values(frame[o], o, "data set", ModelError) for o in outcomes}
    ok_t = np.logical_and.reduce([np.isfinite(cols[t]) for t in treatments])
    ok_o = np.logical_and.reduce([~np.isnan(cols[o]) for o in outcomes])
    keep = ok_t & ok_o
    dropped = {"outcomes": int((~ok_o).sum()), "treatments": int((ok_o & ~ok_t).sum())}
    n_dropped = int((~keep).sum())
    n_rows = int(keep.sum())
    if n_rows < 2:
        msg = (
            f"only {n_rows} usable row(s) after dropping {dropped['outcomes']} with missing "
            f"outcomes and {dropped['treatments']} with missing offsets"
        )
        raise ModelError(msg)
    if goal.variable in cols:
        seen = np.unique(cols[goal.variable][keep])
        if len(seen) < 2:
            msg = (
                f"all {n_rows} usable rows have {goal.variable} = {int(seen[0])}: a model of "
                "them would predict the same everywhere; learn from data with both successes "
                "and failures"
            )
            raise ModelError(msg)
    kept = {c: v[keep] for c, v in cols.items()}
    return kept, dropped, n_dropped, n_rows


def _first_failed_stage(cols: Mapping[str, np.ndarray], outcomes: Sequence[str]) -> np.ndarray:
    out = np.zeros(len(cols[outcomes[0]]), dtype=np.int64)
    for k in range(len(outcomes), 0, -1):
        out[cols[outcomes[k - 1]] != 1] = k
    return out


def learn(
    frame,
    config: LearnConfig | None = None,
    *,
    options: SearchOptions | None = None,
    progress: Callable[[str], None] | None = None,
) -> tuple[CorrectionModel, LearnReport]:
    """Learn a correction model from a simulated data set.

    Parameters
    ----------
    frame
        A pandas DataFrame with every treatment and outcome column of the experiment (a data
        set read with ``mjxstack.read_dataset``). Rows whose outcomes are missing (<NA>: a
        non-finite simulation) or whose offsets are not finite are dropped and counted in
        the report.
    config
        How to learn (:class:`search.LearnConfig`; default: the paper's E1 model).
    options
        The search options stored with the model (the defaults of its tables and queries).
    progress
        Called with a short description before each step.

    Returns
    -------
    model : CorrectionModel
        The model; its ``meta`` holds ``config.to_json()`` and what learning found.
    report : LearnReport
        Rows used and dropped, the arcs found and the tests run.

    Raises
    ------
    ModelError
        When the data cannot make a model (missing columns, too few rows, outcomes all equal).

    Examples
    --------
    >>> import numpy as np, pandas as pd
    >>> rng = np.random.default_rng(0)
    >>> x, y = rng.uniform(-0.03, 0.03, (2, 2000))
    >>> frame = pd.DataFrame({"xOff_1": x, "yOff_1": y, "dropOff_1": rng.uniform(0.005, 0.1, 2000)})
    >>> frame["onTop_1"] = ((abs(x) < 0.02) & (abs(y) < 0.02)).astype(int)
    >>> model, report = learn(frame, LearnConfig("e1"))
    >>> report.arcs
    (('xOff_1', 'onTop_1'), ('yOff_1', 'onTop_1'))
    >>> model.meta["alpha"], model.meta["n_rows"]
    (0.05, 2000)
    """
    import bn

    config = LearnConfig() if config is None else config
    if not isinstance(config, LearnConfig):
        msg = f"config must be a search.LearnConfig, got {type(config).__name__}"
        raise InputError(msg)
    experiment, goal, discretization = config.experiment, config.goal, config.discretization
    candidates, structure_intervals = config.candidates, config.structure_intervals
    step = progress or (lambda _name: None)
    exp = experiment_of(experiment)
    per = dict(config.intervals)
    treatments, outcomes = exp.treatments, exp.outcomes
    check_data_set(frame, exp, ModelError)
    step("reading")
    kept, dropped, n_dropped, n_rows = _usable(frame, treatments, outcomes, goal)
    target = _first_failed_stage(kept, outcomes) if discretization == "supervised" else None
    try:
        step("discretizing")

        def coded(counts, method):
            extra = {"target": target, "candidates": candidates} if method == "supervised" else {}
            disc = bn.discretize({t: kept[t] for t in treatments}, counts, method, **extra)
            data_cols = {t: disc.interval_index(t, kept[t]) for t in treatments}
            data_cols |= {o: kept[o].astype(np.int8) for o in outcomes}
            levels = {t: disc.labels(t) for t in treatments}
            levels |= dict.fromkeys(outcomes, ("0", "1"))
            return disc, bn.DiscreteData.from_columns(data_cols, levels)

        disc, data = coded(per, discretization)
        structure_data = (
            data if structure_intervals is None else coded(structure_intervals, "quantile")[1]
        )
        step("learning structure (PC-stable)")
        test = StageAwareTest(structure_data) if config.stage_aware else "x2"
        pc = bn.pc_stable(
            structure_data,
            alpha=config.alpha,
            test=test,
            max_sx=config.max_sx,
            blacklist=blacklist(treatments, outcomes),
            whitelist=chain(outcomes) if config.stage_aware else None,
        )
        dag = bn.cextend(pc.cpdag)
        step("fitting CPTs")
        net = bn.fit(dag, data, iss=config.iss)
        em = {}
        if config.balance:
            net, em = _balance(net, data, outcomes, config.iss)
    except bn.BNError as exc:
        msg = f"learning failed: {exc}"
        raise ModelError(msg) from None
    into = [(u, v) for u, v in dag.edges if v in treatments]
    if into:
        msg = f"the learned DAG has arcs into treatments {into} despite the blacklist"
        raise ModelError(msg)
    arcs = tuple(sorted((str(u), str(v)) for u, v in dag.edges))
    meta = {
        **config.to_json(),
        "n_rows": n_rows,
        "n_dropped": n_dropped,
        "ntests": int(pc.ntests),
        "arcs": [list(a) for a in arcs],
    }
    if em:
        meta["em"] = em
        meta["latent"] = [f for rec in em.values() for f in rec["causes"]]
    model = CorrectionModel(net, disc, treatments, goal, meta, options)
    return model, LearnReport(n_rows, n_dropped, arcs, int(pc.ntests), per, dropped)


def _balance(net, data, outcomes: Sequence[str], iss: float):
    """Replace each ``onTop_k`` CPT over treatments by the AND of its outcome parents and one
    latent cause per treatment kind, fitted by EM; returns the new network and EM reports."""
    import bn

    parents = {n: list(net.parents(n)) for n in net.column_order}
    levels = {n: net.levels(n) for n in net.column_order}
    cpts = {n: net.cpt(n) for n in net.column_order}
    support = {n: net.support(n) for n in net.column_order if net.support(n) is not None}
    em = {}
    for o in outcomes:
        gates = [p for p in parents[o] if p.startswith("onTop_")]
        groups: dict[str, list[str]] = {}
        for p in parents[o]:
            m = re.fullmatch(r"(xOff|yOff|dropOff)_\d+", p)
            if m:
                groups.setdefault(f"{LATENT[m.group(1)]}_{cube_of(o)}", []).append(p)
        if not groups:
            continue
        fit = bn.fit_and_gate(data, o, gates, groups, iss=iss)
        for f, ps in groups.items():
            parents[f] = ps
            levels[f] = ("0", "1")
            cpts[f] = fit.cpts[f]
            support[f] = fit.support[f]
        parents[o] = [*gates, *groups]
        cpts[o] = fit.child_cpt
        reached = int(next(iter(fit.support.values())).sum())
        support[o] = np.full(fit.child_cpt.shape[:-1], reached, dtype=np.int64)
        em[o] = {
            "causes": {f: list(ps) for f, ps in groups.items()},
            "gates": gates,
            "iterations": fit.iterations,
            "converged": fit.converged,
            "log_likelihood": fit.log_likelihood,
        }
    # The treatments, then each outcome preceded by its new latent causes.
    order = [n for n in net.column_order if n not in outcomes]
    for o in outcomes:
        order += [f for f in parents[o] if f not in order] + [o]
    net = bn.DiscreteBN({n: parents[n] for n in order}, levels, cpts, iss=net.iss, support=support)
    return net, em
