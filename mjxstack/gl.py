"""The off-screen OpenGL platform for rendering, chosen before anything imports mujoco.

mujoco picks its OpenGL layer when it is first imported (``MUJOCO_GL``; GLFW by default, which
needs a display). Importing :mod:`mjxstack` sets ``MUJOCO_GL`` to ``egl`` when the EGL library
is installed, else to ``osmesa`` when OSMesa is, unless the user has set it: rendering then
works headless, and nothing else changes.
"""

from __future__ import annotations

import ctypes.util
import os

__all__ = ["choose_gl"]


def choose_gl() -> str | None:
    """Set ``MUJOCO_GL`` (if unset) to a headless platform; returns the value in force."""
    if "MUJOCO_GL" not in os.environ:
        if ctypes.util.find_library("EGL"):
            os.environ["MUJOCO_GL"] = "egl"
        elif ctypes.util.find_library("OSMesa"):
            os.environ["MUJOCO_GL"] = "osmesa"
            os.environ.setdefault("PYOPENGL_PLATFORM", "osmesa")
    return os.environ.get("MUJOCO_GL")


choose_gl()
