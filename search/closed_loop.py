"""The closed loop, scored: predict every test tower, correct the flagged plans, re-simulate them.

``evaluate(source, test, simulate)`` answers the question a user of this project asks: *if the
robot had used this model, how many of these towers would have stood?* It takes a model or a
lookup table, a test data set (the plans and their simulated outcomes without correction) and a
simulator for given plans, and returns an :class:`Evaluation`: failure rates before and after,
failures prevented, false alarms, missed failures, failures the corrections caused, failures by
stage and the confusion matrix of the prediction.

Three ways to use a model, chosen by ``mode``:

* ``"plan"`` (offline, the paper's): the whole plan of a tower is predicted and, if flagged,
  corrected at once before the first cube is dropped;
* ``"online"`` (history-aware): before cube k is dropped, the cubes already placed are fixed at
  their executed values and their outcomes are evidence (``onTop_j = 1`` for j < k); only cube
  k's correction is executed, later cubes are re-planned at their own turn. Towers that have
  fallen are not corrected further;
* ``"per-cube"``: a one-cube model applied to every cube of a taller tower on its own (cube k's
  offsets looked up as if they were cube 1's: no history). Chosen automatically when a one-cube
  model meets taller towers.

Only towers whose plan changed are re-simulated: the others keep their outcome, because a
simulated outcome is a deterministic function of the plan. ``simulate`` is the one contact with
the physics (``mjxstack.resimulate`` in practice; any function of the plans in tests), so this
module is pure: the same inputs give the same :class:`Evaluation`. A non-finite simulation
(``onTop = <NA>``) counts as a failure.
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from search.core.errors import InputError
from search.paper.batch import numeric_columns
from search.paper.table.memory import LookupTable
from stackfix.values import outcomes
from stackfix.variables import KINDS, cube_vars, treatment_names

__all__ = ["MODES", "Confusion", "Evaluation", "StageDecision", "evaluate", "test_plans"]

MODES = ("plan", "online", "per-cube")

#: ``simulate(plans)``: plans is a frame of ``xOff_i, yOff_i, dropOff_i`` (i = 1..N) and
#: ``sample``; the answer holds ``sample`` and ``onTop_1..N`` for exactly those samples.
Simulator = Callable[[pd.DataFrame], pd.DataFrame]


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
        return {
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


def _on_top(frame: pd.DataFrame, n_cubes: int) -> np.ndarray:
    """(n, N) whether each stage stood: an outcome is 0, 1 or missing (a failure), any other
    value is refused (:func:`stackfix.values.outcomes`)."""
    return np.stack(
        [
            outcomes(frame[f"onTop_{i}"], f"onTop_{i}", "the test data set", InputError) == 1
            for i in range(1, n_cubes + 1)
        ],
        axis=1,
    )


def first_failed_stage(on_top: np.ndarray) -> np.ndarray:
    """(n,) first failed stage 1..N per tower, 0 for a tower that stands."""
    ok = on_top.all(axis=1)
    return np.where(ok, 0, np.argmin(on_top, axis=1) + 1)


# ----------------------------------------------------------------------------- policies
class _Tables:
    """The lookup tables a policy needs, per (fixed variables, evidence); built once each."""

    def __init__(self, source, build: Callable[..., LookupTable] | None) -> None:
        self.source, self.build = source, build
        self._cache: dict[tuple, LookupTable] = {}

    @property
    def space(self):
        return self.source.space

    def get(self, fixed: Sequence[str] = (), evidence: Mapping[str, str] | None = None):
        evidence = dict(evidence or {})
        key = (tuple(fixed), tuple(sorted(evidence.items())))
        if key not in self._cache:
            self._cache[key] = self.source.table(fixed=fixed, evidence=evidence, build=self.build)
        return self._cache[key]


def _source_cubes(space) -> int:
    cubes = {int(n.rsplit("_", 1)[1]) for n in space.names}
    return max(cubes)


# ----------------------------------------------------------------------------- the loop
def evaluate(
    source,
    test: pd.DataFrame,
    simulate: Simulator,
    *,
    mode: str | None = None,
    build_table: Callable[..., LookupTable] | None = None,
    progress: Callable[[str], None] | None = None,
) -> Evaluation:
    """Score a model or lookup table on a test data set in the closed loop.

    Parameters
    ----------
    source
        A :class:`search.LookupTable` or a :class:`search.CorrectionModel`.
    test
        The uncorrected test towers: ``xOff_i, yOff_i, dropOff_i, onTop_i`` (i = 1..N) and
        ``sample`` (a data set read with ``mjxstack.read_dataset``).
    simulate
        The simulator for corrected plans (see :data:`Simulator`).
    mode
        ``"plan"`` (default for a model of the towers' height), ``"online"`` or ``"per-cube"``
        (default, and the only mode, for a one-cube model on taller towers).
    build_table
        ``build_table(model, fixed=..., evidence=...)`` for the tables a model source needs;
        default :func:`search.build_table` with the model's stored options.
    progress
        Called with a short description before each step.

    Returns
    -------
    Evaluation
        Its ``towers`` frame holds, per test tower, the flag, whether the plan changed, the
        corrected plan and the outcomes before and after.

    Examples
    --------
    >>> import pandas as pd
    >>> from tests.search.models import E1_SIZES, make_model
    >>> model = make_model(1, E1_SIZES, seed=11)
    >>> test = pd.DataFrame({"xOff_1": [0.0, 0.027], "yOff_1": [0.0, 0.0], "dropOff_1": 0.01})
    >>> test["onTop_1"], test["sample"] = [1, 0], [0, 1]
    >>> from tests.search.synth import stacks_and_physics
    >>> _, physics = stacks_and_physics(10)
    >>> ev = evaluate(model, test, physics)
    >>> ev.baseline_failures, ev.failures, ev.changed
    (1, 1, 1)
    """
    step = progress or (lambda _text: None)
    plans, base, n_cubes = test_plans(test)
    if build_table is None:
        from search.paper.table.build import build_table as default_build

        def build_table(model, **kw):
            return default_build(model, **kw)

    tables = _Tables(source, build_table)
    src_cubes = _source_cubes(source.space)
    names = list(source.space.names)
    if src_cubes == 1 and n_cubes > 1:
        if mode not in (None, "per-cube"):
            msg = f"a one-cube model on towers of {n_cubes} cubes is used per cube, not {mode!r}"
            raise InputError(msg)
        mode = "per-cube"
    elif src_cubes != n_cubes:
        msg = (
            f"the model covers {src_cubes} cube(s) but the test towers have {n_cubes}; "
            "use a model of the same height, or a one-cube model per cube"
        )
        raise InputError(msg)
    else:
        mode = mode or "plan"
        if mode not in ("plan", "online"):
            msg = f"unknown mode {mode!r}; known: {list(MODES)}"
            raise InputError(msg)
        if sorted(names) != sorted(treatment_names(n_cubes)):
            msg = f"the model's treatments {names} are not the towers' offsets"
            raise InputError(msg)
    plan = {t: plans[t].to_numpy(dtype=np.float64) for t in plans.columns if t != "sample"}
    samples = plans["sample"].to_numpy()
    resim = _Resimulator(simulate, samples, n_cubes)
    if mode == "plan":
        step("predicting and correcting every plan")
        ans = tables.get().answers(plan)
        new_plan, flagged = ans.corrected, ans.needs
        unreached = int((ans.needs & ~ans.reached).sum())
        first = ~ans.needs
        stages: tuple[StageDecision, ...] = ()
        step("re-simulating the corrected plans")
        after = resim(new_plan, _changed(plan, new_plan), base)
    elif mode == "per-cube":
        new_plan, flagged, first, unreached, stages = _per_cube(tables.get(), plan, n_cubes)
        step("re-simulating the corrected plans")
        after = resim(new_plan, _changed(plan, new_plan), base)
    else:
        new_plan, after, flagged, first, unreached, stages = _online(
            tables, plan, base, n_cubes, resim, step
        )
    return score(
        mode, test, samples, base, plan, new_plan, after, flagged, first, unreached, stages
    )


def score(
    mode, test, samples, base, plan, new_plan, after, flagged, first, unreached, stages=()
) -> Evaluation:
    """The :class:`Evaluation` of decisions already made and simulated.

    ``base`` and ``after`` are (n, N) outcomes without and with the policy; ``plan`` and
    ``new_plan`` the plans (name -> array); ``flagged`` the towers predicted to fail at any
    decision, ``first`` the first decision's prediction (success = True).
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
    )


