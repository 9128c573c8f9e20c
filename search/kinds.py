"""The kinds of correction model, and where each kind lives: the registry.

Two kinds come with the project, each answering the query interface
(:class:`search.core.protocol.Source`):

* ``paper``: the paper's discrete network with interval CPTs and its lookup tables
  (:mod:`search.paper`; ``table`` is the command line's older name for it);
* ``balance``: our balance model, derived geometry nodes and logistic balance causes,
  answering from the action itself (:mod:`search.balance`).

A :class:`Kind` names its file ``format`` (how :func:`search.load_source` recognises a model
file by its content), whether it has lookup tables, the command-line options it accepts or
refuses, and its ``plugin``: the object that implements :class:`search.core.plugin.ModelKind`
(loading, learning, the held-out choice, what ``show`` prints, its flags' checks). ``stackfix
learn/choose --kind`` and ``stackfix show`` call the plugin through this registry alone. A new
kind is a package with its plugin and one entry, :func:`register` (the test suite registers a
third). Lookup tables are registered beside the kinds (:data:`TABLES`): they are the answers
of a model, not a kind of model.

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

__all__ = [
    "DEFAULT",
    "KINDS",
    "TABLES",
    "Kind",
    "Refusal",
    "TableFormat",
    "check_option",
    "choices",
    "get",
    "of_format",
    "of_source",
    "register",
    "takers",
    "unregister",
]


def _given(given: Mapping[str, Any], option: str) -> bool:
    """Whether ``option`` was given: present with a value other than None and False (a 0 or
    an empty text was given)."""
    value = given.get(option)
    return value is not None and value is not False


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
        whether it was given) holds as given (any value but None and False): one
        :class:`search.InputError`.

        Examples
        --------
        >>> r = Refusal("learn", ("--iss", "--balance"), "{options} {belongs} elsewhere")
        >>> r.check({"--iss": False, "--balance": True})
        Traceback (most recent call last):
        ...
        search.core.errors.InputError: --balance belongs elsewhere
        """
        bad = [name for name in self.options if _given(given, name)]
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
    adapts
        Whether its models can be adapted to new towers (``stackfix adapt``).
    plugin_path
        ``"module:name"`` of the object that implements
        :class:`search.core.plugin.ModelKind` (:attr:`plugin`).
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
    plugin_path: str
    adapts: bool = False
    aliases: tuple[str, ...] = ()
    accepts: tuple[tuple[str, tuple[str, ...]], ...] = ()
    refuses: tuple[Refusal, ...] = ()

    @property
    def plugin(self):
        """The kind's :class:`search.core.plugin.ModelKind`, imported now."""
        return _load(self.plugin_path)

    def load(self, obj, source: str = "<model>"):
        """A model of this kind from its parsed file (a :class:`search.ModelError` names
        ``source`` when it is damaged)."""
        return self.plugin.load(obj, source)

    @property
    def config(self) -> type:
        """The learning configuration class (:class:`search.LearnConfig`,
        :class:`search.BalanceConfig`)."""
        return self.plugin.config

    @property
    def learner(self):
        """``learner(frame, config, *, options, progress) -> (model, report)``."""
        return self.plugin.learner

    @property
    def selection(self) -> type:
        """The held-out choice's configuration class, with ``for_experiment(name, ...)``."""
        return self.plugin.selection

    @property
    def select(self):
        """The held-out choice (:func:`search.select`, :func:`search.select_balance`)."""
        return self.plugin.select

    @property
    def figure(self):
        """``figure(model, path, ...)``: writes the model's figure, returns what it drew."""
        return self.plugin.figure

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
        others = {o for k in KINDS.values() for o in k.accepted(command)}
        stray = sorted(o for o in others - set(self.accepted(command)) if _given(given, o))
        stray = [o for o in stray if o not in self.refused(command)]
        if stray:
            takers = sorted(k.name for k in KINDS.values() if set(stray) & set(k.accepted(command)))
            msg = (
                f"{', '.join(stray)}: --kind {' or '.join(takers)} only; a {self.name} model "
                "does not take it"
            )
            raise InputError(msg)


