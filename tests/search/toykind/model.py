"""The toy model: each stage stands with probability sigmoid(w0 + w1 |xOff_k| + w2 |yOff_k| +
w3 dropOff_k), whatever happened below (no history); P(goal) is the product over the stages
not yet known to have stood. A flagged plan is corrected by shrinking its free offsets towards
the centre and its free drops towards the lowest one, by the least factor that reaches the
target (bisection)."""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field, replace
from functools import cached_property
from typing import Any, ClassVar

import numpy as np

from search.core.actions import Treatments, as_evidence, as_names, check_action, check_actions
from search.core.errors import InputError, ModelError
from search.core.goal import Goal
from search.core.noise import exact_only
from search.core.options import HoldsOptions, SearchOptions
from search.core.scene import own_cubes_only
from stackfix.files import atomic_write_text
from stackfix.variables import SUPPORT, treatment_names, treatment_of
from tests.search.toykind import FORMAT

__all__ = ["ToyModel"]


class ToySpace(Treatments):
    """Every treatment, a number in its range (the action is its own state)."""

    def __init__(self, names):
        self.names = tuple(names)
        self.ranges = tuple(SUPPORT[treatment_of(n)] for n in self.names)
        self._pos = {n: i for i, n in enumerate(self.names)}

    def parse_values(self, values, clip=False):
        return check_action(values, self.names, self.ranges, clip)

    def state_of(self, values):
        return tuple(float(values[n]) for n in self.names)

    def states_of(self, values):
        return {n: np.asarray(values[n], dtype=np.float64) for n in self.names}

    def interval_labels(self, state):
        return {n: f"{1000 * v:.2f} mm" for n, v in zip(self.names, state, strict=True)}


@dataclass(frozen=True)
class ToyAnswers:
    p: np.ndarray
    needs: np.ndarray
    reached: np.ndarray
    changed: np.ndarray
    corrected: dict[str, np.ndarray]
    names: tuple[str, ...]
    p_solution: np.ndarray
    support: np.ndarray
    shrink: np.ndarray

    @property
    def any_changed(self):
        return self.changed.any(axis=1)


@dataclass(frozen=True)
class ToyAnswer(HoldsOptions):
    goal: str
    options: SearchOptions
    input: dict[str, float]
    p_current: float
    p_solution: float
    reached: bool
    corrected: dict[str, float]
    changed: tuple[str, ...]
    fixed: tuple[str, ...]
    evidence: dict[str, str]
    shrink: float

    @property
    def needs_correction(self) -> bool:
        return bool(self.options.flags(self.p_current))

    @property
    def explanation(self) -> list[str]:
        if not self.needs_correction:
            return [f"P({self.goal}) = {self.p_current:.3g} > {self.epsilon:g}: no correction."]
        return [
            f"P({self.goal}) = {self.p_current:.3g}: the cubes are too far from the centre or "
            "dropped too high.",
            f"Correction: the free offsets and drops scaled by {self.shrink:.3f}, P = "
            f"{self.p_solution:.3g}.",
        ]

    def table_rows(self):
        rows = [[n, f"{self.input[n]:g}", f"{self.corrected[n]:.6g}"] for n in self.input]
        return ["variable", "input", "corrected"], rows

    def summary(self) -> str:
        return f"current p = {self.p_current:.3f}; expected p = {self.p_solution:.3f}"

    def to_json(self) -> dict[str, Any]:
        labels = ToySpace(tuple(self.input)).interval_labels
        return {
            "goal": self.goal,
            "input": self.input,
            "input_intervals": labels(tuple(self.input.values())),
            "p_current": self.p_current,
            "needs_correction": self.needs_correction,
            "solution_intervals": labels(tuple(self.corrected.values())),
            "p_solution": self.p_solution,
            "reached": self.reached,
            "corrected": self.corrected,
            "changed": list(self.changed),
            "explanation": " ".join(self.explanation),
        }


@dataclass(frozen=True)
class ToyPolicy(HoldsOptions):
    model: ToyModel
    options: SearchOptions
    fixed: tuple[str, ...] = ()
    last: int = 0

    @property
    def space(self):
        return self.model.space

    def answers(self, values, clip=False, *, fixed=None, evidence=None):
        return self.model._answers(values, clip, self.fixed, self.last, self.options)


