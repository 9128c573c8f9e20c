"""The kinds of correction model, and where each kind's parts live: the registry.

Two kinds answer the query interface (:class:`search.core.protocol.Source`):

* ``paper``: the paper's discrete network with interval CPTs and its lookup tables
  (:mod:`search.paper`; ``table`` is the command line's older name for it);
* ``balance``: our balance model, derived geometry nodes and logistic balance causes,
  answering from the action itself (:mod:`search.balance`).

A :class:`Kind` names its file ``format`` (how :func:`search.load_source` recognises a model
file by its content), how it is loaded from the parsed file, its learning configuration and
learner, its held-out choice, its figure, whether it has lookup tables, and the command-line
options it accepts or refuses. ``stackfix learn/choose --kind`` and ``stackfix show`` dispatch
through :data:`KINDS`, and a lookup table (``stackfix.table``, :mod:`search.paper.table`) is
recognised beside them: it is the answers of a model, not a kind of model.

Every part is named by its import path and loaded on first use, so importing this module loads
the standard library only (a command that does not need numpy, pandas or bn never loads them).

Examples
--------
>>> get("table") is get("paper"), get("balance").format
(True, 'stackfix.balance-model')
>>> get("magic")
Traceback (most recent call last):
...
search.core.errors.InputError: unknown model kind 'magic'; known: ['paper', 'balance']
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from importlib import import_module
from typing import Any

from search.core.errors import InputError

__all__ = ["CHOICES", "KINDS", "Kind", "Refusal", "get", "of_format", "of_source"]


def _load(path: str) -> Any:
    """The object at ``"module:name"``, imported now."""
    module, _, name = path.partition(":")
    return getattr(import_module(module), name)


@dataclass(frozen=True)
class Refusal:
    """Options of one command that a kind does not take, and the one line that refuses them.

    Parameters
    ----------
    command
        The command: ``"learn"``, ``"choose"`` or ``"show"``.
    options
        The options refused, as typed (``"--intervals"``), in the order a message names them.
    message
        The refusal; ``{options}`` is replaced by the options given, ``{belongs}`` by
        "belongs" or "belong".
    """

    command: str
    options: tuple[str, ...]
    message: str

    def check(self, given: Mapping[str, Any]) -> None:
        """Refuse the options of :attr:`options` that ``given`` (option -> its value, or
        whether it was given) holds a true value for: one :class:`search.InputError`.

        Examples
        --------
        >>> r = Refusal("learn", ("--iss", "--balance"), "{options} {belongs} elsewhere")
        >>> r.check({"--iss": False, "--balance": True})
        Traceback (most recent call last):
        ...
        search.core.errors.InputError: --balance belongs elsewhere
        """
        bad = [name for name in self.options if given.get(name)]
        if bad:
            belongs = "belongs" if len(bad) == 1 else "belong"
            msg = self.message.format(options=", ".join(bad), belongs=belongs)
            raise InputError(msg)


@dataclass(frozen=True)
class Kind:
    """One kind of correction model (see the module docstring).

    Parameters
    ----------
    name
        The registry's name (``--kind NAME``).
    summary
        What it is, in a few words (the help of ``--kind``).
    source_kind
        What its models answer as :attr:`search.core.protocol.Source.kind`.
    format
        The ``format`` field of its model files.
    tables
        Whether its models have lookup tables (``stackfix table build``).
    loader, config_path, learner_path, selection_path, select_path, figure_path
        ``"module:name"`` of: ``load(obj, source)`` (a model from its parsed file), its learning
        configuration class and learner, its held-out choice's configuration class and
        function, its figure (``figure(model, path, ...)``).
    aliases
        Other names ``--kind`` accepts for it.
    accepts
        ``(command, options)`` pairs: the options of that command that only some kinds take,
        and this one does.
    refuses
        The :class:`Refusal` of each command whose options it does not take.
    """

    name: str
    summary: str
    source_kind: str
    format: str
    tables: bool
    loader: str
    config_path: str
    learner_path: str
    selection_path: str
    select_path: str
    figure_path: str
    aliases: tuple[str, ...] = ()
    accepts: tuple[tuple[str, tuple[str, ...]], ...] = ()
    refuses: tuple[Refusal, ...] = ()

    def load(self, obj, source: str = "<model>"):
        """A model of this kind from its parsed file (a :class:`search.ModelError` names
        ``source`` when it is damaged)."""
        return _load(self.loader)(obj, source)

    @property
    def config(self) -> type:
        """The learning configuration class (:class:`search.LearnConfig`,
        :class:`search.BalanceConfig`)."""
        return _load(self.config_path)

    @property
    def learner(self):
        """``learner(frame, config, *, options, progress) -> (model, report)``."""
        return _load(self.learner_path)

    @property
    def selection(self) -> type:
        """The held-out choice's configuration class, with ``for_experiment(name, ...)``."""
        return _load(self.selection_path)

    @property
    def select(self):
        """The held-out choice (:func:`search.select`, :func:`search.select_balance`)."""
        return _load(self.select_path)

    @property
    def figure(self):
        """``figure(model, path, ...)``: writes the model's figure, returns what it drew."""
        return _load(self.figure_path)

    def accepted(self, command: str) -> tuple[str, ...]:
        """The options of ``command`` that only some kinds take, and this one does."""
        return dict(self.accepts).get(command, ())

    def refused(self, command: str) -> tuple[str, ...]:
        """The options of ``command`` this kind refuses."""
        return tuple(o for r in self.refuses if r.command == command for o in r.options)

    def refuse(self, command: str, given: Mapping[str, Any]) -> None:
        """Refuse, in one :class:`search.InputError`, the options of ``command`` given that this
        kind does not take (``given``: option -> its value, or whether it was given).

        Examples
        --------
        >>> get("paper").refuse("learn", {"--intervals": "xOff=4"})  # the paper's: taken
        >>> get("balance").refused("show"), get("balance").accepted("choose")
        (('--counts',), ('--prevented', '--noise', '--noise-seed', '--cubes'))
        >>> get("balance").refuse("show", {"--counts": True})  # doctest: +ELLIPSIS
        Traceback (most recent call last):
        ...
        search.core.errors.InputError: --counts shows the ...; a balance model has none
        """
        for refusal in self.refuses:
            if refusal.command == command:
                refusal.check(given)


