"""See a tower: its motion re-simulated (native MuJoCo) and rendered off-screen.

:func:`record` simulates one tower stage by stage exactly as a data set does (the native
backend, the same release rule and status test) and keeps every step; :func:`render_frames`
draws the frames (cubes in distinct colours, a camera that frames the whole tower, each cube's
offsets printed); :func:`write_animation` writes them as an animated GIF and a PNG filmstrip of
the key frames (the release of each cube, the moment of failure, the final state);
:func:`write_comparison` puts two towers side by side (an action and its correction).

Rendering is headless: importing :mod:`mjxstack` sets ``MUJOCO_GL`` to ``egl`` when the EGL
library is installed, else ``osmesa`` (:mod:`mjxstack.gl`); with neither, a
:class:`RenderError` names what to install.

    python -m mjxstack.render data/e2-test --sample 7 --out tower7.gif
    python -m mjxstack.render --params corrected.csv --row 3 --out fix.gif
    python -m mjxstack.render xOff_1=0.01 yOff_1=0 dropOff_1=0.02 --out one.gif
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated

import numpy as np
import typer

from mjxstack.config import PhysicsConfig
from mjxstack.errors import SimError

__all__ = [
    "RenderError",
    "Recording",
    "record",
    "render_frames",
    "write_animation",
    "write_comparison",
]

#: Cube colours, cube 1 first (the base is grey).
COLOURS = [
    (0.12, 0.47, 0.71),
    (1.00, 0.50, 0.05),
    (0.17, 0.63, 0.17),
    (0.84, 0.15, 0.16),
    (0.58, 0.40, 0.74),
    (0.55, 0.34, 0.29),
    (0.89, 0.47, 0.76),
    (0.50, 0.50, 0.50),
    (0.74, 0.74, 0.13),
    (0.09, 0.75, 0.81),
]


class RenderError(SimError):
    """Rendering is impossible here (no off-screen OpenGL) or was asked wrongly."""


@dataclass
class Recording:
    """One tower's motion: ``frames`` are full qpos vectors of a scene with ``n_cubes`` upper
    cubes (cubes not yet released are parked out of view), ``stage`` and ``step`` say where
    each frame is, ``outcome`` is the simulated row (as :func:`mjxstack.simulate` gives)."""

    params: np.ndarray
    physics: PhysicsConfig
    frames: np.ndarray
    stage: np.ndarray
    step: np.ndarray
    outcome: dict

    @property
    def n_cubes(self) -> int:
        return len(self.params)

    def keyframes(self) -> list[tuple[int, str]]:
        """(frame index, label): each cube's release, the failure, the final state."""
        out = []
        for i in range(1, self.n_cubes + 1):
            where = np.flatnonzero(self.stage == i)
            if not len(where):
                break
            out.append((int(where[0]), f"cube {i} released"))
            status = self.outcome.get(f"status_{i}")
            if status not in ("settled", None):
                out.append((int(where[-1]), f"stage {i}: {status}"))
        last = len(self.frames) - 1
        if out[-1][0] != last:
            out.append((last, "final"))
        return out


def record(params, physics: PhysicsConfig | None = None) -> Recording:
    """Simulate one tower (``(N, 3)`` offsets in metres) and keep its motion."""
    from mjxstack.params import check_params
    from mjxstack.simulate import simulate

    physics = physics or PhysicsConfig()
    p, _ = check_params(np.asarray(params, dtype=np.float64)[None], source="tower")
    paths: list = []
    row = simulate(p, physics, backend="native", batch=1, paths=paths).iloc[0].to_dict()
    n = p.shape[1]
    nb = 7 * (n + (1 if physics.free_base else 0))
    park = _parked(n, physics)
    frames, stage, step = [], [], []
    for i, lanes in enumerate(paths, start=1):
        path = lanes[0]
        for t, q in enumerate(path):
            full = park.copy()
            full[: len(q)] = q
            frames.append(full)
            stage.append(i)
            step.append(t)
    return Recording(
        p[0], physics, np.asarray(frames).reshape(-1, nb), np.array(stage), np.array(step), row
    )


def _parked(n: int, physics: PhysicsConfig) -> np.ndarray:
    """qpos with every upper cube far below the table (out of view)."""
    bodies = n + (1 if physics.free_base else 0)
    q = np.zeros(7 * bodies)
    for b in range(bodies):
        q[7 * b : 7 * b + 7] = [0, 0, -10.0 - b, 1, 0, 0, 0]
    if physics.free_base:
        q[:7] = [0, 0, physics.half, 1, 0, 0, 0]
    return q


