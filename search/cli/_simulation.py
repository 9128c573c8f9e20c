"""The options of the commands that simulate corrected plans (``evaluate``, ``choose``).

Their choices and defaults are ``mjxstack``'s (``BACKENDS``, ``CLUSTERS``, ``Job``); this
module imports mjxstack, so only the commands that simulate load it. A command takes them as
one keyword, ``simulation``: the arguments of :class:`search.DataSetSimulator` and
:func:`search.evaluate_files` (``work`` included).
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer

from mjxstack.run import CLUSTERS, MAX_BATCH, Job
from mjxstack.simulate import BACKENDS
from search.cli._options import bundle, choice

__all__ = ["SIMULATION_OPTIONS", "with_simulation"]

Backend = choice("Backend", BACKENDS)
Cluster = choice("Cluster", CLUSTERS)

#: name -> (option, default), the defaults as the library defines them.
SIMULATION_OPTIONS: dict[str, tuple[Any, Any]] = {
    "backend": (
        Annotated[
            Backend | None,
            typer.Option("--backend", help="Simulator of the corrections; default: the data's."),
        ],
        None,
    ),
    "workers": (
        Annotated[
            int, typer.Option("--workers", min=0, help="Simulation processes (0: one per core).")
        ],
        Job.workers,
    ),
    "batch": (
        Annotated[
            int, typer.Option("--batch", min=1, max=MAX_BATCH, help="Lanes simulated together.")
        ],
        Job.batch,
    ),
    "cluster": (
        Annotated[
            Cluster,
            typer.Option("--cluster", help="Where corrections are simulated: local or ray tasks."),
        ],
        Cluster(Job.cluster),
    ),
    "work": (
        Annotated[
            Path | None,
            typer.Option(
                "--work",
                help="Keep the re-simulated data sets here (resumable); default: a temporary "
                "folder.",
            ),
        ],
        None,
    ),
}


def _simulation(*, backend, cluster, **rest) -> dict[str, Any]:
    return {
        "backend": Backend(backend).value if backend else None,
        "cluster": Cluster(cluster).value,
        **rest,
    }


#: ``@with_simulation()``: a command takes every option above as one dict, ``simulation``.
with_simulation = bundle(SIMULATION_OPTIONS, "simulation", _simulation)
