"""The figure of a balance model: its network in four rows and its success probability computed
from the action itself (matplotlib, Agg backend, imported only when a figure is asked for)."""

from __future__ import annotations

import os

from search.core.figure import ModelFigure
from stackfix.files import atomic_write

__all__ = ["balance_network", "plot_balance"]


def balance_network(model) -> tuple[list[tuple[str, str]], dict[str, tuple[float, float]]]:
    """The balance model's network as arcs and positions in four rows: the treatments, the
    derived nodes that are parents of a balance cause (and the drops), the latent balance
    causes, the outcomes. Arcs: the derived nodes' definitions (offsets -> derived), the
    causes' parents, causes -> their stage's outcome, the ``onTop`` chain."""
    from search.balance.derived import derived_variables

    causes = [c for cs in model.stages for c in cs]
    used = []
    for c in causes:
        for p in c.parents:
            if p not in used and not p.startswith("dropOff"):
                used.append(p)
    by_name = {}
    for d in derived_variables(model.n_cubes):
        by_name[f"|{d.name}|" if d.kind == "over" else d.name] = d
    edges: list[tuple[str, str]] = []
    for f in used:
        d = by_name[f]
        offsets = d.offsets if d.kind == "over" else d.overhang.offsets
        weights = d.weights if d.kind == "over" else d.overhang.weights
        edges += [(t, f) for t, w in zip(offsets, weights, strict=True) if w]
    for c in causes:
        edges += [(p, c.name) for p in c.parents]
    for k, cs in enumerate(model.stages, start=1):
        edges += [(c.name, f"onTop_{k}") for c in cs]
        if k > 1:
            edges.append((f"onTop_{k - 1}", f"onTop_{k}"))
    pos: dict[str, tuple[float, float]] = {}
    n_t = len(model.treatments)
    for i, t in enumerate(model.treatments):
        pos[t] = (float(i) * max(1.0, len(used) / max(n_t, 1)), 3.0)
    for i, f in enumerate(used):
        pos[f] = (float(i), 2.0)
    for i, c in enumerate(causes):
        pos[c.name] = (float(i) * max(1.0, len(used) / max(len(causes), 1)), 1.0)
    for k in range(1, model.n_cubes + 1):
        pos[f"onTop_{k}"] = (max(len(used), n_t) * k / (model.n_cubes + 1), 0.0)
    return edges, pos


def plot_balance(model, path: str | os.PathLike) -> ModelFigure:
    """Write a PNG of a balance model: its network (:func:`balance_network`) and its success
    probability computed from the action itself, over pairs of offsets with the others
    centred and every drop 10 mm (a tower: cube 1 against cube 2 and cube 2 against cube 3
    along x, where the diagonal edges of balance show; one cube: x against y at a low and a
    high drop)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    edges, pos = balance_network(model)
    width = max(9.0, 0.55 * len({x for x, _ in pos.values()}) + 2.0)
    fig = plt.figure(figsize=(width, 9.0), layout="constrained")
    grid = fig.add_gridspec(2, 2, height_ratios=[1.1, 1.0])
    ax = fig.add_subplot(grid[0, :])
    for a, b in edges:
        (x0, y0), (x1, y1) = pos[a], pos[b]
        same = abs(y0 - y1) < 1e-9
        ax.annotate(
            "",
            xy=(x1, y1),
            xytext=(x0, y0),
            arrowprops={
                "arrowstyle": "-|>",
                "color": "#b03a2e" if same else "0.55",
                "lw": 1.4 if same else 0.5,
                "shrinkA": 10,
                "shrinkB": 10,
                "connectionstyle": "arc3,rad=0.3" if same else "arc3,rad=0.0",
            },
            zorder=1,
        )
    goal = model.goal.variable
    for n, (x, y) in pos.items():
        fc = {3.0: "#d6eaf8", 2.0: "#fcf3cf", 1.0: "#e8f8f5", 0.0: "#fdebd0"}[y]
        ec, lw = ("#7d6608", 2.0) if n == goal else ("0.4", 0.7)
        ax.text(
            x, y, n, ha="center", va="center", fontsize=6, zorder=3, rotation=0,
            bbox={"boxstyle": "round,pad=0.25", "fc": fc, "ec": ec, "lw": lw},
        )  # fmt: skip
    for y, label in ((3.0, "treatments"), (2.0, "derived"), (1.0, "balance causes"), (0.0, "")):
        ax.text(-1.2, y, label, ha="right", va="center", fontsize=7, color="0.3")
    xs = [x for x, _ in pos.values()]
    ax.set_xlim(min(xs) - 2.6, max(xs) + 0.8)
    ax.set_ylim(-0.5, 3.4)
    ax.axis("off")
    ax.set_title(
        "the network: derived nodes (overhang |xOver_k_l| of the centre of mass of cubes l..k "
        "over cube l-1, landing xLand_k_l) computed from the offsets; goal highlighted",
        fontsize=8,
    )
    record = ModelFigure(fig, pos, edges)
    _probability_panels(model, fig, grid, record)
    fig.suptitle(f"Balance model and P({model.goal} | action)", fontsize=10)
    try:
        atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=120, format="png"))
    finally:
        plt.close(fig)
    return record


def _probability_panels(model, fig, grid, record) -> None:
    """P(goal) over pairs of offsets in the figure's second row (the drops 10 mm)."""
    import numpy as np

    goal = model.goal.variable
    grid_mm = np.linspace(-30, 30, 121)
    base = dict.fromkeys(model.treatments, 0.0)
    base |= {t: 0.01 for t in model.treatments if t.startswith("dropOff")}
    if model.n_cubes > 1:
        pairs = [("xOff_1", "xOff_2", {}), ("xOff_2", "xOff_3", {})]
    else:
        pairs = [
            ("xOff_1", "yOff_1", {"dropOff_1": 0.01}),
            ("xOff_1", "yOff_1", {"dropOff_1": 0.08}),
        ]
    im = None
    for i, (xv, yv, extra) in enumerate(pairs):
        if xv not in model.treatments or yv not in model.treatments:
            continue
        a = fig.add_subplot(grid[1, i])
        gx, gy = np.meshgrid(grid_mm / 1000, grid_mm / 1000, indexing="xy")
        vals = {t: np.full(gx.size, v) for t, v in (base | extra).items()}
        vals[xv], vals[yv] = gx.ravel(), gy.ravel()
        p = model.p_values(model.check_values(vals, clip=True)).reshape(gx.shape)
        im = a.imshow(
            p, origin="lower", extent=[-30, 30, -30, 30], vmin=0, vmax=1, cmap="RdYlGn",
            aspect="auto",
        )  # fmt: skip
        a.set_xlabel(f"{xv} (mm)", fontsize=8)
        a.set_ylabel(f"{yv} (mm)", fontsize=8)
        rest = ", ".join(f"{k} {1000 * v:.0f} mm" for k, v in extra.items()) or "others 0"
        a.set_title(f"P({goal}), {rest}, drops 10 mm", fontsize=8)
        record.panels.append(f"{xv},{yv}")
    if im is not None:
        fig.colorbar(im, ax=fig.axes[1:], shrink=0.85, label=f"P({model.goal})")
