"""The model figures draw what the model says: exactly its arcs, none through a node box, and
success panels only over the goal's parents."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import search
from search.paper.figure import model_figure, plot_model

MODELS = Path(__file__).resolve().parents[2] / "benchmarks" / "results" / "models"


def _arcs(model):
    return {(p, n) for n in model.network.nodes for p in model.network.parents(n)}


@pytest.fixture(
    scope="module", params=["e1_paper.json", "e2_paper_1stack.json", "e2_paper_3stack.json"]
)
def drawn(request):
    import matplotlib.pyplot as plt

    model = search.load_model(MODELS / request.param)
    record = model_figure(model, counts=True)
    yield model, record
    plt.close(record.figure)


def test_the_drawn_arcs_are_the_models_arcs(drawn):
    model, record = drawn
    assert set(record.edges) == _arcs(model)
    gids = {t.get_gid() for t in record.figure.axes[0].texts if t.get_gid()}
    assert gids == {f"{p}->{n}" for p, n in _arcs(model)}


def test_a_model_without_an_arc_does_not_draw_it():
    model = search.load_model(MODELS / "e1_paper.json")
    assert ("dropOff_1", "onTop_1") not in _arcs(model)  # PC-stable found no drop effect
    record = model_figure(model)
    assert ("dropOff_1", "onTop_1") not in record.edges
    # and no panel per drop interval: the drop height is no parent of the goal
    assert record.panels == ["xOff_1,yOff_1: cube 1"]


def test_no_arc_crosses_another_node_box(drawn):
    model, record = drawn
    pos = record.positions
    half_w, half_h = 0.45, 0.12  # a label box in data units (x: one column per treatment)
    for p, n in record.edges:
        (x0, y0), (x1, y1) = pos[p], pos[n]
        if abs(y0 - y1) < 1e-9 and abs(x1 - x0) > 3.5:
            continue  # a long jump inside a row bows below it
        for t in np.linspace(0.05, 0.95, 200):
            x, y = x0 + t * (x1 - x0), y0 + t * (y1 - y0)
            for m, (mx, my) in pos.items():
                if m in (p, n):
                    continue
                assert not (abs(x - mx) < half_w and abs(y - my) < half_h), (p, n, m)


def test_tower_panels_show_each_cube_with_the_others_centred():
    import matplotlib.pyplot as plt

    model = search.load_model(MODELS / "e2_paper_3stack.json")
    record = model_figure(model, counts=True)
    plt.close(record.figure)
    assert record.panels == [f"xOff_{k},yOff_{k}: cube {k}, other cubes centred" for k in (1, 2, 3)]
    texts = [t.get_text() for a in record.figure.axes[1:4] for t in a.texts]
    assert any("n=" in t for t in texts)  # counts=True: training rows behind each cell


def test_the_cube_1_panel_is_the_table_probability(tmp_path):
    # cube 1's panel cell equals the model's exact p at that state (others centred)
    model = search.load_model(MODELS / "e2_paper_3stack.json")
    record = plot_model(model, tmp_path / "f.png")
    assert (tmp_path / "f.png").stat().st_size > 10_000
    space = model.space
    values = {
        n: space.midpoints[i][space.interval(n, 0.0) if not n.startswith("drop") else 0]
        for i, n in enumerate(space.names)
    }
    values["xOff_1"] = space.midpoints[0][0]  # the outermost x interval
    want = model.p(values)
    fig = record.figure
    cell = [t for t in fig.axes[1].texts if t.get_position() == (0, space.interval("yOff_1", 0))]
    assert cell and float(cell[0].get_text()) == pytest.approx(want, abs=0.005)
