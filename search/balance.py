"""A causal model of a tower whose variables follow its physics: the balance model.

The network, for a tower of N cubes:

* the treatments ``xOff_i, yOff_i, dropOff_i`` (what the robot sets, metres);
* derived nodes, deterministic children of the offsets (:mod:`search.derived`): for each stage
  k and level l <= k, the overhang of the centre of mass of cubes l..k over cube l-1
  (``xOver_k_l``, ``yOver_k_l``) and where cube k lands over cube l-1 in the direction of that
  overhang (``xLand_k_l``, ``yLand_k_l``, for l < k);
* latent balance causes ``xBal_k_l`` / ``yBal_k_l``: level l balances along that axis after
  cube k is dropped. Each is a child of its level's derived nodes (``|xOver_k_l|``,
  ``xLand_k_l``) and of ``dropOff_k``, with a logistic CPD (:func:`bn.fit_logistic_and`);
* the outcomes: ``onTop_k = onTop_(k-1) AND every balance cause of stage k``.

Which derived nodes and drops are parents of each stage's balance is learned by PC-stable
(stage-aware x2 tests on their quantile intervals, :class:`search.paper.learning.StageAwareTest`)
with the background knowledge of the physics as a blacklist: a stage's outcome can depend only
on the tower as it stands at that stage (its own derived nodes and the drop of its cube),
derived nodes do not cause each other (they are functions of the same offsets), and a tower
that fell stays fallen (the ``onTop`` chain is whitelisted).

A query gives every treatment exactly: the derived nodes are computed from the continuous
action, never from intervals, so the model follows the edge of balance as sharply as the
weights allow, and ``P(onTop_N = 1 | action)`` is a product of sigmoids (no table). Evidence
``onTop_j = 1`` (cubes already placed stood) removes stages 1..j from the product. A flagged
plan is corrected by the least move that brings it to ``p > target``
(:meth:`BalanceModel.answers`): its free offsets projected so that every level's overhang
is within a bound, the largest bound that reaches the target found by bisection, its free
drops kept or lowered; the cheapest such plan (Euclidean distance in metres) is the answer
(:mod:`search.balance_kernels`).
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np

from search.core.actions import Treatments, check_action, check_actions
from search.core.errors import InputError, ModelError
from search.core.goal import Goal
from search.core.options import SearchOptions
from search.derived import AXES, Derived, compute, derived_variables, ordinal
from stackfix.variables import SUPPORT, cube_of, kind_of, outcome_names, treatment_names

__all__ = [
    "FORMAT",
    "ActionSpace",
    "BalanceConfig",
    "BalancePolicy",
    "BalanceAnswer",
    "BalanceAnswers",
    "BalanceModel",
    "BalanceReport",
    "learn_balance",
    "load_balance",
]

FORMAT = "stackfix.balance-model"
VERSION = 1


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


@dataclass(frozen=True)
class BalanceReport:
    """What :func:`learn_balance` did: rows used and dropped, parents found, tests run."""

    n_rows: int
    n_dropped: int
    parents: dict[str, tuple[str, ...]]
    ntests: int
    dropped: dict[str, int] = field(default_factory=dict)


@dataclass(frozen=True)
class BalanceAnswers:
    """Answers for many actions at once (as :class:`search.TableAnswers`): ``p``, ``needs``
    (flagged), ``reached`` (the correction meets the target), ``changed`` (rows x treatments),
    ``corrected`` (name -> values), ``p_solution`` and ``support`` (-1: not recorded)."""

    p: np.ndarray
    needs: np.ndarray
    reached: np.ndarray
    changed: np.ndarray
    corrected: dict[str, np.ndarray]
    names: tuple[str, ...]
    p_solution: np.ndarray
    support: np.ndarray

    @property
    def any_changed(self) -> np.ndarray:
        return self.changed.any(axis=1)


@dataclass(frozen=True)
class BalanceAnswer:
    """One action, its prediction and (if flagged) its correction.

    The explanation and the weakest cause are worded when first read: a robot that needs only
    ``corrected`` does not pay for the sentences.
    """

    goal: str
    epsilon: float
    target: float
    input: dict[str, float]
    p_current: float
    p_solution: float
    reached: bool
    corrected: dict[str, float]
    changed: tuple[str, ...]
    fixed: tuple[str, ...] = ()
    evidence: dict[str, str] = field(default_factory=dict)
    model: Any = field(default=None, repr=False, compare=False)

    @cached_property
    def weakest(self) -> dict[str, Any]:
        """The balance cause most likely to fail (see :meth:`BalanceModel.weakest_cause`)."""
        return self.model.weakest_cause(self.input, self.model.check_evidence(self.evidence))

    @cached_property
    def explanation(self) -> list[str]:
        """Why the plan fails (its weakest level) and what the correction moves, in words."""
        lines = self.model._explain(
            self.input,
            self.corrected,
            self.changed,
            self.weakest if self.needs_correction else {},
            self.p_current,
            self.p_solution,
            self.needs_correction,
            self.epsilon,
        )
        if self.needs_correction and not self.reached:
            lines.append(
                f"No move within the ranges reaches P({self.model.goal.variable}) > "
                f"{self.target:g}; this is the likeliest plan found."
            )
        return lines

    @property
    def needs_correction(self) -> bool:
        return not self.p_current > self.epsilon

    @property
    def moved_m(self) -> float:
        """How far the correction moves the action (Euclidean, metres)."""
        return math.sqrt(sum((self.corrected[n] - self.input[n]) ** 2 for n in self.input))

    def table_rows(self) -> tuple[list[str], list[list[str]]]:
        """Headers and rows of what ``stackfix correct`` prints."""
        rows = [
            [
                f"{n}{'*' if n in self.changed else ''}",
                f"{self.input[n]:g}",
                f"{1000 * (self.corrected[n] - self.input[n]):+.2f}",
                f"{self.corrected[n]:.6g}",
            ]
            for n in self.input
        ]
        return ["variable", "input", "move (mm)", "corrected"], rows

    def summary(self) -> str:
        short = "" if self.reached or not self.needs_correction else ", target not reached"
        return (
            f"current p = {self.p_current:.3f}; expected p = {self.p_solution:.3f} "
            f"(epsilon {self.epsilon:g}, target {self.target:g}, moved "
            f"{1000 * self.moved_m:.1f} mm{short})"
        )

    def to_json(self) -> dict[str, Any]:
        return {
            "goal": self.goal,
            "epsilon": self.epsilon,
            "target": self.target,
            "input": self.input,
            "p_current": self.p_current,
            "needs_correction": self.needs_correction,
            "p_solution": self.p_solution,
            "reached": self.reached,
            "corrected": self.corrected,
            "changed": list(self.changed),
            "moved_m": self.moved_m,
            "weakest": self.weakest,
            "explanation": " ".join(self.explanation),
            "fixed": list(self.fixed),
            "evidence": self.evidence,
        }


class ActionSpace(Treatments):
    """The actions a balance model answers about: every treatment, a continuous value in its
    range. What a table model calls a *state* (interval indices) is here the action itself.

    Examples
    --------
    >>> space = ActionSpace(("xOff_1", "yOff_1", "dropOff_1"), {"xOff_1": (-0.03, 0.03),
    ...     "yOff_1": (-0.03, 0.03), "dropOff_1": (0.005, 0.1)})
    >>> space.state_of(space.parse_values({"xOff_1": "0.01", "yOff_1": 0, "dropOff_1": 0.02}))
    (0.01, 0.0, 0.02)
    """

    def __init__(self, names: Sequence[str], ranges: Mapping[str, tuple[float, float]]) -> None:
        self.names = tuple(names)
        self.ranges = tuple(tuple(ranges[n]) for n in self.names)
        self._pos = {n: i for i, n in enumerate(self.names)}

    def parse_values(self, values: Mapping[str, object], clip: bool = False) -> dict[str, float]:
        """One action: every treatment, nothing else, finite numbers in range (or clipped)."""
        return check_action(values, self.names, self.ranges, clip)

    def state_of(self, values: Mapping[str, float]) -> tuple[float, ...]:
        return tuple(float(values[n]) for n in self.names)

    def states_of(self, values: Mapping[str, Any]) -> dict[str, np.ndarray]:
        return {n: np.asarray(values[n], dtype=np.float64) for n in self.names}

    def interval_labels(self, state) -> dict[str, str]:
        return {n: f"{1000 * v:.2f} mm" for n, v in zip(self.names, state, strict=True)}


@dataclass(frozen=True)
class BalancePolicy:
    """A balance model bound to fixed variables, evidence and options: what a lookup table is
    to a table model (:meth:`BalanceModel.table`), answering many actions at once."""

    model: BalanceModel
    options: SearchOptions
    fixed: tuple[str, ...] = ()
    evidence: dict[str, str] = field(default_factory=dict)

    kind = "balance"

    @property
    def space(self) -> ActionSpace:
        return self.model.space

    @property
    def epsilon(self) -> float:
        return self.options.epsilon

    def with_options(self, *, epsilon: float | None = None) -> BalancePolicy:
        return BalancePolicy(
            self.model, self.options.replace(epsilon=epsilon), self.fixed, self.evidence
        )

    def answers(self, values, clip: bool = False, *, fixed=None, evidence=None) -> BalanceAnswers:
        if (fixed and tuple(fixed) != self.fixed) or (evidence and dict(evidence) != self.evidence):
            msg = "this policy answers for its own fixed variables and evidence only"
            raise InputError(msg)
        return self.model.answers(
            values,
            clip,
            fixed=self.fixed,
            evidence=self.evidence,
            epsilon=self.options.epsilon,
            target=self.options.target,
        )


class BalanceModel:
    """The balance model of towers of ``n_cubes`` (see the module docstring).

    Parameters
    ----------
    n_cubes
        Cubes per tower.
    stages
        One tuple of :class:`bn.LogisticCause` per stage (``stages[k - 1]``: the balance causes
        of stage k; a cause without parents is the stage's constant success rate).
    goal
        The outcome to make succeed (``onTop_N = 1`` by default).
    ranges
        ``{treatment: (lo, hi)}``, the values a query accepts (m).
    options
        The flag threshold and correction target (:class:`search.SearchOptions`;
        ``min_support`` and ``tie_break`` are those of the table models and must stay at
        their defaults here).
    structure, meta
        What structure learning found and what the model was learned from (recorded).
    """

    kind = "balance"

    def __init__(
        self,
        n_cubes: int,
        stages: Sequence[Sequence[Any]],
        goal: Goal | None = None,
        ranges: Mapping[str, tuple[float, float]] | None = None,
        options: SearchOptions | None = None,
        structure: Mapping[str, Any] | None = None,
        meta: Mapping[str, Any] | None = None,
    ) -> None:
        if n_cubes < 1 or len(stages) != n_cubes:
            msg = f"a balance model of {n_cubes} cube(s) needs one set of causes per stage"
            raise ModelError(msg)
        self.n_cubes = int(n_cubes)
        self.stages = tuple(tuple(s) for s in stages)
        self.treatments = treatment_names(self.n_cubes)
        self.outcomes = outcome_names(self.n_cubes)
        self.goal = goal or Goal(self.outcomes[-1], ("1",))
        if self.goal.variable not in self.outcomes or self.goal.levels != ("1",):
            msg = f"a balance model's goal is onTop_k = 1 for some k, got {self.goal}"
            raise ModelError(msg)
        self.goal_stage = cube_of(self.goal.variable)
        self.ranges = {
            t: tuple(map(float, (ranges or {}).get(t, SUPPORT[kind_of(t)])))
            for t in self.treatments
        }
        for t, (lo, hi) in self.ranges.items():
            if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
                msg = f"{t}: range [{lo}, {hi}] is not a finite, increasing pair"
                raise ModelError(msg)
        self.options = options or SearchOptions()
        if self.options.min_support or self.options.tie_break.value != "first":
            msg = (
                "min_support and tie_break belong to the table models; a balance model "
                "corrects by the least move, with no CPT cells to count"
            )
            raise ModelError(msg)
        self.structure = dict(structure or {})
        self.meta = dict(meta or {})
        known = {f for k in range(1, self.n_cubes + 1) for f in stage_features(self.n_cubes, k)}
        for k, causes in enumerate(self.stages, start=1):
            allowed = set(stage_features(self.n_cubes, k))
            for c in causes:
                bad = [p for p in c.parents if p not in allowed]
                if bad:
                    where = "" if bad[0] in known else " (not a feature of this tower)"
                    msg = f"cause {c.name} of stage {k} has parent(s) {bad}{where}"
                    raise ModelError(msg)

    # ------------------------------------------------------------------ identity
    def to_json(self) -> dict[str, Any]:
        body = self._content()
        return {
            "format": FORMAT,
            "version": VERSION,
            **body,
            "options": self.options.to_json(),
            "structure": self.structure,
            "meta": self.meta,
            "fingerprint": self.fingerprint,
        }

    def _content(self) -> dict[str, Any]:
        return {
            "n_cubes": self.n_cubes,
            "goal": self.goal.to_json(),
            "ranges": {t: list(r) for t, r in self.ranges.items()},
            "stages": [[c.to_json() for c in causes] for causes in self.stages],
        }

    @property
    def fingerprint(self) -> str:
        """SHA-256 of what the answers depend on: causes, weights, goal, ranges."""
        text = json.dumps(self._content(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()

    def with_options(self, **changes) -> BalanceModel:
        return BalanceModel(
            self.n_cubes,
            self.stages,
            self.goal,
            self.ranges,
            self.options.replace(**changes),
            self.structure,
            self.meta,
        )

    def save(self, path) -> None:
        """Write the model as JSON, atomically."""
        from stackfix.files import atomic_write_text

        atomic_write_text(path, json.dumps(self.to_json(), indent=1) + "\n")

    # ------------------------------------------------------- the query interface
    @cached_property
    def space(self) -> ActionSpace:
        """The actions this model answers about (:class:`ActionSpace`)."""
        return ActionSpace(self.treatments, self.ranges)

    def p_of(self, states, evidence: Mapping[str, str] | None = None) -> np.ndarray:
        """P(goal) of many actions: ``states`` as :meth:`ActionSpace.states_of` gives them (a
        mapping of arrays), or one action's tuple."""
        if not isinstance(states, Mapping):
            states = dict(zip(self.treatments, np.asarray(states, dtype=np.float64).T, strict=True))
        return self.p_values(self.check_values(states), self.check_evidence(evidence))

    def table(self, *, fixed=None, evidence=None, build=None, **options) -> BalancePolicy:
        """The policy that answers for these fixed variables, evidence and options (a balance
        model needs no table: ``build`` is not used)."""
        opts = self.options.replace(**options)
        if opts.min_support or opts.tie_break.value != "first":
            msg = (
                "a balance model corrects by the least move: --min-support and --tie-break "
                "belong to the table models"
            )
            raise InputError(msg)
        self.check_evidence(evidence)
        return BalancePolicy(self, opts, self.check_fixed(fixed), dict(evidence or {}))

    def check(self, query) -> None:
        """Refuse what a balance model does not do: logic sampling, least supports,
        tie-breaks; and malformed fixed variables or evidence."""
        if query.method != "exact":
            msg = "a balance model computes exact answers; --method logic is for table models"
            raise InputError(msg)
        self.table(fixed=query.fixed, evidence=query.evidence, **query.overrides())

    def predict(self, state, query) -> dict:
        """P(goal) of one action (``state`` is the action, :meth:`ActionSpace.state_of`)."""
        values = dict(zip(self.treatments, state, strict=True))
        return {"p": self.p(values, query.evidence), "evidence": dict(query.evidence or {})}

    def correct(self, values, query) -> BalanceAnswer:
        """Predict and prevent one action with the query's options."""
        self.check(query)
        opts = query.options(self.options)
        return self.correct_one(
            values,
            fixed=query.fixed,
            evidence=query.evidence,
            epsilon=opts.epsilon,
            target=opts.target,
            clip=query.clip,
        )

    def with_table(self, table):
        msg = "a balance model answers directly; it has no lookup table to answer from"
        raise InputError(msg)

    # ------------------------------------------------------------------ values
    def check_values(self, values: Mapping[str, Any], clip: bool = False) -> dict[str, np.ndarray]:
        """Every treatment as a float64 array inside its range (or clipped to it); an unknown
        or missing name, a non-number or a value outside the range is an InputError."""
        ranges = [self.ranges[n] for n in self.treatments]
        return check_actions(values, self.treatments, ranges, clip)

    def check_evidence(self, evidence: Mapping[str, str] | None) -> int:
        """The last stage known to have stood (0: none); evidence is ``onTop_j = "1"`` for
        cubes already placed. A fallen tower (``onTop_j = 0`` before the goal) cannot be
        corrected and is refused, as evidence beyond the goal."""
        last = 0
        zeros = []
        for name, value in (evidence or {}).items():
            if name in self.ranges:
                msg = f"{name} is a treatment variable; fix it with --fixed, not as evidence"
                raise InputError(msg)
            if name not in self.outcomes:
                msg = f"unknown evidence variable {name!r}; outcomes: {list(self.outcomes)}"
                raise InputError(msg)
            if name == self.goal.variable:
                msg = f"the goal {name} cannot be evidence"
                raise InputError(msg)
            if str(value) not in ("0", "1"):
                msg = f"{name}={value!r} is not a level of {name}; levels: ['0', '1']"
                raise InputError(msg)
            k = cube_of(name)
            if k > self.goal_stage:
                msg = f"evidence {name} comes after the goal {self.goal.variable}"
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
                f"evidence onTop_{first}=0 rules out the goal {self.goal}: a tower that fell "
                "stays fallen, and no correction can change that"
            )
            raise InputError(msg)
        return last

    def check_fixed(self, fixed: Sequence[str] | None) -> tuple[str, ...]:
        out = tuple(fixed or ())
        unknown = [n for n in out if n not in self.ranges]
        if unknown:
            msg = (
                f"unknown fixed variable(s) {unknown}; treatment variables: {list(self.treatments)}"
            )
            raise InputError(msg)
        return out

    # ------------------------------------------------------------------ inference
    def _scope(self, last: int) -> range:
        return range(last + 1, self.goal_stage + 1)

    def cause_probabilities(self, vals: Mapping[str, np.ndarray], stages) -> dict[str, np.ndarray]:
        """P(cause = 1 | action) of every balance cause of the given stages."""
        from scipy.special import expit

        feats = features(vals, self.n_cubes, stages)
        return {c.name: expit(c.logit(feats)) for k in stages for c in self.stages[k - 1]}

    def stage_probabilities(self, vals: Mapping[str, np.ndarray], stages) -> np.ndarray:
        """``(n, len(stages))``: P(stage k stands | stage k-1 stood, action)."""
        from bn.logistic import and_probability

        feats = features(vals, self.n_cubes, stages)
        return np.stack([and_probability(self.stages[k - 1], feats) for k in stages], -1)

    @cached_property
    def _program(self) -> dict[str, np.ndarray]:
        """The model as the arrays of :mod:`search.balance_kernels`."""
        from search.balance_kernels import ABSOLUTE, IDENTITY, SIGNED

        index = {t: j for j, t in enumerate(self.treatments)}
        names = [f for k in range(1, self.n_cubes + 1) for f in stage_features(self.n_cubes, k)]
        pos = {f: i for i, f in enumerate(names)}
        fmap = np.zeros((len(names), len(self.treatments)))
        ftype = np.zeros(len(names), np.int64)
        fref = np.zeros(len(names), np.int64)
        for d in derived_variables(self.n_cubes):
            f = pos[_abs_name(d) if d.kind == "over" else d.name]
            for w, t in zip(d.weights, d.offsets, strict=True):
                fmap[f, index[t]] = w
            ftype[f] = ABSOLUTE if d.kind == "over" else SIGNED
            fref[f] = pos[_abs_name(d.overhang)]
        for k in range(1, self.n_cubes + 1):
            f = pos[f"dropOff_{k}"]
            fmap[f, index[f"dropOff_{k}"]] = 1.0
            ftype[f] = IDENTITY
        causes = [(k, c) for k, cs in enumerate(self.stages, start=1) for c in cs]
        width = max([len(c.parents) for _, c in causes] + [1])
        cstage = np.array([k for k, _ in causes], np.int64)
        cfeat = np.full((len(causes), width), -1, np.int64)
        cw = np.zeros((len(causes), width + 1))
        for i, (_, c) in enumerate(causes):
            cfeat[i, : len(c.parents)] = [pos[p] for p in c.parents]
            cw[i, : len(c.weights)] = c.weights
        lo = np.array([self.ranges[t][0] for t in self.treatments])
        hi = np.array([self.ranges[t][1] for t in self.treatments])
        return {
            "fmap": fmap, "ftype": ftype, "fref": fref, "cstage": cstage, "cfeat": cfeat,
            "cw": cw, "lo": lo, "hi": hi,
        }  # fmt: skip

    def _matrix(self, vals: Mapping[str, np.ndarray]) -> np.ndarray:
        return np.ascontiguousarray(np.stack([vals[t] for t in self.treatments], -1), np.float64)

    def p_values(self, vals: Mapping[str, np.ndarray], last: int = 0) -> np.ndarray:
        """P(goal | action, stages 1..last stood) for checked values (arrays)."""
        from search.balance_kernels import p_rows

        pr = self._program
        v = self._matrix(vals)
        shape = v.shape[:-1]
        out = p_rows(
            v.reshape(-1, v.shape[-1]),
            pr["fmap"],
            pr["ftype"],
            pr["fref"],
            pr["cstage"],
            pr["cfeat"],
            pr["cw"],
            last + 1,
            self.goal_stage,
        )
        return out.reshape(shape)

    def p(self, values: Mapping[str, object], evidence=None, clip: bool = False) -> float:
        """P(goal | one continuous action (metres), evidence).

        Examples
        --------
        >>> from bn.logistic import LogisticCause
        >>> c = LogisticCause("xBal_1_1", ("|xOver_1_1|",), (60.0, -2500.0))  # tips at 24 mm
        >>> model = BalanceModel(1, [(c,)])
        >>> round(model.p({"xOff_1": 0.02, "yOff_1": 0.0, "dropOff_1": 0.01}), 3)
        1.0
        >>> round(model.p({"xOff_1": -0.026, "yOff_1": 0.0, "dropOff_1": 0.01}), 3)
        0.007
        """
        from search.balance_kernels import p_one

        given = self.space.parse_values(values, clip)
        last = self.check_evidence(evidence) if evidence else 0
        pr = self._program
        v = np.fromiter((given[t] for t in self.treatments), np.float64, len(self.treatments))
        args = (pr["fmap"], pr["ftype"], pr["fref"], pr["cstage"], pr["cfeat"], pr["cw"])
        return float(p_one(v, *args, last + 1, self.goal_stage))

    # ------------------------------------------------------------------ corrections
    def answers(
        self,
        values: Mapping[str, Any],
        clip: bool = False,
        *,
        fixed: Sequence[str] | None = None,
        evidence: Mapping[str, str] | None = None,
        epsilon: float | None = None,
        target: float | None = None,
    ) -> BalanceAnswers:
        """Predict many actions and correct the flagged ones (arrays over rows, metres)."""
        opts = self.options.replace(epsilon=epsilon, target=target)
        vals = self.check_values(values, clip)
        n = len(np.atleast_1d(vals[self.treatments[0]]))
        vals = {
            k: np.broadcast_to(np.atleast_1d(v), (n,)).astype(np.float64) for k, v in vals.items()
        }
        last = self.check_evidence(evidence)
        fixed = self.check_fixed(fixed)
        p = self.p_values(vals, last)
        needs = opts.flags(p)
        corrected = {k: v.copy() for k, v in vals.items()}
        p_solution = p.copy()
        reached = ~needs
        rows = np.flatnonzero(needs)
        if len(rows):
            sub = {k: v[rows] for k, v in vals.items()}
            new, p_new, ok = self._correct(sub, fixed, last, opts.target)
            for k in corrected:
                corrected[k][rows] = new[k]
            p_solution[rows] = p_new
            reached[rows] = ok
        changed = np.stack(
            [~np.isclose(corrected[t], vals[t], rtol=0, atol=1e-12) for t in self.treatments], 1
        )
        return BalanceAnswers(
            p, needs, reached, changed, corrected, self.treatments, p_solution, np.full(n, -1)
        )

    def _plan_arrays(self, held: Sequence[str], last: int) -> dict[str, np.ndarray]:
        """What the correction kernels need for these fixed variables and evidence (cached)."""
        from search.balance_kernels import DROP_LEVELS

        key = (tuple(held), last)
        cache = self.__dict__.setdefault("_plans", {})
        if key in cache:
            return cache[key]
        scope = self._scope(last)
        index = {t: j for j, t in enumerate(self.treatments)}
        goal = self.goal_stage
        idx, rows, counts = [], [], []
        for axis, kind in AXES.items():
            idx.append([index[f"{kind}_{j}"] for j in range(1, goal + 1)])
            over = [
                d.weights + (0.0,) * (goal - d.stage)
                for d in derived_variables(self.n_cubes, scope)
                if d.kind == "over" and d.axis == axis
            ]
            rows.append(over)
            counts.append(len(over))
        width = max([*counts, 1])
        axis_rows = np.zeros((len(AXES), width, goal))
        for a, r in enumerate(rows):
            if r:
                axis_rows[a, : len(r)] = r
        cache[key] = {
            "free": np.array([t not in set(held) for t in self.treatments]),
            "axis_idx": np.array(idx, np.int64),
            "axis_rows": axis_rows,
            "axis_n": np.array(counts, np.int64),
            "drop_idx": np.array([index[f"dropOff_{k}"] for k in scope], np.int64),
            "levels": np.array(DROP_LEVELS),
        }
        return cache[key]

    def _correct(self, vals, fixed, last, target):
        """The cheapest plan with p > target per row (or the likeliest one found), computed by
        :func:`search.balance_kernels.correct_rows`."""
        v = self._matrix(vals)
        corrected, p, ok = self._correct_matrix(v, tuple(fixed), last, target)
        return {t: corrected[:, j] for j, t in enumerate(self.treatments)}, p, ok

    def _correct_matrix(self, v: np.ndarray, held: tuple[str, ...], last: int, target: float):
        """The kernel's corrections of the rows of ``v`` (plans x treatments), ``held`` kept."""
        from search.balance_kernels import correct_rows

        pr = self._program
        plan = self._plan_arrays(held, last)
        free = np.broadcast_to(plan["free"], v.shape).copy()
        return correct_rows(
            v, free, pr["lo"], pr["hi"], pr["fmap"], pr["ftype"], pr["fref"], pr["cstage"],
            pr["cfeat"], pr["cw"], last + 1, self.goal_stage, float(target), plan["axis_idx"],
            plan["axis_rows"], plan["axis_n"], plan["drop_idx"], 0.05, plan["levels"],
        )  # fmt: skip

    def correct_one(
        self,
        values: Mapping[str, object],
        *,
        fixed: Sequence[str] | None = None,
        evidence: Mapping[str, str] | None = None,
        epsilon: float | None = None,
        target: float | None = None,
        clip: bool = False,
    ) -> BalanceAnswer:
        """One action: its prediction and, if flagged, its least-move correction (the robot's
        query; the explanation is worded when first read).

        Examples
        --------
        >>> from bn.logistic import LogisticCause
        >>> c = LogisticCause("xBal_1_1", ("|xOver_1_1|",), (60.0, -2500.0))  # tips at 24 mm
        >>> model = BalanceModel(1, [(c,)], options=SearchOptions(target=0.95))
        >>> a = model.correct_one({"xOff_1": 0.027, "yOff_1": 0.0, "dropOff_1": 0.01})
        >>> a.needs_correction, a.changed, round(a.corrected["xOff_1"], 4), a.p_solution > 0.95
        (True, ('xOff_1',), 0.0227, True)
        """
        from search.balance_kernels import p_one

        opts = self.options.replace(epsilon=epsilon, target=target)
        given = self.space.parse_values(values, clip)
        last = self.check_evidence(evidence) if evidence else 0
        held = self.check_fixed(fixed) if fixed else ()
        pr = self._program
        v = np.fromiter((given[t] for t in self.treatments), np.float64, len(self.treatments))
        args = (pr["fmap"], pr["ftype"], pr["fref"], pr["cstage"], pr["cfeat"], pr["cw"])
        p0 = float(p_one(v, *args, last + 1, self.goal_stage))
        corrected, p1, reached, changed = given, p0, True, ()
        if opts.flags(p0):
            best, p1s, ok = self._correct_matrix(v[None, :], held, last, opts.target)
            corrected = dict(zip(self.treatments, best[0].tolist(), strict=True))
            changed = tuple(t for t in self.treatments if abs(corrected[t] - given[t]) > 1e-12)
            p1, reached = float(p1s[0]), bool(ok[0])
        return BalanceAnswer(
            goal=str(self.goal),
            epsilon=opts.epsilon,
            target=opts.target,
            input=given,
            p_current=p0,
            p_solution=p1,
            reached=reached,
            corrected=corrected,
            changed=changed,
            fixed=held,
            evidence=dict(evidence or {}),
            model=self,
        )

    def weakest_cause(self, given: Mapping[str, float], last: int = 0) -> dict[str, Any]:
        """Why the plan would fail: the stage where the tower most likely falls first and, in
        it, the balance cause least likely to hold, with its level's geometry."""
        scope = self._scope(last)
        vals = {k: np.array([v]) for k, v in given.items()}
        probs = self.cause_probabilities(vals, scope)
        if not probs:
            return {}
        stood = 1.0
        first: dict[int, float] = {}
        for k, s in zip(scope, self.stage_probabilities(vals, scope)[0], strict=True):
            first[k] = stood * (1.0 - float(s))
            stood *= float(s)
        stage = max(first, key=lambda k: first[k])
        mine = [c.name for c in self.stages[stage - 1] if c.name in probs and c.parents]
        if not mine:
            return {}
        name = min(mine, key=lambda c: float(probs[c][0]))
        axis, level = name[0], int(name.split("_")[2])
        feats = features(vals, self.n_cubes, range(stage, stage + 1))
        over = Derived("over", axis, stage, level)
        signed = float(feats[f"signed {over.name}"][0])
        return {
            "cause": name,
            "p": float(probs[name][0]),
            "stage": stage,
            "p_first_failure": first[stage],
            "level": level,
            "axis": axis,
            "overhang_m": signed,
            "cubes": over.cubes(),
            "below": over.below(),
            "drop_m": float(given[f"dropOff_{stage}"]),
        }

    def _explain(self, given, corrected, changed, weakest, p0, p1, needs, epsilon) -> list[str]:
        goal = self.goal.variable
        if not needs:
            return [f"No correction needed: P({goal}) = {p0:.3g} > {epsilon:g}."]
        lines = []
        if weakest:
            sign = "+" if weakest["overhang_m"] >= 0 else "-"
            lines.append(
                f"After cube {weakest['stage']} is dropped, the centre of mass of "
                f"{weakest['cubes']} overhangs {weakest['below']} by "
                f"{abs(weakest['overhang_m']) * 1000:.1f} mm in {sign}{weakest['axis']} "
                f"(dropped from {weakest['drop_m'] * 1000:.0f} mm): that level balances with "
                f"probability {weakest['p']:.2g}, and P({goal}) = {p0:.3g}."
            )
        moves = []
        for t in changed:
            kind, cube = kind_of(t), cube_of(t)
            delta = corrected[t] - given[t]
            if kind == "dropOff":
                moves.append(
                    f"drop the {ordinal(cube)} cube from {corrected[t] * 1000:.0f} mm instead "
                    f"of {given[t] * 1000:.0f} mm"
                )
            else:
                axis = "x" if kind == "xOff" else "y"
                sign = "+" if delta > 0 else "-"
                moves.append(f"move cube {cube} {abs(delta) * 1000:.1f} mm in {sign}{axis}")
        if moves:
            lines.append("Correction: " + "; ".join(moves) + f" (P({goal}) = {p1:.3g} after it).")
        return lines


