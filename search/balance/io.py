"""The balance model's file: its format and version, reading (:func:`load_balance`,
:func:`balance_from_json`) and writing (:func:`to_json`, :func:`save`)."""

from __future__ import annotations

import hashlib
import json
from typing import Any

from search.balance.model import BalanceModel
from search.core.errors import ModelError, SearchError
from search.core.goal import Goal
from search.core.options import SearchOptions
from search.core.scene import Scene

__all__ = [
    "FORMAT",
    "VERSION",
    "balance_from_json",
    "decisions_sha256",
    "load_balance",
    "save",
    "to_json",
]

FORMAT = "stackfix.balance-model"
VERSION = 2
"""2: the options (noise-free and per noise level) are inside the file's checksum."""


def decisions_sha256(model: BalanceModel) -> str:
    """SHA-256 of what a query reads beside the causes: the fingerprint (causes, weights,
    goal, ranges, scene) and the stored options, noise-free and per noise level."""
    body = {
        "fingerprint": model.fingerprint,
        "options": model.options.to_json(),
        "noise_options": [o.to_json() for o in model.noise_options],
    }
    text = json.dumps(body, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


def to_json(model: BalanceModel) -> dict[str, Any]:
    """The content of ``model``'s file: format, version, causes, options, structure, meta and
    fingerprint."""
    body = model._content()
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
    out["checksum"] = decisions_sha256(model)
    return out


def save(model: BalanceModel, path) -> None:
    """Write ``model`` as JSON at ``path``, atomically."""
    from stackfix.files import atomic_write_text

    atomic_write_text(path, json.dumps(model.to_json(), indent=1) + "\n")


def load_balance(path) -> BalanceModel:
    """Read a model written by :meth:`BalanceModel.save`; a damaged file is a ModelError.

    Parameters
    ----------
    path
        The model file (JSON).

    Returns
    -------
    BalanceModel

    Examples
    --------
    >>> import tempfile
    >>> from bn.logistic import LogisticCause
    >>> c = LogisticCause("xBal_1_1", ("|xOver_1_1|",), (60.0, -2500.0))
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     BalanceModel(1, [(c,)]).save(tmp + "/m.json")
    ...     load_balance(tmp + "/m.json").stages[0][0].name
    'xBal_1_1'
    """

    try:
        with open(path, encoding="utf-8") as fh:
            obj = json.load(fh)
    except FileNotFoundError:
        msg = f"model file {str(path)!r} does not exist"
        raise ModelError(msg) from None
    except (OSError, ValueError) as exc:
        msg = f"cannot read model file {str(path)!r}: {exc}"
        raise ModelError(msg) from None
    return balance_from_json(obj, repr(str(path)))


def balance_from_json(obj, source: str = "<model>") -> BalanceModel:
    from bn.errors import BNError
    from bn.logistic import LogisticCause

    if not isinstance(obj, dict) or obj.get("format") != FORMAT:
        msg = f"{source} is not a {FORMAT} file"
        raise ModelError(msg)
    if obj.get("version") != VERSION:
        msg = f"{source}: unsupported version {obj.get('version')!r}; expected {VERSION}"
        raise ModelError(msg)
    try:
        stages = [[LogisticCause.from_json(c) for c in causes] for causes in obj["stages"]]
        model = BalanceModel(
            int(obj["n_cubes"]),
            stages,
            Goal.from_json(obj["goal"]),
            {t: (float(r[0]), float(r[1])) for t, r in obj["ranges"].items()},
            SearchOptions.from_json(obj.get("options")),
            obj.get("structure"),
            obj.get("meta"),
            [SearchOptions.from_json(o) for o in obj.get("noise_options", [])],
            Scene.from_json(obj.get("scene")),
        )
    except (KeyError, TypeError, ValueError, IndexError, BNError, SearchError) as exc:
        msg = f"{source}: malformed balance model ({exc})"
        raise ModelError(msg) from None
    if obj.get("fingerprint") != model.fingerprint or obj.get("checksum") != decisions_sha256(
        model
    ):
        msg = f"{source}: content does not match its fingerprint (the file was modified)"
        raise ModelError(msg)
    return model
