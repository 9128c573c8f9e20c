"""A correction model: a discrete BN, its Discretizer, the treatment variables, the goal and
the search options chosen for it.

The model file is a ``bn`` model file whose ``meta["search"]`` names the treatments, the
goal, the search options and a fingerprint of everything a lookup table depends on
(structure, CPTs, their support, intervals, treatments, goal), so a table built for another
model is refused. Learning one from a simulated data set is :func:`search.learn`.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping, Sequence
from functools import cached_property
from typing import Any

import numpy as np

from search.core.actions import as_evidence, as_names
from search.core.errors import InputError, ModelError
from search.core.goal import Goal
from search.core.options import SearchOptions
from search.paper.space import StateSpace
from stackfix.variables import cube_of

__all__ = ["CorrectionModel", "PaperModel", "load_model", "model_from_json", "model_from_network"]

META_KEY = "search"
META_VERSION = 2
"""2: the stored search options are inside the file's checksum (``meta.search.checksum``)."""


def _support(network, node: str):
    """Rows behind each parent configuration of ``node``, if the network records them."""
    get = getattr(network, "support", None)
    return None if get is None else get(node)


class CorrectionModel:
    """A fitted network plus what the search needs: discretizer, treatments, goal, options.

    ``network`` is a ``bn.DiscreteBN`` (or any object with ``nodes``, ``parents``, ``cpt``,
    ``levels`` and optionally ``support``); ``discretizer`` a ``bn.Discretizer`` knowing every
    treatment variable, whose interval labels are the network's level labels for that
    variable. ``options`` are the search options chosen for this model (stored in its file,
    the defaults of tables built from it); they are not part of the fingerprint.
    """

    def __init__(
        self,
        network,
        discretizer,
        treatments: Sequence[str],
        goal: Goal,
        meta: Mapping[str, Any] | None = None,
        options: SearchOptions | None = None,
    ) -> None:
        self.network = network
        self.discretizer = discretizer
        self.treatments = tuple(treatments)
        self.goal = goal
        self.meta = dict(meta or {})
        self.options = options or SearchOptions()
        nodes = set(network.nodes)
        missing = [t for t in (*self.treatments, goal.variable) if t not in nodes]
        if missing:
            msg = f"variable(s) {missing} are not in the network; its nodes: {list(network.nodes)}"
            raise ModelError(msg)
        if goal.variable in self.treatments:
            msg = f"the goal {goal.variable!r} cannot be a treatment variable"
            raise ModelError(msg)
        bad_goal = [v for v in goal.levels if v not in network.levels(goal.variable)]
        if bad_goal:
            msg = (
                f"goal level(s) {bad_goal} are not levels of {goal.variable}: "
                f"{list(network.levels(goal.variable))}"
            )
            raise ModelError(msg)
        for t in self.treatments:
            if t not in discretizer.variables:
                msg = f"the discretizer has no intervals for treatment {t!r}"
                raise ModelError(msg)
            if tuple(discretizer.labels(t)) != tuple(network.levels(t)):
                msg = (
                    f"{t}: discretizer intervals {list(discretizer.labels(t))} differ from the "
                    f"network's levels {list(network.levels(t))}"
                )
                raise ModelError(msg)
        self._grids: dict[tuple, np.ndarray] = {}
        self._supports: dict[tuple, np.ndarray | None] = {}

    # ---------------------------------------------------------------- derived
    @cached_property
    def space(self) -> StateSpace:
        d = self.discretizer
        return StateSpace(
            self.treatments,
            tuple(tuple(float(v) for v in d.edges(t)) for t in self.treatments),
            tuple(tuple(d.labels(t)) for t in self.treatments),
            tuple(
                tuple(d.midpoint(t, k) for k in range(d.n_intervals(t))) for t in self.treatments
            ),
        )

    @cached_property
    def fingerprint(self) -> str:
        """SHA-256 of structure, levels, CPT bytes, treatment intervals, treatments and goal."""
        net = self.network
        h = hashlib.sha256()
        head = {
            "nodes": sorted(net.nodes),
            "parents": {n: list(net.parents(n)) for n in sorted(net.nodes)},
            "levels": {n: list(net.levels(n)) for n in sorted(net.nodes)},
            "space": self.space.to_json(),
            "goal": self.goal.to_json(),
        }
        h.update(json.dumps(head, sort_keys=True).encode())
        for n in sorted(net.nodes):
            h.update(np.ascontiguousarray(net.cpt(n), dtype="<f8").tobytes())
        for n in sorted(net.nodes):  # models without support keep their old fingerprint
            if (s := _support(net, n)) is not None:
                h.update(f"support:{n}".encode())
                h.update(np.ascontiguousarray(s, dtype="<i8").tobytes())
        return h.hexdigest()

    @property
    def latent(self) -> tuple[str, ...]:
        """Hidden nodes (latent causes of an AND-gated outcome): never observed."""
        return tuple(self.meta.get("latent", ()))

    @property
    def outcomes(self) -> tuple[str, ...]:
        """Observable outcomes: the nodes that are neither treatments nor latent."""
        hidden = set(self.latent)
        return tuple(n for n in self.network.nodes if n not in self.treatments and n not in hidden)

    def check_evidence(self, evidence: Mapping[str, str] | None) -> dict[str, str]:
        """Evidence are observed outcomes (labels); treatments and the goal are refused."""
        out = {}
        for name, value in as_evidence(evidence).items():
            if name in self.treatments:
                msg = f"{name} is a treatment variable; fix it with --fixed, not as evidence"
                raise InputError(msg)
            if name == self.goal.variable:
                msg = f"the goal {name} cannot be evidence"
                raise InputError(msg)
            if name in self.latent:
                msg = f"{name} is a latent cause, never observed; it cannot be evidence"
                raise InputError(msg)
            if name not in self.network.nodes:
                msg = f"unknown evidence variable {name!r}; outcomes: {list(self.outcomes)}"
                raise InputError(msg)
            levels = list(self.network.levels(name))
            if str(value) not in levels:
                msg = f"{name}={value!r} is not a level of {name}; levels: {levels}"
                raise InputError(msg)
            out[name] = str(value)
        self._check_possible(out)
        return out

    def _check_possible(self, evidence: Mapping[str, str]) -> None:
        """Refuse evidence of probability zero: a tower that fell stays fallen, so
        ``onTop_i = 0`` rules out ``onTop_j = 1`` (and a goal ``onTop_j = 1``) for j > i."""
        fell = [cube_of(n) for n, v in evidence.items() if n.startswith("onTop_") and v == "0"]
        if not fell:
            return
        first = min(fell)
        stood = sorted(
            cube_of(n) for n, v in evidence.items() if n.startswith("onTop_") and v == "1"
        )
        later = [j for j in stood if j > first]
        if later:
            msg = (
                f"evidence onTop_{first}=0 and onTop_{later[0]}=1 is impossible: a tower that "
                "fell stays fallen"
            )
            raise InputError(msg)
        goal = self.goal.variable
        if goal.startswith("onTop_") and cube_of(goal) > first and "0" not in self.goal.levels:
            msg = (
                f"evidence onTop_{first}=0 rules out the goal {self.goal}: a tower that fell "
                "stays fallen, and no correction can change that"
            )
            raise InputError(msg)

    # -------------------------------------------------------------- inference
    def success_grid(self, evidence: Mapping[str, str] | None = None) -> np.ndarray:
        """P(goal | state, evidence) of every state, shape ``space.shape`` (cached, read-only)."""
        from search.paper.inference import success_grid

        evidence = self.check_evidence(evidence)
        key = tuple(sorted(evidence.items()))
        if key not in self._grids:
            grid = success_grid(self.network, self.goal, self.treatments, evidence)
            grid.flags.writeable = False
            self._grids[key] = grid
        return self._grids[key]

    def support_grid(self, evidence: Mapping[str, str] | None = None) -> np.ndarray | None:
        """Training rows behind each state's CPT cells (see :func:`search.support_grid`)."""
        from search.paper.inference import support_grid

        evidence = self.check_evidence(evidence)
        key = tuple(sorted(evidence.items()))
        if key not in self._supports:
            grid = support_grid(self.network, self.goal, self.treatments, evidence)
            if grid is not None:
                grid.flags.writeable = False
            self._supports[key] = grid
        return self._supports[key]

    def eligible_grid(self, min_support: int, evidence=None) -> np.ndarray | None:
        """States whose CPT cells rest on at least ``min_support`` rows (None: no limit)."""
        if not min_support:
            return None
        support = self.support_grid(evidence)
        if support is None:
            msg = (
                f"min_support={min_support} needs a model that records its training rows "
                "per CPT cell; learn it again with this version"
            )
            raise InputError(msg)
        return support >= min_support

    # ------------------------------------------------------- the query interface
    #: What :class:`search.core.query.Source` calls this kind of source.
    kind = "model"

    def p_of(self, states, evidence: Mapping[str, str] | None = None) -> np.ndarray:
        """P(goal | state, evidence) of many states at once (exact).

        Parameters
        ----------
        states
            ``(n, k)`` interval indices (:meth:`search.StateSpace.states_of`).
        evidence
            Observed outcomes (labels).

        Returns
        -------
        numpy.ndarray
            ``(n,)`` probabilities (NaN where the evidence is impossible).

        Examples
        --------
        >>> from search.paper.synthetic import E1_SIZES, random_model
        >>> model = random_model(1, E1_SIZES, seed=11)
        >>> model.p_of([[0, 0, 0], [2, 2, 0]]).round(3).tolist()
        [0.976, 0.55]
        """
        grid = self.success_grid(evidence)
        try:
            raw = np.asarray(states, dtype=np.float64)
        except (TypeError, ValueError, OverflowError):
            msg = f"states must be (n, {grid.ndim}) interval indices, got {type(states).__name__}"
            raise InputError(msg) from None
        if raw.ndim == 1 and raw.size == grid.ndim:
            raw = raw.reshape(1, -1)
        if raw.ndim != 2 or raw.shape[1] != grid.ndim:
            msg = (
                f"states of shape {raw.shape}: expected (n, {grid.ndim}), one interval index "
                f"per treatment {list(self.treatments)}"
            )
            raise InputError(msg)
        bad = ~np.isfinite(raw) | (raw != np.round(raw)) | (raw < 0) | (raw >= grid.shape)
        if bad.any():
            row, col = (int(v) for v in np.argwhere(bad)[0])
            msg = (
                f"state row {row + 1}: {self.treatments[col]} index {raw[row, col]:g} is not an "
                f"interval index in 0..{grid.shape[col] - 1}"
            )
            raise InputError(msg)
        return grid[tuple(raw.astype(np.int64).T)]

    def table(self, options=None, *, fixed=None, evidence=None, build=None, progress=None):
        """The lookup table that answers with these options, fixed variables and evidence.

        Parameters
        ----------
        options
            The search options (:class:`search.SearchOptions`; None: the model's).
        fixed, evidence
            Treatment variables held, observed outcomes (None: none).
        build
            ``build(model, fixed=..., evidence=..., options=..., progress=...)``; default
            :func:`search.build_table`.
        progress
            Called with a short description before each step of the build.

        Examples
        --------
        >>> from search.paper.synthetic import E1_SIZES, random_model
        >>> m = random_model(1, E1_SIZES, seed=11)
        >>> m.table(m.options.replace(epsilon=0.5)).n_states
        75
        """
        if build is None:
            from search.paper.table.build import build_table as build
        fixed, evidence = as_names(fixed, "fixed variable"), as_evidence(evidence)
        options = options or self.options
        self.options_for(options.noise)
        return build(self, fixed=list(fixed), evidence=evidence, options=options,
                     progress=progress)  # fmt: skip

    def policy(
        self, options=None, *, fixed=None, evidence=None, build=None, progress=None,
        observation=None,
    ):  # fmt: skip
        """What answers many actions (:class:`search.core.protocol.Source`): its lookup table,
        :meth:`table` (a camera's error is refused: it answers for exact values)."""
        from search.core.noise import exact_only

        exact_only(observation, "the paper's model", "--observation-noise")
        return self.table(options, fixed=fixed, evidence=evidence, build=build, progress=progress)

    def options_for(self, noise) -> SearchOptions:
        """The model's options; execution noise is refused (it answers for the exact action)."""
        from search.core.noise import exact_only

        exact_only(noise, "the paper's model")
        return self.options

    def query_options(self, query) -> SearchOptions:
        """The query's options in place of the model's (noise refused)."""
        return query.options(self.options_for(query.noise))

    def answers(self, values, clip: bool = False, *, fixed=None, evidence=None):
        """:meth:`search.LookupTable.lookup` for many actions (the table is built first).

        Examples
        --------
        >>> from search.paper.synthetic import E1_SIZES, random_model
        >>> model = random_model(1, E1_SIZES, seed=11)
        >>> values = {"xOff_1": [0.0, 0.02], "yOff_1": [0.0, 0.0], "dropOff_1": [0.01, 0.01]}
        >>> model.answers(values).needs
        array([ True, False])
        """
        return self.table(fixed=fixed, evidence=evidence).answers(values, clip)

    def check(self, query) -> None:
        """A model answers any query whose options, variables and evidence are valid (for the
        exact action: no execution noise)."""
        from search.core.noise import exact_only

        exact_only(query.noise, "the paper's model")
        query.options(self.options)
        self.space.axes(query.fixed)
        self.check_evidence(query.evidence)

    def predict(self, state: tuple[int, ...], query) -> dict:
        """P(goal) of one state: exact, or by logic sampling (``query.method``)."""
        evidence = query.evidence or {}
        if query.method == "logic":
            rng = np.random.default_rng(query.seed)
            res = self.sampled_p(state, evidence, n=query.samples, rng=rng)
            return {
                "p": res.p,
                "n_samples": res.n,
                "n_accepted": res.n_accepted,
                "standard_error": res.standard_error,
                "evidence": evidence,
            }
        return {"p": float(self.success_grid(evidence)[state]), "evidence": evidence}

    def correct(self, values, query):
        """Algorithm 2 for one action with the query's options (:func:`search.prevent`)."""
        from search.paper.prevention import prevent

        self.check(query)
        return prevent(
            self,
            values,
            options=query.options(self.options),
            fixed=query.fixed,
            evidence=query.evidence,
            method=query.method,
            n_samples=query.samples,
            rng=np.random.default_rng(query.seed),
            clip=query.clip,
        )

    def at(self, names=None, scene=None):
        """This source for the tower whose treatments are ``names`` and the cubes of ``scene``:
        itself, for its own cubes (its checks refuse names of another tower; other cubes are
        refused here, :func:`search.core.scene.own_cubes_only`)."""
        from search.core.scene import own_cubes_only

        own_cubes_only(self.kind, scene)
        return self

    def outside(self, names=None, scene=None, noise=None) -> list:
        """Nothing: this source answers for its own tower and cubes only (it refuses others)."""
        return []

    def with_table(self, table):
        """``table`` to answer in this model's place, once it is known to be this model's."""
        table.check_model(self)
        return table

    def with_options(self, **changes) -> CorrectionModel:
        """The same model with other search options (``epsilon``, ``target``, ...)."""
        return CorrectionModel(
            self.network,
            self.discretizer,
            self.treatments,
            self.goal,
            self.meta,
            self.options.replace(**changes),
        )

    def p(
        self,
        values: Mapping[str, object],
        evidence: Mapping[str, str] | None = None,
        clip: bool = False,
    ) -> float:
        """Exact success probability of one continuous parametrization (metres); values outside
        their range are an error, or moved to its nearest end with ``clip``."""
        state = self.space.state_of(self.space.parse_values(values, clip))
        return float(self.success_grid(evidence)[state])

    def assignment(self, state: Sequence[int]) -> dict[str, str]:
        return self.space.interval_labels(state)

    def sampled_p(self, state, evidence=None, *, n: int, rng: np.random.Generator):
        """Logic-sampling estimate of ``P(goal | state, evidence)`` (``bn.LogicSamplingResult``)."""
        import bn
        from search.paper.inference import sampled_probability

        assignment = {**self.assignment(state), **self.check_evidence(evidence)}
        try:
            return sampled_probability(self.network, self.goal, assignment, n=n, rng=rng)
        except bn.BNError as exc:
            raise InputError(str(exc)) from exc

    # -------------------------------------------------------------------- I/O
    def meta_record(self) -> dict[str, Any]:
        return {
            **self.meta,
            META_KEY: {
                "version": META_VERSION,
                "treatments": list(self.treatments),
                "goal": self.goal.to_json(),
                "fingerprint": self.fingerprint,
                "options": self.options.to_json(),
                "checksum": _options_sha256(self.fingerprint, self.options),
            },
        }

    def save(self, path) -> None:
        """Write a ``bn`` model file (atomic) carrying the discretizer and ``meta['search']``."""
        import bn

        net = self.network
        out = bn.DiscreteBN(
            {n: net.parents(n) for n in getattr(net, "column_order", net.nodes)},
            {n: net.levels(n) for n in net.nodes},
            {n: net.cpt(n) for n in net.nodes},
            iss=getattr(net, "iss", None),
            discretizer=self.discretizer,
            meta=self.meta_record(),
            support={n: s for n in net.nodes if (s := _support(net, n)) is not None},
        )
        bn.save(out, path)