def render_frames(
    rec: Recording, *, size: tuple[int, int] = (320, 240), fps: float = 30.0, keep=None
) -> tuple[list, list[int]]:
    """RGB frames (PIL images) of a recording at ``fps`` of simulated time (every frame in
    ``keep`` too); returns the images and the recording's frame index of each."""
    import mujoco
    from PIL import Image

    from mjxstack.scene import build_model

    model = build_model(rec.n_cubes, rec.physics)
    for g in range(model.ngeom):
        name = model.geom(g).name
        if name.startswith("CubeUp"):
            r, gg, b = COLOURS[(int(name.removeprefix("CubeUp")) - 1) % len(COLOURS)]
            model.geom_rgba[g] = (r, gg, b, 1.0)
        elif name == "CubeDown":
            model.geom_rgba[g] = (0.22, 0.22, 0.26, 1.0)
        elif name == "table":
            model.geom_rgba[g] = (0.92, 0.92, 0.90, 1.0)
    model.vis.headlight.ambient[:] = (0.45, 0.45, 0.45)
    model.vis.headlight.diffuse[:] = (0.65, 0.65, 0.65)
    data = mujoco.MjData(model)
    width, height = size
    try:
        renderer = mujoco.Renderer(model, height, width)
    except Exception as exc:  # no OpenGL context: a one-line error naming the fix
        msg = (
            f"no off-screen renderer ({type(exc).__name__}: {str(exc).splitlines()[0]}); "
            "install EGL (Debian: libegl1) or OSMesa (libosmesa6), and import mjxstack "
            "before mujoco (or set MUJOCO_GL=egl)"
        )
        raise RenderError(msg) from None
    cam = mujoco.MjvCamera()
    top = (rec.n_cubes + 1) * rec.physics.cube_size
    cam.lookat[:] = (0.0, 0.0, top / 2)
    cam.distance = 0.22 + 1.6 * top
    cam.azimuth, cam.elevation = 135.0, -14.0
    stride = max(1, round(1.0 / (fps * rec.physics.timestep)))
    wanted = sorted(
        set(range(0, len(rec.frames), stride)) | {len(rec.frames) - 1} | set(keep or [])
    )
    images = []
    try:
        for i in wanted:
            data.qpos[:] = rec.frames[i]
            mujoco.mj_kinematics(model, data)
            renderer.update_scene(data, cam)
            images.append(_annotate(Image.fromarray(renderer.render()), rec, i))
    finally:
        renderer.close()
    return images, wanted


def _annotate(img, rec: Recording, i: int):
    from PIL import ImageDraw

    draw = ImageDraw.Draw(img)
    stage = int(rec.stage[i])
    lines = [f"stage {stage}/{rec.n_cubes}  t = {rec.step[i] * rec.physics.timestep:.2f} s"]
    for k, (x, y, z) in enumerate(rec.params[:stage], start=1):
        lines.append(f"cube {k}: x {1000 * x:+.1f} y {1000 * y:+.1f} drop {1000 * z:.1f} mm")
    for j, text in enumerate(lines):
        colour = (255, 255, 255) if j == 0 else tuple(int(255 * c) for c in COLOURS[(j - 1) % 10])
        draw.text((4, 2 + 11 * j), text, fill=colour)
    return img


def _outcome_text(rec: Recording) -> str:
    tops = [rec.outcome.get(f"onTop_{i}") for i in range(1, rec.n_cubes + 1)]
    shown = ["?" if v is None or v != v else str(int(v)) for v in tops]
    return "onTop " + "/".join(shown)


def write_animation(
    rec: Recording,
    out: str | os.PathLike,
    *,
    size: tuple[int, int] = (320, 240),
    fps: float = 30.0,
) -> dict:
    """Write an animated GIF at ``out`` (``.gif``) and the key-frame filmstrip beside it
    (``.png``; ``out`` itself when it is a ``.png``), both or neither. Returns what was
    written."""
    out = Path(out)
    keys = rec.keyframes()
    images, index = render_frames(rec, size=size, fps=fps, keep=[k for k, _ in keys])
    by_index = dict(zip(index, images, strict=True))
    strip = _filmstrip([(by_index[k], label) for k, label in keys], _outcome_text(rec))
    png = out if out.suffix.lower() == ".png" else out.with_suffix(".png")
    written = {"filmstrip": str(png), "keyframes": [label for _, label in keys]}
    frames = [by_index[i] for i in index]
    _write_both(png, strip, None if out.suffix.lower() == ".png" else out, frames, fps)
    if out.suffix.lower() != ".png":
        written["animation"] = str(out)
        written["frames"] = len(frames)
    return written


