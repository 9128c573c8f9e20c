"""A balance model for another tower: another height, another cube.

The physics of a level does not depend on where it is in the tower but on what rests on it: a
level balances while the centre of mass of the cubes above it stays over the face below, and
how sharply it tips depends on how many cubes are above (one cube, or a stack that sways) and
on what it rests on (the static ``CubeDown``, or a cube that can move). So the cause of stage k,
level l has the *type* ``(cubes above, on the base)`` = ``(k - l + 1, l == 1)``, and
:func:`for_height` builds a tower of any height from the causes a model learned, each level of
each stage from a learned cause of its type (the one of the highest stage; more cubes above
than were ever learned: the most learned; a type never learned on a cube: the same count on the
base), its parents renamed to the new stage and level. The centre of mass of all four cubes of
a 4-cube tower over ``CubeDown`` is then a parent of its fourth stage, with the weights learned
for three.

A level tips when its overhang passes half a face, so a model's geometry is in units of its
cube: :func:`for_scene` rescales the weights of every overhang and landing by the ratio of the
cube sizes (a 4.5 cm cube tips at 0.9 of the overhang a 5 cm cube does). The drop height and
the cubes' mass enter unchanged: the drop is a fall in metres, and the balance of identical
cubes does not depend on their mass.
"""

from __future__ import annotations

from typing import Any

from search.balance.edges import parse_feature
from search.core.errors import InputError
from search.core.scene import Scene
from stackfix.limits import MAX_CUBES
from stackfix.variables import CUBE_TREATMENTS, treatment_names

__all__ = ["MAX_CUBES", "cause_type", "for_height", "for_scene", "height_of"]


def cause_type(stage: int, level: int) -> tuple[int, bool]:
    """``(cubes above the level, whether it rests on the base)``.

    Examples
    --------
    >>> cause_type(3, 1), cause_type(3, 3)
    ((3, True), (1, False))
    """
    return stage - level + 1, level == 1


def height_of(names) -> int:
    """The height of the tower whose treatments are ``names`` (every ``xOff_i, yOff_i,
    dropOff_i`` for i = 1..N); 0 when they are not such a set.

    Examples
    --------
    >>> height_of(["xOff_1", "yOff_1", "dropOff_1", "xOff_2", "yOff_2", "dropOff_2"])
    2
    >>> height_of(["xOff_1", "yOff_1"])
    0
    """
    names = set(names)
    n = len(names) // len(CUBE_TREATMENTS)
    return n if n and names == set(treatment_names(n)) else 0


def _learned(model) -> dict[tuple[str, int, bool], Any]:
    """Per (axis, cubes above, on the base): the learned cause of the highest stage."""
    out = {}
    for k, causes in enumerate(model.stages, start=1):
        for c in causes:
            if not c.parents or "Bal_" not in c.name:
                continue
            axis = c.name[0]
            level = int(c.name.split("_")[2])
            out[(axis, *cause_type(k, level))] = c
    return out


def _source(learned, axis: str, above: int, base: bool):
    """The learned cause a level of this type takes (see the module)."""
    mine = sorted(n for a, n, b in learned if a == axis and b == base)
    other = sorted(n for a, n, b in learned if a == axis and b != base)
    for pool, on_base in ((mine, base), (other, not base)):
        if not pool:
            continue
        n = above if above in pool else (max(pool) if above > max(pool) else None)
        if n is None:
            n = min(pool, key=lambda m: (abs(m - above), -m))
        return learned[(axis, n, on_base)]
    return None


def _renamed(cause, stage: int, level: int):
    """``cause`` with its parents and name moved to ``stage``, ``level``."""
    from bn.logistic import LogisticCause

    parents = []
    for p in cause.parents:
        d = parse_feature(p)
        if d is None:
            parents.append(f"dropOff_{stage}")
        elif d.kind == "over":
            parents.append(f"|{d.axis}Over_{stage}_{level}|")
        elif level < stage:
            parents.append(f"{d.axis}Land_{stage}_{level}")
        else:  # one cube above: it has no landing of its own
            return None
    return LogisticCause(f"{cause.name[0]}Bal_{stage}_{level}", tuple(parents), cause.weights)


def _without_land(cause):
    """A cause of a landing type applied where there is no landing: its landing dropped."""
    from bn.logistic import LogisticCause

    keep = [
        (p, w) for p, w in zip(cause.parents, cause.weights[1:], strict=True) if "Land_" not in p
    ]
    return LogisticCause(
        cause.name, tuple(p for p, _ in keep), (cause.weights[0], *(w for _, w in keep))
    )


