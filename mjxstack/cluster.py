"""The parts of a data set as Ray tasks: a cluster instead of this machine's workers.

Each missing part is one Ray task (one CPU) that runs :func:`mjxstack.part.compute_part`, the
code path of a local worker, on the rows shipped with the task (a :class:`mjxstack.part.PartWork`:
no node reads the ``--params`` file or plans the job again) and returns the part's simulated
rows; this process writes each part atomically into the data set as it comes back, so neither
``--out`` nor the params file need be on a file system the nodes share. Ray retries a task
whose worker process died (``max_retries``); a part is written once, when its task returns,
so a retried part is neither lost nor written twice. A rerun simulates only the parts still
missing, wherever they are run.

The cluster is ``RAY_ADDRESS`` when set (``ray start --head`` on one node, ``ray start
--address=HEAD:6379`` on the others), else a local Ray instance on this machine's cores.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import Any

from mjxstack.errors import ConfigError, SimError
from mjxstack.mujoco_log import warnings_to
from mjxstack.part import PartWork, compute_part

__all__ = ["RETRIES", "connect", "run_on_ray"]

#: Times Ray reruns a part whose worker died (a killed process, a lost node).
RETRIES = 3


def _ray():
    try:
        import ray
    except ImportError:
        msg = "--cluster ray needs Ray: pip install -e '.[ray]' (or pip install 'ray>=2.9')"
        raise ConfigError(msg) from None
    return ray


def connect():
    """Join ``RAY_ADDRESS`` (or start a local instance); returns the ``ray`` module."""
    ray = _ray()
    if ray.is_initialized():
        return ray
    address = os.environ.get("RAY_ADDRESS") or None
    if address is not None:
        _reachable(address)
    kwargs: dict[str, Any] = {"include_dashboard": False, "log_to_driver": False}
    if address is None:
        kwargs["num_cpus"] = len(os.sched_getaffinity(0))
    try:
        ray.init(address=address, **kwargs)
    except Exception as exc:  # Ray raises ConnectionError, RuntimeError, ... : one line
        text = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        msg = f"cannot reach the Ray cluster at RAY_ADDRESS={address!r}: {text}"
        raise SimError(msg) from None
    return ray


def _reachable(address: str, timeout: float = 5.0) -> None:
    """Refuse, in bounded time, a ``host:port`` address nothing listens on (Ray itself would
    retry for minutes)."""
    import socket

    text = address.removeprefix("ray://")
    host, sep, port = text.rpartition(":")
    if not sep or not port.isdigit():
        return  # "auto" and other forms: Ray resolves them
    try:
        socket.create_connection((host or "127.0.0.1", int(port)), timeout=timeout).close()
    except OSError as exc:
        msg = (
            f"cannot reach the Ray cluster at RAY_ADDRESS={address!r}: "
            f"{exc.strerror or type(exc).__name__} (start it with `ray start --head`, or unset "
            "RAY_ADDRESS for a local instance)"
        )
        raise SimError(msg) from None


def _task(work: PartWork):
    with warnings_to():  # the node's own log: the data set is not on this node
        return compute_part(work)


def run_on_ray(
    pl,
    writer,
    todo: list[int],
    progress: Callable[[int, int], None] | None = None,
    log: Callable[[str], None] | None = None,
) -> list[dict[str, float]]:
    """Simulate the parts ``todo`` of a prepared job as Ray tasks, writing each as it returns.

    ``pl`` is the job's :class:`mjxstack.run.Plan` (its ``work(start, stop)`` gives each part's
    rows) and ``writer`` its :class:`mjxstack.dataset.DatasetWriter`.
    """
    ray = connect()
    remote = ray.remote(num_cpus=1, max_retries=RETRIES)(_task)
    pending = {}
    for p in todo:
        start, stop = writer.part_range(p)
        pending[remote.remote(pl.work(start, stop))] = p
        if progress is not None:
            progress(0, stop - start)
    if log is not None:
        cpus = int(ray.cluster_resources().get("CPU", 0))
        log(f"{len(todo)} part(s) as Ray tasks on {cpus} CPU(s)")
    stats = []
    nodes = _alive_nodes(ray)
    try:
        while pending:
            done, _ = ray.wait(list(pending), num_returns=1, timeout=_POLL_S)
            if not done:
                try:
                    _check_nodes(ray, nodes, len(pending))
                except SimError:
                    # disconnect first: Ray's own notices of the lost node come before the
                    # error line, not after it
                    pending.clear()
                    ray.shutdown()
                    raise
                continue
            p = pending.pop(done[0])
            try:
                frame, st = ray.get(done[0])
            except ray.exceptions.RayError as exc:
                cause = getattr(exc, "cause", None) or exc
                text = str(cause).strip().splitlines()
                msg = (
                    f"part {p} failed on the cluster: {text[-1] if text else type(cause)}; the "
                    "parts already written are kept: rerun the same command to continue"
                )
                raise SimError(msg) from None
            writer.write_part(p, frame)
            stats.append(st)
            if progress is not None:
                progress(len(frame), 0)
    finally:
        for ref in pending:
            try:
                ray.cancel(ref, force=True)
            except Exception:  # noqa: BLE001 - a lost node's task cannot be cancelled: fine
                pass
    return stats


#: Seconds between two looks at the cluster's nodes while parts are running.
_POLL_S = 2.0


def _alive_nodes(ray) -> dict[str, float]:
    """``{node id: CPUs}`` of the cluster's live nodes."""
    return {
        n["NodeID"]: float(n.get("Resources", {}).get("CPU", 0))
        for n in ray.nodes()
        if n.get("Alive")
    }


def _check_nodes(ray, nodes: dict[str, float], running: int) -> None:
    """Raise when nodes were lost and the live ones have no CPU left for the parts (Ray
    retries a lost node's tasks on the others, but with none they would wait forever)."""
    alive = _alive_nodes(ray)
    lost = [n for n in nodes if n not in alive]
    if lost and sum(alive.values()) < 1:
        msg = (
            f"{len(lost)} Ray node(s) were lost with {running} part(s) unfinished, and the "
            "nodes left have no CPU for them; the parts already written are kept: restart the "
            "nodes (or use --cluster local) and rerun the same command to continue"
        )
        raise SimError(msg)
