"""What a kind of model implements to be one: :class:`ModelKind`, and the values that cross it.

A kind is a package (``search.paper``, ``search.balance``, or one of a user's own) holding one
object that implements :class:`ModelKind`, and one entry in the registry
(:mod:`search.kinds`) that names it. The command line and the library reach a kind's models
through that object only: ``stackfix learn``, ``choose`` and ``show`` call its
:meth:`~ModelKind.learn`, :meth:`~ModelKind.choose` and :meth:`~ModelKind.show` with the
options the user gave (:class:`Flags`), and print what it returns (:class:`Learned`,
:class:`Shown`); :func:`search.load_source` loads its files with :meth:`~ModelKind.load`. What
its models answer is the query interface of :mod:`search.core.protocol`.

A kind reads the flags it takes from :class:`Flags` and is never given one it does not: the
registry's entry lists the kind-specific options it accepts, and every other one given is
refused in one line before any work (:meth:`search.kinds.Kind.refuse`). Importing this module
loads the standard library only.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Protocol

if TYPE_CHECKING:
    from search.core.options import SearchOptions
    from search.core.scene import Scene

__all__ = ["Flags", "Learned", "ModelKind", "Shown", "TextTable", "lazy", "learn_record"]


class lazy:
    """A plugin's attribute that is the object at ``"module:name"``, imported when first read
    (so a registry of plugins loads none of their packages).

    Examples
    --------
    >>> class Plugin:
    ...     path_type = lazy("pathlib:Path")
    >>> Plugin().path_type.__name__
    'Path'
    """

    def __init__(self, path: str) -> None:
        self.path = path

    def __get__(self, obj, owner=None):
        from importlib import import_module

        module, _, name = self.path.partition(":")
        return getattr(import_module(module), name)


@dataclass(frozen=True)
class Flags:
    """The options of one command as the user gave them.

    Parameters
    ----------
    given
        Option (as typed, ``"--alpha"``) -> its value, for the options given only (a flag
        that was not given is absent, whatever its default).
    experiment
        The experiment named by ``--experiment`` (``"e1"``, ``"e2"``).
    options
        The search options (``--epsilon``, ``--target``, ...), one :class:`search.SearchOptions`.
    scene
        The cubes of the data set (its manifest's physics), for ``learn`` and ``choose``.

    Examples
    --------
    >>> f = Flags({"--alpha": 0.01}, "e1")
    >>> f.get("--alpha", 0.05), f.get("--iss", 1.0), "--alpha" in f
    (0.01, 1.0, True)
    """

    given: Mapping[str, Any] = field(default_factory=dict)
    experiment: str = "e1"
    options: SearchOptions | None = None
    scene: Scene | None = None

    def get(self, option: str, default: Any = None) -> Any:
        """The value given for ``option``, else ``default``."""
        return self.given.get(option, default)

    def __contains__(self, option: str) -> bool:
        return option in self.given


@dataclass(frozen=True)
class TextTable:
    """A table a command prints: a title, column headers and rows of text."""

    title: str
    headers: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]


@dataclass(frozen=True)
class Learned:
    """A model a kind learned or chose, and what the command says of it.

    Parameters
    ----------
    model
        The model (it has ``save(path)`` and ``fingerprint``).
    record
        What ``--json`` prints (the command adds the model's path), and ``choose --record``
        writes.
    lines
        What the command prints, line by line (the command adds where the model went).
    """

    model: Any
    record: dict[str, Any]
    lines: tuple[str, ...] = ()


@dataclass(frozen=True)
class Shown:
    """What ``stackfix show`` prints of a model: ``--json``'s record, its tables and lines."""

    record: dict[str, Any]
    tables: tuple[TextTable, ...] = ()
    lines: tuple[str, ...] = ()


def learn_record(experiment: str, report, model, **structure) -> dict[str, Any]:
    """What ``learn --json`` prints of a learned model (beside its path): the rows used and
    dropped, the structure found (the keyword arguments), the goal, options and fingerprint."""
    return {
        "experiment": experiment,
        "rows": report.n_rows,
        "dropped_rows": report.n_dropped,
        "dropped": report.dropped,
        **structure,
        "ntests": report.ntests,
        "goal": str(model.goal),
        "options": model.options.to_json(),
        "fingerprint": model.fingerprint,
    }


class ModelKind(Protocol):
    """What one kind of model implements (see the module docstring).

    Attributes
    ----------
    learn_steps : int
        The named steps :meth:`learn` reports to its ``progress`` (the command's bar).
    """

    learn_steps: int

    def check(self, option: str, value: Any) -> Any:
        """The value given for one of the options it accepts (the registry's entry), checked
        and normalised (the command line calls it as the option is read)."""
        ...

    def load(self, obj: Any, source: str) -> Any:
        """A model from its file's parsed content (a :class:`search.ModelError` naming
        ``source`` when it is damaged)."""
        ...

    def learn(self, frame: Any, flags: Flags, progress: Callable[[str], None]) -> Learned:
        """A model learned on the training rows of ``frame`` with the options of ``flags``."""
        ...

    def choose(
        self,
        train: Any,
        flags: Flags,
        simulate: Callable[[Any], Any],
        progress: Callable[[str], None] | None,
    ) -> Learned:
        """A model chosen on held-out training towers (corrections simulated by
        ``simulate``), learned on every training tower with what was chosen stored."""
        ...

    def show(self, model: Any, plot: Any, flags: Flags) -> Shown:
        """What ``stackfix show`` prints of ``model``, its figure written to ``plot`` (a path,
        or None for no figure)."""
        ...

    def adapt_steps(self, flags: Flags) -> int:
        """The named steps :meth:`adapt` reports with these options."""
        ...

    def adapt(
        self,
        model: Any,
        frame: Any,
        flags: Flags,
        simulate: Callable[[Any], Any],
        progress: Callable[[str], None],
    ) -> Learned:
        """``model`` adapted to the new towers of ``frame`` (``stackfix adapt``; corrections
        simulated by ``simulate`` where a choice needs them); a kind whose models cannot be
        adapted refuses in one :class:`search.InputError`."""
        ...
