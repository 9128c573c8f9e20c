"""Reading the balance model's file (:func:`load_balance`, :func:`balance_from_json`); its
format and writing are :mod:`search.balance.fileformat`'s, re-exported here."""

from __future__ import annotations

from search.balance.fileformat import FORMAT, VERSION, decisions_sha256, save, to_json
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
    from stackfix.files import read_json

    return balance_from_json(read_json(path, "model file", ModelError), repr(str(path)))


def balance_from_json(obj, source: str = "<model>") -> BalanceModel:
    """A model from its file's parsed content; a damaged or modified one is a ModelError
    naming ``source``."""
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
            n_cubes=int(obj["n_cubes"]),
            stages=stages,
            goal=Goal.from_json(obj["goal"]),
            ranges={t: (float(r[0]), float(r[1])) for t, r in obj["ranges"].items()},
            options=SearchOptions.from_json(obj.get("options")),
            structure=obj.get("structure"),
            meta=obj.get("meta"),
            noise_options=[SearchOptions.from_json(o) for o in obj.get("noise_options", [])],
            height_options={
                int(n): SearchOptions.from_json(o) for n, o in obj.get("height_options", {}).items()
            },
            scene=Scene.from_json(obj.get("scene")),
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
