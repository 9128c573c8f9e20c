"""Rendered rollouts: the pictures show the simulated tower, key frames are in order, and bad
input is one line."""

from __future__ import annotations

import numpy as np
from PIL import Image
from typer.testing import CliRunner

from mjxstack.config import PhysicsConfig
from mjxstack.render import COLOURS, _app, record, render_frames, write_animation
from mjxstack.simulate import simulate

P = PhysicsConfig()
STACKED = np.array([[0.0, 0.0, 0.01], [0.004, -0.002, 0.01]])
FALLS = np.array([[0.0, 0.0, 0.01], [0.012, 0.0, 0.02], [0.024, 0.005, 0.01]])


def _mask(img, colour, tol=0.6):
    """Pixels whose colour has the hue of ``colour`` (lighting scales brightness)."""
    a = np.asarray(img, dtype=float) / 255.0
    c = np.asarray(colour)
    norm = np.linalg.norm(a, axis=-1, keepdims=True) + 1e-9
    cos = (a / norm) @ (c / np.linalg.norm(c))
    return (cos > 0.97) & (norm[..., 0] > tol * 0.3)


def test_a_frame_has_the_asked_size_and_the_cubes_where_they_stand():
    rec = record(STACKED)
    images, index = render_frames(rec, size=(200, 150), fps=10)
    final = images[-1]
    assert final.size == (200, 150) and index[-1] == len(rec.frames) - 1
    low, high = _mask(final, COLOURS[0]), _mask(final, COLOURS[1])
    assert low.sum() > 50 and high.sum() > 50  # both cubes are in the picture
    rows = np.arange(150)[:, None]
    # cube 2 stands on cube 1: its pixels lie above (smaller image rows) cube 1's
    assert (rows * high).sum() / high.sum() < (rows * low).sum() / low.sum()


def test_the_recorded_motion_ends_at_the_simulated_pose():
    rec = record(FALLS)
    row = simulate(FALLS[None], P, backend="native", batch=1).iloc[0]
    assert rec.outcome["onTop_3"] == row["onTop_3"] == 0
    last = {i: np.flatnonzero(rec.stage == i)[-1] for i in (1, 2, 3)}
    for i in (1, 2, 3):
        pose = rec.frames[last[i]][7 * (i - 1) : 7 * (i - 1) + 3]
        np.testing.assert_allclose(pose, [row[f"x_{i}"], row[f"y_{i}"], row[f"z_{i}"]])


def test_a_falling_towers_filmstrip_shows_the_fall_after_the_release(tmp_path):
    rec = record(FALLS)
    keys = rec.keyframes()
    labels = [label for _, label in keys]
    assert labels == ["cube 1 released", "cube 2 released", "cube 3 released", "stage 3: fell"]
    frames = {label: k for k, label in keys}
    assert frames["stage 3: fell"] > frames["cube 3 released"]
    written = write_animation(rec, tmp_path / "t.gif", size=(160, 120), fps=15)
    with Image.open(written["filmstrip"]) as strip:
        assert strip.size[0] == 4 * 160
    with Image.open(written["animation"]) as gif:
        assert gif.n_frames >= written["frames"] and gif.size == (160, 120)
    assert (tmp_path / "t.gif").stat().st_size < 1_000_000


def _run(*args):
    return CliRunner().invoke(_app(), [str(a) for a in args])


def _one_line(r, *words):
    assert r.exit_code == 2, r.output
    lines = r.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), r.output
    for w in words:
        assert w in lines[0], r.output


def test_the_command_renders_a_data_set_row_and_says_if_it_agrees(tmp_path):
    import pandas as pd

    from mjxstack.run import Job, execute, prepare

    job = Job(out=str(tmp_path / "d"), experiment="e2", n=4, seed=2, backend="native")
    execute(*prepare(job))
    r = _run(
        "--data", tmp_path / "d", "--sample", 1, "--out", tmp_path / "s.gif", "--size", "96x72"
    )
    assert r.exit_code == 0, r.output
    assert "equals the data set's row" in r.output
    r = _run(tmp_path / "d", "--sample", 2, "--out", tmp_path / "p.gif", "--size", "96x72")
    assert r.exit_code == 0 and "equals the data set's row" in r.output, r.output
    assert (tmp_path / "s.gif").exists() and (tmp_path / "s.png").exists()
    _one_line(
        _run("--data", tmp_path / "d", "--sample", 99, "--out", tmp_path / "x.gif"),
        "sample 99 is not in data set",
        "samples 0..3",
    )
    blocker = tmp_path / "file"
    blocker.write_text("x")
    _one_line(_run("xOff_1=0", "yOff_1=0", "dropOff_1=0.01", "--out", blocker / "x.gif"))
    _one_line(_run("xOff_1=0", "--out", tmp_path / "x.gif"), "give xOff_i, yOff_i, dropOff_i")
    _one_line(_run("--out", tmp_path / "x.gif"), "give one tower")
    pd.DataFrame({"xOff_1": [0.0], "yOff_1": [0.0], "dropOff_1": [0.01]}).to_csv(
        tmp_path / "p.csv", index=False
    )
    _one_line(
        _run("--params", tmp_path / "p.csv", "--row", 2, "--out", tmp_path / "x.gif"),
        "--row=2",
        "[1, 1]",
    )


def test_explain_renders_the_action_and_its_correction(tmp_path):
    from pathlib import Path

    from search.cli import app

    model = Path(__file__).resolve().parents[2] / "benchmarks/results/models/e2_paper_3stack.json"
    action = [f"{k}_{i}=0.0" for i in (1, 2, 3) for k in ("xOff", "yOff")]
    action = [*action, "xOff_1=0.02", "dropOff_1=0.01", "dropOff_2=0.01", "dropOff_3=0.01"]
    action = [a for a in action if a != "xOff_1=0.0"]
    gif = tmp_path / "e.gif"
    r = CliRunner().invoke(app, ["explain", str(model), *action, "--render", str(gif)])
    assert r.exit_code == 0, r.output
    with Image.open(tmp_path / "e.png") as picture:
        assert picture.size[0] == 2 * 320
    with Image.open(gif) as anim:
        assert anim.n_frames > 10


def test_a_render_that_cannot_write_its_animation_leaves_no_filmstrip(tmp_path):
    (tmp_path / "t.gif").mkdir()  # the animation's path is taken by a directory
    r = CliRunner().invoke(
        _app(), ["xOff_1=0", "yOff_1=0", "dropOff_1=0.01", "--out", str(tmp_path / "t.gif")]
    )
    assert r.exit_code == 2 and r.output.startswith("error:"), r.output
    assert "Traceback" not in r.output and len(r.output.strip().splitlines()) == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["t.gif"]  # no t.png, no temporary