def _changed(plan: Mapping[str, np.ndarray], new: Mapping[str, np.ndarray]) -> np.ndarray:
    mask = np.zeros(len(next(iter(plan.values()))), dtype=bool)
    for t in plan:
        mask |= plan[t] != new[t]
    return mask


class _Resimulator:
    """Simulates the towers whose plan changed; the others keep their known outcomes."""

    def __init__(self, simulate: Simulator, samples: np.ndarray, n_cubes: int) -> None:
        self.simulate, self.samples, self.n_cubes = simulate, samples, n_cubes

    def __call__(
        self, new: Mapping[str, np.ndarray], rows: np.ndarray, known: np.ndarray
    ) -> np.ndarray:
        """Outcomes ``known`` with the towers at ``rows`` (bool mask) simulated under ``new``."""
        out = known.copy()
        rows = np.flatnonzero(rows)
        if len(rows) == 0:
            return out
        frame = pd.DataFrame({t: new[t][rows] for t in new})
        frame["sample"] = self.samples[rows]
        sim = self.simulate(frame)
        missing = [f"onTop_{i}" for i in range(1, self.n_cubes + 1) if f"onTop_{i}" not in sim]
        if missing or "sample" not in sim:
            msg = f"the simulator's answer lacks column(s) {missing or ['sample']}"
            raise InputError(msg)
        pos = pd.Series(np.arange(len(sim)), index=sim["sample"].to_numpy())
        if pos.index.has_duplicates or not np.isin(frame["sample"], pos.index).all():
            msg = "the simulator's answer does not hold each re-simulated sample exactly once"
            raise InputError(msg)
        order = pos.loc[frame["sample"].to_numpy()].to_numpy()
        out[rows] = _on_top(sim.iloc[order].reset_index(drop=True), self.n_cubes)
        return out


