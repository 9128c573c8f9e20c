"""How a correction model is learned, as one typed value: :class:`LearnConfig`.

Every option of :func:`search.learn` is a field of this frozen dataclass; ``stackfix learn``,
``stackfix choose``, the held-out selection and the experiment drivers build one, and the
learned model records it from itself (:meth:`LearnConfig.to_json` is
:func:`dataclasses.asdict`), so no option can be accepted and then ignored: a field either
changes what is learned or is refused when it cannot (``candidates`` without the supervised
discretization, ``stage_aware`` for a single cube). The defaults reproduce the paper.

The fields beyond the paper:

* ``discretization``: ``"interval"`` (equal widths, bnlearn's) or ``"supervised"`` (breaks
  that tell the most about the tower's outcome, see :func:`bn.supervised_breaks`; the target
  is the stage at which the tower fell, 0 if it stands), with ``candidates`` breaks tried per
  variable;
* ``stage_aware``: the CI tests that involve ``onTop_k`` use only the towers that reached stage
  k (where ``onTop_{k-1} = 1``). A tower that fell earlier has ``onTop_k = 0`` whatever cube
  k's offsets were, so those rows only add degrees of freedom; the chain arcs
  ``onTop_{k-1} -> onTop_k`` are known (a fallen tower stays fallen) and whitelisted;
* ``structure_intervals``: learn the structure on coarser quantile intervals (bnlearn's, e.g.
  the paper's counts: more power per test, and breaks that resolve the middle of each offset)
  and fit the parameters on the finer ``intervals``;
* ``max_sx``: the largest conditioning set PC-stable tries (bnlearn's ``max.sx``). An x2 test
  given five variables has thousands of degrees of freedom and no power at a few hundred
  thousand towers, so PC would drop a real arc (xOff_1 -> onTop_3) on such a test;
* ``balance``: a tower stands after cube k only if it stood before and it balances along x and
  along y (and, if the drop height matters, it survives the drop). The CPT of ``onTop_k`` is
  then the AND of ``onTop_{k-1}`` and one latent cause per kind of treatment parent
  (``xOk_k`` over the xOff parents, ``yOk_k``, ``dropOk_k``), fitted by EM
  (:func:`bn.fit_and_gate`): two 3-dimensional tables instead of one 6-dimensional one.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass, fields, replace
from typing import Any

from bn import MAX_CANDIDATES
from search.core.errors import InputError
from search.core.experiments import DEFAULT_EXPERIMENT, experiment_of
from search.core.goal import Goal
from search.core.structure import check_alpha, check_max_sx
from stackfix.assignments import parse_assignments
from stackfix.variables import CUBE_TREATMENTS

__all__ = [
    "DISCRETIZATIONS",
    "SUPERVISED_CANDIDATES",
    "LearnConfig",
    "default_intervals",
    "parse_intervals",
]

#: The ways of cutting a treatment's range into intervals (see :func:`bn.discretize`).
DISCRETIZATIONS = ("quantile", "interval", "supervised")
#: Candidate breaks per variable of the supervised discretization unless told otherwise.
SUPERVISED_CANDIDATES = 100
#: The most intervals of one treatment: a model's table holds every combination of them, and
#: the experiments' choices use 3 to 20.
MAX_INTERVALS = 1000


def default_intervals(experiment: str) -> dict[str, int]:
    """The paper's interval count of every treatment variable of an experiment.

    Parameters
    ----------
    experiment
        ``"e1"`` (one cube) or ``"e2"`` (a three-cube tower).

    Returns
    -------
    dict
        Treatment variable -> number of intervals (e1: 5/5/3; e2: 5/5/3 for cubes 1-2 and
        3/3/3 for cube 3).

    Examples
    --------
    >>> default_intervals("e1")
    {'xOff_1': 5, 'yOff_1': 5, 'dropOff_1': 3}
    """
    return dict(experiment_of(experiment).intervals)


def parse_intervals(text: str | None, experiment: str) -> dict[str, int]:
    """Interval counts from text: the paper's, with some overridden.

    Parameters
    ----------
    text
        ``"xOff=4,dropOff_2=5"``: a kind sets the variable of every cube, a full name one
        variable (full names win over kinds regardless of order); empty or None: the paper's.
    experiment
        The experiment whose treatment variables are meant.

    Returns
    -------
    dict
        Every treatment variable -> its interval count.

    Raises
    ------
    InputError
        For an unknown name, a count below 2, or a name given twice.

    Examples
    --------
    >>> parse_intervals("xOff=4,dropOff_1=2", "e1")
    {'xOff_1': 4, 'yOff_1': 5, 'dropOff_1': 2}
    """
    out = default_intervals(experiment)
    by_kind: dict[str, int] = {}
    by_name: dict[str, int] = {}
    counts = parse_assignments(
        [text or ""], what="interval count", example="xOff=5", error=InputError
    )
    for name, value in counts.items():
        try:
            k = int(value)
        except ValueError:
            k = None
        if k is None or not 2 <= k <= MAX_INTERVALS:
            msg = (
                f"interval count '{name}={value}' must look like NAME=K with K in "
                f"[2, {MAX_INTERVALS}], e.g. xOff=5"
            )
            raise InputError(msg)
        if name in CUBE_TREATMENTS:
            by_kind[name] = k
        elif name in out:
            by_name[name] = k
        else:
            msg = (
                f"unknown variable {name!r} in --intervals; known: {list(CUBE_TREATMENTS)} or "
                f"{list(out)}"
            )
            raise InputError(msg)
    for var in out:
        kind = var.rsplit("_", 1)[0]
        out[var] = by_name.get(var, by_kind.get(kind, out[var]))
    return out


@dataclass(frozen=True)
class LearnConfig:
    """Every choice :func:`search.learn` makes, checked when it is made.

    Each field is checked on its own (:meth:`check`) and against the others when the
    configuration is made; the defaults (None: the paper's) are resolved then, so that the
    record a model keeps (:meth:`to_json`) says exactly what was learned.

    Parameters
    ----------
    experiment
        ``"e1"`` or ``"e2"``: the towers' height and the paper's interval counts.
    intervals
        Treatment variable -> interval count; None: the paper's (:func:`default_intervals`).
    discretization
        One of :data:`DISCRETIZATIONS`.
    candidates
        Candidate breaks per variable of the supervised discretization (None: 100); refused
        with the other discretizations, where it would change nothing.
    structure_intervals
        Learn the structure on these quantile interval counts (None: on ``intervals``).
    alpha
        PC-stable's significance level, in (0, 1).
    max_sx
        The largest conditioning set PC-stable tries (None: no limit).
    iss
        BDeu's imaginary sample size (> 0).
    goal
        Success; None: the last cube's ``onTop = 1``.
    stage_aware
        Test each ``onTop_k`` on the towers that reached stage k (towers only).
    balance
        Fit each ``onTop_k`` as the AND of ``onTop_(k-1)`` and latent balance causes.

    Examples
    --------
    >>> cfg = LearnConfig("e1", discretization="supervised")
    >>> cfg.candidates, cfg.goal.variable, cfg.intervals["dropOff_1"]
    (100, 'onTop_1', 3)
    >>> LearnConfig.from_json(cfg.to_json()) == cfg
    True
    >>> LearnConfig("e1", candidates=50)
    Traceback (most recent call last):
    ...
    search.core.errors.InputError: candidates=50 applies to the supervised discretization only
    """

    experiment: str = DEFAULT_EXPERIMENT
    intervals: Mapping[str, int] | None = None
    discretization: str = "quantile"
    candidates: int | None = None
    structure_intervals: Mapping[str, int] | None = None
    alpha: float = 0.05
    max_sx: int | None = None
    iss: float = 1.0
    goal: Goal | None = None
    stage_aware: bool = False
    balance: bool = False

    def __post_init__(self) -> None:
        for f in fields(self):
            if f.name not in ("intervals", "structure_intervals", "goal", "candidates"):
                object.__setattr__(self, f.name, self.check(f.name, getattr(self, f.name)))
        exp = experiment_of(self.experiment)
        treatments, outcomes = exp.treatments, exp.outcomes
        intervals = exp.intervals if self.intervals is None else self.intervals
        object.__setattr__(self, "intervals", _counts("intervals", intervals, treatments))
        if self.structure_intervals is not None:
            coarse = _counts("structure_intervals", self.structure_intervals, treatments)
            object.__setattr__(self, "structure_intervals", coarse)
        if self.discretization == "supervised":
            k = SUPERVISED_CANDIDATES if self.candidates is None else self.candidates
            if isinstance(k, bool) or not isinstance(k, int) or not 2 <= k <= MAX_CANDIDATES:
                msg = f"candidates={k!r}: expected a whole number in [2, {MAX_CANDIDATES}]"
                raise InputError(msg)
            object.__setattr__(self, "candidates", k)
        elif self.candidates is not None:
            msg = f"candidates={self.candidates!r} applies to the supervised discretization only"
            raise InputError(msg)
        goal = self.goal or Goal(outcomes[-1], ("1",))
        if not isinstance(goal, Goal):
            msg = f"goal={goal!r}: expected a search.Goal"
            raise InputError(msg)
        if goal.variable not in outcomes:
            msg = f"goal {goal} is not an outcome of experiment {self.experiment!r}: {outcomes}"
            raise InputError(msg)
        object.__setattr__(self, "goal", goal)
        if self.stage_aware and len(outcomes) < 2:
            msg = (
                f"stage_aware needs towers of two cubes or more; experiment "
                f"{self.experiment!r} has {len(outcomes)}"
            )
            raise InputError(msg)

    @classmethod
    def check(cls, name: str, value: Any) -> Any:
        """One field's value on its own (the checks that need no other field).

        The command line checks an option with it before any work is done; a configuration
        checks every field with it when it is made.

        Parameters
        ----------
        name, value
            A field of :class:`LearnConfig` and the value proposed for it.

        Returns
        -------
        object
            The value, normalised (``alpha`` and ``iss`` as floats); a refused value is an
            :class:`InputError` naming the field, the value and what was expected.

        Examples
        --------
        >>> LearnConfig.check("alpha", 0.01)
        0.01
        >>> LearnConfig.check("alpha", 2)
        Traceback (most recent call last):
        ...
        search.core.errors.InputError: alpha=2 is not in the open interval (0, 1)
        """
        if name == "experiment":
            if not isinstance(value, str):
                msg = f"experiment={value!r}: expected a name such as 'e1'"
                raise InputError(msg)
            experiment_of(value)
            return value
        if name == "discretization":
            if value not in DISCRETIZATIONS:
                msg = f"unknown discretization {value!r}; known: {list(DISCRETIZATIONS)}"
                raise InputError(msg)
            return value
        if name == "alpha":
            return check_alpha(value)
        if name == "iss":
            if not _number(value) or not value > 0:
                msg = f"iss={value!r}: expected a positive number"
                raise InputError(msg)
            return float(value)
        if name == "max_sx":
            return check_max_sx(value)
        if name in ("stage_aware", "balance") and not isinstance(value, bool):
            msg = f"{name}={value!r}: expected True or False"
            raise InputError(msg)
        return value

    def replace(self, **changes) -> LearnConfig:
        """A copy with some fields changed, checked as a new configuration.

        Examples
        --------
        >>> LearnConfig("e1").replace(alpha=0.01).alpha
        0.01
        """
        return replace(self, **changes)

    def first_cube(self) -> LearnConfig:
        """The same choices for cube 1 alone: a one-cube model (experiment e1) of the first
        stacking action, with cube 1's interval counts and no stage-aware tests.

        Examples
        --------
        >>> LearnConfig("e2", balance=True).first_cube().intervals
        {'xOff_1': 5, 'yOff_1': 5, 'dropOff_1': 3}
        """

        def cube1(counts):
            return None if counts is None else {t: k for t, k in counts.items() if t.endswith("_1")}

        return replace(
            self,
            experiment="e1",
            intervals=cube1(self.intervals),
            structure_intervals=cube1(self.structure_intervals),
            goal=None,
            stage_aware=False,
        )

    def to_json(self) -> dict[str, Any]:
        """Every field, as :func:`dataclasses.asdict` gives it (the record a model keeps).

        Examples
        --------
        >>> sorted(LearnConfig("e1").to_json())[:3]
        ['alpha', 'balance', 'candidates']
        """
        out = asdict(self)
        out["goal"] = self.goal.to_json()
        return out

    @classmethod
    def from_json(cls, obj: Mapping[str, Any]) -> LearnConfig:
        """The configuration of a record (:meth:`to_json`, or a model's ``meta``).

        Keys that are not fields (a model's row counts, arcs, ...) are left out.

        Examples
        --------
        >>> LearnConfig.from_json({"experiment": "e1", "alpha": 0.01, "n_rows": 100}).alpha
        0.01
        """
        if not isinstance(obj, Mapping):
            msg = f"a learning configuration must be an object, got {type(obj).__name__}"
            raise InputError(msg)
        names = {f.name for f in fields(cls)}
        kw = {k: v for k, v in obj.items() if k in names}
        if kw.get("goal") is not None and not isinstance(kw["goal"], Goal):
            kw["goal"] = Goal.from_json(kw["goal"])
        return cls(**kw)


def _number(value) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


def _counts(name: str, counts, treatments) -> dict[str, int]:
    if not isinstance(counts, Mapping) or set(counts) != set(treatments):
        got = sorted(counts) if isinstance(counts, Mapping) else counts
        msg = f"{name} must list exactly {list(treatments)}, got {got!r}"
        raise InputError(msg)
    out = {}
    for t in treatments:
        k = counts[t]
        if isinstance(k, bool) or not isinstance(k, int) or not 2 <= k <= MAX_INTERVALS:
            msg = (
                f"{name}[{t!r}]={k!r}: expected a whole number of intervals in [2, {MAX_INTERVALS}]"
            )
            raise InputError(msg)
        out[t] = k
    return out
