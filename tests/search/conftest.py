"""Session fixtures of the search tests: an E1-sized model and a three-cube tower model."""

from __future__ import annotations

import pytest

from search.paper.model import CorrectionModel
from tests.search.models import E1_SIZES, TOWER_SIZES, make_model


@pytest.fixture(scope="session")
def e1_model() -> CorrectionModel:
    return make_model(1, E1_SIZES, seed=11)


@pytest.fixture(scope="session")
def tower_model() -> CorrectionModel:
    # xOff_1 -> onTop_3: the paper's "timely shifted" effect of the first cube on the third.
    return make_model(3, TOWER_SIZES, seed=5, extra_arcs={"onTop_3": ("xOff_1",)})
