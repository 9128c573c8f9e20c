"""Names and ``NAME=VALUE`` pairs as a user writes them, each name at most once.

Every command line of the distribution reads its lists through here (an action's values, the
evidence, the fixed variables, interval counts, a tower to render, distribution overrides), so
that one rule holds everywhere: a name given twice is refused, naming both values, never
silently replaced by the last one. Standard library only.
"""

from __future__ import annotations

from collections.abc import Iterable

__all__ = ["parse_assignments", "parse_names"]


def _refuse(error: type[Exception], msg: str):
    raise error(msg)


def parse_assignments(
    items: Iterable[str] | None,
    *,
    what: str = "value",
    example: str = "xOff_1=0.02",
    split: bool = True,
    error: type[Exception] = ValueError,
) -> dict[str, str]:
    """``NAME=VALUE`` pairs as a dict of texts, each name once.

    Parameters
    ----------
    items
        The pairs; with ``split`` each item may also be a comma-separated list of them.
    what
        How a message names a pair (``"value"``, ``"evidence"``, ...).
    example
        A well-formed pair, shown when one is malformed.
    split
        Split items at commas (off for values that hold commas, e.g. ``normal(0,0.01)``).
    error
        The exception to raise (a domain error of the caller's package).

    Returns
    -------
    dict
        Name -> value text (stripped), in the order given.

    Raises
    ------
    error
        For a pair without ``=``, an empty name or value, or a name given twice.

    Examples
    --------
    >>> parse_assignments(["xOff_1=0.02,yOff_1=0", "dropOff_1=0.01"])
    {'xOff_1': '0.02', 'yOff_1': '0', 'dropOff_1': '0.01'}
    >>> parse_assignments(["xOff_1=0.02", "xOff_1=0.03"])
    Traceback (most recent call last):
    ...
    ValueError: value for 'xOff_1' given twice ('0.02' and '0.03')
    """
    out: dict[str, str] = {}
    for item in items or ():
        for part in str(item).split(",") if split else [str(item)]:
            part = part.strip()
            if not part and split:
                continue
            name, sep, value = part.partition("=")
            name, value = name.strip(), value.strip()
            if not sep or not name or not value:
                _refuse(error, f"{what} {part!r} must look like NAME=VALUE, e.g. {example}")
            if name in out:
                _refuse(error, f"{what} for {name!r} given twice ({out[name]!r} and {value!r})")
            out[name] = value
    return out


def parse_names(
    items: Iterable[str] | None, *, what: str = "variable", error: type[Exception] = ValueError
) -> list[str]:
    """Names from items that may be comma-separated lists, each name once.

    Examples
    --------
    >>> parse_names(["xOff_1,yOff_1", "dropOff_1"])
    ['xOff_1', 'yOff_1', 'dropOff_1']
    >>> parse_names(["xOff_1", "xOff_1"], what="fixed variable")
    Traceback (most recent call last):
    ...
    ValueError: fixed variable 'xOff_1' given twice
    """
    out: list[str] = []
    for item in items or ():
        for name in (n.strip() for n in str(item).split(",")):
            if not name:
                continue
            if name in out:
                _refuse(error, f"{what} {name!r} given twice")
            out.append(name)
    return out