_BALANCE_REFUSES = "{options} {belongs} to --kind table; a balance model does not take them"
_PAPER_LEARN = (
    "--intervals",
    "--iss",
    "--discretize",
    "--candidates",
    "--structure-intervals",
    "--stage-aware",
    "--balance",
    "--min-support",
    "--tie-break",
)
_PAPER_CHOOSE = ("--grid", "--drop-intervals", "--epsilon", "--min-supports")

#: The model kinds by name.
KINDS: dict[str, Kind] = {
    "paper": Kind(
        name="paper",
        summary="a discrete network with interval CPTs and a lookup table, the paper's",
        source_kind="model",
        format="bn.DiscreteBN",
        tables=True,
        loader="search.paper.model:model_from_json",
        config_path="search.paper.config:LearnConfig",
        learner_path="search.paper.learning:learn",
        selection_path="search.paper.selection:SelectionConfig",
        select_path="search.paper.selection:select",
        figure_path="search.paper.figure:plot_model",
        aliases=("table",),
        accepts=(("learn", _PAPER_LEARN), ("choose", _PAPER_CHOOSE), ("show", ("--counts",))),
        refuses=(
            Refusal(
                "choose",
                ("--prevented",),
                "{options} is the goal of --kind balance's choice; the table models' is --epsilon",
            ),
            *(
                Refusal(
                    command,
                    ("--cubes",),
                    "--cubes: the paper's network is learned for its experiment's height (e1: 1 "
                    "cube, e2: 3); towers of another height are learned with --kind balance",
                )
                for command in ("learn", "choose")
            ),
            Refusal(
                "choose",
                ("--noise", "--noise-seed"),
                "{options}: the paper's model answers for the exact action; thresholds under "
                "execution noise are chosen for --kind balance",
            ),
        ),
    ),
    "balance": Kind(
        name="balance",
        summary="derived overhang nodes and logistic balance causes, search.BalanceModel",
        source_kind="balance",
        format="stackfix.balance-model",
        tables=False,
        loader="search.balance.io:balance_from_json",
        config_path="search.balance.config:BalanceConfig",
        learner_path="search.balance.learning:learn_balance",
        selection_path="search.balance.selection:BalanceSelection",
        select_path="search.balance.selection:select_balance",
        figure_path="search.balance.figure:plot_balance",
        accepts=(
            ("learn", ("--cubes",)),
            ("choose", ("--prevented", "--noise", "--noise-seed", "--cubes")),
        ),
        refuses=(
            Refusal("learn", _PAPER_LEARN, _BALANCE_REFUSES),
            Refusal("choose", _PAPER_CHOOSE, _BALANCE_REFUSES),
            Refusal(
                "show",
                ("--counts",),
                "--counts shows the training rows behind a table model's cells; a balance "
                "model has none",
            ),
        ),
    ),
}

#: Every name ``--kind`` accepts: the kinds' names, then their aliases.
CHOICES: tuple[str, ...] = (*KINDS, *(a for k in KINDS.values() for a in k.aliases))


def get(name: str) -> Kind:
    """The kind named ``name`` (or one of its aliases).

    Parameters
    ----------
    name
        ``"paper"`` (or ``"table"``) or ``"balance"``.

    Returns
    -------
    Kind

    Raises
    ------
    InputError
        One line naming the known kinds.

    Examples
    --------
    >>> get("paper").tables, get("balance").tables
    (True, False)
    """
    for kind in KINDS.values():
        if name == kind.name or name in kind.aliases:
            return kind
    msg = f"unknown model kind {name!r}; known: {list(KINDS)}"
    raise InputError(msg)


def of_format(fmt: object) -> Kind | None:
    """The kind whose model files have ``format`` ``fmt``; None for any other.

    Parameters
    ----------
    fmt
        The ``format`` field of a parsed file (anything: a foreign file has any).

    Returns
    -------
    Kind or None

    Examples
    --------
    >>> of_format("bn.DiscreteBN").name, of_format("stackfix.table")
    ('paper', None)
    """
    return next((k for k in KINDS.values() if k.format == fmt), None)


def of_source(source) -> Kind:
    """The kind of a loaded model (by its :attr:`search.core.protocol.Source.kind`).

    Parameters
    ----------
    source
        A model (:func:`search.load_source`).

    Returns
    -------
    Kind

    Raises
    ------
    InputError
        For a source that is no kind of model (a lookup table).

    Examples
    --------
    >>> from search.balance.synthetic import physics_model
    >>> of_source(physics_model(1)).name
    'balance'
    """
    for kind in KINDS.values():
        if kind.source_kind == source.kind:
            return kind
    msg = f"a {source.kind} is not a model; model kinds: {list(KINDS)}"
    raise InputError(msg)
