"""Figures of a correction model: its DAG and the success CPT over the x/y grid (paper Fig. 4).

The success panel shows ``P(onTop_1 = 1 | xOff_1, yOff_1, dropOff_1)`` as a heat map over the
x/y intervals, one panel per dropOff interval; for a tower model the other cubes' offsets are
marginalised. matplotlib (Agg backend) is imported only here, and only when a figure is asked for.
"""

from __future__ import annotations

import os

from search.goal import Goal
from search.inference import success_grid
from stackfix.files import atomic_write

__all__ = ["plot_model", "plot_tradeoff"]


_ROWS = {"xOff": 0, "yOff": 1, "dropOff": 2, "onTop": 3}


def _positions(network) -> dict[str, tuple[float, float]]:
    """Cube i in column i, one row per kind (xOff, yOff, dropOff, onTop); others below."""
    pos, extra = {}, []
    cubes = set()
    for n in network.nodes:
        kind, _, cube = n.rpartition("_")
        if kind in _ROWS and cube.isdigit():
            pos[n] = (int(cube), _ROWS[kind])
            cubes.add(int(cube))
        else:
            extra.append(n)
    for i, n in enumerate(extra):
        pos[n] = (1 + i, len(_ROWS))
    n_cols = max([*cubes, len(extra), 1])
    n_rows = len(_ROWS) + bool(extra)
    return {n: (c / (n_cols + 1), 1 - (r + 0.5) / n_rows) for n, (c, r) in pos.items()}


def plot_model(model, path: str | os.PathLike) -> None:
    """Write a PNG: the DAG (left) and the first cube's success CPT panels (right)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    net = model.network
    cube = "1"
    x, y, z, goal = f"xOff_{cube}", f"yOff_{cube}", f"dropOff_{cube}", Goal(f"onTop_{cube}", ("1",))
    have_cpt = all(v in net.nodes for v in (x, y, z, goal.variable))
    nz = len(net.levels(z)) if have_cpt else 0
    fig, axes = plt.subplots(
        1, 1 + nz, figsize=(5 + 4.2 * nz, 5.4), squeeze=False, layout="constrained"
    )
    ax = axes[0, 0]
    pos = _positions(net)
    for n in net.nodes:
        for p in net.parents(n):
            ax.annotate(
                "",
                xy=pos[n],
                xytext=pos[p],
                arrowprops={
                    "arrowstyle": "->",
                    "color": "0.4",
                    "shrinkA": 12,
                    "shrinkB": 12,
                    "connectionstyle": "arc3,rad=0.15",
                },
            )
    for n, (px, py) in pos.items():
        color = "#cde" if n in model.treatments else "#fdc"
        ax.text(
            px,
            py,
            n,
            ha="center",
            va="center",
            fontsize=7,
            bbox={"boxstyle": "round", "fc": color, "ec": "0.3"},
        )
    ax.set_xlim(0, 1)
    ax.set_ylim(0, 1)
    ax.axis("off")
    ax.set_title("DAG")
    if have_cpt:
        grid = success_grid(net, goal, [x, y, z])
        xl, yl, zl = net.levels(x), net.levels(y), net.levels(z)
        for k in range(nz):
            a = axes[0, 1 + k]
            im = a.imshow(grid[:, :, k].T, origin="lower", vmin=0, vmax=1, cmap="RdYlGn")
            a.set_xticks(range(len(xl)), xl, rotation=60, fontsize=6)
            a.set_yticks(range(len(yl)), yl, fontsize=6)
            a.set_xlabel(x)
            if k == 0:
                a.set_ylabel(y)
            a.set_title(f"{z} in {zl[k]}", fontsize=9)
            for i in range(len(xl)):
                for j in range(len(yl)):
                    a.text(i, j, f"{grid[i, j, k]:.2f}", ha="center", va="center", fontsize=6)
        fig.colorbar(im, ax=axes[0, 1:].tolist(), shrink=0.8, label=f"P({goal})")
        fig.suptitle(f"DAG and P({goal} | {x}, {y}, {z})", fontsize=11)
    try:
        atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=120, format="png"))
    finally:
        plt.close(fig)


def plot_tradeoff(points, chosen, path: str | os.PathLike, *, title: str = "") -> None:
    """Write a PNG: failures prevented against false alarms, one line per correction target
    and least support, a dot per flag threshold (labelled), the chosen point circled.

    ``points`` are :class:`search.selection.Point` (or objects with the same fields).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.2, 5.0), layout="constrained")
    groups: dict[tuple, list] = {}
    for p in points:
        groups.setdefault((p.target if p.target != p.epsilon else None, p.min_support), []).append(
            p
        )
    for (tau, m), pts in sorted(groups.items(), key=lambda kv: (kv[0][0] or 0, kv[0][1])):
        pts = sorted(pts, key=lambda p: p.epsilon)
        label = ("target = epsilon" if tau is None else f"target {tau:g}") + (
            f", support >= {m}" if m else ""
        )
        xs = [100 * p.false_alarm_rate for p in pts]
        ys = [100 * p.prevented for p in pts]
        ax.plot(xs, ys, marker="o", ms=4, lw=1.2, label=label)
        for p, x, y in zip(pts, xs, ys, strict=True):
            ax.annotate(
                f"{p.epsilon:g}",
                (x, y),
                textcoords="offset points",
                xytext=(3, -9),
                fontsize=6,
                color="0.35",
            )
    ax.scatter(
        [100 * chosen.false_alarm_rate],
        [100 * chosen.prevented],
        s=160,
        facecolors="none",
        edgecolors="black",
        linewidths=1.5,
        zorder=5,
        label=f"chosen: epsilon {chosen.epsilon:g}, target {chosen.target:g}"
        + (f", support >= {chosen.min_support}" if chosen.min_support else ""),
    )
    ax.set_xlabel("false alarms: towers that stood but were flagged (%)")
    ax.set_ylabel("failures prevented (%)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="lower right")
    ax.set_title(
        title
        or "Held-out training towers: prevented vs false alarms (labels: flag threshold epsilon)",
        fontsize=9,
    )
    try:
        atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=120, format="png"))
    finally:
        plt.close(fig)