def _write_both(png: Path, picture, gif: Path | None, frames: list, fps: float) -> None:
    """The PNG and the GIF, both or neither: the GIF is published while the PNG is still a
    temporary file, so a GIF that cannot be written leaves no PNG behind."""
    from stackfix.files import atomic_write

    def write_png(tmp: str) -> None:
        picture.save(tmp, format="PNG")
        if gif is not None:
            _write_gif(gif, frames, fps)

    atomic_write(png, write_png)


def _write_gif(out: Path, frames: list, fps: float) -> None:
    """An animated GIF, atomically; the last frame is held for a second before the loop."""
    from stackfix.files import atomic_write

    def gif(tmp: str) -> None:
        frames[0].save(
            tmp,
            format="GIF",
            save_all=True,
            append_images=[*frames[1:], *[frames[-1]] * round(fps)],
            duration=round(1000 / fps),
            loop=0,
        )

    atomic_write(out, gif)


def _filmstrip(panels, caption: str):
    from PIL import Image, ImageDraw

    w, h = panels[0][0].size
    strip = Image.new("RGB", (w * len(panels), h + 28), "white")
    draw = ImageDraw.Draw(strip)
    for j, (img, label) in enumerate(panels):
        strip.paste(img, (j * w, 0))
        draw.text((j * w + 4, h + 2), label, fill=(0, 0, 0))
    draw.text((4, h + 15), caption, fill=(0, 0, 0))
    return strip


