"""The figure of a closed-loop trade-off: failures prevented against false alarms on held-out
towers, for every model kind (matplotlib, Agg backend, imported only when it is drawn)."""

from __future__ import annotations

import os

from stackfix.files import atomic_write

__all__ = ["plot_tradeoff"]


def plot_tradeoff(points, chosen, path: str | os.PathLike, *, title: str = "") -> None:
    """Write a PNG: failures prevented against false alarms, one line per correction target
    and least support, a dot per flag threshold (labelled), the chosen point circled.

    ``points`` are :class:`search.evaluation.tradeoff.Point` (or objects with the same fields).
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
