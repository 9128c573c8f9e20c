"""A third kind of model that lives in the test suite only: a logistic model of the offsets
(:mod:`tests.search.toykind.model`) and its plugin (:mod:`tests.search.toykind.kind`), added to
the registry by one entry (:data:`ENTRY`) to show that a kind is a plug-in: every command runs
on it with no change to the command line, the query engine or the closed loop."""

from __future__ import annotations

from search.kinds import Kind

__all__ = ["ENTRY", "FORMAT"]

FORMAT = "tests.toy-logistic"

#: The toy kind's one registry entry (:func:`search.kinds.register`).
ENTRY = Kind(
    name="toy",
    summary="a logistic model of the offsets, each cube on its own (tests only)",
    source_kind="toy",
    format=FORMAT,
    tables=False,
    plugin_path="tests.search.toykind.kind:TOY",
)
