"""A causal model of a tower whose variables follow its physics: the balance model.

The network, for a tower of N cubes:

* the treatments ``xOff_i, yOff_i, dropOff_i`` (what the robot sets, metres);
* derived nodes, deterministic children of the offsets (:mod:`search.balance.derived`): for each
  stage k and level l <= k, the overhang of the centre of mass of cubes l..k over cube l-1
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
(:mod:`search.balance.kernels`).
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Mapping, Sequence
from functools import cached_property
from typing import Any

import numpy as np

from search.balance.answers import BalanceAnswer, BalanceAnswers
from search.balance.derived import AXES, Derived, derived_variables
from search.balance.features import _abs_name, features, stage_features
from search.balance.policy import BalancePolicy
from search.balance.space import ActionSpace
from search.core.actions import check_actions
from search.core.errors import InputError, ModelError
from search.core.goal import Goal
from search.core.options import SearchOptions
from stackfix.variables import SUPPORT, cube_of, kind_of, outcome_names, treatment_names

__all__ = ["BalanceModel"]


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
        """The model file's content (:func:`search.balance.io.to_json`)."""
        from search.balance.io import to_json

        return to_json(self)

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
        """Write the model as JSON, atomically (:func:`search.balance.io.save`)."""
        from search.balance.io import save

        save(self, path)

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
        """The model as the arrays of :mod:`search.balance.kernels`."""
        from search.balance.kernels import ABSOLUTE, IDENTITY, SIGNED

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
        from search.balance.kernels import p_rows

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
        from search.balance.kernels import p_one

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
        from search.balance.kernels import DROP_LEVELS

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
        :func:`search.balance.kernels.correct_rows`."""
        v = self._matrix(vals)
        corrected, p, ok = self._correct_matrix(v, tuple(fixed), last, target)
        return {t: corrected[:, j] for j, t in enumerate(self.treatments)}, p, ok

    def _correct_matrix(self, v: np.ndarray, held: tuple[str, ...], last: int, target: float):
        """The kernel's corrections of the rows of ``v`` (plans x treatments), ``held`` kept."""
        from search.balance.kernels import correct_rows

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
        from search.balance.kernels import p_one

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
