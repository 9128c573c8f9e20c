"""The physics of a data set, as the simulator of corrected plans.

:class:`DataSetSimulator` is the ``simulate`` argument of :func:`search.evaluate`,
:func:`search.tradeoff` and :func:`search.select` for towers of a data set on disk: it runs
``mjxstack.resimulate`` under the data set's own physics (from its manifest) and, unless told
otherwise, its backend, so that corrected and uncorrected towers obey the same physics. Each
simulated set of plans is kept in ``store`` as a data set named by its content (resumable, and
reused by a later call with the same plans).
"""

from __future__ import annotations

import os
import time
from pathlib import Path
from typing import Any

from search.core.errors import StoreBusyError, StoreError

__all__ = ["DataSetSimulator"]


class DataSetSimulator:
    """``simulate(plans)`` under the physics of the data set at ``data``.

    Parameters
    ----------
    data
        The data set whose physics (and backend) the plans are simulated with: a
        ``mjxstack.rollout`` directory; a CSV or Parquet file has no manifest and gets the
        default physics.
    store
        The folder that keeps every simulated set of plans.
    backend
        ``"mjx"`` or ``"native"``; None: the data set's (MJX for a file).
    batch, workers, cluster
        As ``python -m mjxstack.rollout``.
    label
        What the progress bar calls the plans.
    console
        A rich console for the progress bar; None with ``quiet`` prints nothing.
    quiet
        No progress bar.
    calls
        The list that records each call (default: a new one); several simulators may share one.

    Attributes
    ----------
    physics
        The ``mjxstack.PhysicsConfig`` the plans are simulated with.
    identity
        The data set's manifest identity ({} for a file).
    calls
        One ``{"label", "rows", "wall_s"}`` appended per call (``wall_s`` about 0 when the
        store already held those plans).

    Examples
    --------
    >>> import tempfile
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     sim = DataSetSimulator(tmp + "/plans.csv", tmp, backend="native", quiet=True)
    ...     sim.backend, sim.physics.friction
    ('native', 0.6)
    """

    def __init__(
        self,
        data: str | os.PathLike,
        store: str | os.PathLike,
        *,
        backend: str | None = None,
        batch: int | None = None,
        workers: int = 0,
        cluster: str = "local",
        label: str = "corrections",
        console=None,
        quiet: bool = False,
        calls: list[dict[str, Any]] | None = None,
    ) -> None:
        import mjxstack
        from mjxstack.run import Job

        path = Path(data)
        manifest = mjxstack.read_manifest(path) if path.is_dir() else None
        self.identity: dict[str, Any] = (manifest or {}).get("identity", {})
        try:
            self.physics = (
                mjxstack.PhysicsConfig.from_dict(self.identity["physics"])
                if "physics" in self.identity
                else mjxstack.default_physics()
            )
        except mjxstack.ConfigError as exc:
            msg = f"the manifest of test data set {str(path)!r}: {exc}"
            raise mjxstack.ConfigError(msg) from None
        self.backend = backend or self.identity.get("backend", "mjx")
        self.batch = Job.batch if batch is None else batch
        self.workers, self.cluster, self.store = workers, cluster, Path(store)
        self.label, self.console, self.quiet = label, console, quiet
        self.calls: list[dict[str, Any]] = [] if calls is None else calls

    def __call__(self, plans):
        import mjxstack

        t0 = time.perf_counter()
        enabled = not self.quiet
        try:
            with mjxstack.rollout_progress(self.label, self.console, enabled=enabled) as bar:
                settings = {k: getattr(self, k) for k in ("physics", "backend", "batch")}
                settings |= {k: getattr(self, k) for k in ("workers", "store", "cluster")}
                frame = mjxstack.resimulate(plans, **settings, progress=bar[0], log=bar[1])
        except mjxstack.DatasetBusyError as exc:
            # the lock's advice names the rollout command's option; the store is ours
            msg = f"{exc.path!r} is being written by another run ({exc.holder})"
            msg += "; wait for it to finish"
            raise StoreBusyError(msg) from None
        except mjxstack.DatasetError as exc:
            # its advice names the rollout command's options (--out, --force); the store is ours
            raise StoreError(str(exc).split("; ")[0]) from None
        wall = round(time.perf_counter() - t0, 3)
        self.calls.append({"label": self.label, "rows": len(plans), "wall_s": wall})
        return frame

    def record(self) -> dict[str, Any]:
        """What the simulator is, for a result's provenance."""
        return {"backend": self.backend, "physics": self.physics.to_dict(), "cluster": self.cluster}