def _per_cube(table: LookupTable, plan: dict[str, np.ndarray], n_cubes: int):
    """A one-cube table on every cube of the plan, each cube as if it were cube 1."""
    new = {t: v.copy() for t, v in plan.items()}
    flagged = np.zeros(len(plan["xOff_1"]), dtype=bool)
    stages = []
    unreached = 0
    for k in range(1, n_cubes + 1):
        ans = table.answers({f"{kind}_1": plan[f"{kind}_{k}"] for kind in KINDS})
        for kind in KINDS:
            new[f"{kind}_{k}"] = ans.corrected[f"{kind}_1"]
        flagged |= ans.needs
        u = int((ans.needs & ~ans.reached).sum())
        unreached += u
        stages.append(
            StageDecision(k, len(flagged), int(ans.needs.sum()), int(ans.any_changed.sum()), u)
        )
    return new, flagged, ~flagged, unreached, tuple(stages)


def _online(tables: _Tables, plan, base, n_cubes: int, resim: _Resimulator, step):
    """Cube by cube: correct cube k given the cubes placed and their outcomes, re-simulate."""
    cur = {t: v.copy() for t, v in plan.items()}
    on_top = base.copy()
    flagged = np.zeros(len(base), dtype=bool)
    first = None
    unreached = 0
    stages = []
    for k in range(1, n_cubes + 1):
        fixed = [t for j in range(1, k) for t in cube_vars(j)]
        evidence = {f"onTop_{j}": "1" for j in range(1, k)}
        step(f"cube {k}: predicting and correcting with the executed history")
        table = tables.get(fixed, evidence)
        standing = on_top[:, k - 2] if k > 1 else np.ones(len(base), dtype=bool)
        ans = table.answers(cur)
        if first is None:
            first = ~ans.needs
        needs = standing & ans.needs
        flagged |= needs
        prev = {t: cur[t].copy() for t in cube_vars(k)}
        for t in cube_vars(k):
            cur[t] = np.where(standing, ans.corrected[t], cur[t])
        moved = _changed(prev, {t: cur[t] for t in cube_vars(k)})
        u = int((needs & ~ans.reached).sum())
        unreached += u
        stages.append(StageDecision(k, int(standing.sum()), int(needs.sum()), int(moved.sum()), u))
        if moved.any():
            step(f"cube {k}: re-simulating {int(moved.sum())} towers")
            on_top = resim(cur, moved, on_top)
    return cur, on_top, flagged, first, unreached, tuple(stages)


