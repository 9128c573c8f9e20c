"""The balance model's file format: its name and version, its checksum and its content
(:func:`to_json`, :func:`save`). Reading a file back is :mod:`search.balance.io`'s."""

from __future__ import annotations

import hashlib
import json
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from search.balance.model import BalanceModel

__all__ = ["FORMAT", "VERSION", "content", "decisions_sha256", "fingerprint", "save", "to_json"]

FORMAT = "stackfix.balance-model"
VERSION = 2
"""2: the options (noise-free and per noise level) are inside the file's checksum."""


def content(model: BalanceModel) -> dict[str, Any]:
    """What a model's answers depend on: its height, goal, ranges, causes and (for other
    cubes than the paper's 5 cm ones of 100 g) its scene."""
    from search.core.scene import Scene

    out = {
        "n_cubes": model.n_cubes,
        "goal": model.goal.to_json(),
        "ranges": {t: list(r) for t, r in model.ranges.items()},
        "stages": [[c.to_json() for c in causes] for causes in model.stages],
    }
    if model.scene != Scene():  # the paper's cubes: files of old keep their form
        out["scene"] = model.scene.to_json()
    return out


def fingerprint(model: BalanceModel) -> str:
    """SHA-256 of :func:`content`."""
    text = json.dumps(content(model), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


def decisions_sha256(model: BalanceModel) -> str:
    """SHA-256 of what a query reads beside the causes: the fingerprint (causes, weights,
    goal, ranges, scene) and the stored options, noise-free and per noise level."""
    body = {
        "fingerprint": model.fingerprint,
        "options": model.options.to_json(),
        "noise_options": [o.to_json() for o in model.noise_options],
    }
    if model.height_options:  # files without them keep their checksum
        body["height_options"] = {str(n): o.to_json() for n, o in model.height_options.items()}
    text = json.dumps(body, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


def to_json(model: BalanceModel) -> dict[str, Any]:
    """The content of ``model``'s file: format, version, causes, options, structure, meta and
    fingerprint."""
    body = content(model)
    out = {
        "format": FORMAT,
        "version": VERSION,
        **body,
        "options": model.options.to_json(),
        "structure": model.structure,
        "meta": model.meta,
        "fingerprint": model.fingerprint,
    }
    if model.noise_options:
        out["noise_options"] = [o.to_json() for o in model.noise_options]
    if model.height_options:
        out["height_options"] = {str(n): o.to_json() for n, o in model.height_options.items()}
    out["checksum"] = decisions_sha256(model)
    return out


def save(model: BalanceModel, path) -> None:
    """Write ``model`` as JSON at ``path``, atomically."""
    from stackfix.files import atomic_write_text

    atomic_write_text(path, json.dumps(to_json(model), indent=1) + "\n")