# ---------------------------------------------------------------------- learning
def _experiment(name: str):
    from mjxstack.errors import ConfigError
    from mjxstack.experiments import experiment

    try:
        return experiment(name)
    except ConfigError as exc:
        raise InputError(str(exc)) from None


@dataclass(frozen=True)
class BalanceConfig:
    """How :func:`learn_balance` learns: recorded in the model from itself.

    Parameters
    ----------
    experiment
        ``"e1"`` or ``"e2"`` (the tower height and the support of the offsets).
    alpha, max_sx
        PC-stable's significance level and largest conditioning set (None: no limit).
    bins
        Quantile intervals of each derived node and drop for the structure's x2 tests.
    prior_sd
        The logistic CPDs' prior (:func:`bn.fit_logistic_and`).
    goal
        The goal (default ``onTop_N = 1``).
    drops
        Whitelist ``dropOff_k -> onTop_k`` for every stage (background knowledge: the impact
        of the cube dropped at stage k can tip that stage). The drop shifts a level's tipping
        point by a fraction of a millimetre, which x2 tests on quantile intervals do not see:
        PC-stable left ``dropOff_1`` out of E1's model at any interval count, and on held-out
        E1 drops catching 99.9% of the failures then cost 1.15% false alarms against 0.70%
        with the drop as a parent.

    Examples
    --------
    >>> BalanceConfig("e1").to_json()["max_sx"]
    2
    >>> BalanceConfig("e2", bins=1)
    Traceback (most recent call last):
    ...
    search.core.errors.InputError: bins must be an integer >= 2, got 1
    """

    experiment: str = "e2"
    alpha: float = 0.05
    max_sx: int | None = 2
    bins: int = 5
    prior_sd: float = 10.0
    goal: Goal | None = None
    drops: bool = True

    def __post_init__(self) -> None:
        _experiment(self.experiment)
        a = self.alpha
        if isinstance(a, bool) or not isinstance(a, int | float) or not 0 < a < 1:
            msg = f"alpha must be in (0, 1), got {a!r}"
            raise InputError(msg)
        m = self.max_sx
        if m is not None and (isinstance(m, bool) or not isinstance(m, int) or m < 0):
            msg = f"max_sx must be None or an integer >= 0, got {m!r}"
            raise InputError(msg)
        b = self.bins
        if isinstance(b, bool) or not isinstance(b, int) or b < 2:
            msg = f"bins must be an integer >= 2, got {b!r}"
            raise InputError(msg)
        sd = self.prior_sd
        if (
            isinstance(sd, bool)
            or not isinstance(sd, int | float)
            or not math.isfinite(sd)
            or sd <= 0
        ):
            msg = f"prior_sd must be a positive number, got {sd!r}"
            raise InputError(msg)
        if not isinstance(self.drops, bool):
            msg = f"drops must be True or False, got {self.drops!r}"
            raise InputError(msg)

    def to_json(self) -> dict[str, Any]:
        from dataclasses import asdict

        out = asdict(self)
        out["goal"] = None if self.goal is None else self.goal.to_json()
        return out


