"""The balance model's checks of a query's evidence and fixed variables (cubes placed)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from search.core.actions import as_evidence, as_names
from search.core.errors import InputError
from stackfix.variables import cube_of

__all__ = ["held_names", "last_stood"]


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
