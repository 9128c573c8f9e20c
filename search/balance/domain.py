"""Where a balance model was checked, and what an answer outside it says.

A model's *domain* is where a closed loop on unused towers prevented at least 99% of the
failures: tower heights, cube edges and execution noise, each with the towers it rests on
(``meta["domain"]``, written by the study that measured it, ``benchmarks/domain.py``). A model
without one was checked only where it was learned: its own height and cube, and the noise
levels its thresholds were chosen for. A query outside the domain is answered with a note
saying so; a height where the loop was measured to fail (``refused_heights``) is refused unless
forced.
"""

from __future__ import annotations

from typing import Any

from search.core.noise import Noise
from stackfix.variables import CUBE_TREATMENTS

__all__ = ["Note", "domain_of", "outside"]

#: One thing an answer is outside of: its words, and whether it refuses the answer.
Note = tuple[str, bool]


def domain_of(model) -> dict[str, Any]:
    """The model's recorded domain, or where it was learned (its height and cube, its noise
    levels).

    Examples
    --------
    >>> from search.balance.synthetic import physics_model
    >>> domain_of(physics_model(3))["heights"], domain_of(physics_model(3))["cube_sizes"]
    ([3], [0.05, 0.05])
    """
    recorded = model.meta.get("domain")
    if recorded:
        return recorded
    learned = model.meta.get("transferred", {}).get("from_cubes", model.n_cubes)
    size = model.scene.cube_size
    return {
        "heights": [learned],
        "refused_heights": [],
        "cube_sizes": [size, size],
        "noise_xy": max((o.noise.xy for o in model.noise_options), default=0.0),
        "entries": [],
    }


def _heights(hs) -> str:
    hs = sorted(hs)
    if len(hs) > 2 and hs == list(range(hs[0], hs[-1] + 1)):
        return f"{hs[0]} to {hs[-1]} cubes"
    return " or ".join(map(str, hs)) + (" cube" if hs == [1] else " cubes")


def _measured(domain: dict[str, Any], cubes: int) -> str:
    found = [
        e for e in domain.get("entries", ()) if e.get("value") == cubes and "cubes" in e["what"]
    ]
    if not found:
        return ""
    e = min(found, key=lambda e: e["prevented"])
    return (
        f" (the closed loop prevented {100 * e['prevented']:.1f}% of {e['failures']:,} failures "
        f"on {e['towers']:,} such towers, {e['source']})"
    )


def outside(model, names, scene, noise: Noise | None) -> list[Note]:
    """What a query of the tower ``names`` (its treatments; None: the model's own), with the
    cubes of ``scene`` and the hand's ``noise``, is outside of in ``model``'s domain.

    Examples
    --------
    >>> from search.balance.synthetic import physics_model
    >>> from stackfix.variables import treatment_names
    >>> outside(physics_model(3), treatment_names(3), None, None)
    []
    >>> [text[:48] for text, refused in outside(physics_model(3), treatment_names(5), None, None)]
    ['this model was checked on towers of 3 cubes, not']
    """
    domain = domain_of(model)
    n = len(names) // len(CUBE_TREATMENTS) if names else model.n_cubes
    notes: list[Note] = []
    heights = domain.get("heights") or [model.n_cubes]
    if n in domain.get("refused_heights", ()):
        notes.append((
            f"towers of {n} cubes are outside what this model answers{_measured(domain, n)}; "
            "give --force (force=True) to be answered anyway",
            True,
        ))  # fmt: skip
    elif n not in heights:
        what = (
            f"this model was checked on a single cube, not a tower of {n}: it answers each level "
            "from one cube's balance, without the tower's history"
            if heights == [1]
            else f"this model was checked on towers of {_heights(heights)}, not {n}"
        )
        notes.append((f"{what}; the answer is outside what it was checked on", False))
    lo, hi = domain.get("cube_sizes", (model.scene.cube_size,) * 2)
    size = (scene or model.scene).cube_size
    if not lo - 1e-12 <= size <= hi + 1e-12:
        edges = f"{1000 * lo:g} mm" if lo == hi else f"{1000 * lo:g}-{1000 * hi:g} mm"
        notes.append((
            f"this model was checked on cubes of {edges}, not {1000 * size:g} mm; the answer is "
            "outside what it was checked on",
            False,
        ))  # fmt: skip
    checked = float(domain.get("noise_xy", 0.0))
    if noise is not None and noise.xy > checked + 1e-12:
        notes.append((
            f"this model was checked under execution noise up to {1000 * checked:g} mm, not "
            f"{1000 * noise.xy:g} mm; the answer is outside what it was checked on",
            False,
        ))  # fmt: skip
    return notes
