"""Queries on a fitted network: forward sampling, logic sampling and exact inference.

* :func:`sample` draws complete observations by forward sampling in topological order.
* :func:`logic_sampling` estimates ``P(event | evidence)`` by the probabilistic logic sampling
  of M. Henrion, "Propagating uncertainty in Bayesian networks by probabilistic logic
  sampling", in *Uncertainty in Artificial Intelligence 2* (1988) 149-163, as bnlearn's
  ``cpquery`` (``method = "ls"``): draw forward samples in vectorized batches, keep those that agree
  with the evidence, and report the share of them in which the event holds. Only
  ancestors of the queried variables are sampled; the others cannot change the answer.
  When no sample matches the evidence the answer is undefined and an error is raised.
* :func:`exact_query` computes the same probability by variable elimination and is the
  yardstick the sampler is tested against.

Events and evidence are ``{variable: state}`` or ``{variable: [states]}``; a state is a
label (``str``) or an integer code.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from bn.dag import ancestral_nodes
from bn.data import DiscreteData
from bn.errors import InferenceError
from bn.model import DiscreteBN

__all__ = ["LogicSamplingResult", "exact_query", "logic_sampling", "sample"]

_BATCH = 1 << 17


@dataclass(frozen=True)
class LogicSamplingResult:
    """``p`` = n_event / n_accepted over ``n`` forward samples."""

    p: float
    n_accepted: int
    n_event: int
    n: int

    @property
    def standard_error(self) -> float:
        return math.sqrt(self.p * (1 - self.p) / self.n_accepted)


def _states(model: DiscreteBN, var: str, spec) -> np.ndarray:
    """Boolean mask over the levels of ``var`` that ``spec`` allows."""
    levels = model.levels(var)
    items = list(spec) if isinstance(spec, list | tuple | set | frozenset | np.ndarray) else [spec]
    if not items:
        msg = f"no states given for {var!r}"
        raise InferenceError(msg)
    mask = np.zeros(len(levels), dtype=bool)
    for s in items:
        if isinstance(s, bool | np.bool_):
            msg = f"state {s!r} of {var!r} is a boolean; give a label {list(levels)} or a code"
            raise InferenceError(msg)
        if isinstance(s, int | np.integer):
            if not 0 <= s < len(levels):
                msg = (
                    f"state code {int(s)} of {var!r} is outside 0 .. {len(levels) - 1} (levels "
                    f"{list(levels)})"
                )
                raise InferenceError(msg)
            mask[int(s)] = True
        elif isinstance(s, str):
            if s not in levels:
                msg = f"unknown state {s!r} of {var!r}; levels: {list(levels)}"
                raise InferenceError(msg)
            mask[levels.index(s)] = True
        else:
            msg = f"state {s!r} of {var!r} must be a label or an integer code"
            raise InferenceError(msg)
    return mask


def _constraints(model: DiscreteBN, spec: Mapping | None, what: str) -> dict[str, np.ndarray]:
    if spec is None:
        return {}
    if not isinstance(spec, Mapping):
        msg = f"{what} must be a mapping {{variable: state(s)}}, got {type(spec).__name__}"
        raise InferenceError(msg)
    out = {}
    for var, s in spec.items():
        if var not in model.nodes:
            msg = f"{what} names unknown variable {var!r}; known: {list(model.nodes)}"
            raise InferenceError(msg)
        out[var] = _states(model, var, s)
    return out


class _Sampler:
    """Forward sampler for a set of nodes closed under parents (topological order).

    Inverse-CDF sampling on a 2^-31 grid: each node draws a 31-bit integer u and its
    state is the number of thresholds ``ceil(P(state <= k) * 2^31)`` that are ``<= u``.
    States of probability zero are never drawn; other probabilities are exact to within
    2^-31 (R's own uniforms have a 2^-32 grid). Integers straight from the bit generator
    and uint32 comparisons are about twice as fast as float64 uniforms.
    """

    _SCALE = float(2**31)

    def __init__(self, model: DiscreteBN, nodes: list[str]) -> None:
        self.nodes = nodes
        self.plan = []
        for n in nodes:
            cpt = model.cpt(n)
            r = cpt.shape[-1]
            cum = np.cumsum(cpt.reshape(-1, r), axis=1)[:, :-1]
            thr = np.clip(np.ceil(cum * self._SCALE), 0, self._SCALE).astype(np.uint32)
            parents = model.parents(n)
            strides = []
            s = 1
            for p in reversed(parents):
                strides.append(s)
                s *= len(model.levels(p))
            strides = [np.intp(v) for v in strides[::-1]]
            thresholds = [np.ascontiguousarray(thr[:, k]) for k in range(r - 1)]
            self.plan.append((n, parents, strides, thresholds))

    def draw(self, size: int, rng: np.random.Generator) -> dict[str, np.ndarray]:
        out: dict[str, np.ndarray] = {}
        m = len(self.plan)
        raw = rng.bit_generator.random_raw((m * size + 1) // 2).view(np.uint32)[: m * size]
        bits = (raw >> 1).reshape(m, size)
        for (n, parents, strides, thresholds), u in zip(self.plan, bits, strict=True):
            if parents:
                cfg = out[parents[0]] * strides[0]
                for p, s in zip(parents[1:], strides[1:], strict=True):
                    cfg += out[p] * s
                state = (thresholds[0].take(cfg) <= u).view(np.uint8)
                for t in thresholds[1:]:
                    state += t.take(cfg) <= u
            else:
                state = (u >= thresholds[0][0]).view(np.uint8)
                for t in thresholds[1:]:
                    state += u >= t[0]
            out[n] = state
        return out


def _rng(rng) -> np.random.Generator:
    if isinstance(rng, np.random.Generator):
        return rng
    msg = (
        "rng must be a numpy.random.Generator (e.g. np.random.default_rng(seed)), got "
        f"{type(rng).__name__}"
    )
    raise InferenceError(msg)


def sample(model: DiscreteBN, n: int, rng: np.random.Generator) -> DiscreteData:
    """``n`` forward samples of every node (logic sampling's draws, without evidence).

    Parameters
    ----------
    model
        The network.
    n
        The number of samples.
    rng
        The random generator.

    Returns
    -------
    DiscreteData
        One row per sample, the columns in the model's column order.

    Examples
    --------
    >>> import numpy as np
    >>> from bn.io import read_bif
    >>> draws = sample(read_bif("tests/bn/data/asia.pgmpy.bif"), 5, np.random.default_rng(1))
    >>> draws.names, len(draws.column("A"))
    (('A', 'B', 'D', 'E', 'L', 'S', 'T', 'X'), 5)
    """
    rng = _rng(rng)
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 1:
        msg = f"n must be a positive integer, got {n!r}"
        raise InferenceError(msg)
    sampler = _Sampler(model, list(model.nodes))
    parts: dict[str, list[np.ndarray]] = {v: [] for v in model.nodes}
    done = 0
    while done < n:
        size = min(_BATCH, n - done)
        batch = sampler.draw(size, rng)
        for v in model.nodes:
            parts[v].append(batch[v])
        done += size
    cols = {v: np.concatenate(parts[v]) for v in model.column_order}
    levels = {v: model.levels(v) for v in model.column_order}
    return DiscreteData.from_columns(cols, levels)


def default_samples(model: DiscreteBN) -> int:
    """bnlearn's default: ``5000 * max(1, round(log10(nparams)))``."""
    return 5000 * max(1, round(math.log10(max(model.nparams, 1))))


def logic_sampling(
    model: DiscreteBN,
    event: Mapping,
    evidence: Mapping | None = None,
    n: int | None = None,
    rng: np.random.Generator | None = None,
    batch_size: int = _BATCH,
) -> LogicSamplingResult:
    """Estimate ``P(event | evidence)`` by logic (rejection) sampling (Henrion 1988).

    Forward samples of the whole network are drawn; those that do not match the evidence are
    rejected, and the estimate is the share of the rest in which the event holds.

    Parameters
    ----------
    model, event, evidence
        As :func:`exact_query`.
    n
        Samples to draw (default :func:`default_samples`, bnlearn's rule).
    rng
        The random generator.
    batch_size
        Samples drawn at once.

    Returns
    -------
    LogicSamplingResult
        The estimate, the samples drawn and accepted, and its standard error.

    Raises
    ------
    InferenceError
        If no sample matches the evidence.

    Examples
    --------
    >>> import numpy as np
    >>> from bn.io import read_bif
    >>> model = read_bif("tests/bn/data/asia.pgmpy.bif")  # the true asia network
    >>> rng = np.random.default_rng(0)
    >>> res = logic_sampling(model, {"L": "yes"}, {"S": "yes"}, n=20000, rng=rng)
    >>> round(res.p, 3), res.n_accepted
    (0.116, 10069)
    """
    if rng is None:
        msg = "logic_sampling needs an explicit rng=np.random.default_rng(seed)"
        raise InferenceError(msg)
    rng = _rng(rng)
    ev = _constraints(model, event, "event")
    if not ev:
        msg = "event must constrain at least one variable"
        raise InferenceError(msg)
    evi = _constraints(model, evidence, "evidence")
    if n is None:
        n = default_samples(model)
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 1:
        msg = f"n must be a positive integer, got {n!r}"
        raise InferenceError(msg)
    sampler = _Sampler(model, ancestral_nodes(model, [*ev, *evi]))
    accepted = hits = done = 0
    while done < n:
        size = min(int(batch_size), n - done)
        s = sampler.draw(size, rng)
        keep = None
        for v, mask in evi.items():
            m = mask[s[v]]
            keep = m if keep is None else keep & m
        hit = None
        for v, mask in ev.items():
            m = mask[s[v]]
            hit = m if hit is None else hit & m
        if keep is None:
            accepted += size
            hits += int(np.count_nonzero(hit))
        else:
            accepted += int(np.count_nonzero(keep))
            hits += int(np.count_nonzero(hit & keep))
        done += size
    if accepted == 0:
        msg = (
            f"no sample out of {n} matched the evidence {dict(evidence or {})}; its probability "
            "is zero or too small for logic sampling (use more samples or exact_query)"
        )
        raise InferenceError(msg)
    return LogicSamplingResult(p=hits / accepted, n_accepted=accepted, n_event=hits, n=int(n))


# ------------------------------------------------------------------ exact inference
def _eliminate(factors: list[tuple[tuple[str, ...], np.ndarray]]) -> float:
    """Sum the product of factors over all variables (min-degree elimination order)."""
    factors = list(factors)

    def subscripts(groups) -> list[str]:
        # einsum letters are assigned per call, so any number of variables works overall.
        local: dict[str, str] = {}
        alphabet = "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ"
        out = []
        for vs in groups:
            for v in vs:
                if v not in local:
                    local[v] = alphabet[len(local)]
            out.append("".join(local[v] for v in vs))
        return out

    variables = {v for vs, _ in factors for v in vs}
    while variables:
        # Pick the variable whose elimination creates the smallest factor.
        def cost(v, factors=factors):
            scope = set()
            for vs, _ in factors:
                if v in vs:
                    scope.update(vs)
            return (len(scope), v)

        v = min(variables, key=cost)
        touching = [f for f in factors if v in f[0]]
        factors = [f for f in factors if v not in f[0]]
        scope = []
        for vs, _ in touching:
            for w in vs:
                if w not in scope and w != v:
                    scope.append(w)
        subs = subscripts([vs for vs, _ in touching] + [scope])
        spec = ",".join(subs[:-1]) + "->" + subs[-1]
        arr = np.einsum(spec, *[t for _, t in touching])
        factors.append((tuple(scope), arr))
        variables.discard(v)
    total = 1.0
    for _, t in factors:
        total *= float(t)
    return total


def exact_query(model: DiscreteBN, event: Mapping, evidence: Mapping | None = None) -> float:
    """``P(event | evidence)`` by variable elimination over the ancestors of the query.

    Parameters
    ----------
    model
        The network.
    event
        Variable -> level label of the event.
    evidence
        Variable -> level label observed.

    Returns
    -------
    float

    Raises
    ------
    InferenceError
        If the evidence has probability zero.

    Examples
    --------
    >>> from bn import cextend, fit, pc_stable, read_csv
    >>> levels = dict.fromkeys("ASTLBEXD", ("no", "yes"))
    >>> data = read_csv("tests/bn/data/asia.codes.csv.gz", levels=levels, codes=True)
    >>> model = fit(cextend(pc_stable(data).cpdag), data)
    >>> round(exact_query(model, {"L": "yes"}, {"S": "yes"}), 4)
    0.1178
    """
    ev = _constraints(model, event, "event")
    if not ev:
        msg = "event must constrain at least one variable"
        raise InferenceError(msg)
    evi = _constraints(model, evidence, "evidence")
    nodes = ancestral_nodes(model, [*ev, *evi])

    def joint(constraints: dict[str, np.ndarray]) -> float:
        factors = []
        for n in nodes:
            t = np.asarray(model.cpt(n))
            if n in constraints:
                t = t * constraints[n]
            factors.append(((*model.parents(n), n), t))
        return _eliminate(factors)

    both = dict(evi)
    for v, m in ev.items():
        both[v] = both[v] & m if v in both else m
    p_evidence = joint(evi) if evi else 1.0
    if p_evidence <= 0:
        msg = (
            f"the evidence {dict(evidence or {})} has probability zero; P(event | evidence) is "
            "undefined"
        )
        raise InferenceError(msg)
    return min(1.0, max(0.0, joint(both) / p_evidence))
