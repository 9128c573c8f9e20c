"""The scene a tower stands in, as a model carries it: the size and mass of its cubes.

A data set records its physics (``mjxstack.PhysicsConfig`` in its manifest); a model records
the scene it was learned in, and a query may name another (``--cube-size 0.045``): the balance
model answers it in the cube's own units (:meth:`search.BalanceModel.for_scene`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from search.core.errors import InputError
from stackfix.limits import CUBE_SIZES

__all__ = ["Scene", "own_cubes_only"]


@dataclass(frozen=True)
class Scene:
    """The cubes of a tower.

    Parameters
    ----------
    cube_size
        Edge of every cube (m; the paper's 5 cm).
    cube_mass
        Mass of every cube (kg).

    Examples
    --------
    >>> Scene(cube_size=0.045).half
    0.0225
    >>> Scene(cube_size=0.5)
    Traceback (most recent call last):
    ...
    search.core.errors.InputError: cube size 0.5 m is not in [0.01, 0.2] m
    """

    cube_size: float = 0.05
    cube_mass: float = 0.1

    def __post_init__(self) -> None:
        for name, unit in (("cube_size", "m"), ("cube_mass", "kg")):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                msg = f"{name.replace('_', ' ')} {v!r} is not a number ({unit})"
                raise InputError(msg)
            object.__setattr__(self, name, float(v))
        lo, hi = CUBE_SIZES
        if not lo <= self.cube_size <= hi:
            msg = f"cube size {self.cube_size:g} m is not in [{lo:g}, {hi:g}] m"
            raise InputError(msg)
        if not self.cube_mass > 0:
            msg = f"cube mass {self.cube_mass:g} kg is not positive"
            raise InputError(msg)

    @property
    def half(self) -> float:
        """Half a cube face (m): where a level's overhang tips it."""
        return 0.5 * self.cube_size

    def to_json(self) -> dict[str, float]:
        return {"cube_size": self.cube_size, "cube_mass": self.cube_mass}

    @classmethod
    def from_json(cls, obj: Any) -> Scene:
        """The scene of a record (:meth:`to_json`, or a data set's physics); None: the default.

        Examples
        --------
        >>> Scene.from_json({"cube_size": 0.06, "cube_mass": 0.1, "friction": 0.6}).cube_size
        0.06
        """
        if obj is None:
            return cls()
        if not isinstance(obj, dict):
            msg = f"a scene is {{'cube_size': m, 'cube_mass': kg}}, got {obj!r}"
            raise InputError(msg)
        return cls(
            cube_size=obj.get("cube_size", cls.cube_size),
            cube_mass=obj.get("cube_mass", cls.cube_mass),
        )

    def label(self) -> str:
        return f"{1000 * self.cube_size:g} mm cubes of {1000 * self.cube_mass:g} g"


def own_cubes_only(what: str, scene: Scene | None) -> None:
    """Refuse ``scene`` for a source that answers for the paper's cubes only (``what`` names
    it): one :class:`search.InputError`.

    Examples
    --------
    >>> own_cubes_only("model", Scene())
    >>> own_cubes_only("model", Scene(cube_size=0.04))  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    search.core.errors.InputError: a model answers for the cubes it was learned with; ...
    """
    if scene is not None and scene != Scene():
        msg = (
            f"a {what} answers for the cubes it was learned with; {scene.label()} are answered "
            "by a balance model"
        )
        raise InputError(msg)