def learn_balance(
    frame,
    config: BalanceConfig | None = None,
    *,
    options: SearchOptions | None = None,
    progress: Callable[[str], None] | None = None,
) -> tuple[BalanceModel, BalanceReport]:
    """Learn a balance model from a simulated data set (a pandas DataFrame).

    Parameters
    ----------
    frame
        ``xOff_i, yOff_i, dropOff_i, onTop_i`` for the experiment's cubes.
    config
        How to learn (:class:`BalanceConfig`; default: E2's).
    options
        The flag threshold and target stored in the model.
    progress
        Called with a short description before each step.

    Returns
    -------
    (BalanceModel, BalanceReport)

    Examples
    --------
    >>> from tests.search.test_balance import towers
    >>> model, report = learn_balance(towers(3000, 1, 0), BalanceConfig("e1"))
    >>> report.parents["onTop_1"]
    ('|xOver_1_1|', '|yOver_1_1|', 'dropOff_1')
    """
    import bn
    from search.paper.learning import StageAwareTest

    config = config or BalanceConfig()
    if not isinstance(config, BalanceConfig):
        msg = f"config must be a search.BalanceConfig, got {type(config).__name__}"
        raise InputError(msg)
    step = progress or (lambda _s: None)
    experiment, alpha, max_sx, bins = config.experiment, config.alpha, config.max_sx, config.bins
    prior_sd, goal = config.prior_sd, config.goal
    exp = _experiment(experiment)
    n_cubes = exp.n_cubes
    treatments, outcomes = exp.treatments, exp.outcomes
    missing = [c for c in (*treatments, *outcomes) if c not in frame.columns]
    if missing:
        msg = f"data set lacks column(s) {missing} needed for experiment {experiment!r}"
        raise ModelError(msg)
    step("reading")
    import pandas as pd

    cols = {}
    for c in (*treatments, *outcomes):
        raw = frame[c]
        v = pd.to_numeric(raw, errors="coerce")
        text = v.isna() & raw.notna()
        if text.any():
            row = int(np.flatnonzero(text.to_numpy())[0])
            msg = f"column {c} in row {row + 1} is {raw.iloc[row]!r}; expected a number"
            raise ModelError(msg)
        cols[c] = v.to_numpy(dtype=np.float64, na_value=np.nan)
    ok_t = np.logical_and.reduce([np.isfinite(cols[t]) for t in treatments])
    ok_o = np.logical_and.reduce([~np.isnan(cols[o]) for o in outcomes])
    keep = ok_t & ok_o
    dropped = {"outcomes": int((~ok_o).sum()), "treatments": int((ok_o & ~ok_t).sum())}
    for o in outcomes:
        bad = keep & (cols[o] != 0) & (cols[o] != 1)
        if bad.any():
            msg = f"column {o} must hold 0/1, found {cols[o][bad][0]!r}"
            raise ModelError(msg)
    n = int(keep.sum())
    goal = goal or Goal(outcomes[-1], ("1",))
    if n < 2 or len(np.unique(cols[goal.variable][keep])) < 2:
        msg = (
            f"{n} usable row(s), and a model needs towers that stood and towers that fell "
            f"({goal.variable})"
        )
        raise ModelError(msg)
    vals = {t: cols[t][keep] for t in treatments}
    top = {o: cols[o][keep].astype(np.int8) for o in outcomes}
    feats = features(vals, n_cubes, range(1, n_cubes + 1))
    per_stage = {k: stage_features(n_cubes, k) for k in range(1, n_cubes + 1)}
    names = [f for k in per_stage for f in per_stage[k]]

    step("learning structure (PC-stable)")
    try:
        disc = bn.discretize({f: feats[f] for f in names}, dict.fromkeys(names, bins), "quantile")
    except bn.BNError as exc:
        msg = f"learning failed: {exc}"
        raise ModelError(msg) from None
    data_cols = {f: disc.interval_index(f, feats[f]) for f in names} | top
    levels = {f: disc.labels(f) for f in names} | dict.fromkeys(outcomes, ("0", "1"))
    data = bn.DiscreteData.from_columns(data_cols, levels)
    allowed = {(f, f"onTop_{k}") for k, fs in per_stage.items() for f in fs}
    chain = [(a, b) for a, b in zip(outcomes, outcomes[1:], strict=False)]
    white = chain + (
        [(f"dropOff_{k}", o) for k, o in enumerate(outcomes, 1)] if config.drops else []
    )
    every = [*names, *outcomes]
    black = [(u, v) for u in every for v in every if u != v and (u, v) not in allowed]
    black = [a for a in black if a not in white]
    pc = bn.pc_stable(
        data,
        alpha=alpha,
        test=StageAwareTest(data) if n_cubes > 1 else "x2",
        max_sx=max_sx,
        blacklist=black,
        whitelist=white,
    )
    adjacent = {frozenset(e) for e in pc.skeleton.edges}
    parents = {
        o: tuple(f for f in per_stage[k] if frozenset((f, o)) in adjacent)
        for k, o in enumerate(outcomes, start=1)
    }

    step("fitting the balance causes")
    stages = []
    fits = []
    for k, o in enumerate(outcomes, start=1):
        reach = np.ones(n, bool) if k == 1 else top[outcomes[k - 2]] == 1
        causes: dict[str, dict[str, np.ndarray]] = {}
        drop = f"dropOff_{k}"
        for lev in range(1, k + 1):
            for axis in AXES:
                over = Derived("over", axis, k, lev)
                geometry = [_abs_name(over)]
                if lev < k:
                    geometry.append(Derived("land", axis, k, lev).name)
                mine = [f for f in geometry if f in parents[o]]
                if not mine:
                    continue
                if drop in parents[o]:
                    mine.append(drop)
                causes[f"{axis}Bal_{k}_{lev}"] = {f: feats[f][reach] for f in mine}
        if not causes:
            causes[f"ok_{k}"] = {}
        try:
            fit = bn.fit_logistic_and(causes, top[o][reach], prior_sd=prior_sd)
        except bn.BNError as exc:
            msg = f"fitting stage {k} failed: {exc}"
            raise ModelError(msg) from None
        stages.append(fit.causes)
        fits.append(
            {
                "stage": k,
                "rows": fit.n,
                "failures": fit.failures,
                "log_likelihood": fit.log_likelihood,
                "iterations": fit.iterations,
                "converged": fit.converged,
            }
        )
    ranges = {}
    for t in treatments:
        lo, hi = SUPPORT[kind_of(t)]
        ranges[t] = (min(lo, float(vals[t].min())), max(hi, float(vals[t].max())))
    structure = {
        "alpha": float(alpha),
        "max_sx": max_sx,
        "bins": bins,
        "ntests": int(pc.ntests),
        "parents": {o: list(ps) for o, ps in parents.items()},
    }
    meta = {
        "experiment": experiment,
        "config": config.to_json(),
        "n_rows": n,
        "n_dropped": int((~keep).sum()),
        "fits": fits,
    }
    model = BalanceModel(n_cubes, stages, goal, ranges, options, structure, meta)
    return model, BalanceReport(n, int((~keep).sum()), parents, int(pc.ntests), dropped)


