"""The balance model's checks: of its own causes and ranges when it is made (a file changed or
made by hand), and of a query's evidence and fixed variables (cubes placed)."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

from search.balance.features import stage_features
from search.core.actions import as_evidence, as_names
from search.core.errors import InputError, ModelError
from search.core.towers import PLAUSIBLE
from stackfix.variables import cube_of, treatment_of

__all__ = [
    "MAX_WEIGHT",
    "RANGE_BOUNDS",
    "check_causes",
    "check_heights",
    "check_options",
    "check_ranges",
    "held_names",
    "last_stood",
]

#: The largest weight a cause may have (the committed models' steepest is 2.6e4 per metre).
MAX_WEIGHT = 1e7
#: Where a treatment's range may lie (m): where a tower's offsets may (ten times the support).
RANGE_BOUNDS = PLAUSIBLE


def check_ranges(ranges: Mapping[str, tuple[float, float]]) -> None:
    """Every range a finite, increasing pair inside :data:`RANGE_BOUNDS`; else a ModelError."""
    for t, (lo, hi) in ranges.items():
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            msg = f"{t}: range [{lo}, {hi}] is not a finite, increasing pair"
            raise ModelError(msg)
        bound = RANGE_BOUNDS[treatment_of(t)]
        if lo < bound[0] or hi > bound[1]:
            msg = (
                f"{t}: range [{lo:g}, {hi:g}] m is outside [{bound[0]:g}, {bound[1]:g}] m "
                "(ten times the experiments' support)"
            )
            raise ModelError(msg)


def check_causes(n_cubes: int, stages) -> None:
    """Every cause's weights finite and at most :data:`MAX_WEIGHT`, its parents features of its
    stage; else a ModelError naming the cause."""
    known = {f for k in range(1, n_cubes + 1) for f in stage_features(n_cubes, k)}
    for k, causes in enumerate(stages, start=1):
        allowed = set(stage_features(n_cubes, k))
        for c in causes:
            big = [w for w in c.weights if not (math.isfinite(w) and abs(w) <= MAX_WEIGHT)]
            if big:
                msg = (
                    f"cause {c.name}: weight {big[0]:g} is not a finite number of at most "
                    f"{MAX_WEIGHT:g} (per metre: an edge sharper than 0.1 um)"
                )
                raise ModelError(msg)
            bad = [p for p in c.parents if p not in allowed]
            if bad:
                where = "" if bad[0] in known else " (not a feature of this tower)"
                msg = f"cause {c.name} of stage {k} has parent(s) {bad}{where}"
                raise ModelError(msg)


def last_stood(model, evidence: Mapping[str, str] | None) -> int:
    """The last stage known to have stood (0: none); evidence is ``onTop_j = "1"`` for
    cubes already placed. A fallen tower (``onTop_j = 0`` before the goal) cannot be
    corrected and is refused, as evidence beyond the goal."""
    last = 0
    zeros = []
    for name, value in as_evidence(evidence).items():
        if name in model.ranges:
            msg = f"{name} is a treatment variable; fix it with --fixed, not as evidence"
            raise InputError(msg)
        if name not in model.outcomes:
            msg = f"unknown evidence variable {name!r}; outcomes: {list(model.outcomes)}"
            raise InputError(msg)
        if name == model.goal.variable:
            msg = f"the goal {name} cannot be evidence"
            raise InputError(msg)
        if str(value) not in ("0", "1"):
            msg = f"{name}={value!r} is not a level of {name}; levels: ['0', '1']"
            raise InputError(msg)
        k = cube_of(name)
        if k > model.goal_stage:
            msg = f"evidence {name} comes after the goal {model.goal.variable}"
            raise InputError(msg)
        if str(value) == "1":
            last = max(last, k)
        else:
            zeros.append(k)
    if zeros:
        first = min(zeros)
        if first <= last:
            msg = (
                f"evidence onTop_{first}=0 and onTop_{last}=1 is impossible: a tower that "
                "fell stays fallen"
            )
            raise InputError(msg)
        msg = (
            f"evidence onTop_{first}=0 rules out the goal {model.goal}: a tower that fell "
            "stays fallen, and no correction can change that"
        )
        raise InputError(msg)
    return last


def held_names(model, fixed: Sequence[str] | None) -> tuple[str, ...]:
    out = as_names(fixed, "fixed variable")
    unknown = [n for n in out if n not in model.ranges]
    if unknown:
        msg = f"unknown fixed variable(s) {unknown}; treatment variables: {list(model.treatments)}"
        raise InputError(msg)
    return out


def check_options(options, noise_options) -> None:
    """The noise-free options (:class:`search.SearchOptions`) and one per noise level, none
    with the table models' options; else a ModelError."""
    levels = [o.noise for o in noise_options]
    if any(n.is_zero for n in levels) or len(set(levels)) != len(levels):
        msg = "noise options are one per noise level, each with some noise"
        raise ModelError(msg)
    for o in (options, *noise_options):
        if o.min_support or o.tie_break.value != "first":
            msg = (
                "min_support and tie_break belong to the table models; a balance model "
                "corrects by the least move, with no CPT cells to count"
            )
            raise ModelError(msg)
    if not options.noise.is_zero:
        msg = "a balance model's own options are the noise-free ones; see noise_options"
        raise ModelError(msg)


def check_heights(levels) -> dict[int, Any]:
    """Options per tower height (height -> :class:`search.SearchOptions`), each a height of 1
    to :data:`stackfix.limits.MAX_CUBES` with noise-free options of the least move; else a
    ModelError."""
    from stackfix.limits import MAX_CUBES

    out = {}
    for n, o in dict(levels or {}).items():
        if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= MAX_CUBES:
            msg = f"height options are for towers of 1 to {MAX_CUBES} cubes, not {n!r}"
            raise ModelError(msg)
        check_options(o, ())
        out[n] = o
    return dict(sorted(out.items()))
