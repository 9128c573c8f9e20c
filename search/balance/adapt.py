"""A balance model adapted to towers of another kind with a few of them: the transferred model
as the prior, its weights moved only as far as the new towers show.

:func:`adapt_balance` takes a learned model to the new towers' height and cube
(:func:`search.balance.transfer.for_height`, :func:`~search.balance.transfer.for_scene`) and
fits every cause again on the new towers, by maximum a posteriori with a Gaussian prior centred
on the transferred weights (:func:`bn.fit_logistic_and` with ``prior``): the causes and their
parents stay the transferred ones (no structure is learned from a few towers), their weights
follow the data where the data are many and stay where they are not. How strongly the prior
holds (``prior_sd``, in units of each parent's spread) is chosen on held-out new towers by
:func:`choose_prior_sd` (held-out log loss, no simulation). The flag threshold and target are
the model's own, or chosen again on the held-out new towers in the closed loop
(:func:`adapt_and_choose`, every correction simulated, the rule of the model's own choice).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from search.balance.data import prepare
from search.balance.features import features
from search.balance.learning import fit_record, fit_stage
from search.balance.model import BalanceModel
from search.core.errors import InputError, ModelError
from search.core.experiments import experiment_of
from search.core.scene import Scene
from search.core.towers import check_towers
from stackfix.variables import CUBE_TREATMENTS, cube_of, treatment_of

__all__ = [
    "PRIOR_SDS",
    "Adapted",
    "adapt_and_choose",
    "adapt_balance",
    "check_prior_sd",
    "choose_prior_sd",
    "height_of_frame",
]

#: The prior strengths :func:`choose_prior_sd` tries (standard deviations per parameter, in
#: units of the parent's spread): from holding the weights close to letting the data decide.
PRIOR_SDS = (0.1, 0.3, 1.0, 3.0, 10.0)
#: The prior strengths a user may give (``--prior-sd``).
PRIOR_SD_RANGE = (1e-6, 1e6)


@dataclass(frozen=True)
class Adapted:
    """What :func:`adapt_balance` did."""

    n_rows: int
    n_dropped: int
    prior_sd: float
    from_cubes: int
    n_cubes: int
    held_out: dict[str, Any] | None = None  # the choice of prior_sd, when it was made


def height_of_frame(frame) -> int:
    """The height of the towers in ``frame``: the highest cube with an offset and an outcome.

    Examples
    --------
    >>> import pandas as pd
    >>> cols = [f"{k}_{i}" for i in (1, 2) for k in ("xOff", "yOff", "dropOff", "onTop")]
    >>> height_of_frame(pd.DataFrame(columns=cols))
    2
    """
    cols = {str(c) for c in frame.columns}
    n = max((cube_of(c) for c in cols if treatment_of(c) is not None or c.startswith("onTop_")),
            default=0)  # fmt: skip
    need = [f"{k}_{i}" for i in range(1, n + 1) for k in (*CUBE_TREATMENTS, "onTop")]
    missing = [c for c in need if c not in cols]
    if n < 1 or missing:
        msg = "the new towers need xOff_i, yOff_i, dropOff_i and onTop_i for every cube" + (
            f"; missing {missing[:4]}" if missing else ""
        )
        raise ModelError(msg)
    return n


def check_prior_sd(prior_sd) -> float:
    """``prior_sd`` as a float, or an InputError: a positive, finite number.

    Examples
    --------
    >>> check_prior_sd(0)
    Traceback (most recent call last):
    ...
    search.core.errors.InputError: prior_sd must be a positive number, got 0
    """
    sd = prior_sd
    if isinstance(sd, bool) or not isinstance(sd, int | float) or not 0 < sd < float("inf"):
        msg = f"prior_sd must be a positive number, got {sd!r}"
        raise InputError(msg)
    lo, hi = PRIOR_SD_RANGE
    if not lo <= sd <= hi:  # beyond it the prior's precision over- or underflows
        msg = (
            f"prior_sd must be in [{lo:g}, {hi:g}] (in units of a parent's spread; the held-out "
            f"choice tries {', '.join(f'{v:g}' for v in PRIOR_SDS)}), got {sd!r}"
        )
        raise InputError(msg)
    return float(sd)


@dataclass(frozen=True)
class _Prepared:
    """New towers read once: the model transferred to them, their rows and features."""

    model: BalanceModel  # the model adapted from
    base: BalanceModel  # transferred to the towers' height and cube
    exp: Any
    towers: Any
    feats: dict


def _experiment_name(model: BalanceModel) -> str:
    """The experiment a balance model was learned for (its record; a model file without one:
    E2's for a tower, E1's for one cube), whose sampling design and selection rule apply."""
    return model.meta.get("experiment") or ("e2" if model.n_cubes > 1 else "e1")


def _prepare(model, frame, scene: Scene | None) -> _Prepared:
    if not isinstance(model, BalanceModel):
        msg = f"adapting needs a balance model, got {type(model).__name__}"
        raise InputError(msg)
    n_cubes = height_of_frame(frame)
    base = model.for_height(n_cubes).for_scene(scene or Scene())
    exp = experiment_of(_experiment_name(model), n_cubes)
    towers = prepare(frame, exp)
    return _Prepared(
        model, base, exp, towers, features(towers.values, n_cubes, range(1, n_cubes + 1))
    )


def _provenance(model: BalanceModel, sd: float) -> dict[str, Any]:
    return {
        "from_fingerprint": model.fingerprint,
        "from_cubes": model.n_cubes,
        "from_scene": model.scene.to_json(),
        "prior_sd": sd,
    }


def _refit(p: _Prepared, sd: float) -> BalanceModel:
    """Every cause of the transferred model fitted again on the towers, its weights the
    prior's mean."""
    base, towers = p.base, p.towers
    stages, fits = [], []
    for k, causes in enumerate(base.stages, start=1):
        named = {c.name: list(c.parents) for c in causes}
        fit = fit_stage(k, named, p.feats, towers, sd, prior=causes)
        stages.append(fit.causes)
        fits.append(fit_record(k, fit))
    ranges = {
        t: (min(lo, base.ranges[t][0]), max(hi, base.ranges[t][1]))
        for t, (lo, hi) in towers.ranges.items()
    }
    parents = {
        f"onTop_{k}": sorted({q for c in causes for q in c.parents})
        for k, causes in enumerate(stages, start=1)
    }
    meta = {
        "experiment": p.exp.name,
        "config": dict(p.model.meta.get("config", {})),
        "n_rows": towers.n,
        "n_dropped": towers.n_dropped,
        "fits": fits,
        "adapted": _provenance(p.model, sd),
    }
    structure = {**base.structure, "parents": parents}
    return base.replace(stages=stages, ranges=ranges, structure=structure, meta=meta)


