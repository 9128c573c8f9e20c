"""The goal of a correction: an outcome variable and the levels that count as success.

``onTop_1 = 1`` for a single stack, ``onTop_3 = 1`` for a three-cube tower (the paper's
``X_goal``). Parsing and printing live here so the model, the table and the CLI agree on the
text form ``NAME=LEVEL[|LEVEL...]``.
"""

from __future__ import annotations

from dataclasses import dataclass

from search.core.errors import InputError

__all__ = ["Goal", "parse_goal"]


@dataclass(frozen=True)
class Goal:
    """Success means ``variable`` takes one of ``levels`` (level labels, e.g. ``("1",)``)."""

    variable: str
    levels: tuple[str, ...] = ("1",)

    def __post_init__(self) -> None:
        if not self.variable or not self.levels:
            msg = (
                "a goal needs a variable and at least one level, got "
                f"{self.variable!r}={self.levels!r}"
            )
            raise InputError(msg)

    def __str__(self) -> str:
        return f"{self.variable} = {'|'.join(self.levels)}"

    def to_json(self) -> dict:
        return {"variable": self.variable, "levels": list(self.levels)}

    @classmethod
    def from_json(cls, obj) -> Goal:
        try:
            return cls(str(obj["variable"]), tuple(str(v) for v in obj["levels"]))
        except (KeyError, TypeError) as exc:
            msg = f"goal must be {{'variable': ..., 'levels': [...]}}, got {obj!r}"
            raise InputError(msg) from exc


def parse_goal(text: str) -> Goal:
    """A goal from text: ``NAME=LEVEL``, or ``NAME=LEVEL|LEVEL`` for several levels.

    Parameters
    ----------
    text
        The goal, e.g. ``"onTop_3=1"``.

    Returns
    -------
    Goal

    Examples
    --------
    >>> parse_goal("onTop_3=1")
    Goal(variable='onTop_3', levels=('1',))
    """
    name, sep, value = text.partition("=")
    name, value = name.strip(), value.strip()
    if not sep or not name or not value:
        msg = f"goal {text!r} must look like NAME=LEVEL, e.g. onTop_3=1"
        raise InputError(msg)
    return Goal(name, tuple(v.strip() for v in value.split("|") if v.strip()))