# ----------------------------------------------------------------------------- files
@contextlib.contextmanager
def _terminate_as_exit():
    """While the block runs, a SIGTERM (``kill``, a job manager's stop) ends the process as
    ``SystemExit(143)`` raised in the main thread, so the block's temporary folders and
    worker processes are cleaned up on the way out (by default Python dies at once and leaves
    them). A handler someone else installed is left alone."""
    import signal
    import threading

    if (
        threading.current_thread() is not threading.main_thread()
        or signal.getsignal(signal.SIGTERM) is not signal.SIG_DFL
    ):
        yield
        return

    def stop(signum, frame):
        raise SystemExit(128 + signum)

    signal.signal(signal.SIGTERM, stop)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, signal.SIG_DFL)


def evaluate_files(
    source_path,
    test_path,
    *,
    online: bool = False,
    backend: str | None = None,
    workers: int = 0,
    batch: int | None = None,
    work=None,
    console=None,
    quiet: bool = False,
    cluster: str = "local",
) -> tuple[Evaluation, dict[str, Any]]:
    """:func:`evaluate` on files: a model or table file and a test data set on disk.

    The corrections are simulated by :class:`search.DataSetSimulator`: ``mjxstack.resimulate``
    under the physics of the test data set's manifest (so that corrected and uncorrected towers
    obey the same physics) and, unless ``backend`` says otherwise, its backend. Each
    re-simulated set of plans is kept in ``work`` (resumable, named by the plans' content) or
    in a temporary folder, which is removed when the evaluation ends, is interrupted or is
    stopped by SIGTERM.

    Parameters
    ----------
    source_path
        A model or a table file.
    test_path
        The test towers: a ``mjxstack.rollout`` directory, or a CSV or Parquet file.
    online
        Correct cube by cube (needs a model).
    backend, workers, batch, cluster
        The simulator of the corrections (``mjxstack.rollout``'s options).
    work
        The folder that keeps the re-simulations.
    console, quiet
        Progress goes to ``console`` (rich; stderr by default) unless ``quiet``.

    Returns
    -------
    (Evaluation, dict)
        The evaluation, and a JSON record of it with its provenance (source fingerprint, test
        data identity, simulator settings, package versions).

    Examples
    --------
    >>> import tempfile
    >>> import numpy as np
    >>> from tests.search.synth import stack_frame
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     stack_frame(20, 1, np.random.default_rng(2)).to_csv(tmp + "/test.csv", index=False)
    ...     ev, record = evaluate_files(
    ...         "benchmarks/results/models/e1_paper.json", tmp + "/test.csv",
    ...         backend="native", work=tmp, quiet=True)
    >>> ev.n, record["source"]["kind"], record["simulator"]["backend"]
    (20, 'model', 'native')
    """
    import tempfile
    from pathlib import Path

    import mjxstack
    from search.core.sources import load_source
    from search.simulator import DataSetSimulator

    src = load_source(source_path)
    test_path = Path(test_path)
    frame = mjxstack.read_dataset(test_path)
    with _terminate_as_exit(), tempfile.TemporaryDirectory(prefix="stackfix-evaluate-") as tmp:
        folder = Path(work) if work is not None else Path(tmp)
        settings = {"backend": backend, "batch": batch, "workers": workers, "cluster": cluster}
        simulate = DataSetSimulator(test_path, folder, **settings, console=console, quiet=quiet)
        say = (
            (lambda text: console.print(text, highlight=False, markup=False))
            if console is not None and not quiet
            else None
        )
        ev = evaluate(src, frame, simulate, mode="online" if online else None, progress=say)
    identity = simulate.identity
    record = {
        "source": {"path": str(source_path), "kind": src.kind, "fingerprint": src.fingerprint},
        "test_data": {
            "path": str(test_path),
            "rows": len(frame),
            "identity_sha256": mjxstack.identity_sha256(identity) if identity else None,
        },
        "simulator": simulate.record(),
        "evaluation": ev.to_json(),
        "versions": mjxstack.package_versions(),
    }
    return ev, record
