"""Small correction models of the paper's form with known structure and random CPTs: the
examples of the documentation and the tests' fixtures, without data or learning.

The CPTs are drawn from a seeded generator, so an example sees an irregular probability surface
(many ties at distance, several successes) rather than one hand-picked case; a fallen tower
stays fallen.
"""

from __future__ import annotations

import numpy as np

import bn
from search.core.goal import Goal
from search.paper.model import CorrectionModel

__all__ = ["E1_SIZES", "TOWER_SIZES", "random_model"]


def _edges(n: int, lo: float, hi: float) -> list[float]:
    return list(np.linspace(lo, hi, n + 1))


def _cpt(rng: np.random.Generator, shape: tuple[int, ...], sharp: float = 0.4) -> np.ndarray:
    return rng.dirichlet(np.full(shape[-1], sharp), size=shape[:-1]).reshape(shape)


def random_model(
    n_cubes: int,
    sizes: dict[str, int],
    seed: int,
    extra_arcs: dict[str, tuple[str, ...]] | None = None,
) -> CorrectionModel:
    """A tower model: cube i's offsets -> onTop_i, onTop_{i-1} -> onTop_i, plus ``extra_arcs``.

    Parameters
    ----------
    n_cubes
        The tower's height.
    sizes
        Each treatment's number of equal-width intervals (:data:`E1_SIZES`,
        :data:`TOWER_SIZES`).
    seed
        Seed of the CPTs: every cell's distribution is drawn from a Dirichlet.
    extra_arcs
        More parents of an outcome, e.g. ``{"onTop_3": ("xOff_1",)}``.

    Returns
    -------
    CorrectionModel

    Examples
    --------
    >>> m = random_model(1, E1_SIZES, seed=11)
    >>> list(m.treatments), [len(labels) for labels in m.space.labels]
    (['xOff_1', 'yOff_1', 'dropOff_1'], [5, 5, 3])
    """
    rng = np.random.default_rng(seed)
    treatments = [f"{k}_{i}" for i in range(1, n_cubes + 1) for k in ("xOff", "yOff", "dropOff")]
    edges = {}
    for t in treatments:
        lo, hi = (0.005, 0.1) if t.startswith("drop") else (-0.03, 0.03)
        edges[t] = _edges(sizes[t], lo, hi)
    disc = bn.Discretizer(edges)
    parents: dict[str, tuple[str, ...]] = dict.fromkeys(treatments, ())
    for i in range(1, n_cubes + 1):
        ps = (f"xOff_{i}", f"yOff_{i}", f"dropOff_{i}") + ((f"onTop_{i - 1}",) if i > 1 else ())
        parents[f"onTop_{i}"] = ps + tuple((extra_arcs or {}).get(f"onTop_{i}", ()))
    levels = {t: disc.labels(t) for t in treatments} | {
        f"onTop_{i}": ("0", "1") for i in range(1, n_cubes + 1)
    }
    cpts = {}
    for node, ps in parents.items():
        shape = tuple(len(levels[p]) for p in ps) + (len(levels[node]),)
        if node.startswith("onTop") and f"onTop_{int(node[-1]) - 1}" in ps:
            # A fallen tower stays fallen: onTop_i = 0 whenever onTop_{i-1} = 0.
            arr = _cpt(rng, shape)
            k = ps.index(f"onTop_{int(node[-1]) - 1}")
            idx = [slice(None)] * len(shape)
            idx[k] = 0
            arr[tuple(idx)] = [0.999, 0.001]
            cpts[node] = arr
        else:
            cpts[node] = _cpt(rng, shape, sharp=0.4 if node.startswith("onTop") else 5.0)
    net = bn.DiscreteBN(parents, levels, cpts)
    return CorrectionModel(net, disc, treatments, Goal(f"onTop_{n_cubes}", ("1",)))


E1_SIZES = {"xOff_1": 5, "yOff_1": 5, "dropOff_1": 3}
TOWER_SIZES = {
    "xOff_1": 3,
    "yOff_1": 2,
    "dropOff_1": 2,
    "xOff_2": 3,
    "yOff_2": 2,
    "dropOff_2": 2,
    "xOff_3": 2,
    "yOff_3": 2,
    "dropOff_3": 2,
}
