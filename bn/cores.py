"""How many threads a batch of counting should use: the cores other processes leave free.

PC-stable counts its contingency tables in batches, thousands per run. Spread over numba's
threads, a batch waits for its slowest thread; on a machine where other processes keep a core
busy, the thread that shares that core (and every hand-off to a thread that is not running)
makes a parallel batch slower than the calling thread alone: measured 3x slower than one
thread with one other process spinning on a 2-core machine. So before each batch the
:class:`FreeCores` monitor estimates how many of this process's cores are free of other
processes' work, from the kernel's per-CPU busy time (``/proc/stat``) less this process's own
CPU time, over the time since its last look; a batch runs in parallel only while at least two
cores are free (:func:`kernel_threads`), and in the calling thread alone otherwise. The counts
and statistics are the same either way, bit for bit (see :mod:`bn.kernels`).

Where ``/proc/stat`` cannot be read (not Linux), the one-minute load average stands in for the
other processes' work.
"""

from __future__ import annotations

import os
import threading
import time

__all__ = ["FreeCores", "kernel_threads"]

#: The shortest time between two looks at the machine (s): the kernel counts CPU time in
#: ticks of 10 ms, so shorter windows would be mostly rounding.
WINDOW_S = 0.1

#: Free cores a parallel batch needs, counting the one the calling thread runs on.
PARALLEL_FROM = 1.5


class FreeCores:
    """Estimates of the cores of this process's CPU set that other processes leave free.

    Parameters
    ----------
    stat
        The file of per-CPU time counters (``/proc/stat``).

    Examples
    --------
    >>> cores = FreeCores()
    >>> 0 <= cores() <= len(cores.cpus)
    True
    """

    def __init__(self, stat: str = "/proc/stat") -> None:
        self.stat = stat
        self.cpus = (
            sorted(os.sched_getaffinity(0))
            if hasattr(os, "sched_getaffinity")
            else list(range(os.cpu_count() or 1))
        )
        self._tick = os.sysconf("SC_CLK_TCK") if hasattr(os, "sysconf") else 100
        self._lock = threading.Lock()
        self._last = self._sample()
        self._free = float(len(self.cpus)) if self._last is not None else self._from_load()

    def _sample(self) -> tuple[float, float, float] | None:
        """``(wall s, busy s of our CPUs, this process's CPU s)``, or None without a stat file."""
        try:
            with open(self.stat, "rb") as fh:
                text = fh.read().decode("ascii", "replace")
        except OSError:
            return None
        wanted = {f"cpu{c}" for c in self.cpus}
        busy = 0
        seen = 0
        for line in text.splitlines():
            fields = line.split()
            if fields and fields[0] in wanted and len(fields) >= 9:
                # user nice system idle iowait irq softirq steal: all but idle and iowait
                v = [int(x) for x in fields[1:9]]
                busy += v[0] + v[1] + v[2] + v[5] + v[6] + v[7]
                seen += 1
        if seen == 0:
            return None
        return time.monotonic(), busy / self._tick, time.process_time()

    def _from_load(self) -> float:
        try:
            load = os.getloadavg()[0]
        except OSError:
            return float(len(self.cpus))
        return max(0.0, len(self.cpus) - load)

    def __call__(self) -> float:
        """Free cores over the time since the last look (at most every :data:`WINDOW_S`)."""
        with self._lock:
            if self._last is None:
                return self._from_load()
            now = time.monotonic()
            if now - self._last[0] < WINDOW_S:
                return self._free
            sample = self._sample()
            if sample is None:
                return self._free
            wall = sample[0] - self._last[0]
            others = (sample[1] - self._last[1]) - (sample[2] - self._last[2])
            others = min(max(others / wall, 0.0), float(len(self.cpus)))
            self._free = len(self.cpus) - others
            self._last = sample
            return self._free


_MONITOR: FreeCores | None = None


def kernel_threads(limit: int, monitor: FreeCores | None = None) -> int:
    """Threads for the next batch.

    Parameters
    ----------
    limit
        The most threads (numba's thread count).
    monitor
        Where the free cores are read (default: one monitor for the process).

    Returns
    -------
    int
        ``limit`` or the free cores, whichever is fewer, while at least
        :data:`PARALLEL_FROM` cores are free of other processes' work; else 1 (the calling
        thread alone).
    """
    global _MONITOR
    if limit <= 1:
        return 1
    if monitor is None:
        if _MONITOR is None:
            _MONITOR = FreeCores()
        monitor = _MONITOR
    free = monitor()
    if free < PARALLEL_FROM:
        return 1
    return max(1, min(limit, int(free + 0.5)))
