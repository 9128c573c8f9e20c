"""The off-screen OpenGL platform for rendering, chosen before anything imports mujoco.

mujoco picks its OpenGL layer when it is first imported (``MUJOCO_GL``; GLFW by default, which
needs a display). Importing :mod:`mjxstack` sets ``MUJOCO_GL`` to ``egl`` when the EGL library
is installed, else to ``osmesa`` when OSMesa is, unless the user has set it: rendering then
works headless, and nothing else changes.
"""

from __future__ import annotations

import ctypes
import os

__all__ = ["choose_gl"]


def _loadable(*names: str) -> bool:
    # dlopen (a few ms), not ctypes.util.find_library (which runs ldconfig: ~20 ms an import)
    for name in names:
        try:
            ctypes.CDLL(name)
        except OSError:
            continue
        return True
    return False


def choose_gl() -> str | None:
    """Set ``MUJOCO_GL`` (if unset) to a headless platform; returns the value in force."""
    if "MUJOCO_GL" not in os.environ:
        if _loadable("libEGL.so.1", "libEGL.so"):
            os.environ["MUJOCO_GL"] = "egl"
        elif _loadable("libOSMesa.so.8", "libOSMesa.so.6", "libOSMesa.so"):
            os.environ["MUJOCO_GL"] = "osmesa"
            os.environ.setdefault("PYOPENGL_PLATFORM", "osmesa")
    return os.environ.get("MUJOCO_GL")


choose_gl()
