"""Figures of a correction model: its DAG and its success probability (paper Figs. 4 and 5).

:func:`model_figure` draws

* the DAG in layers: the treatments in a top row, cube by cube (``xOff_1, yOff_1, dropOff_1,
  xOff_2, ...``), latent balance causes (if any) in a middle row under their treatments, the
  outcomes in a bottom row under their cube, the ``onTop`` chain as arrows between neighbours
  (a longer jump bows below the row) and the goal highlighted. Arcs run only from a row to a
  lower one, so none crosses a node box;
* the success probability as the lookup table sees it, ``P(goal | treatments)`` with the other
  variables summed out: one heat map over ``xOff_k, yOff_k`` for each cube whose offsets are
  ancestors of the goal, the other cubes centred (the interval holding 0) and the drops at
  their lowest interval; for one cube whose drop height is an ancestor, one panel per drop
  interval. For a tower, cube 1's panel shows how the first cube's placement decides whether
  the *top* cube stands (the history effect). ``counts`` writes in each cell the training
  rows behind it.

matplotlib (Agg backend) is imported only by the figure modules, and only when a figure is
asked for.
"""

from __future__ import annotations

import os

from search.core.figure import ModelFigure
from stackfix.files import atomic_write
from stackfix.variables import CUBE_TREATMENTS, cube_of, treatment_of

__all__ = ["FIGURE_VERSION", "model_figure", "plot_model"]

#: Changes when the figures are drawn differently (drivers redraw cached figures then).
FIGURE_VERSION = 3


def _layout(model) -> dict[str, tuple[float, float]]:
    """Treatments on top (x: their index), latent causes in the middle (under their kind's
    treatment of their cube), outcomes at the bottom (under their cube), others below."""
    net = model.network
    pos: dict[str, tuple[float, float]] = {}
    col = {t: float(i) for i, t in enumerate(model.treatments)}
    latent = set(model.latent)
    # two rows apart even with no latent row: an arc from cube 1's offsets to the top cube's
    # outcome then clears the neighbouring treatment's box
    rows = {"treatment": 2.0, "latent": 1.0, "outcome": 0.0}
    for t in model.treatments:
        pos[t] = (col[t], rows["treatment"])
    others = []
    for n in net.nodes:
        if n in pos:
            continue
        k = cube_of(n)
        if n in latent:
            kind = next((c for c in CUBE_TREATMENTS if n.startswith(c.replace("Off", "Ok"))), None)
            anchor = f"{kind}_{k}" if kind else None
            parents = list(net.parents(n))
            x = col.get(anchor, sum(col.get(p, 0.0) for p in parents) / max(1, len(parents)))
            pos[n] = (x, rows["latent"])
        elif n.startswith("onTop_") and k:
            pos[n] = (col.get(f"yOff_{k}", 3.0 * (k - 1) + 1), rows["outcome"])
        else:
            others.append(n)
    for i, n in enumerate(others):
        pos[n] = (float(i), -1.0)
    return pos


def _draw_dag(ax, model, pos) -> list[tuple[str, str]]:
    net = model.network
    goal = model.goal.variable
    edges = []
    for n in net.nodes:
        for p in net.parents(n):
            (x0, y0), (x1, y1) = pos[p], pos[n]
            same_row = abs(y0 - y1) < 1e-9
            far = same_row and abs(x1 - x0) > 3.5  # not neighbours: bow below the row
            ann = ax.annotate(
                "",
                xy=(x1, y1),
                xytext=(x0, y0),
                arrowprops={
                    "arrowstyle": "-|>",
                    "color": "#b03a2e" if n.startswith("onTop_") and same_row else "0.45",
                    "lw": 1.6 if same_row else 0.9,
                    "shrinkA": 14,
                    "shrinkB": 14,
                    "connectionstyle": "arc3,rad=0.35" if far else "arc3,rad=0.0",
                },
                zorder=1,
            )
            ann.set_gid(f"{p}->{n}")
            edges.append((p, n))
    latent = set(model.latent)
    for n, (x, y) in pos.items():
        if n == goal:
            fc, ec, lw = "#f8c471", "#7d6608", 2.0
        elif n in model.treatments:
            fc, ec, lw = "#d6eaf8", "0.3", 0.8
        elif n in latent:
            fc, ec, lw = "#e8f8f5", "0.5", 0.8
        else:
            fc, ec, lw = "#fdebd0", "0.3", 0.8
        ax.text(
            x,
            y,
            n,
            ha="center",
            va="center",
            fontsize=7,
            zorder=3,
            bbox={"boxstyle": "round,pad=0.3", "fc": fc, "ec": ec, "lw": lw},
        )
    xs = [x for x, _ in pos.values()]
    ys = [y for _, y in pos.values()]
    ax.set_xlim(min(xs) - 0.8, max(xs) + 0.8)
    ax.set_ylim(min(ys) - 0.6, max(ys) + 0.4)
    ax.axis("off")
    return edges


