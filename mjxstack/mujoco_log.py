"""Where native MuJoCo's warnings go: the run's own log, never the user's working directory.

MuJoCo writes each warning (``Nan, Inf or huge value in QACC ...``: a lane whose physics blew
up, which the native backend records as non-finite) to ``MUJOCO_LOG.TXT`` in the current
directory and to the console. A data set run sends them to ``OUT/mujoco.log`` instead
(:func:`warnings_to`, around the simulation, in every worker process), and the other native
simulations (renders, Ray tasks) to :data:`DEFAULT_LOG`.
"""

from __future__ import annotations

import contextlib
import os
import time
from collections.abc import Iterator
from pathlib import Path

__all__ = ["DEFAULT_LOG", "warnings_to"]

#: The log of native simulations that belong to no data set.
DEFAULT_LOG = Path(os.path.expanduser("~/.cache/stackfix/mujoco.log"))


@contextlib.contextmanager
def warnings_to(path: str | os.PathLike = DEFAULT_LOG) -> Iterator[Path]:
    """Send MuJoCo's warnings to ``path`` (appended, created on the first warning) while the
    block runs, and only there (not to the console); the previous setting after it.

    Parameters
    ----------
    path
        The log file; its folder is created if needed.

    Yields
    ------
    pathlib.Path
        The log file.
    """
    import mujoco

    path = Path(path)
    with contextlib.suppress(OSError):
        path.parent.mkdir(parents=True, exist_ok=True)
    if hasattr(mujoco, "MjLogConfig"):
        config = mujoco.MjLogConfig.get()
        old = (config.logfile, config.logto_console, config.logto_file)
        config.logfile, config.logto_console, config.logto_file = str(path), False, True
        config.set()
        try:
            yield path
        finally:
            config = mujoco.MjLogConfig.get()
            config.logfile, config.logto_console, config.logto_file = old
            config.set()
        return
    previous = mujoco.get_mju_user_warning()

    def write(message: str) -> None:
        stamp = time.strftime("%a %b %d %H:%M:%S %Y")
        with contextlib.suppress(OSError), open(path, "a", encoding="utf-8") as fh:
            fh.write(f"WARNING {stamp}: {message}\n")

    mujoco.set_mju_user_warning(write)
    try:
        yield path
    finally:
        mujoco.set_mju_user_warning(previous)