#: The paper's model under a name that says whose it is (``CorrectionModel`` is its first name:
#: every kind of model corrects).
PaperModel = CorrectionModel


def load_model(path) -> CorrectionModel:
    """Read a model file written by :meth:`CorrectionModel.save`.

    Parameters
    ----------
    path
        The model file.

    Returns
    -------
    CorrectionModel

    Raises
    ------
    ModelError
        For a missing, damaged or foreign file, or one whose content does not match its
        fingerprint.

    Examples
    --------
    >>> import pathlib, shutil, tempfile
    >>> from search.paper.synthetic import E1_SIZES, random_model
    >>> folder = pathlib.Path(tempfile.mkdtemp())
    >>> random_model(1, E1_SIZES, seed=11).save(folder / "paper.json")
    >>> model = load_model(folder / "paper.json")
    >>> model.goal
    Goal(variable='onTop_1', levels=('1',))
    >>> shutil.rmtree(folder)
    """
    import bn

    try:
        net = bn.load(path)
    except bn.BNError as exc:
        raise ModelError(str(exc)) from None
    return model_from_network(net, repr(str(path)))


def model_from_network(net, source: str = "<model>") -> CorrectionModel:
    """The correction model carried by a loaded ``bn.DiscreteBN`` (its ``meta['search']``)."""
    rec = (net.meta or {}).get(META_KEY)
    if not isinstance(rec, dict) or net.discretizer is None:
        msg = (
            f"{source} is a bn model without search metadata (treatments, goal, "
            "discretizer); learn it with `stackfix learn`"
        )
        raise ModelError(msg)
    if rec.get("version") != META_VERSION:
        msg = (
            f"{source}: unsupported search metadata version {rec.get('version')!r}; "
            f"expected {META_VERSION}"
        )
        raise ModelError(msg)
    try:
        treatments = [str(t) for t in rec["treatments"]]
        goal = Goal.from_json(rec["goal"])
        options = SearchOptions.from_json(rec.get("options"))
    except (KeyError, TypeError, InputError) as exc:
        msg = f"{source}: malformed search metadata ({exc})"
        raise ModelError(msg) from None
    meta = {k: v for k, v in net.meta.items() if k != META_KEY}
    model = CorrectionModel(net, net.discretizer, treatments, goal, meta, options)
    if rec.get("fingerprint") != model.fingerprint or rec.get("checksum") != _options_sha256(
        model.fingerprint, model.options
    ):
        msg = f"{source}: content does not match its fingerprint (the file was modified)"
        raise ModelError(msg)
    return model


def _options_sha256(fingerprint: str, options: SearchOptions) -> str:
    """SHA-256 of the fingerprint and the stored options: what a model file decides."""
    text = json.dumps({"fingerprint": fingerprint, "options": options.to_json()}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()


def model_from_json(obj, source: str = "<model>") -> CorrectionModel:
    """The correction model in a parsed model file (a ``bn.DiscreteBN`` JSON object with search
    metadata); a damaged or foreign one is a :class:`search.ModelError` naming ``source``.

    Examples
    --------
    >>> import json
    >>> import pathlib, shutil, tempfile
    >>> from search.paper.synthetic import E1_SIZES, random_model
    >>> folder = pathlib.Path(tempfile.mkdtemp())
    >>> random_model(1, E1_SIZES, seed=11).save(folder / "paper.json")
    >>> model_from_json(json.loads((folder / "paper.json").read_text())).goal.variable
    'onTop_1'
    >>> shutil.rmtree(folder)
    """
    import bn

    try:
        net = bn.io.model_from_dict(obj, source)
    except bn.BNError as exc:
        raise ModelError(str(exc)) from None
    return model_from_network(net, source)
