"""Process-wide JAX settings for the simulator, applied before JAX is first imported.

XLA flags only take effect if set before JAX initialises its CPU client, so this module sets
them through the environment the first time it is imported (existing user flags win):

* ``--xla_cpu_enable_concurrency_optimized_scheduler=false``: with the default scheduler a
  large single-device batch was seen to deadlock (all threads idle) on this kind of machine.
* ``--xla_cpu_multi_thread_eigen=false``: one thread per process; the rollout command runs
  one process per core instead, which measured faster and never hung (pmap over two host
  devices did).
* ``--xla_cpu_max_isa=AVX2`` (x86-64 only): with AVX-512 code a tower's outcome depended on its
  lane (the same 160 drops simulated in batches of 16 and 64, or in reverse order, settled 2 of
  them differently, x_1 = 0.061264 against 0.061272 m); limited to AVX2 every lane computes
  the same numbers, as on CPUs without AVX-512, so a data set does not depend on ``--batch``,
  on the order of its towers or on the CPU's generation.

It also turns on JAX's persistent compilation cache (``$STACKFIX_JAX_CACHE`` or
``~/.cache/stackfix/jax``) so a compiled MJX step is reused across processes and runs.
"""

from __future__ import annotations

import os
import platform
import sys
from pathlib import Path

_FLAGS = (
    "--xla_cpu_enable_concurrency_optimized_scheduler=false",
    "--xla_cpu_multi_thread_eigen=false",
    *(("--xla_cpu_max_isa=AVX2",) if platform.machine().lower() in ("x86_64", "amd64") else ()),
)
_done = False


def cache_dir() -> Path:
    """Directory of the persistent compilation cache."""
    env = os.environ.get("STACKFIX_JAX_CACHE")
    return Path(env) if env else Path.home() / ".cache" / "stackfix" / "jax"


def configure() -> None:
    """Set XLA flags (if JAX is not initialised yet) and enable the compilation cache."""
    global _done
    if _done:
        return
    if "jax" not in sys.modules:
        flags = os.environ.get("XLA_FLAGS", "")
        extra = [f for f in _FLAGS if f.split("=")[0] not in flags]
        os.environ["XLA_FLAGS"] = " ".join([flags, *extra]).strip()
        if not _has_accelerator_hint():
            os.environ.setdefault("JAX_PLATFORMS", "cpu")
    import logging

    # mujoco.mjx logs an import failure of the optional Warp backend at import time.
    logging.getLogger("mujoco").setLevel(logging.ERROR)
    logging.getLogger("mujoco.mjx").setLevel(logging.ERROR)
    import jax

    path = cache_dir()
    try:
        path.mkdir(parents=True, exist_ok=True)
        jax.config.update("jax_compilation_cache_dir", str(path))
        jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.5)
        jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)
    except OSError:
        pass  # an unwritable cache only costs compile time
    _done = True


def _has_accelerator_hint() -> bool:
    return bool(os.environ.get("CUDA_VISIBLE_DEVICES")) or Path("/dev/nvidia0").exists()