@dataclass(frozen=True)
class TableFormat:
    """Lookup tables as a source (:func:`search.load_source` opens them beside the models).

    Parameters
    ----------
    format
        The ``format`` field of a table's JSON file.
    magic_path
        ``"module:name"`` of the bytes a binary table file starts with.
    table_path
        ``"module:name"`` of the table class: ``from_json(obj, source)`` and ``load(path)``.
    formats_path, exports_path
        ``"module:name"`` of the file formats a table is written in (``table build
        --format``) and exported to (``table export --format``).
    """

    format: str
    magic_path: str
    table_path: str
    formats_path: str
    exports_path: str

    @property
    def formats(self) -> tuple[str, ...]:
        return _load(self.formats_path)

    @property
    def exports(self) -> tuple[str, ...]:
        return _load(self.exports_path)

    @property
    def magic(self) -> bytes:
        return _load(self.magic_path)

    @property
    def table(self):
        return _load(self.table_path)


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
        plugin_path="search.paper.kind:PAPER",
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
        plugin_path="search.balance.kind:BALANCE",
        adapts=True,
        accepts=(
            ("learn", ("--cubes",)),
            ("choose", ("--prevented", "--noise", "--noise-seed", "--cubes")),
            ("adapt", ("--prior-sd", "--thresholds")),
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

#: The kind ``--kind`` means when it is not given (the paper's, which the defaults reproduce).
DEFAULT = "paper"

#: Lookup tables, the answers of a model (the paper's kind builds them).
TABLES = TableFormat(
    format="stackfix.table",
    magic_path="search.paper.table.formats:MAGIC",
    table_path="search.paper.table.memory:LookupTable",
    formats_path="search.paper.table.formats:FORMATS",
    exports_path="search.paper.table.export:EXPORT_FORMATS",
)


def choices() -> tuple[str, ...]:
    """Every name ``--kind`` accepts: the kinds' names, then their aliases.

    Examples
    --------
    >>> choices()
    ('paper', 'balance', 'table')
    """
    return (*KINDS, *(a for k in KINDS.values() for a in k.aliases))


def register(kind: Kind) -> Kind:
    """Add ``kind`` to the registry (its name, aliases and format new to it); returns it.

    Examples
    --------
    >>> toy = Kind("toy", "a toy", "toy", "my.toy", False, "my.toy.kind:TOY")
    >>> register(toy).name in choices(), of_format("my.toy") is toy
    (True, True)
    >>> unregister("toy"); "toy" in choices()
    False
    """
    taken = set(choices())
    clash = sorted({kind.name, *kind.aliases} & taken)
    if clash or of_format(kind.format) is not None or kind.format == TABLES.format:
        msg = f"cannot register kind {kind.name!r}: {clash or [kind.format]} already taken"
        raise InputError(msg)
    KINDS[kind.name] = kind
    return kind


def unregister(name: str) -> None:
    """Remove the kind ``name`` from the registry (one that :func:`register` added)."""
    KINDS.pop(name, None)


def takers(command: str, option: str) -> str:
    """The kinds that take ``option`` in ``command``, as a help text's prefix.

    Examples
    --------
    >>> takers("choose", "--prevented")
    '--kind balance: '
    """
    names = [k.name for k in KINDS.values() if option in k.accepted(command)]
    return f"--kind {' or '.join(names)}: " if names else ""


def check_option(command: str, option: str, value: Any) -> Any:
    """``value`` checked by the rule of the kinds that take ``option`` in ``command`` (each
    plugin's ``check(option, value)``), normalised; a refusal is one
    :class:`search.InputError`.

    Examples
    --------
    >>> check_option("learn", "--iss", 2)
    2.0
    >>> check_option("learn", "--iss", -1)
    Traceback (most recent call last):
    ...
    search.core.errors.InputError: iss=-1: expected a positive number
    """
    for kind in KINDS.values():
        if option in kind.accepted(command):
            value = kind.plugin.check(option, value)
    return value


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