def _goal_for(model, n_cubes: int):
    """The goal of ``model`` for towers of ``n_cubes``: the whole tower for a model whose goal
    is its whole tower; else the model's own goal, which a shorter tower does not have."""
    from search.core.goal import Goal

    if model.goal_stage == model.n_cubes:
        return Goal(f"onTop_{n_cubes}", ("1",))
    if model.goal_stage > n_cubes:
        msg = (
            f"this model's goal is {model.goal}; a tower of {n_cubes} cube(s) has no "
            f"{model.goal.variable}"
        )
        raise InputError(msg)
    return model.goal


def for_height(model, n_cubes: int):
    """The model for towers of ``n_cubes`` (the same model for its own height).

    Examples
    --------
    >>> from search.balance.synthetic import physics_model
    >>> m = physics_model(3)
    >>> four = for_height(m, 4)
    >>> four.goal.variable, [c.name for c in four.stages[3]][:3]
    ('onTop_4', ['xBal_4_1', 'yBal_4_1', 'xBal_4_2'])
    >>> four.stages[3][0].weights == m.stages[2][0].weights  # 4 over the base: as 3 over it
    True
    """
    if isinstance(n_cubes, bool) or not isinstance(n_cubes, int) or not 1 <= n_cubes <= MAX_CUBES:
        msg = f"a balance model answers towers of 1 to {MAX_CUBES} cubes, not {n_cubes!r}"
        raise InputError(msg)
    if n_cubes == model.n_cubes:
        return model
    learned = _learned(model)
    stages = []
    for k in range(1, n_cubes + 1):
        causes = []
        for lev in range(1, k + 1):
            for axis in ("x", "y"):
                src = _source(learned, axis, *cause_type(k, lev))
                if src is None:
                    continue
                c = _renamed(src, k, lev) or _renamed(_without_land(src), k, lev)
                causes.append(c)
        if not causes:  # a model whose causes have no parents: its stages' constant rates
            causes = list(model.stages[min(k, model.n_cubes) - 1])
        stages.append(tuple(causes))
    ranges = {}
    for t in treatment_names(n_cubes):
        kind = t.rsplit("_", 1)[0]
        own = [r for name, r in model.ranges.items() if name.startswith(kind + "_")]
        ranges[t] = (min(r[0] for r in own), max(r[1] for r in own))
    meta = dict(model.meta) | {
        "transferred": {"from_cubes": model.n_cubes, "fingerprint": model.fingerprint}
    }
    # the thresholds chosen for this height, where there are any (else the model's own)
    options = model.height_options.get(n_cubes, model.options)
    return model.replace(
        n_cubes=n_cubes, stages=stages, goal=_goal_for(model, n_cubes), ranges=ranges, meta=meta,
        options=options, height_options={},
    )  # fmt: skip


def for_scene(model, scene: Scene | None):
    """The model for cubes of ``scene`` (the same model for its own scene).

    Examples
    --------
    >>> from search.balance.synthetic import physics_model
    >>> m = physics_model(1)  # tips at 23.85 mm from a 1 cm drop
    >>> small = for_scene(m, Scene(cube_size=0.045))  # there: at 90% of that
    >>> plan = {"xOff_1": 0.0225, "yOff_1": 0.0, "dropOff_1": 0.01}
    >>> round(m.p(plan), 3), round(small.p(plan), 3)  # past the edge of a 4.5 cm cube
    (0.937, 0.091)
    """
    from bn.logistic import LogisticCause

    scene = scene or Scene()
    if not isinstance(scene, Scene):
        msg = f"scene: expected a search.Scene (e.g. Scene(cube_size=0.045)), got {scene!r}"
        raise InputError(msg)
    if scene.cube_size == model.scene.cube_size:
        if scene == model.scene:
            return model
        causes = model.stages
    else:
        ratio = model.scene.half / scene.half
        causes = tuple(
            tuple(
                LogisticCause(
                    c.name,
                    c.parents,
                    (
                        c.weights[0],
                        *(
                            w * ratio if parse_feature(p) is not None else w
                            for p, w in zip(c.parents, c.weights[1:], strict=True)
                        ),
                    ),
                )
                for c in stage
            )
            for stage in model.stages
        )
    return model.replace(stages=causes, scene=scene)
