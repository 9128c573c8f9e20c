"""The closed loop on files: a model or table file and a test data set on disk
(:func:`evaluate_files`, ``stackfix evaluate``), the corrections simulated with the test data
set's own physics."""

from __future__ import annotations

import contextlib
from typing import Any

from search.evaluation.closed_loop import evaluate
from search.evaluation.scoring import Evaluation

__all__ = ["evaluate_files"]


@contextlib.contextmanager
def _terminate_as_exit():
    """While the block runs, a SIGTERM (``kill``, a job manager's stop) ends the process as
    ``SystemExit(143)`` raised in the main thread, so the block's temporary folders and
    worker processes are cleaned up on the way out (by default Python dies at once and leaves
    them). A handler someone else installed is left alone."""
    import signal
    import threading

    if (
        threading.current_thread() is not threading.main_thread()
        or signal.getsignal(signal.SIGTERM) is not signal.SIG_DFL
    ):
        yield
        return

    def stop(signum, frame):
        raise SystemExit(128 + signum)

    signal.signal(signal.SIGTERM, stop)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, signal.SIG_DFL)


def evaluate_files(
    source_path,
    test_path,
    *,
    online: bool = False,
    noise=None,
    execution=None,
    noise_seed: int = 0,
    observation=None,
    force: bool = False,
    backend: str | None = None,
    workers: int = 0,
    batch: int | None = None,
    work=None,
    console=None,
    quiet: bool = False,
    cluster: str = "local",
) -> tuple[Evaluation, dict[str, Any]]:
    """:func:`evaluate` on files: a model or table file and a test data set on disk.

    The corrections are simulated by :class:`search.DataSetSimulator`: ``mjxstack.resimulate``
    under the physics of the test data set's manifest (so that corrected and uncorrected towers
    obey the same physics) and, unless ``backend`` says otherwise, its backend. Each
    re-simulated set of plans is kept in ``work`` (resumable, named by the plans' content) or
    in a temporary folder, which is removed when the evaluation ends, is interrupted or is
    stopped by SIGTERM.

    Parameters
    ----------
    source_path
        A model or a table file.
    test_path
        The test towers: a ``mjxstack.rollout`` directory, or a CSV or Parquet file.
    online
        Correct cube by cube (needs a model).
    noise, execution, noise_seed, observation
        The noise the policy answers under, the hand's error every plan is executed with, its
        seed and, online, the error of the camera the placed cubes are seen through
        (:func:`search.evaluate`).
    force
        Score towers outside what the source answers instead of refusing them.
    backend, workers, batch, cluster
        The simulator of the corrections (``mjxstack.rollout``'s options).
    work
        The folder that keeps the re-simulations.
    console, quiet
        Progress goes to ``console`` (rich; stderr by default) unless ``quiet``.

    Returns
    -------
    (Evaluation, dict)
        The evaluation, and a JSON record of it with its provenance (source fingerprint, test
        data identity, simulator settings, package versions).

    Examples
    --------
    >>> import tempfile
    >>> import numpy as np
    >>> from search.evaluation.synthetic import rule_towers
    >>> from search.paper.synthetic import E1_SIZES, random_model
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     random_model(1, E1_SIZES, seed=11).save(tmp + "/model.json")
    ...     rule_towers(20, 1, np.random.default_rng(2)).to_csv(tmp + "/test.csv", index=False)
    ...     ev, record = evaluate_files(
    ...         tmp + "/model.json", tmp + "/test.csv", backend="native", work=tmp, quiet=True)
    >>> ev.n, record["source"]["kind"], record["simulator"]["backend"]
    (20, 'model', 'native')
    """
    import tempfile
    from pathlib import Path

    import mjxstack
    from search.core.scene import Scene
    from search.core.sources import load_source
    from search.evaluation.simulator import DataSetSimulator

    src = load_source(source_path)
    test_path = Path(test_path)
    frame = mjxstack.read_dataset(test_path)
    with _terminate_as_exit(), tempfile.TemporaryDirectory(prefix="stackfix-evaluate-") as tmp:
        folder = Path(work) if work is not None else Path(tmp)
        settings = {"backend": backend, "batch": batch, "workers": workers, "cluster": cluster}
        simulate = DataSetSimulator(test_path, folder, **settings, console=console, quiet=quiet)
        say = (
            (lambda text: console.print(text, highlight=False, markup=False))
            if console is not None and not quiet
            else None
        )
        ev = evaluate(
            src,
            frame,
            simulate,
            mode="online" if online else None,
            progress=say,
            noise=noise,
            execution=execution,
            noise_seed=noise_seed,
            scene=Scene.from_json(simulate.physics.to_dict()),
            observation=observation,
            force=force,
        )
    identity = simulate.identity
    record = {
        "source": {"path": str(source_path), "kind": src.kind, "fingerprint": src.fingerprint},
        "test_data": {
            "path": str(test_path),
            "rows": len(frame),
            "identity_sha256": mjxstack.identity_sha256(identity) if identity else None,
        },
        "simulator": simulate.record(),
        "evaluation": ev.to_json(),
        "versions": mjxstack.package_versions(),
    }
    return ev, record
