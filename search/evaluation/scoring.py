"""The score of a closed loop: the test towers checked and split (:func:`test_plans`), and the
decisions already made and simulated counted (:func:`score`) into an :class:`Evaluation`:
failure rates before and after, failures prevented, false alarms, missed failures, failures the
corrections caused, failures by stage and the :class:`Confusion` of the prediction. A
non-finite simulation (``onTop = <NA>``) counts as a failure.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from search.core.errors import InputError
from search.core.frames import numeric_columns
from search.core.towers import check_towers
from stackfix.values import outcomes
from stackfix.variables import treatment_names

__all__ = ["Confusion", "Evaluation", "StageDecision", "first_failed_stage", "score", "test_plans"]


def _rate(x: float, n: float) -> float:
    return float(x) / n if n else float("nan")


@dataclass(frozen=True)
class Confusion:
    """Counts of the success prediction against the uncorrected outcome (2 x 2)."""

    success_predicted_success: int
    success_predicted_failure: int
    failure_predicted_success: int
    failure_predicted_failure: int

    @classmethod
    def of(cls, actual_ok: np.ndarray, predicted_ok: np.ndarray) -> Confusion:
        a, p = np.asarray(actual_ok, bool), np.asarray(predicted_ok, bool)
        return cls(
            int((a & p).sum()), int((a & ~p).sum()), int((~a & p).sum()), int((~a & ~p).sum())
        )

    @property
    def n(self) -> int:
        return (
            self.success_predicted_success
            + self.success_predicted_failure
            + self.failure_predicted_success
            + self.failure_predicted_failure
        )

    @property
    def false_alarm_rate(self) -> float:
        """Share of the towers that stood without correction that were predicted to fail."""
        return _rate(
            self.success_predicted_failure,
            self.success_predicted_success + self.success_predicted_failure,
        )

    @property
    def missed_failure_rate(self) -> float:
        """Share of the towers that failed without correction that were predicted to stand."""
        return _rate(
            self.failure_predicted_success,
            self.failure_predicted_success + self.failure_predicted_failure,
        )

    def fractions(self) -> dict[str, dict[str, float]]:
        n = self.n
        return {
            "actually_success": {
                "predicted_success": _rate(self.success_predicted_success, n),
                "predicted_failure": _rate(self.success_predicted_failure, n),
            },
            "actually_failure": {
                "predicted_success": _rate(self.failure_predicted_success, n),
                "predicted_failure": _rate(self.failure_predicted_failure, n),
            },
        }

    def to_json(self) -> dict[str, Any]:
        return {
            "counts": asdict(self),
            "fractions": self.fractions(),
            "false_alarm_rate": _nan_none(self.false_alarm_rate),
            "missed_failure_rate": _nan_none(self.missed_failure_rate),
        }


@dataclass(frozen=True)
class StageDecision:
    """What the policy did before cube ``cube`` was dropped (online and per-cube modes)."""

    cube: int
    standing: int  # towers still standing when the decision was made
    flagged: int  # of those, predicted to fail
    changed: int  # of those, whose cube was moved (and re-simulated)
    unreached: int  # of the flagged, no reachable state met the correction target


@dataclass(frozen=True)
class Evaluation:
    """The closed-loop score of one policy on one test set.

    ``failures_by_stage[i]`` counts the towers whose first failed stage is ``i + 1``. A tower
    is *flagged* when the policy predicted it to fail (at any decision, in the online modes)
    and *changed* when its plan was corrected; only changed towers were re-simulated.
    """

    mode: str
    n: int
    n_cubes: int
    baseline_failures_by_stage: tuple[int, ...]
    failures_by_stage: tuple[int, ...]
    flagged: int
    changed: int
    unreached: int
    false_alarms: int  # stood without correction, flagged
    new_failures: int  # stood without correction, fell after it
    failures_after_correction: int  # changed towers that fell anyway
    missed_failures: int  # fell without correction and were not flagged
    outcome_unknown: int  # non-finite simulations (counted as failures)
    confusion: Confusion  # the first decision (the whole plan, before cube 1) vs the baseline
    stages: tuple[StageDecision, ...] = ()
    towers: pd.DataFrame | None = field(default=None, repr=False, compare=False)
    untouched_failures: int = 0  # towers left as planned that fell
    conditions: dict[str, Any] = field(default_factory=dict)  # noise of the policy and the hand
    notes: tuple[str, ...] = ()  # what the towers are outside of in where the source was checked

    @property
    def baseline_failures(self) -> int:
        return int(sum(self.baseline_failures_by_stage))

    @property
    def failures(self) -> int:
        return int(sum(self.failures_by_stage))

    @property
    def baseline_failure_rate(self) -> float:
        return _rate(self.baseline_failures, self.n)

    @property
    def failure_rate(self) -> float:
        return _rate(self.failures, self.n)

    @property
    def prevented(self) -> float:
        """Share of the uncorrected failures that the policy removed (net of new failures)."""
        return _rate(self.baseline_failures - self.failures, self.baseline_failures)

    @property
    def false_alarm_rate(self) -> float:
        """Share of the towers that stood without correction that the policy flagged."""
        return _rate(self.false_alarms, self.n - self.baseline_failures)

    @property
    def missed_failure_rate(self) -> float:
        return _rate(self.missed_failures, self.baseline_failures)

    def to_json(self) -> dict[str, Any]:
        share = [_rate(c, self.failures) for c in self.failures_by_stage]
        base_share = [_rate(c, self.baseline_failures) for c in self.baseline_failures_by_stage]
        return (
            {
                "mode": self.mode,
                "n": self.n,
                "n_cubes": self.n_cubes,
                "baseline": {
                    "failures": self.baseline_failures,
                    "failure_rate": _nan_none(self.baseline_failure_rate),
                    "failures_by_stage": list(self.baseline_failures_by_stage),
                    "share_by_stage": [_nan_none(s) for s in base_share],
                },
                "failures": self.failures,
                "failure_rate": _nan_none(self.failure_rate),
                "failures_by_stage": list(self.failures_by_stage),
                "share_by_stage": [_nan_none(s) for s in share],
                "prevented": _nan_none(self.prevented),
                "flagged": self.flagged,
                "changed": self.changed,
                "unreached": self.unreached,
                "false_alarms": self.false_alarms,
                "false_alarm_rate": _nan_none(self.false_alarm_rate),
                "missed_failures": self.missed_failures,
                "missed_failure_rate": _nan_none(self.missed_failure_rate),
                "new_failures": self.new_failures,
                "failures_after_correction": self.failures_after_correction,
                "outcome_unknown": self.outcome_unknown,
                "confusion": self.confusion.to_json(),
                "stages": [asdict(s) for s in self.stages],
            }
            | (
                {
                    "conditions": self.conditions,
                    "failures_by_cause": {
                        "untouched": self.untouched_failures,
                        "corrected": self.failures_after_correction,
                    },
                }
                if self.conditions
                else {}
            )
            | ({"notes": list(self.notes)} if self.notes else {})
        )


def _nan_none(x: float) -> float | None:
    return None if isinstance(x, float) and math.isnan(x) else x


# ----------------------------------------------------------------------------- test data
def _n_cubes_of(frame: pd.DataFrame) -> int:
    n = 0
    while f"onTop_{n + 1}" in frame.columns:
        n += 1
    return n


def test_plans(frame: pd.DataFrame) -> tuple[pd.DataFrame, np.ndarray, int]:
    """Check a test data set and split it: plans (treatments + ``sample``), outcomes, cubes.

    Returns ``(plans, on_top, n_cubes)`` with ``on_top`` an (n, N) bool array (``<NA>`` is
    False) and rows in the data set's ``sample`` order.
    """
    n_cubes = _n_cubes_of(frame)
    if n_cubes == 0:
        msg = "the test data set has no onTop_1 column: it holds no simulated outcomes"
        raise InputError(msg)
    need = list(treatment_names(n_cubes))
    numeric_columns(frame, need, "the test data set")
    _on_top(frame, n_cubes)  # outcomes checked in the rows as given, before sorting
    check_towers(frame, n_cubes, "the test data set", InputError)
    frame = frame.copy()
    if "sample" not in frame.columns:
        frame["sample"] = np.arange(len(frame), dtype=np.int64)
    frame = frame.sort_values("sample", kind="stable").reset_index(drop=True)
    if frame["sample"].duplicated().any():
        dup = int(frame.loc[frame["sample"].duplicated(), "sample"].iloc[0])
        msg = f"the test data set holds sample {dup} twice; samples must be unique"
        raise InputError(msg)
    plans = frame[[*need, "sample"]].copy()
    for t, v in numeric_columns(frame, need, "the test data set").items():
        plans[t] = v
    return plans, _on_top(frame, n_cubes), n_cubes


def _on_top(frame: pd.DataFrame, n_cubes: int, what: str = "the test data set") -> np.ndarray:
    """(n, N) whether each stage stood: an outcome is 0, 1 or missing (a failure), any other
    value is refused (:func:`stackfix.values.outcomes`), naming ``what`` answered it."""
    return np.stack(
        [
            outcomes(frame[f"onTop_{i}"], f"onTop_{i}", what, InputError) == 1
            for i in range(1, n_cubes + 1)
        ],
        axis=1,
    )


def first_failed_stage(on_top: np.ndarray) -> np.ndarray:
    """(n,) first failed stage 1..N per tower, 0 for a tower that stands."""
    ok = on_top.all(axis=1)
    return np.where(ok, 0, np.argmin(on_top, axis=1) + 1)


def score(
    mode,
    test,
    samples,
    base,
    plan,
    new_plan,
    after,
    flagged,
    first,
    unreached,
    stages=(),
    conditions=None,
) -> Evaluation:
    """The :class:`Evaluation` of decisions already made and simulated.

    ``base`` and ``after`` are (n, N) outcomes without and with the policy; ``plan`` and
    ``new_plan`` the plans (name -> array); ``flagged`` the towers predicted to fail at any
    decision, ``first`` the first decision's prediction (success = True); ``conditions`` the
    noise the policy assumed and the hand executed with (recorded, and the failures counted by
    cause, when given).
    """
    n, n_cubes = len(samples), base.shape[1]
    changed = _changed(plan, new_plan)
    base_ok, ok = base.all(axis=1), after.all(axis=1)
    towers = pd.DataFrame(
        {
            "sample": samples,
            "flagged": flagged,
            "changed": changed,
            "baseline_ok": base_ok,
            "ok": ok,
        }
    )
    for i in range(n_cubes):
        towers[f"baseline_onTop_{i + 1}"] = base[:, i]
        towers[f"onTop_{i + 1}"] = after[:, i]
    for t in plan:
        towers[t] = new_plan[t]
    unknown = int(test[[f"onTop_{i}" for i in range(1, n_cubes + 1)]].isna().any(axis=1).sum())
    stage0, stage1 = first_failed_stage(base), first_failed_stage(after)
    return Evaluation(
        mode=mode,
        n=n,
        n_cubes=n_cubes,
        baseline_failures_by_stage=tuple(int((stage0 == i).sum()) for i in range(1, n_cubes + 1)),
        failures_by_stage=tuple(int((stage1 == i).sum()) for i in range(1, n_cubes + 1)),
        flagged=int(flagged.sum()),
        changed=int(changed.sum()),
        unreached=unreached,
        false_alarms=int((flagged & base_ok).sum()),
        new_failures=int((changed & base_ok & ~ok).sum()),
        failures_after_correction=int((changed & ~ok).sum()),
        missed_failures=int((~base_ok & ~flagged).sum()),
        outcome_unknown=unknown,
        confusion=Confusion.of(base_ok, first),
        stages=stages,
        towers=towers,
        untouched_failures=int((~changed & ~ok).sum()),
        conditions=dict(conditions or {}),
    )


def _changed(plan: Mapping[str, np.ndarray], new: Mapping[str, np.ndarray]) -> np.ndarray:
    mask = np.zeros(len(next(iter(plan.values()))), dtype=bool)
    for t in plan:
        mask |= plan[t] != new[t]
    return mask
