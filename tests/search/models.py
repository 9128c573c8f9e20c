"""The tests' correction models: :mod:`search.paper.synthetic`'s, and the midpoint of a state."""

from __future__ import annotations

from search.paper.model import CorrectionModel
from search.paper.synthetic import E1_SIZES, TOWER_SIZES
from search.paper.synthetic import random_model as make_model

__all__ = ["E1_SIZES", "TOWER_SIZES", "make_model", "midpoint_values"]


def midpoint_values(model: CorrectionModel, state) -> dict[str, float]:
    return {
        n: model.space.midpoints[i][k]
        for i, (n, k) in enumerate(zip(model.space.names, state, strict=True))
    }
