"""The black-box reference our model is held to: gradient boosting on the same towers.

scikit-learn's ``HistGradientBoostingClassifier`` with its default settings (nothing tuned),
trained on the same training towers as our model to predict the goal (the last cube on top)
from the offsets and, for every stage and level, the overhang of the centre of mass of the
cubes above that level over the face below (:mod:`search.balance.derived`). It is a comparison, not
part of the packages: scikit-learn comes with the ``bench`` extra (``pip install -e
'.[bench]'``); without it the drivers leave the reference out and say so.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["available", "features", "fit", "predict"]

NAME = "gradient boosting (offsets + overhang)"


def available() -> bool:
    """Whether scikit-learn is installed."""
    try:
        import sklearn  # noqa: F401
    except ImportError:
        return False
    return True


def features(frame, n_cubes: int) -> np.ndarray:
    """``(n, 3 N + N (N + 1))``: the offsets, then every stage's and level's overhang in x, y."""
    from search.balance.derived import compute, derived_variables
    from stackfix.variables import treatment_names

    offsets = [frame[t].to_numpy(dtype=np.float64) for t in treatment_names(n_cubes)]
    over = [d for d in derived_variables(n_cubes) if d.kind == "over"]
    values = {t: frame[t].to_numpy(dtype=np.float64) for t in treatment_names(n_cubes)}
    derived = compute(values, over)
    return np.stack([*offsets, *(derived[d.name] for d in over)], axis=1)


def fit(frame, n_cubes: int, goal: str, seed: int = 0) -> Any:
    """The classifier trained on towers ``frame`` (rows whose goal is known)."""
    from sklearn.ensemble import HistGradientBoostingClassifier

    known = frame[goal].notna().to_numpy()
    x = features(frame[known], n_cubes)
    y = (frame.loc[known, goal] == 1).to_numpy(dtype=int)
    return HistGradientBoostingClassifier(random_state=seed).fit(x, y)


def predict(model, frame, n_cubes: int) -> np.ndarray:
    """P(goal) of every tower of ``frame``."""
    return model.predict_proba(features(frame, n_cubes))[:, 1]