def load_balance(path) -> BalanceModel:
    """Read a model written by :meth:`BalanceModel.save`; a damaged file is a ModelError.

    Parameters
    ----------
    path
        The model file (JSON).

    Returns
    -------
    BalanceModel

    Examples
    --------
    >>> import tempfile
    >>> from bn.logistic import LogisticCause
    >>> c = LogisticCause("xBal_1_1", ("|xOver_1_1|",), (60.0, -2500.0))
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     BalanceModel(1, [(c,)]).save(tmp + "/m.json")
    ...     load_balance(tmp + "/m.json").stages[0][0].name
    'xBal_1_1'
    """

    try:
        with open(path, encoding="utf-8") as fh:
            obj = json.load(fh)
    except FileNotFoundError:
        msg = f"model file {str(path)!r} does not exist"
        raise ModelError(msg) from None
    except (OSError, ValueError) as exc:
        msg = f"cannot read model file {str(path)!r}: {exc}"
        raise ModelError(msg) from None
    return balance_from_json(obj, repr(str(path)))


def balance_from_json(obj, source: str = "<model>") -> BalanceModel:
    from bn.errors import BNError
    from bn.logistic import LogisticCause

    if not isinstance(obj, dict) or obj.get("format") != FORMAT:
        msg = f"{source} is not a {FORMAT} file"
        raise ModelError(msg)
    if obj.get("version") != VERSION:
        msg = f"{source}: unsupported version {obj.get('version')!r}; expected {VERSION}"
        raise ModelError(msg)
    try:
        stages = [[LogisticCause.from_json(c) for c in causes] for causes in obj["stages"]]
        model = BalanceModel(
            int(obj["n_cubes"]),
            stages,
            Goal.from_json(obj["goal"]),
            {t: (float(r[0]), float(r[1])) for t, r in obj["ranges"].items()},
            SearchOptions.from_json(obj.get("options")),
            obj.get("structure"),
            obj.get("meta"),
        )
    except (KeyError, TypeError, ValueError, IndexError, BNError) as exc:
        msg = f"{source}: malformed balance model ({exc})"
        raise ModelError(msg) from None
    if obj.get("fingerprint") != model.fingerprint:
        msg = f"{source}: content does not match its fingerprint (the file was modified)"
        raise ModelError(msg)
    return model