def _reference_index(space, name: str) -> int:
    """The interval a panel holds ``name`` at: the one holding 0 for offsets, else the first."""
    if treatment_of(name) in ("xOff", "yOff"):
        return space.interval(name, 0.0)
    return 0


def _panels(model) -> list[tuple[str, str, dict[str, int], str]]:
    """(x variable, y variable, fixed intervals of the others, title) per panel."""
    import bn

    space = model.space
    ancestors = set(bn.ancestral_nodes(model.network, [model.goal.variable]))
    cubes = sorted({cube_of(t) for t in model.treatments if t in ancestors})
    out = []
    for k in cubes:
        x, y, z = f"xOff_{k}", f"yOff_{k}", f"dropOff_{k}"
        if x not in space.names or y not in space.names:
            continue
        base = {n: _reference_index(space, n) for n in space.names if cube_of(n) != k or n == z}
        others = "" if len(cubes) == 1 else ", other cubes centred"
        if z in ancestors and len(model.treatments) == 3:  # one cube: one panel per drop
            for j, label in enumerate(space.labels[space.position(z)]):
                out.append((x, y, {**base, z: j}, f"{z} in {label}"))
        else:
            drop = f", {z} lowest" if z in ancestors else ""
            out.append((x, y, base, f"cube {k}{others}{drop}"))
    return out


def model_figure(model, *, counts: bool = False) -> ModelFigure:
    """The figure of a correction model (see the module docstring); not yet written."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    space = model.space
    panels = _panels(model)
    n_panels = max(1, len(panels))
    width = max(7.0, 0.95 * len(model.treatments) + 1.5, 3.6 * n_panels + 1.2)
    fig = plt.figure(figsize=(width, 8.4), layout="constrained")
    grid = fig.add_gridspec(2, n_panels, height_ratios=[1.0, 1.35])
    ax = fig.add_subplot(grid[0, :])
    pos = _layout(model)
    edges = _draw_dag(ax, model, pos)
    ax.set_title(f"goal {model.goal} highlighted; other variables summed out below", fontsize=8)
    record = ModelFigure(fig, pos, edges)
    p = np.asarray(model.success_grid())
    support = model.support_grid() if counts else None
    im = None
    for i, (xv, yv, fixed, title) in enumerate(panels):
        a = fig.add_subplot(grid[1, i])
        index = tuple(
            slice(None) if n in (xv, yv) else fixed.get(n, _reference_index(space, n))
            for n in space.names
        )
        cell = p[index]
        rows = None if support is None else np.asarray(support)[index]
        if space.position(xv) > space.position(yv):
            cell = cell.T
            rows = None if rows is None else rows.T
        xl, yl = space.labels[space.position(xv)], space.labels[space.position(yv)]
        im = a.imshow(cell.T, origin="lower", vmin=0, vmax=1, cmap="RdYlGn", aspect="auto")
        a.set_xticks(range(len(xl)), xl, rotation=60, fontsize=6)
        a.set_yticks(range(len(yl)), yl, fontsize=6)
        a.set_xlabel(xv, fontsize=8)
        a.set_ylabel(yv, fontsize=8)
        a.set_title(title, fontsize=8)
        small = len(xl) * len(yl) > 64
        for u in range(len(xl)):
            for v in range(len(yl)):
                text = f"{cell[u, v]:.2f}"
                if rows is not None:
                    text += f"\nn={int(rows[u, v])}"
                a.text(u, v, text, ha="center", va="center", fontsize=4 if small else 6)
        record.panels.append(f"{xv},{yv}: {title}")
    if im is not None:
        fig.colorbar(im, ax=fig.axes[1:], shrink=0.85, label=f"P({model.goal})")
        fig.suptitle(f"DAG and P({model.goal} | treatments)", fontsize=10)
    return record


def plot_model(model, path: str | os.PathLike, *, counts: bool = False) -> ModelFigure:
    """Write :func:`model_figure` as a PNG at ``path`` (atomically); returns what was drawn."""
    import matplotlib.pyplot as plt

    record = model_figure(model, counts=counts)
    try:
        atomic_write(path, lambda tmp: record.figure.savefig(tmp, dpi=120, format="png"))
    finally:
        plt.close(record.figure)
    return record