def _done(p: _Prepared, sd: float, held_out=None) -> Adapted:
    return Adapted(p.towers.n, p.towers.n_dropped, sd, p.model.n_cubes, p.base.n_cubes, held_out)


def adapt_balance(
    model: BalanceModel,
    frame,
    *,
    scene: Scene | None = None,
    prior_sd: float = 1.0,
    progress: Callable[[str], None] | None = None,
) -> tuple[BalanceModel, Adapted]:
    """``model`` adapted to the towers of ``frame`` (their height, and the cubes of ``scene``).

    Parameters
    ----------
    model
        A learned balance model.
    frame
        New towers (a pandas DataFrame of ``xOff_i, yOff_i, dropOff_i, onTop_i``).
    scene
        The cubes the new towers were simulated with (default: the paper's 5 cm cubes).
    prior_sd
        How far the new towers may move each weight (standard deviation of the prior around
        the transferred weight, in units of the parent's spread).
    progress
        Called with a short description before each step.

    Returns
    -------
    (BalanceModel, Adapted)

    Examples
    --------
    >>> from search.balance.synthetic import physics_model, towers
    >>> three = physics_model(3)
    >>> four, done = adapt_balance(three, towers(400, 4, seed=1))
    >>> four.n_cubes, four.goal.variable, done.n_rows, four.meta["adapted"]["from_cubes"]
    (4, 'onTop_4', 400, 3)
    """
    sd = check_prior_sd(prior_sd)
    step = progress or (lambda _s: None)
    step("reading")
    p = _prepare(model, frame, scene)
    step("fitting every cause again, the transferred weights as the prior")
    return _refit(p, sd), _done(p, sd)


def _held_out_choice(model, frame, scene, grid, every: int, progress):
    """The prior strength of the lowest held-out log loss (0: the transferred model), the
    record of the choice, and the model as adapted on the rows not held out."""
    from search.evaluation.tradeoff import holdout, prediction_scores

    n_cubes = height_of_frame(frame)
    check_towers(frame, n_cubes, "the new towers", ModelError)
    if "sample" not in frame.columns:
        frame = frame.assign(sample=np.arange(len(frame)))
    fit, held = holdout(frame, every)
    if len(held) < 2 or len(fit) < 2:
        msg = f"{len(frame)} new tower(s) are too few to hold out a fifth and adapt on the rest"
        raise ModelError(msg)
    p = _prepare(model, fit, scene)
    losses = {"none": prediction_scores(p.base, held, [p.base.options.epsilon])["log_loss"]}
    models = {0.0: p.base}
    for sd in grid:
        (progress or (lambda _s: None))(f"prior_sd {sd:g}: adapting on {len(fit):,} towers")
        models[float(sd)] = m = _refit(p, check_prior_sd(sd))
        losses[f"{sd:g}"] = prediction_scores(m, held, [m.options.epsilon])["log_loss"]
    best = min(grid, key=lambda sd: (losses[f"{sd:g}"], -sd))
    if losses["none"] <= losses[f"{best:g}"]:  # the new towers do not improve on the prior
        best = 0.0
    record = {"log_loss": losses, "held_out": len(held), "fit": len(fit), "grid": list(grid)}
    return float(best), record, models[float(best)], held


