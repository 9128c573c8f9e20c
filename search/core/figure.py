"""What a model's figure records, for every model kind: :class:`ModelFigure`."""

from __future__ import annotations

from dataclasses import dataclass, field

__all__ = ["ModelFigure"]


@dataclass
class ModelFigure:
    """What a model's figure drew (:func:`search.paper.figure.model_figure`,
    :func:`search.balance.figure.plot_balance`): node positions, arcs, and one entry per panel."""

    figure: object
    positions: dict[str, tuple[float, float]] = field(default_factory=dict)
    edges: list[tuple[str, str]] = field(default_factory=list)
    panels: list[str] = field(default_factory=list)
