"""Search options shared by the model path and the table path, and the rules that flag a plan
and that say when a correction succeeds.

Two thresholds: a plan is *flagged* when its success probability is not above ``epsilon`` (0.8,
the paper's): :meth:`SearchOptions.flags` is that rule, and every place that decides whether a
plan needs a correction asks it. A flagged plan is corrected to the closest state with
``p > target`` (``target >= epsilon``; target = epsilon is the paper's rule) whose CPT cells rest
on at least ``min_support`` training rows (BDeu with iss 1 makes a cell with one tower look
certain): :meth:`SearchOptions.reaches` (:func:`reaches` for a bare target) is that success
rule. The tie-break picks among equally close corrections. A model file stores its chosen
:class:`SearchOptions`, so a table built from it with no further options is the table used in
the results.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields
from enum import StrEnum
from typing import Any

from search.core.errors import InputError
from search.core.noise import Noise, parse_noise

__all__ = ["DEFAULT_EPSILON", "HoldsOptions", "SearchOptions", "TieBreak", "reaches"]

DEFAULT_EPSILON = 0.8  # the paper's threshold in its Table 6 examples


class TieBreak(StrEnum):
    """Which of several equally close successful states is the answer."""

    FIRST = "first"  # the paper's: the first one the BFS finds
    BEST = "best"  # the highest success probability (then first found)

    @classmethod
    def parse(cls, value) -> TieBreak:
        """The tie-break named ``value``.

        Examples
        --------
        >>> TieBreak.parse("best")
        <TieBreak.BEST: 'best'>
        """
        try:
            return cls(value)
        except ValueError:
            msg = f"unknown tie-break {value!r}; known: {[t.value for t in cls]}"
            raise InputError(msg) from None


def reaches(p, target: float):
    """The success rule: a p reaches the target when it is above it (``p > target``).

    An undefined p (NaN) reaches nothing. :meth:`SearchOptions.reaches` is this rule at the
    options' target; the compiled balance kernels (:mod:`search.balance.kernels`) write the
    same comparison inline.

    Parameters
    ----------
    p
        One success probability, or an array of them.
    target
        The correction target.

    Returns
    -------
    bool or numpy.ndarray
        ``p > target``, elementwise for an array.

    Examples
    --------
    >>> import numpy as np
    >>> reaches(0.9, 0.9), reaches(np.array([0.85, 0.95, np.nan]), 0.9)
    (False, array([False,  True, False]))
    """
    if isinstance(p, int | float):
        return p > target
    import numpy as np

    return np.asarray(p) > target


def _open_unit(name: str, value) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        msg = f"{name}={value!r} is not a number in the open interval (0, 1)"
        raise InputError(msg) from None
    if isinstance(value, bool) or not (math.isfinite(x) and 0 < x < 1):
        msg = f"{name}={value!r} is not in the open interval (0, 1)"
        raise InputError(msg)
    return x


@dataclass(frozen=True)
class SearchOptions:
    """Flag threshold, correction target, least support of a target, tie-break rule.

    Parameters
    ----------
    epsilon
        A plan with ``p <= epsilon`` is flagged (corrected); in (0, 1).
    target
        A flagged plan is corrected to a state with ``p > target``; in ``[epsilon, 1)``.
        None: epsilon (the paper's single threshold).
    min_support
        A correction's CPT cells rest on at least this many training rows.
    tie_break
        Among equally close corrections, the first found or the best.
    noise
        The robot's execution noise the answers hold under (:class:`search.Noise`; none by
        default): P(goal) is the expectation over the executed action, and a correction
        reaches its target under the noise. Only the balance model answers under noise.

    Examples
    --------
    >>> opts = SearchOptions(epsilon=0.8, target=0.9)
    >>> opts.flags(0.8), opts.flags(0.85), opts.reaches(0.9), opts.reaches(0.95)
    (True, False, False, True)
    >>> SearchOptions(epsilon=0.8, target=0.7)
    Traceback (most recent call last):
    ...
    search.core.errors.InputError: target must be in [epsilon, 1) = [0.8, 1), got 0.7
    """

    epsilon: float = DEFAULT_EPSILON
    target: float | None = None  # None: epsilon (the paper's single threshold)
    min_support: int = 0
    tie_break: TieBreak = TieBreak.FIRST
    noise: Noise = Noise()

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name == "target" and value is None:
                value = self.epsilon
            object.__setattr__(self, f.name, self.check(f.name, value))
        if not self.epsilon <= self.target:
            msg = f"target must be in [epsilon, 1) = [{self.epsilon:g}, 1), got {self.target!r}"
            raise InputError(msg)

    @staticmethod
    def check(name: str, value: Any) -> Any:
        """One option's value on its own (the target's bound by epsilon is checked with both).

        Parameters
        ----------
        name
            ``"epsilon"``, ``"target"``, ``"min_support"``, ``"tie_break"`` or ``"noise"``.
        value
            Its proposed value.

        Returns
        -------
        object
            The value normalised (a float, an int, a :class:`TieBreak`, a :class:`Noise`).

        Raises
        ------
        InputError
            Naming the option, the value and what was expected.

        Examples
        --------
        >>> SearchOptions.check("epsilon", "0.5")
        0.5
        >>> SearchOptions.check("epsilon", 1.5)
        Traceback (most recent call last):
        ...
        search.core.errors.InputError: epsilon=1.5 is not in the open interval (0, 1)
        """
        if name in ("epsilon", "target"):
            return _open_unit(name, value)
        if name == "min_support":
            if isinstance(value, bool) or not isinstance(value, int) or value < 0:
                msg = f"min_support must be an integer >= 0, got {value!r}"
                raise InputError(msg)
            return value
        if name == "tie_break":
            return TieBreak.parse(value)
        if name == "noise":
            if isinstance(value, Noise):  # checked when it was made
                return value
            return Noise.from_json(value) if isinstance(value, dict) else parse_noise(value)
        msg = f"unknown search option {name!r}"
        raise InputError(msg)

    def flags(self, p):
        """The flag rule: a plan is flagged when its p is not above epsilon.

        An undefined p (NaN: evidence of probability zero) is flagged too.

        Parameters
        ----------
        p
            One success probability, or an array of them.

        Returns
        -------
        bool or numpy.ndarray
            ``not p > epsilon``, elementwise for an array.

        Examples
        --------
        >>> import numpy as np
        >>> SearchOptions(epsilon=0.5).flags(np.array([0.2, 0.5, 0.7, np.nan]))
        array([ True,  True, False,  True])
        """
        if isinstance(p, int | float):
            return not p > self.epsilon
        import numpy as np

        return ~(np.asarray(p) > self.epsilon)

    def reaches(self, p):
        """The success rule: a correction reaches the target when its p is above it.

        An undefined p (NaN) reaches nothing (:func:`reaches` at this target).

        Parameters
        ----------
        p
            One success probability, or an array of them.

        Returns
        -------
        bool or numpy.ndarray
            ``p > target``, elementwise for an array.

        Examples
        --------
        >>> import numpy as np
        >>> SearchOptions(epsilon=0.5, target=0.9).reaches(np.array([0.5, 0.9, 0.95, np.nan]))
        array([False, False,  True, False])
        """
        return reaches(p, self.target)

    def replace(self, **changes) -> SearchOptions:
        """A copy with some options changed (``None`` values keep the current one).

        Only the changed values are checked (this record's own were checked when it was
        made); a target that followed epsilon keeps following it when epsilon changes.

        Examples
        --------
        >>> SearchOptions().replace(epsilon=0.6, min_support=None).target
        0.6
        >>> SearchOptions().replace(epsilon=2)
        Traceback (most recent call last):
        ...
        search.core.errors.InputError: epsilon=2 is not in the open interval (0, 1)
        """
        return self._merged({k: self.check(k, v) for k, v in changes.items() if v is not None})

    def _merged(self, checked: dict[str, Any]) -> SearchOptions:
        """A copy with the values ``checked`` in place of this record's: values already
        normalised by :meth:`check` (by :meth:`replace`, or a :class:`search.Query`'s), so that
        one option given once is checked once on its way from the command line to the kernel.
        Only the bound of the target by epsilon is checked again. Not for values from
        elsewhere: nothing else of them is checked here.

        Examples
        --------
        >>> SearchOptions(epsilon=0.5, target=0.9)._merged({"epsilon": 0.7}).target
        0.9
        >>> SearchOptions(epsilon=0.5, target=0.9)._merged({"epsilon": 0.95})
        Traceback (most recent call last):
        ...
        search.core.errors.InputError: target must be in [epsilon, 1) = [0.95, 1), got 0.9
        """
        if not checked:
            return self
        values = {f.name: getattr(self, f.name) for f in fields(self)}
        if "epsilon" in checked and "target" not in checked and self.target == self.epsilon:
            values["target"] = checked["epsilon"]  # a target that followed epsilon follows it
        values |= checked
        if not values["epsilon"] <= values["target"]:
            msg = (
                f"target must be in [epsilon, 1) = [{values['epsilon']:g}, 1), "
                f"got {values['target']!r}"
            )
            raise InputError(msg)
        out = object.__new__(SearchOptions)
        for name, value in values.items():
            object.__setattr__(out, name, value)
        return out

    def to_json(self) -> dict:
        """Every option, as :func:`dataclasses.asdict` gives it (the tie-break by name; the
        noise only when there is one, so that the records of noise-free options keep their
        form).

        Examples
        --------
        >>> SearchOptions().to_json()
        {'epsilon': 0.8, 'target': 0.8, 'min_support': 0, 'tie_break': 'first'}
        >>> SearchOptions(noise="xy=2mm").to_json()["noise"]
        {'xy': 0.002, 'drop': 0.0}
        """
        out = asdict(self) | {"tie_break": self.tie_break.value, "noise": self.noise.to_json()}
        if self.noise.is_zero:
            del out["noise"]
        return out

    @classmethod
    def from_json(cls, obj) -> SearchOptions:
        """The options of a record (:meth:`to_json`); None gives the defaults.

        Examples
        --------
        >>> SearchOptions.from_json({"epsilon": 0.7}).target
        0.7
        """
        if obj is None:
            return cls()
        if not isinstance(obj, dict):
            msg = f"search options must be an object, got {type(obj).__name__}"
            raise InputError(msg)
        unknown = sorted(set(obj) - {f.name for f in fields(cls)})
        if unknown:
            msg = f"unknown search option(s) {unknown}"
            raise InputError(msg)
        return cls(**obj)


class HoldsOptions:
    """What an answer, a lookup table or a policy answers with, read from its ``options`` (a
    :class:`SearchOptions`): the one place these views are written.

    Examples
    --------
    >>> class Answer(HoldsOptions):
    ...     options = SearchOptions(epsilon=0.7, target=0.9)
    >>> Answer().epsilon, Answer().target, Answer().min_support, Answer().noise.is_zero
    (0.7, 0.9, 0, True)
    """

    @property
    def epsilon(self) -> float:
        """The flag threshold."""
        return self.options.epsilon

    @property
    def target(self) -> float:
        """The correction target."""
        return self.options.target

    @property
    def min_support(self) -> int:
        """The least training rows behind a correction's cells."""
        return self.options.min_support

    @property
    def tie_break(self) -> TieBreak:
        """The rule among equally close corrections."""
        return self.options.tie_break

    @property
    def noise(self) -> Noise:
        """The execution noise the answers hold under."""
        return self.options.noise
