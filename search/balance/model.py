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
(stage-aware x2 tests on their quantile intervals, :class:`search.core.knowledge.StageAwareTest`)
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

import dataclasses
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import Any, ClassVar

import numpy as np

from search.balance import fileformat, transfer
from search.balance.answers import BalanceAnswer, BalanceAnswers
from search.balance.checks import (
    MAX_WEIGHT,
    RANGE_BOUNDS,
    check_causes,
    check_heights,
    check_options,
    check_ranges,
    held_names,
    last_stood,
)
from search.balance.edges import edge_factors
from search.balance.policy import BalancePolicy
from search.balance.space import ActionSpace
from search.core.actions import check_actions
from search.core.errors import InputError, ModelError
from search.core.goal import Goal
from search.core.noise import Noise, parse_noise
from search.core.options import SearchOptions, TieBreak
from search.core.scene import Scene
from stackfix.variables import SUPPORT, cube_of, outcome_names, treatment_names, treatment_of

__all__ = ["MAX_WEIGHT", "RANGE_BOUNDS", "BalanceModel"]


@dataclass(frozen=True, eq=False)
class BalanceModel:
    """The balance model of towers of ``n_cubes`` (see the module docstring): a value. Every
    change is a new model, :meth:`replace` (its fields checked again); the caches of its
    answers are its own.

    Parameters
    ----------
    n_cubes
        Cubes per tower.
    stages
        One tuple of :class:`bn.LogisticCause` per stage (``stages[k - 1]``: the balance causes
        of stage k; a cause without parents is the stage's constant success rate).
    goal
        The outcome to make succeed (None: ``onTop_N = 1``, the whole tower).
    ranges
        ``{treatment: (lo, hi)}``, the values a query accepts (m; None: the experiments'
        support).
    options
        The flag threshold and correction target (:class:`search.SearchOptions`;
        ``min_support`` and ``tie_break`` are those of the table models and must stay at
        their defaults here).
    structure, meta
        What structure learning found and what the model was learned from (recorded).
    noise_options
        The options chosen for each execution noise level (:meth:`with_noise_options`).
    scene
        The cubes the model answers for (None: the paper's 5 cm cubes of 100 g).
    height_options
        The noise-free options chosen for towers of other heights (height -> options): the
        model for that height answers with them (:meth:`for_height`).
    """

    n_cubes: int
    stages: tuple[tuple[Any, ...], ...]
    goal: Goal | None = None
    ranges: Mapping[str, tuple[float, float]] | None = None
    options: SearchOptions | None = None
    structure: Mapping[str, Any] | None = None
    meta: Mapping[str, Any] | None = None
    noise_options: Sequence[SearchOptions] = ()
    scene: Scene | None = None
    height_options: Mapping[int, SearchOptions] | None = None

    kind: ClassVar[str] = "balance"

    def __post_init__(self) -> None:
        n_cubes, stages = self.n_cubes, self.stages
        if isinstance(n_cubes, bool) or n_cubes < 1 or len(stages) != n_cubes:
            msg = f"a balance model of {n_cubes} cube(s) needs one set of causes per stage"
            raise ModelError(msg)
        n_cubes = int(n_cubes)
        treatments, outcomes = treatment_names(n_cubes), outcome_names(n_cubes)
        goal = self.goal or Goal(outcomes[-1], ("1",))
        if goal.variable not in outcomes or goal.levels != ("1",):
            msg = f"a balance model's goal is onTop_k = 1 for some k, got {goal}"
            raise ModelError(msg)
        ranges = {
            t: tuple(map(float, (self.ranges or {}).get(t, SUPPORT[treatment_of(t)])))
            for t in treatments
        }
        check_ranges(ranges)
        options = self.options or SearchOptions()
        noise_options = tuple(self.noise_options)
        check_options(options, noise_options)
        fields = {
            "n_cubes": n_cubes,
            "stages": tuple(tuple(s) for s in stages),
            "goal": goal,
            "ranges": ranges,
            "options": options,
            "structure": dict(self.structure or {}),
            "meta": dict(self.meta or {}),
            "noise_options": noise_options,
            "scene": self.scene or Scene(),
            "height_options": check_heights(self.height_options),
            "treatments": treatments,
            "outcomes": outcomes,
            "goal_stage": cube_of(goal.variable),
        }
        for name, value in fields.items():
            object.__setattr__(self, name, value)
        check_causes(self.n_cubes, self.stages)

    def replace(self, **changes) -> BalanceModel:
        """This model with some fields changed (checked as a new model is); the caches start
        empty.

        Examples
        --------
        >>> from bn.logistic import LogisticCause
        >>> c = LogisticCause("xBal_1_1", ("|xOver_1_1|",), (60.0, -2500.0))
        >>> m = BalanceModel(1, [(c,)])
        >>> m.replace(meta={"note": "x"}).meta, m.meta
        ({'note': 'x'}, {})
        """
        return dataclasses.replace(self, **changes)

    # ------------------------------------------------------------------ identity
    def to_json(self) -> dict[str, Any]:
        """The model file's content (:func:`search.balance.fileformat.to_json`)."""
        return fileformat.to_json(self)

    @property
    def fingerprint(self) -> str:
        """SHA-256 of what the answers depend on: causes, weights, goal, ranges, scene
        (:func:`search.balance.fileformat.fingerprint`)."""
        return fileformat.fingerprint(self)

    def with_options(self, **changes) -> BalanceModel:
        """The model with its noise-free options changed (its noise options kept)."""
        return self.replace(options=self.options.replace(**changes))

    def _cached(self, name: str, key, make):
        cache = self.__dict__.setdefault(name, {})
        if key not in cache:
            cache[key] = make()
        return cache[key]

    def for_height(self, n_cubes: int) -> BalanceModel:
        """This model for towers of ``n_cubes`` (:func:`.transfer.for_height`, made once)."""
        return self._cached("_heights", n_cubes, lambda: transfer.for_height(self, n_cubes))

    def for_scene(self, scene: Scene | None) -> BalanceModel:
        """This model for the cubes of ``scene`` (:func:`search.balance.transfer.for_scene`;
        made once per scene)."""
        scene = scene or Scene()
        return self._cached("_scenes", scene, lambda: transfer.for_scene(self, scene))

    def at(self, names=None, scene: Scene | None = None) -> BalanceModel:
        """This model for the tower whose treatments are ``names`` (its height read from them;
        its own for names of no tower, which its checks then refuse) and the cubes of
        ``scene``."""
        n = transfer.height_of(names) if names is not None else 0
        model = self.for_height(n) if n and n != self.n_cubes else self
        return model.for_scene(scene) if scene is not None else model

    def with_noise_options(self, options: SearchOptions) -> BalanceModel:
        """The model with the flag threshold and target chosen for ``options.noise`` stored
        (replacing those of that noise level; noise-free options replace :attr:`options`).

        Examples
        --------
        >>> from bn.logistic import LogisticCause
        >>> c = LogisticCause("xBal_1_1", ("|xOver_1_1|",), (60.0, -2500.0))
        >>> m = BalanceModel(1, [(c,)]).with_noise_options(
        ...     SearchOptions(epsilon=0.9, target=0.99, noise="xy=2mm"))
        >>> m.options_for(Noise(xy=0.002)).epsilon, m.options_for(Noise()).epsilon
        (0.9, 0.8)
        """
        if options.noise.is_zero:
            return self.with_options(epsilon=options.epsilon, target=options.target)
        kept = [o for o in self.noise_options if o.noise != options.noise]
        levels = sorted([*kept, options], key=lambda o: (o.noise.xy, o.noise.drop))
        return self.replace(noise_options=levels)

    def options_for(self, noise: Noise | None) -> SearchOptions:
        """The options a query under ``noise`` answers with by default: the flag threshold and
        target chosen for that noise level, else for the nearest level this model was chosen
        for (the noise-free one included; nearest in ``|xy - xy'| + |drop - drop'|``), with
        the query's noise.

        Examples
        --------
        >>> from bn.logistic import LogisticCause
        >>> c = LogisticCause("xBal_1_1", ("|xOver_1_1|",), (60.0, -2500.0))
        >>> m = BalanceModel(1, [(c,)]).with_noise_options(
        ...     SearchOptions(epsilon=0.9, target=0.99, noise="xy=2mm"))
        >>> o = m.options_for(Noise(xy=0.0015))
        >>> o.epsilon, o.noise.label()
        (0.9, 'xy=1.5mm,drop=0mm')
        """
        noise = noise or Noise()
        if noise.is_zero:
            return self.options
        levels = [self.options, *self.noise_options]
        best = min(
            levels, key=lambda o: abs(o.noise.xy - noise.xy) + abs(o.noise.drop - noise.drop)
        )
        return best.replace(noise=noise)

    def save(self, path) -> None:
        """Write the model as JSON, atomically (:func:`search.balance.fileformat.save`)."""
        fileformat.save(self, path)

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

    def policy(
        self, options=None, *, fixed=None, evidence=None, build=None, progress=None,
        observation: Noise | None = None,
    ) -> BalancePolicy:  # fmt: skip
        """The policy that answers with these options (None: the model's), fixed variables and
        evidence, the fixed ones seen through a camera of ``observation``'s error (a balance
        model needs no table: ``build`` and ``progress`` are not used)."""
        return self._policy(options or self.options, fixed, evidence, observation)

    def _policy(self, opts: SearchOptions, fixed, evidence, observation=None) -> BalancePolicy:
        if opts.min_support or opts.tie_break.value != "first":
            msg = (
                "a balance model corrects by the least move: --min-support and --tie-break "
                "belong to the table models"
            )
            raise InputError(msg)
        self.check_evidence(evidence)
        held = self.check_fixed(fixed)
        return BalancePolicy(self, opts, held, dict(evidence or {}), observation)

    def check(self, query) -> None:
        """Refuse what a balance model does not do: logic sampling, least supports,
        tie-breaks; and malformed fixed variables or evidence (the query's options are merged
        where it is answered, once)."""
        if query.method != "exact":
            msg = "a balance model computes exact answers; --method logic is for table models"
            raise InputError(msg)
        if query.min_support or query.tie_break not in (None, TieBreak.FIRST):
            self._policy(self.query_options(query), query.fixed, query.evidence)  # refuses
        self.check_evidence(query.evidence)
        self.check_fixed(query.fixed)

    def query_options(self, query) -> SearchOptions:
        """The options one query answers with: the query's, else those chosen for its noise."""
        return query.options(self.options_for(query.noise))

    def predict(self, state, query) -> dict:
        """P(goal) of one action (``state`` is the action, :meth:`ActionSpace.state_of`), under
        the query's noise (with the noise-free P beside it when there is noise)."""
        v = np.asarray(state, dtype=np.float64)
        noise = query.noise or Noise()
        last, held = self.check_evidence(query.evidence), self.check_fixed(query.fixed)
        out = {"p": self._p_one(v, held, last, noise), "evidence": dict(query.evidence or {})}
        if not noise.is_zero:
            out["noise"] = noise.to_json()
            out["p_without_noise"] = self._p_one(v, (), last, Noise())
        return out

    def correct(self, values, query) -> BalanceAnswer:
        """Predict and prevent one action with the query's options (and noise): merged into
        the model's once, here, and passed down as one value."""
        self.check(query)
        given = self.space.parse_values(values, query.clip)
        last, held = self.check_evidence(query.evidence), self.check_fixed(query.fixed)
        return self._answer(given, held, last, query.evidence, self.query_options(query))

    def with_table(self, table):
        msg = "a balance model answers directly; it has no lookup table to answer from"
        raise InputError(msg)

    def outside(self, names=None, scene=None, noise=None) -> list:
        """Where a query leaves this model's domain (:func:`search.balance.domain.outside`)."""
        from search.balance.domain import outside

        return outside(self, names, scene, noise)

    # ------------------------------------------------------------------ values
    def check_values(self, values: Mapping[str, Any], clip: bool = False) -> dict[str, np.ndarray]:
        """Every treatment as a float64 array inside its range (or clipped to it); an unknown
        or missing name, a non-number or a value outside the range is an InputError."""
        ranges = [self.ranges[n] for n in self.treatments]
        return check_actions(values, self.treatments, ranges, clip)

    def check_evidence(self, evidence: Mapping[str, str] | None) -> int:
        """The last stage known to have stood (:func:`search.balance.checks.last_stood`)."""
        return last_stood(self, evidence)

    def check_fixed(self, fixed: Sequence[str] | None) -> tuple[str, ...]:
        """The fixed treatments, each known (:func:`search.balance.checks.held_names`)."""
        return held_names(self, fixed)

    # ------------------------------------------------------------------ inference
    def _scope(self, last: int) -> range:
        return range(last + 1, self.goal_stage + 1)

    @cached_property
    def _program(self) -> dict[str, Any]:
        """The model as the arrays of :mod:`search.balance.kernels`
        (:func:`search.balance.program.program`; its :class:`~search.balance.program.Program`
        passed as a plain tuple, :func:`search.balance.program.unboxed`)."""
        from search.balance.program import program, unboxed

        out = program(self)
        return {**out, "prog": unboxed(out["prog"])}

    @cached_property
    def factors(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Each cause's edges as logistic factors (:func:`search.balance.edges.edge_factors`)."""
        return edge_factors(self.stages, self.treatments, self.ranges)

    def _noise_args(self, noise: Noise | None, observation: Noise | None = None) -> tuple:
        """The kernels' noise (:func:`search.balance.program.noise_args`), made once each."""
        key = (noise, observation)  # one dict lookup per query (None: no noise)
        found = self.__dict__.get("_noises", {}).get(key)
        if found is None:
            from search.balance.program import noise_args, unboxed

            made = unboxed(noise_args(self, noise or Noise(), observation or Noise()))
            found = self.__dict__.setdefault("_noises", {}).setdefault(key, made)
        return found

    def _free(self, held: Sequence[str]) -> np.ndarray:
        return np.array([t not in set(held) for t in self.treatments])

    def _matrix(self, vals: Mapping[str, np.ndarray]) -> np.ndarray:
        return np.ascontiguousarray(np.stack([vals[t] for t in self.treatments], -1), np.float64)

    def p_values(
        self,
        vals: Mapping[str, np.ndarray],
        last: int = 0,
        noise: Noise | None = None,
        fixed: Sequence[str] = (),
        observation: Noise | None = None,
    ) -> np.ndarray:
        """P(goal | action, stages 1..last stood) for checked values (arrays), under the
        execution noise of the treatments not ``fixed`` (placed cubes have none, or what a
        camera of ``observation``'s error leaves unknown)."""
        from search.balance.kernels import p_rows, p_rows_noisy

        v = self._matrix(vals)
        shape = v.shape[:-1]
        rows = v.reshape(-1, v.shape[-1])
        prog = self._program["prog"]
        if noise is None or noise.is_zero:
            return p_rows(rows, *prog, last + 1, self.goal_stage).reshape(shape)
        free = np.broadcast_to(self._free(fixed), rows.shape).copy()
        args = (prog, self._noise_args(noise, observation), last + 1, self.goal_stage)
        return p_rows_noisy(rows, free, *args).reshape(shape)

    def p(
        self,
        values: Mapping[str, object],
        evidence=None,
        clip: bool = False,
        *,
        noise: Noise | str | None = None,
        fixed: Sequence[str] | None = None,
    ) -> float:
        """P(goal | one continuous action (metres), evidence), exact or, with ``noise``, the
        expectation over the executed action (the ``fixed`` treatments, cubes already placed,
        executed as given).

        Examples
        --------
        >>> from bn.logistic import LogisticCause
        >>> c = LogisticCause("xBal_1_1", ("|xOver_1_1|",), (60.0, -2500.0))  # tips at 24 mm
        >>> model = BalanceModel(1, [(c,)])
        >>> round(model.p({"xOff_1": 0.02, "yOff_1": 0.0, "dropOff_1": 0.01}), 3)
        1.0
        >>> round(model.p({"xOff_1": -0.026, "yOff_1": 0.0, "dropOff_1": 0.01}), 3)
        0.007
        >>> round(model.p({"xOff_1": 0.02, "yOff_1": 0.0, "dropOff_1": 0.01}, noise="xy=3mm"), 3)
        0.903
        """
        noise = noise if noise is None or isinstance(noise, Noise) else parse_noise(noise)
        given = self.space.parse_values(values, clip)
        last = self.check_evidence(evidence) if evidence else 0
        held = self.check_fixed(fixed) if fixed else ()
        return self._p_one(self._vector(given), held, last, noise)

    def _vector(self, given: Mapping[str, float]) -> np.ndarray:
        return np.fromiter((given[t] for t in self.treatments), np.float64, len(self.treatments))

    def _p_one(self, v: np.ndarray, held, last: int, noise: Noise, observation=None) -> float:
        """The kernel's P(goal) of the checked action ``v``, ``held`` executed as given (or seen
        by a camera of ``observation``'s error), stages 1..last known to have stood."""
        from search.balance.kernels import _prob

        prog = self._program["prog"]
        feats = np.empty(prog[0].shape[0])  # Program.fmap
        args = (prog, self._noise_args(noise, observation), last + 1, self.goal_stage, feats)
        return float(_prob(v, self._free(held), *args))

    # ------------------------------------------------------------------ corrections
    def answers(
        self,
        values: Mapping[str, Any],
        clip: bool = False,
        *,
        fixed: Sequence[str] | None = None,
        evidence: Mapping[str, str] | None = None,
        options: SearchOptions | None = None,
        observation: Noise | None = None,
    ) -> BalanceAnswers:
        """Predict many actions and correct the flagged ones (arrays over rows, metres), with
        ``options`` (default: the model's), under their noise; the ``fixed`` treatments are
        where cubes were seen by a camera of ``observation``'s error (None: exactly)."""
        opts = options or self.options
        vals = self.check_values(values, clip)
        n = len(np.atleast_1d(vals[self.treatments[0]]))
        vals = {
            k: np.broadcast_to(np.atleast_1d(v), (n,)).astype(np.float64) for k, v in vals.items()
        }
        last = self.check_evidence(evidence)
        fixed = self.check_fixed(fixed)
        p = self.p_values(vals, last, opts.noise, fixed, observation)
        needs = opts.flags(p)
        corrected = {k: v.copy() for k, v in vals.items()}
        p_solution = p.copy()
        reached = ~needs
        rows = np.flatnonzero(needs)
        if len(rows):
            sub = self._matrix({k: v[rows] for k, v in vals.items()})
            new, p_new, ok = self._correct_matrix(sub, fixed, last, opts, observation)
            for j, k in enumerate(self.treatments):
                corrected[k][rows] = new[:, j]
            p_solution[rows] = p_new
            reached[rows] = ok
        changed = np.stack(
            [~np.isclose(corrected[t], vals[t], rtol=0, atol=1e-12) for t in self.treatments], 1
        )
        return BalanceAnswers(
            p, needs, reached, changed, corrected, self.treatments, p_solution, np.full(n, -1)
        )

    def _plan_arrays(self, held: Sequence[str], last: int) -> dict[str, Any]:
        """What the correction kernels need for these fixed variables and evidence (cached;
        :func:`search.balance.program.plan_arrays`)."""
        from search.balance.program import plan_arrays, unboxed

        def make():
            plan = plan_arrays(self, held, last)
            return {**plan, "shape": unboxed(plan["shape"])}

        return self._cached("_plans", (tuple(held), last), make)

    def _correct_matrix(
        self, v: np.ndarray, held: tuple[str, ...], last: int, options: SearchOptions,
        observation: Noise | None = None,
    ):  # fmt: skip
        """The kernel's corrections of the rows of ``v`` (plans x treatments), ``held`` kept:
        the cheapest plan with ``options.reaches(p)`` per row under ``options.noise``, or the
        likeliest one found (:func:`search.balance.kernels.correct_rows`)."""
        from search.balance.kernels import correct_rows

        pr = self._program
        plan = self._plan_arrays(held, last)
        free = np.broadcast_to(plan["free"], v.shape).copy()
        return correct_rows(
            v, free, pr["lo"], pr["hi"], pr["prog"], self._noise_args(options.noise, observation),
            last + 1,
            self.goal_stage, float(options.target), plan["shape"], 0.05, plan["levels"],
        )  # fmt: skip

    def correct_one(
        self,
        values: Mapping[str, object],
        *,
        fixed: Sequence[str] | None = None,
        evidence: Mapping[str, str] | None = None,
        epsilon: float | None = None,
        target: float | None = None,
        noise: Noise | str | None = None,
        options: SearchOptions | None = None,
        clip: bool = False,
        observation: Noise | str | None = None,
    ) -> BalanceAnswer:
        """One action: its prediction and, if flagged, its least-move correction (the robot's
        query; the explanation is worded when first read).

        Parameters
        ----------
        values
            Every treatment (m).
        fixed, evidence
            Cubes already placed (executed as given) and their outcomes (``onTop_j = "1"``).
        epsilon, target, noise
            Changes to ``options``; a ``noise`` alone brings the flag threshold and target
            chosen for it (:meth:`options_for`).
        options
            The search options (default: the model's, or those chosen for ``noise``).
        clip
            Move a value outside its range to the range's nearest end (else refuse it).
        observation
            The error of the camera the ``fixed`` cubes were seen through: their values are
            where it saw them combined with the commands (:func:`search.core.noise.
            posterior_mean`), and what it leaves unknown is part of P (None: known exactly).

        Examples
        --------
        >>> from bn.logistic import LogisticCause
        >>> c = LogisticCause("xBal_1_1", ("|xOver_1_1|",), (60.0, -2500.0))  # tips at 24 mm
        >>> model = BalanceModel(1, [(c,)], options=SearchOptions(target=0.95))
        >>> a = model.correct_one({"xOff_1": 0.027, "yOff_1": 0.0, "dropOff_1": 0.01})
        >>> a.needs_correction, a.changed, round(a.corrected["xOff_1"], 4), a.p_solution > 0.95
        (True, ('xOff_1',), 0.0227, True)
        >>> plan = {"xOff_1": 0.022, "yOff_1": 0.0, "dropOff_1": 0.01}
        >>> b = model.correct_one(plan, noise="xy=3mm")  # P 0.993 as planned, 0.74 under it
        >>> b.needs_correction, round(b.corrected["xOff_1"], 4), b.p_solution > 0.95
        (True, 0.0188, True)
        """
        noise = noise if noise is None or isinstance(noise, Noise) else parse_noise(noise)
        base = options or self.options_for(noise)
        opts = base.replace(epsilon=epsilon, target=target, noise=noise if options else None)
        given = self.space.parse_values(values, clip)
        last = self.check_evidence(evidence) if evidence else 0
        held = self.check_fixed(fixed) if fixed else ()
        seen = None if observation is None else parse_noise(observation)
        return self._answer(given, held, last, evidence, opts, seen)

    def _answer(self, given, held, last: int, evidence, opts, observation=None) -> BalanceAnswer:
        """One checked action's answer with the options ``opts`` (merged already)."""
        v = self._vector(given)
        p0 = self._p_one(v, held, last, opts.noise, observation)
        corrected, p1, reached, changed = given, p0, True, ()
        if opts.flags(p0):
            best, p1s, ok = self._correct_matrix(v[None, :], held, last, opts, observation)
            corrected = dict(zip(self.treatments, best[0].tolist(), strict=True))
            changed = tuple(t for t in self.treatments if abs(corrected[t] - given[t]) > 1e-12)
            p1, reached = float(p1s[0]), bool(ok[0])
        return BalanceAnswer(
            goal=str(self.goal),
            options=opts,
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