def _on_every_tower(
    model, frame, scene, sd: float, record, progress
) -> tuple[BalanceModel, Adapted]:
    """The chosen strength on every new tower (0: the transferred model), the choice recorded."""
    step = progress or (lambda _s: None)
    step("adapting on every new tower")
    p = _prepare(model, frame, scene)
    adapted = _refit(p, sd) if sd else p.base
    adapted_meta = adapted.meta["adapted"] if sd else _provenance(model, 0.0)
    meta = {**adapted.meta, "adapted": {**adapted_meta, "choice": record}}
    return adapted.replace(meta=meta), _done(p, sd, record)


def choose_prior_sd(
    model: BalanceModel,
    frame,
    *,
    scene: Scene | None = None,
    grid: Sequence[float] = PRIOR_SDS,
    every: int = 5,
    progress: Callable[[str], None] | None = None,
) -> tuple[BalanceModel, Adapted]:
    """:func:`adapt_balance` with the prior strength of the lowest held-out log loss.

    The new towers are split by sample index (every ``every``-th held out,
    :func:`search.evaluation.tradeoff.holdout`); each strength of ``grid`` adapts on the rest
    and predicts the held-out towers' goal; the chosen one adapts on every new tower. The
    transferred model itself is scored too (``"none"``): when no strength predicts the
    held-out towers better, it is the answer, unchanged (``prior_sd`` 0 in the record).

    Examples
    --------
    >>> from search.balance.synthetic import physics_model, towers
    >>> three = physics_model(3)
    >>> four, done = choose_prior_sd(three, towers(500, 4, seed=2), grid=(0.3, 3.0))
    >>> done.prior_sd in (0.0, 0.3, 3.0), sorted(done.held_out["log_loss"])
    (True, ['0.3', '3', 'none'])
    """
    sd, record, _, _ = _held_out_choice(model, frame, scene, grid, every, progress)
    return _on_every_tower(model, frame, scene, sd, record, progress)


def adapt_and_choose(
    model: BalanceModel,
    frame,
    simulate,
    *,
    scene: Scene | None = None,
    selection=None,
    progress: Callable[[str], None] | None = None,
    min_each: int | None = None,
) -> tuple[BalanceModel, Adapted, Any]:
    """:func:`choose_prior_sd`, then the flag threshold and target chosen again on the new
    towers: the model adapted on four fifths of them runs the closed loop on the held-out
    fifth (:func:`search.balance.selection.threshold_choice`, every correction simulated by
    ``simulate``), and the setting :func:`search.least_alarms` picks is stored in the model
    adapted on every new tower.

    Returns
    -------
    (BalanceModel, Adapted, ThresholdChoice)

    Examples
    --------
    >>> from search.balance.selection import BalanceSelection
    >>> from search.balance.synthetic import physics_model
    >>> from search.evaluation.synthetic import stacks_and_physics
    >>> one = physics_model(1)
    >>> new, physics = stacks_and_physics(1000, seed=3)
    >>> grid = BalanceSelection(prevented=0.99, epsilons=(0.5, 0.9), targets=(0.95,))
    >>> m, done, choice = adapt_and_choose(one, new, physics, selection=grid)
    >>> (m.options.epsilon, m.options.target) == (choice.chosen.epsilon, choice.chosen.target)
    True
    """
    from search.balance.selection import BalanceSelection, threshold_choice

    # the rule of the new towers' kind: a tower's (E2's goal and targets) or a single stack's
    tower = "e2" if height_of_frame(frame) > 1 else "e1"
    selection = selection or BalanceSelection.for_experiment(tower)
    if min_each is not None:  # the fewest held-out towers that stood, and failed (0: forced)
        selection = replace(selection, min_each=min_each)
    step = progress or (lambda _s: None)
    sd, record, on_fit, held = _held_out_choice(
        model, frame, scene, PRIOR_SDS, selection.every, progress
    )
    sample = held.sort_values("sample").head(selection.tradeoff_n)
    step(f"the closed loop on {len(sample):,} held-out new towers")
    try:
        choice = threshold_choice(on_fit, sample, selection, simulate, None, progress)
    except InputError as exc:
        msg = f"{exc}; without --thresholds, adapt keeps the model's own thresholds"
        raise InputError(msg) from None
    adapted, done = _on_every_tower(model, frame, scene, sd, record, progress)
    c = choice.chosen
    # the noise levels' thresholds were chosen on the source model's towers: dropped, and said
    dropped = [o.noise.label() for o in adapted.noise_options]
    adapted = adapted.with_options(epsilon=c.epsilon, target=c.target).replace(noise_options=())
    rec = {
        **adapted.meta["adapted"],
        "thresholds": choice.to_json(),
        "noise_levels_dropped": dropped,
    }
    return adapted.replace(meta={**adapted.meta, "adapted": rec}), done, choice
