"""The robot's execution noise: how far an executed action lands from the planned one.

A robot places a cube with an error of a millimetre or two. :class:`Noise` is the model of
that error the queries take into account (``--noise xy=2mm,drop=1mm``) and the closed loop
executes (``--execution-noise``): every executed ``xOff_i`` and ``yOff_i`` is the planned value
plus an independent Gaussian error of standard deviation ``xy``, every ``dropOff_i`` plus one of
standard deviation ``drop``, and a cube is never released below the floor of the drop range
(5 mm; an executed drop below it is the floor). A cube already placed has no error left: its
executed values are observed.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Any

from search.core.errors import InputError
from stackfix.variables import SUPPORT

__all__ = [
    "DROP_FLOOR",
    "MAX_SD",
    "Noise",
    "exact_only",
    "parse_noise",
    "posterior_mean",
    "posterior_sd",
]

#: The largest standard deviation accepted (m): half a cube face.
MAX_SD = 0.025
#: Executed drops are clipped at the drop range's lower end (m).
DROP_FLOOR = SUPPORT["dropOff"][0]

_UNITS = {"mm": 1e-3, "cm": 1e-2, "m": 1.0, "": 1.0}
_PART = re.compile(r"^\s*(xy|drop)\s*=\s*([^=,]*?)\s*(mm|cm|m)?\s*$")


@dataclass(frozen=True)
class Noise:
    """Standard deviations (m) of the executed offsets and drops.

    Parameters
    ----------
    xy
        Of every executed ``xOff_i`` and ``yOff_i``.
    drop
        Of every executed ``dropOff_i`` (clipped at :data:`DROP_FLOOR`).

    Examples
    --------
    >>> n = Noise(xy=0.002, drop=0.001)
    >>> n.label(), n.is_zero
    ('xy=2mm,drop=1mm', False)
    >>> Noise().label()
    'none'
    >>> Noise(xy=0.2)
    Traceback (most recent call last):
    ...
    search.core.errors.InputError: noise xy=0.2 m is not in [0, 0.025] m (half a cube face)
    """

    xy: float = 0.0
    drop: float = 0.0

    def __post_init__(self) -> None:
        for name in ("xy", "drop"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | float):
                msg = f"noise {name}={value!r} is not a number (m)"
                raise InputError(msg)
            if not (math.isfinite(value) and 0.0 <= value <= MAX_SD):
                msg = f"noise {name}={value!r} m is not in [0, {MAX_SD:g}] m (half a cube face)"
                raise InputError(msg)
            object.__setattr__(self, name, float(value))

    @property
    def is_zero(self) -> bool:
        return self.xy == 0.0 and self.drop == 0.0

    def sd_of(self, name: str) -> float:
        """The standard deviation of treatment ``name`` (``xOff_2`` -> ``xy``)."""
        return self.drop if name.startswith("dropOff") else self.xy

    def label(self) -> str:
        """``"xy=2mm,drop=1mm"`` (``"none"`` for no noise): what :func:`parse_noise` reads."""
        if self.is_zero:
            return "none"
        return f"xy={_mm(self.xy)},drop={_mm(self.drop)}"

    def to_json(self) -> dict[str, float]:
        return {"xy": self.xy, "drop": self.drop}

    @classmethod
    def from_json(cls, obj: Any) -> Noise:
        """The noise of a record (:meth:`to_json`); None is no noise.

        Examples
        --------
        >>> Noise.from_json({"xy": 0.001, "drop": 0.0}).label()
        'xy=1mm,drop=0mm'
        """
        if obj is None:
            return cls()
        if not isinstance(obj, dict) or set(obj) - {"xy", "drop"}:
            msg = f"a noise record is {{'xy': m, 'drop': m}}, got {obj!r}"
            raise InputError(msg)
        return cls(**obj)


def _mm(x: float) -> str:
    return f"{x * 1000:g}mm"


def parse_noise(text: str | Noise | None) -> Noise:
    """A noise model from its command-line form.

    ``"xy=2mm,drop=1mm"`` (units mm, cm or m; a bare number is metres, as every value of the
    command line), ``"xy=0.002"`` (drop 0), or ``"0"`` / ``"none"`` for no noise.

    Parameters
    ----------
    text
        The command-line form, a :class:`Noise` (returned as it is) or None (no noise).

    Returns
    -------
    Noise
        Standard deviations in metres.

    Raises
    ------
    InputError
        A malformed form, an unknown key or a deviation outside its bounds, in one line.

    Examples
    --------
    >>> parse_noise("xy=2mm,drop=1mm")
    Noise(xy=0.002, drop=0.001)
    >>> parse_noise("xy=0.0015").drop
    0.0
    >>> parse_noise("none").is_zero
    True
    >>> parse_noise("xy=2")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    search.core.errors.InputError: noise xy=2 m is not in [0, 0.025] m (...); did you mean xy=2mm?
    """
    if text is None:
        return Noise()
    if isinstance(text, Noise):
        return text
    if not isinstance(text, str):
        msg = f"noise must be text such as 'xy=2mm,drop=1mm', got {text!r}"
        raise InputError(msg)
    if text.strip().lower() in ("0", "none", "0mm", ""):
        return Noise()
    values: dict[str, float] = {}
    for part in text.split(","):
        m = _PART.match(part)
        if not m:
            msg = (
                f"noise {text!r}: expected 'xy=2mm,drop=1mm' (each of xy, drop once), got {part!r}"
            )
            raise InputError(msg)
        name, number, unit = m.group(1), m.group(2), m.group(3) or ""
        if name in values:
            msg = f"noise {text!r} gives {name} twice"
            raise InputError(msg)
        try:
            x = float(number)
        except ValueError:
            msg = f"noise {text!r}: {name}={number!r} is not a number"
            raise InputError(msg) from None
        value = x * _UNITS[unit]
        if not unit and x >= 0.1 and x * 1e-3 <= MAX_SD:
            msg = (
                f"noise {name}={number} m is not in [0, {MAX_SD:g}] m (half a cube face); "
                f"did you mean {name}={number}mm?"
            )
            raise InputError(msg)
        values[name] = value
    return Noise(**values)


def exact_only(noise, what: str, option: str = "--noise") -> None:
    """Refuse execution noise for a source that answers for the exact action only (the
    paper's model and its lookup tables): one line naming the source and the kind that does.

    Examples
    --------
    >>> exact_only(None, "the paper's model")
    >>> exact_only("xy=2mm", "the paper's model")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    search.core.errors.InputError: the paper's model answers for the exact action; ... balance)
    """
    n = parse_noise(noise) if not isinstance(noise, dict) else Noise.from_json(noise)
    if not n.is_zero:
        kind = "execution noise" if option == "--noise" else "an observation error"
        msg = (
            f"{what} answers for the exact action; {kind} ({option} {n.label()}) is "
            "answered by a balance model (stackfix choose --kind balance)"
        )
        raise InputError(msg)


def _placed_sds(hand: Noise, camera: Noise, name: str) -> tuple[float, float]:
    """The hand's and the camera's error on treatment ``name`` (a drop is not observed: its cube
    has landed, and only its own stage, known by then, depends on it)."""
    if name.startswith("dropOff"):
        return 0.0, 0.0
    return hand.sd_of(name), camera.sd_of(name)


def posterior_sd(hand: Noise, camera: Noise, name: str) -> float:
    """What is left unknown of where a placed cube landed along treatment ``name`` once a camera
    saw it: the hand placed it with error ``s_h`` around the command, the camera saw it with
    error ``s_c``; given the observation the landing is Gaussian with standard deviation
    ``(1 / s_h**2 + 1 / s_c**2) ** -0.5`` (0 when either is 0: placed, or seen, exactly).

    Examples
    --------
    >>> round(posterior_sd(Noise(xy=0.002), Noise(xy=0.002), "xOff_1") * 1000, 3)
    1.414
    >>> hand, camera = Noise(xy=0.002), Noise(xy=0.001)
    >>> posterior_sd(hand, Noise(), "xOff_1"), posterior_sd(Noise(), camera, "yOff_2")
    (0.0, 0.0)
    """
    s_h, s_c = _placed_sds(hand, camera, name)
    if s_h == 0.0 or s_c == 0.0:
        return 0.0
    return (1.0 / s_h**2 + 1.0 / s_c**2) ** -0.5


def posterior_mean(commanded, observed, hand: Noise, camera: Noise, name: str):
    """Where a placed cube most likely landed along ``name``: the observation and the command
    weighed by their errors (the camera's and the hand's); the observation itself when the
    camera is exact, the command when the hand is.

    Examples
    --------
    >>> round(posterior_mean(0.0, 0.004, Noise(xy=0.002), Noise(xy=0.002), "xOff_1"), 4)
    0.002
    >>> posterior_mean(0.0, 0.004, Noise(xy=0.002), Noise(), "xOff_1")
    0.004
    """
    s_h, s_c = _placed_sds(hand, camera, name)
    if s_c == 0.0:  # seen exactly (a drop: as executed)
        return observed
    if s_h == 0.0:  # placed exactly where commanded
        return commanded
    w = s_c**2 / (s_h**2 + s_c**2)  # the command's weight
    return w * commanded + (1.0 - w) * observed
