"""The candidate parents of each stage's balance, computed from the treatments: the magnitude of
every overhang (``|xOver_k_l|``), every landing (``xLand_k_l``) and the stage's drop."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from search.balance.derived import Derived, compute, derived_variables

__all__ = ["features", "stage_features"]


def _abs_name(d: Derived) -> str:
    return f"|{d.name}|"


def stage_features(n_cubes: int, stage: int) -> list[str]:
    """The candidate parents of stage ``stage``'s balance: ``|xOver_k_l|``, ``xLand_k_l``
    (and y), ``dropOff_k``."""
    out = []
    for d in derived_variables(n_cubes, range(stage, stage + 1)):
        out.append(_abs_name(d) if d.kind == "over" else d.name)
    return [*out, f"dropOff_{stage}"]


def features(values: Mapping[str, np.ndarray], n_cubes: int, stages) -> dict[str, np.ndarray]:
    """Every feature of the given stages from the treatments (arrays, metres)."""
    derived = compute(values, derived_variables(n_cubes, stages))
    out: dict[str, np.ndarray] = {}
    for d in derived_variables(n_cubes, stages):
        out[_abs_name(d) if d.kind == "over" else d.name] = (
            np.abs(derived[d.name]) if d.kind == "over" else derived[d.name]
        )
    for k in stages:
        out[f"dropOff_{k}"] = np.asarray(values[f"dropOff_{k}"], dtype=np.float64)
    out.update({f"signed {name}": v for name, v in derived.items() if "Over" in name})
    return out
