"""Background knowledge about towers, for both learners: the robot's offsets are randomised and
time runs forward (:func:`blacklist`, the paper's network), a tower is built stage by stage (an
outcome's stage), a tower that fell stays fallen (:func:`chain`, whitelisted), and so the
dependencies of stage k's outcome are tested on the towers that reached stage k
(:class:`StageAwareTest`)."""

from __future__ import annotations

from collections.abc import Sequence

from stackfix.variables import cube_of

__all__ = ["StageAwareTest", "blacklist", "chain", "stage_of"]


def stage_of(name: str) -> int:
    """k for ``onTop_k``, 0 for any other variable.

    Examples
    --------
    >>> stage_of("onTop_3"), stage_of("xOff_3")
    (3, 0)
    """
    return cube_of(name) if name.startswith("onTop_") else 0


def blacklist(treatments: Sequence[str], outcomes: Sequence[str]) -> list[tuple[str, str]]:
    """Background knowledge as forbidden arcs ``(from, to)``.

    * nothing points into a treatment (the robot's offsets are randomised);
    * ``onTop_j -> onTop_i`` for ``i < j`` (a later outcome cannot cause an earlier one);
    * a later cube's treatment cannot cause an earlier cube's outcome either (time order).

    Parameters
    ----------
    treatments, outcomes
        The variables of a tower, cube by cube.

    Returns
    -------
    list of (str, str)

    Examples
    --------
    >>> arcs = blacklist(["xOff_1", "xOff_2"], ["onTop_1", "onTop_2"])
    >>> ("xOff_2", "onTop_1") in arcs, ("onTop_2", "onTop_1") in arcs, ("xOff_1", "onTop_2") in arcs
    (True, True, False)
    """
    nodes = [*treatments, *outcomes]
    arcs = {(u, t) for t in treatments for u in nodes if u != t}
    for o in outcomes:
        for u in nodes:
            if u != o and cube_of(u) > cube_of(o):
                arcs.add((u, o))
    order = {n: i for i, n in enumerate(nodes)}
    return sorted(arcs, key=lambda a: (order[a[0]], order[a[1]]))


def chain(outcomes: Sequence[str]) -> list[tuple[str, str]]:
    """The arcs ``onTop_k -> onTop_(k+1)``: a tower that fell stays fallen.

    Examples
    --------
    >>> chain(["onTop_1", "onTop_2", "onTop_3"])
    [('onTop_1', 'onTop_2'), ('onTop_2', 'onTop_3')]
    """
    return list(zip(outcomes, outcomes[1:], strict=False))


class StageAwareTest:
    """A CI test (``f(x, y, z) -> p``, for :func:`bn.pc_stable`) that tests the dependencies of
    ``onTop_k`` on the towers that reached stage k.

    For a test whose highest outcome is ``onTop_k`` (k >= 2) only the rows with
    ``onTop_{k-1} = 1`` are used and the earlier outcomes, constant there, leave the
    conditioning set; an earlier outcome as ``x`` or ``y`` is constant there, so the pair is
    independent given the stage (p = 1). Other tests are bnlearn's x2 on every row.
    """

    def __init__(self, data, test: str = "x2") -> None:
        import bn
        from bn.citest import CountingTest

        self.data, self.test = data, test
        self._engines = {0: CountingTest(data, test)}
        self._bn, self._counting = bn, CountingTest
        self.__name__ = f"stage-aware {test}"

    def _engine(self, stage: int):
        if stage not in self._engines:
            prev = f"onTop_{stage - 1}"
            rows = self.data.column(prev) == list(self.data.levels(prev)).index("1")
            cols = {n: self.data.column(n)[rows] for n in self.data.names}
            sub = self._bn.DiscreteData.from_columns(cols, self.data.all_levels)
            self._engines[stage] = self._counting(sub, self.test)
        return self._engines[stage]

    def __call__(self, x: str, y: str, z: tuple[str, ...]) -> float:
        stage = max(stage_of(x), stage_of(y))
        if stage <= 1:
            engine = self._engines[0]
        else:
            if 0 < min(s for s in (stage_of(x), stage_of(y)) if s) < stage:
                return 1.0  # an earlier outcome is constant (1) among the stage-k towers
            engine = self._engine(stage)
            z = tuple(v for v in z if not 0 < stage_of(v) < stage)
        index = self.data.index
        return engine.pvalue(index(x), index(y), tuple(index(v) for v in z))