def write_comparison(
    left: Recording,
    right: Recording,
    out: str | os.PathLike,
    *,
    labels: tuple[str, str] = ("original", "corrected"),
    caption: str = "",
    size: tuple[int, int] = (320, 240),
    fps: float = 30.0,
) -> dict:
    """Two towers side by side (e.g. an action and its correction): an animated GIF at
    ``out`` and a filmstrip of their final states beside it (``.png``)."""
    import textwrap

    from PIL import Image, ImageDraw

    out = Path(out)
    a, _ = render_frames(left, size=size, fps=fps)
    b, _ = render_frames(right, size=size, fps=fps)
    n = max(len(a), len(b))
    a += [a[-1]] * (n - len(a))
    b += [b[-1]] * (n - len(b))
    w, h = size
    lines = textwrap.wrap(caption, width=max(20, (2 * w) // 6))[:4]
    head = 14 + 12 * len(lines)

    def pair(x, y):
        img = Image.new("RGB", (2 * w, h + head), "white")
        img.paste(x, (0, head))
        img.paste(y, (w, head))
        draw = ImageDraw.Draw(img)
        draw.text((4, 1), f"{labels[0]}: {_outcome_text(left)}", fill=(0, 0, 0))
        draw.text((w + 4, 1), f"{labels[1]}: {_outcome_text(right)}", fill=(0, 0, 0))
        for j, line in enumerate(lines):
            draw.text((4, 13 + 12 * j), line, fill=(60, 60, 60))
        return img

    frames = [pair(x, y) for x, y in zip(a, b, strict=True)]
    png = out if out.suffix.lower() == ".png" else out.with_suffix(".png")
    _write_both(png, frames[-1], None if out.suffix.lower() == ".png" else out, frames, fps)
    written = {"picture": str(png)}
    if out.suffix.lower() != ".png":
        written["animation"] = str(out)
    return written


# ---------------------------------------------------------------------- command line
def _tower_of_values(values: list[str]) -> np.ndarray:
    from stackfix.assignments import parse_assignments
    from stackfix.variables import CUBE_TREATMENTS

    pairs = {}
    given = parse_assignments(
        values, what="value", example="xOff_1=0.01", split=False, error=RenderError
    )
    for name, raw in given.items():
        try:
            pairs[name] = float(raw)
        except ValueError:
            msg = f"{name}={raw!r} is not a number"
            raise RenderError(msg) from None
    n = len(pairs) // 3
    need = [f"{k}_{i}" for i in range(1, n + 1) for k in CUBE_TREATMENTS]
    if n < 1 or sorted(need) != sorted(pairs):
        msg = f"give xOff_i, yOff_i, dropOff_i for cubes 1..N, got {sorted(pairs)}"
        raise RenderError(msg)
    return np.array([[pairs[f"{k}_{i}"] for k in CUBE_TREATMENTS] for i in range(1, n + 1)])


def _tower_of_sample(data: Path, sample: int):
    from mjxstack.dataset import read_dataset, read_manifest
    from stackfix.variables import CUBE_TREATMENTS

    frame = read_dataset(data)
    rows = frame.index[frame["sample"] == sample]
    if not len(rows):
        lo, hi = int(frame["sample"].min()), int(frame["sample"].max())
        msg = f"sample {sample} is not in data set {str(data)!r} (samples {lo}..{hi})"
        raise RenderError(msg)
    row = frame.loc[rows[0]]
    n = sum(1 for c in frame.columns if str(c).startswith("onTop_"))
    tower = np.array(
        [[row[f"{k}_{i}"] for k in CUBE_TREATMENTS] for i in range(1, n + 1)], dtype=float
    )
    identity = read_manifest(data).get("identity", {}) if data.is_dir() else {}
    physics = (
        PhysicsConfig.from_dict(identity["physics"]) if "physics" in identity else PhysicsConfig()
    )
    tops = [row[f"onTop_{i}"] for i in range(1, n + 1)]
    return tower, physics, tops, identity.get("backend", "mjx")


def _main(
    values: list[str] | None = None,
    data: Path | None = None,
    sample: int | None = None,
    params: Path | None = None,
    row: int | None = None,
    out: Path = Path("tower.gif"),
    fps: float = 30.0,
    size: str = "320x240",
) -> None:
    try:
        width, height = (int(v) for v in size.lower().split("x"))
        if not (16 <= width <= 2048 and 16 <= height <= 2048):
            raise ValueError
    except ValueError:
        msg = f"--size={size!r}: expected WIDTHxHEIGHT, each in [16, 2048], e.g. 320x240"
        raise RenderError(msg) from None
    if values and "=" not in values[0] and data is None:  # DATA given as the first argument
        data, values = Path(values[0]), values[1:]
    given = [data is not None, params is not None, bool(values)]
    if sum(given) != 1:
        msg = "give one tower: --data DATA --sample N, --params FILE --row K, or NAME=VALUE pairs"
        raise RenderError(msg)
    expected, backend, physics = None, None, PhysicsConfig()
    if data is not None:
        if sample is None:
            msg = "DATA needs --sample N (the row's `sample` label)"
            raise RenderError(msg)
        tower, physics, expected, backend = _tower_of_sample(data, sample)
    elif params is not None:
        from mjxstack.params import read_params

        towers, _ = read_params(params)
        if row is None or not 1 <= row <= len(towers):
            msg = f"--row={row!r}: expected a row number in [1, {len(towers)}] of {params}"
            raise RenderError(msg)
        tower = towers[row - 1]
    else:
        tower = _tower_of_values(values or [])
    rec = record(tower, physics)
    written = write_animation(rec, out, size=(width, height), fps=fps)
    typer.echo(f"simulated (native MuJoCo): {_outcome_text(rec)}")
    if expected is not None:
        shown = ["?" if v is None or v != v else str(int(v)) for v in expected]
        got = _outcome_text(rec).removeprefix("onTop ").split("/")
        if got == shown:
            typer.echo(f"equals the data set's row (onTop {'/'.join(shown)}, made with {backend})")
        else:
            typer.echo(
                f"differs from the data set's row (onTop {'/'.join(shown)}, made with {backend}): "
                "the pictures are native MuJoCo, the row is the data set's simulator"
            )
    for key in ("animation", "filmstrip"):
        if key in written:
            typer.echo(f"{key}: {written[key]}")


def _app():
    from stackfix.cli import OneLineErrorsCommand

    app = typer.Typer(add_completion=False, pretty_exceptions_enable=False)

    @app.command(cls=OneLineErrorsCommand)
    def render(
        values: Annotated[
            list[str] | None,
            typer.Argument(
                metavar="[DATA | NAME=VALUE...]",
                help="A data set (with --sample), or a tower's offsets, e.g. xOff_1=0.01.",
            ),
        ] = None,
        data: Annotated[
            Path | None, typer.Option("--data", help="A data set (rollout directory or file).")
        ] = None,
        sample: Annotated[
            int | None, typer.Option("--sample", help="The `sample` label of its row.")
        ] = None,
        params: Annotated[
            Path | None, typer.Option("--params", help="A params CSV/Parquet of towers.")
        ] = None,
        row: Annotated[
            int | None, typer.Option("--row", help="Its row number (1 = first).")
        ] = None,
        out: Annotated[
            Path, typer.Option("--out", "-o", help="Animated GIF (a .png filmstrip beside it).")
        ] = Path("tower.gif"),
        fps: Annotated[
            float, typer.Option("--fps", min=1, max=120, help="Frames per simulated second.")
        ] = 30.0,
        size: Annotated[str, typer.Option("--size", help="WIDTHxHEIGHT pixels.")] = "320x240",
    ) -> None:
        """Re-simulate one tower (native MuJoCo) and render it: a GIF and a key-frame strip."""
        from mjxstack.mujoco_log import warnings_to

        with warnings_to():
            _main(values, data, sample, params, row, out, fps, size)

    return app


if __name__ == "__main__":
    import sys

    _app()(prog_name=f"{Path(sys.executable).name} -m mjxstack.render")