@dataclass(frozen=True, eq=False)
class ToyModel:
    n_cubes: int
    weights: tuple[float, float, float, float]
    options: SearchOptions = field(default_factory=SearchOptions)
    meta: dict = field(default_factory=dict)

    kind: ClassVar[str] = "toy"

    def __post_init__(self):
        if len(self.weights) != 4 or not np.isfinite(self.weights).all():
            msg = f"a toy model has 4 finite weights, got {self.weights!r}"
            raise ModelError(msg)

    @property
    def treatments(self):
        return treatment_names(self.n_cubes)

    @property
    def goal(self):
        return Goal(f"onTop_{self.n_cubes}", ("1",))

    @cached_property
    def space(self):
        return ToySpace(self.treatments)

    @property
    def fingerprint(self) -> str:
        text = json.dumps({"n": self.n_cubes, "w": list(self.weights)})
        return hashlib.sha256(text.encode()).hexdigest()

    # ------------------------------------------------------------ the file
    def to_json(self):
        return {
            "format": FORMAT,
            "n_cubes": self.n_cubes,
            "weights": list(self.weights),
            "options": self.options.to_json(),
            "meta": self.meta,
            "fingerprint": self.fingerprint,
        }

    def save(self, path):
        atomic_write_text(path, json.dumps(self.to_json()) + "\n")

    @classmethod
    def from_json(cls, obj, source):
        try:
            model = cls(
                int(obj["n_cubes"]),
                tuple(float(w) for w in obj["weights"]),
                SearchOptions.from_json(obj.get("options")),
                dict(obj.get("meta") or {}),
            )
        except (KeyError, TypeError, ValueError) as exc:
            msg = f"{source}: malformed toy model ({exc})"
            raise ModelError(msg) from None
        if obj.get("fingerprint") != model.fingerprint:
            msg = f"{source}: content does not match its fingerprint"
            raise ModelError(msg)
        return model

    # ------------------------------------------------------------ P(goal)
    def stage_p(self, vals, k):
        w0, wx, wy, wd = self.weights
        z = w0 + wx * np.abs(vals[f"xOff_{k}"]) + wy * np.abs(vals[f"yOff_{k}"])
        return 1.0 / (1.0 + np.exp(-(z + wd * vals[f"dropOff_{k}"])))

    def p_values(self, vals, last=0):
        p = np.ones(np.shape(vals["xOff_1"]))
        for k in range(last + 1, self.n_cubes + 1):
            p = p * self.stage_p(vals, k)
        return p

    def _last(self, evidence):
        ev = as_evidence(evidence)
        stood = [int(n.split("_")[1]) for n, v in ev.items() if v == "1"]
        unknown = [n for n in ev if n not in {f"onTop_{k}" for k in range(1, self.n_cubes)}]
        if unknown or any(v != "1" for v in ev.values()):
            msg = f"a toy model takes evidence onTop_j=1 for j < {self.n_cubes}, got {ev}"
            raise InputError(msg)
        return max(stood, default=0)

    def _fixed(self, fixed):
        names = as_names(fixed, "fixed variable")
        unknown = [n for n in names if n not in self.treatments]
        if unknown:
            msg = f"unknown fixed variable(s) {unknown}"
            raise InputError(msg)
        return names

    def p_of(self, states, evidence=None):
        return self.p_values(self.space.states_of(states), self._last(evidence))

    # ------------------------------------------------------------ answers
    def _answers(self, values, clip, fixed, last, options):
        ranges = [self.space.ranges[i] for i in range(len(self.treatments))]
        vals = check_actions(values, self.treatments, ranges, clip)
        n = len(np.atleast_1d(vals["xOff_1"]))
        vals = {k: np.broadcast_to(np.atleast_1d(v), (n,)).astype(float) for k, v in vals.items()}
        p = self.p_values(vals, last)
        needs = options.flags(p)

        def scaled(s):
            out = {}
            for t, v in vals.items():
                lo = SUPPORT["dropOff"][0] if treatment_of(t) == "dropOff" else 0.0
                out[t] = v if t in fixed else lo + s * (v - lo)
            return out

        a, z = np.zeros(n), np.ones(n)  # a: reaches (or 0), z: does not (or 1)
        for _ in range(40):
            mid = 0.5 * (a + z)
            ok = options.reaches(self.p_values(scaled(mid), last))
            a, z = np.where(ok, mid, a), np.where(ok, z, mid)
        s = np.where(needs, a, 1.0)
        corrected = scaled(s)
        p_solution = self.p_values(corrected, last)
        changed = np.stack([~np.isclose(corrected[t], vals[t], atol=1e-12) for t in vals], 1)
        reached = ~needs | options.reaches(p_solution)
        support = np.full(n, -1)
        return ToyAnswers(p, needs, reached, changed, corrected, self.treatments, p_solution,
                          support, s)  # fmt: skip

    def policy(
        self, options=None, *, fixed=None, evidence=None, build=None, progress=None,
        observation=None,
    ):  # fmt: skip
        exact_only(observation, "a toy model", "--observation-noise")
        opts = options or self.options
        exact_only(opts.noise, "a toy model")
        return ToyPolicy(self, opts, self._fixed(fixed), self._last(evidence))

    def options_for(self, noise):
        exact_only(noise, "a toy model")
        return self.options

    def query_options(self, query):
        return query.options(self.options_for(query.noise))

    def answers(self, values, clip=False, *, fixed=None, evidence=None):
        return self.policy(fixed=fixed, evidence=evidence).answers(values, clip)

    def check(self, query):
        if query.method != "exact":
            msg = "a toy model computes exact answers only"
            raise InputError(msg)
        self.policy(self.query_options(query), fixed=query.fixed, evidence=query.evidence)

    def predict(self, state, query):
        vals = dict(zip(self.treatments, state, strict=True))
        return {"p": float(self.p_of(vals, query.evidence)), "evidence": dict(query.evidence or {})}

    def correct(self, values, query):
        self.check(query)
        opts = self.query_options(query)
        given = self.space.parse_values(values, query.clip)
        fixed, last = self._fixed(query.fixed), self._last(query.evidence)
        ans = self._answers(given, False, fixed, last, opts)
        corrected = {t: float(ans.corrected[t][0]) for t in self.treatments}
        return ToyAnswer(
            goal=str(self.goal), options=opts, input=given, p_current=float(ans.p[0]),
            p_solution=float(ans.p_solution[0]), reached=bool(ans.reached[0]),
            corrected=corrected, changed=tuple(t for t, c in zip(self.treatments,
            ans.changed[0], strict=True) if c), fixed=fixed,
            evidence=dict(query.evidence or {}), shrink=float(ans.shrink[0]),
        )  # fmt: skip

    def outside(self, names=None, scene=None, noise=None):
        return []

    def with_table(self, table):
        msg = "a toy model answers directly; it has no lookup table"
        raise InputError(msg)

    def at(self, names=None, scene=None):
        """For a tower of another height: the same weights, each cube on its own."""
        own_cubes_only(self.kind, scene)
        n = len(names) // 3 if names else self.n_cubes
        if names is not None and n and set(names) == set(treatment_names(n)) and n != self.n_cubes:
            return replace(self, n_cubes=n)
        return self
