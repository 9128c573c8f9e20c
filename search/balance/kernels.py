"""Compiled kernels of the balance model's queries: P(goal) and the least-move correction.

:class:`search.BalanceModel` describes itself as arrays (:class:`Program`): every feature is
a linear map of the treatment vector (the derived nodes' weights, or a unit row for a drop)
with a transform (as it is, its absolute value, or signed by another feature's direction),
and every balance cause a stage, feature indices and weights. The kernels evaluate
``P(goal) = prod over the causes of the stages in scope of sigmoid(w . features)`` and search
the correction of one plan:

* for each way of lowering the free drops (keep them, at most 20 mm, at most 10 mm, their
  lowest) the free offsets are projected (Dykstra) so
  that every level's overhang in scope is within a bound ``b``, the largest ``b`` whose plan
  has ``p > target`` found by bisection (the plan moves less as ``b`` grows);
* the cheapest plan that reaches the target (Euclidean distance in metres over every
  treatment) is the answer; if none does, the likeliest plan found.

Under execution noise every P is the expectation over the executed action
(:func:`search.balance.noise_kernels.p_noisy`) and the same search finds the least move whose
plan reaches the target under the noise.

Numba compiles them on first use and caches the machine code next to this file. They run in
the calling thread (no thread pool to contend with other work, and safe to call from several
threads at once).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from search.balance.noise_kernels import clipped_drop, p_noisy

__all__ = ["correct_rows", "p_rows", "p_rows_noisy"]

IDENTITY, ABSOLUTE, SIGNED = 0, 1, 2
DROP_LEVELS = (-1.0, 0.02, 0.01, 0.0)  # keep, at most 20 mm, at most 10 mm, the lowest
BISECTIONS = 6
SWEEPS = 8


@njit(cache=True, nogil=True)
def _features(v, fmap, ftype, fref, out):
    nf = fmap.shape[0]
    for f in range(nf):
        s = 0.0
        for j in range(v.shape[0]):
            s += fmap[f, j] * v[j]
        out[f] = s
    for f in range(nf):
        if ftype[f] == ABSOLUTE:
            out[f] = abs(out[f])
    for f in range(nf):
        if ftype[f] == SIGNED:
            r = 0.0
            for j in range(v.shape[0]):
                r += fmap[fref[f], j] * v[j]
            if r < 0.0:
                out[f] = -out[f]


@njit(cache=True, nogil=True)
def _p(v, fmap, ftype, fref, cstage, cfeat, cw, first, last, feats):
    _features(v, fmap, ftype, fref, feats)
    logp = 0.0
    for c in range(cstage.shape[0]):
        if cstage[c] < first or cstage[c] > last:
            continue
        t = cw[c, 0]
        for i in range(cfeat.shape[1]):
            f = cfeat[c, i]
            if f < 0:
                break
            t += cw[c, i + 1] * feats[f]
        # log sigmoid(t), stable
        if t >= 0:
            logp -= math.log1p(math.exp(-t))
        else:
            logp += t - math.log1p(math.exp(t))
    return math.exp(logp)


@njit(cache=True, nogil=True)
def p_rows(values, fmap, ftype, fref, cstage, cfeat, cw, first, last):
    """P(goal) of each row of ``values`` (n, treatments) over the stages ``first..last``."""
    n = values.shape[0]
    out = np.empty(n)
    for i in range(n):
        feats = np.empty(fmap.shape[0])
        out[i] = _p(values[i], fmap, ftype, fref, cstage, cfeat, cw, first, last, feats)
    return out


@njit(cache=True, nogil=True)
def _project_axis(v, idx, rows, bound, free, lo, hi, inc, x):
    """Dykstra projection of the offsets ``v[idx]`` onto ``|rows @ x| <= bound`` and the box,
    free entries only; writes the result into ``v``."""
    m = idx.shape[0]
    c = rows.shape[0]
    for j in range(m):
        x[j] = v[idx[j]]
    inc[:, :] = 0.0
    for _ in range(SWEEPS):
        for r in range(c + 1):
            for j in range(m):
                x[j] += inc[r, j]
            if r < c:
                dot = 0.0
                norm = 0.0
                for j in range(m):
                    dot += rows[r, j] * x[j]
                    if free[j]:
                        norm += rows[r, j] * rows[r, j]
                excess = 0.0
                if dot > bound:
                    excess = dot - bound
                elif dot < -bound:
                    excess = dot + bound
                for j in range(m):
                    step = 0.0
                    if norm > 1e-18 and free[j]:
                        step = excess / norm * rows[r, j]
                    inc[r, j] = step
                    x[j] -= step
            else:
                for j in range(m):
                    y = x[j]
                    if free[j]:
                        y = min(max(y, lo[j]), hi[j])
                    else:
                        y = v[idx[j]]
                    inc[r, j] = x[j] - y
                    x[j] = y
    for j in range(m):
        v[idx[j]] = x[j]


@njit(cache=True, nogil=True)
def _plan(base, b, drops_at, axis_idx, axis_rows, axis_n, free, lo, hi, drop_idx, inc, x, out):
    for j in range(base.shape[0]):
        out[j] = base[j]
    if b >= 0.0:
        for a in range(axis_idx.shape[0]):
            idx = axis_idx[a]
            rows = axis_rows[a, : axis_n[a]]
            fr = np.empty(idx.shape[0], np.bool_)
            lo_a = np.empty(idx.shape[0])
            hi_a = np.empty(idx.shape[0])
            for j in range(idx.shape[0]):
                fr[j] = free[idx[j]]
                lo_a[j] = lo[idx[j]]
                hi_a[j] = hi[idx[j]]
            _project_axis(out, idx, rows, b, fr, lo_a, hi_a, inc[: rows.shape[0] + 1], x)
    if drops_at >= 0.0:
        for d in drop_idx:
            if free[d]:
                h = max(lo[d], drops_at)
                if out[d] > h:
                    out[d] = h


@njit(cache=True, nogil=True)
def _prob(v, free, prog, noise, first, last, feats):
    """P(goal) of the plan ``v``: exact, or when ``noise.noisy`` under the execution noise of
    the free treatments and the uncertainty left of the fixed ones (placed cubes seen through
    an observation, ``noise.osd``; see :func:`search.balance.noise_kernels.p_noisy`)."""
    fmap, ftype, fref, cstage, cfeat, cw = prog
    noisy, sd, isdrop, floor, fa, fg, fstage, mix, osd = noise
    if not noisy:
        return _p(v, fmap, ftype, fref, cstage, cfeat, cw, first, last, feats)
    mu = np.empty(v.shape[0])
    var = np.empty(v.shape[0])
    for i in range(v.shape[0]):
        mu[i] = v[i]
        var[i] = 0.0
        if free[i] and sd[i] > 0.0:
            if isdrop[i]:
                mu[i], var[i] = clipped_drop(v[i], sd[i], floor)
            else:
                var[i] = sd[i] * sd[i]
        elif not free[i] and osd[i] > 0.0:  # a placed cube, known through an observation
            var[i] = osd[i] * osd[i]
    return p_noisy(mu, var, fa, fg, fstage, first, last, mix)


@njit(cache=True, nogil=True)
def p_rows_noisy(values, free, prog, noise, first, last):
    """P(goal) of each row of ``values`` (n, treatments) under execution noise of its free
    treatments (``free`` (n, treatments))."""
    n = values.shape[0]
    out = np.empty(n)
    feats = np.empty(prog[0].shape[0])  # Program.fmap
    for i in range(n):
        out[i] = _prob(values[i], free[i], prog, noise, first, last, feats)
    return out


@njit(cache=True, nogil=True)
def _correct(v, free, lo, hi, prog, noise, first, last, target, shape, bmax, best, levels):
    axis_idx, axis_rows, axis_n, drop_idx = shape
    feats = np.empty(prog[0].shape[0])  # Program.fmap
    inc = np.zeros((axis_rows.shape[1] + 1, axis_idx.shape[1]))
    x = np.empty(axis_idx.shape[1])
    plan = np.empty(v.shape[0])
    best_cost = np.inf
    best_p = -1.0
    reached = False
    for j in range(v.shape[0]):
        best[j] = v[j]
    for lev in levels:
        for stage in range(2):
            if stage == 0:
                b = -1.0  # the offsets as they are
            else:
                # the largest bound whose plan reaches the target, by bisection
                _plan(
                    v, 0.0, lev, axis_idx, axis_rows, axis_n, free, lo, hi, drop_idx, inc, x, plan
                )
                # the success rule, SearchOptions.reaches: p > target
                if not _prob(plan, free, prog, noise, first, last, feats) > target:
                    b = 0.0
                else:
                    a, z = 0.0, bmax
                    for _ in range(BISECTIONS):
                        mid = 0.5 * (a + z)
                        _plan(
                            v, mid, lev, axis_idx, axis_rows, axis_n, free, lo, hi, drop_idx,
                            inc, x, plan,
                        )  # fmt: skip
                        if _prob(plan, free, prog, noise, first, last, feats) > target:
                            a = mid
                        else:
                            z = mid
                    b = a
            _plan(v, b, lev, axis_idx, axis_rows, axis_n, free, lo, hi, drop_idx, inc, x, plan)
            p = _prob(plan, free, prog, noise, first, last, feats)
            cost = 0.0
            for j in range(v.shape[0]):
                cost += (plan[j] - v[j]) ** 2
            ok = p > target
            if (ok and (not reached or cost < best_cost)) or (
                not ok and not reached and p > best_p
            ):
                for j in range(v.shape[0]):
                    best[j] = plan[j]
                best_cost = cost
                best_p = p
                reached = reached or ok
    return best_p, reached


@njit(cache=True, nogil=True)
def correct_rows(values, free, lo, hi, prog, noise, first, last, target, shape, bmax, levels):
    """The correction of each row: ``(corrected (n, treatments), p (n,), reached (n,))``.

    ``prog`` is the model (:class:`search.balance.program.Program`), ``noise`` the execution
    noise (:class:`search.balance.program.NoiseArgs`), ``shape`` the correction's projections
    (:class:`search.balance.program.Projections`)."""
    n = values.shape[0]
    out = np.empty_like(values)
    p = np.empty(n)
    ok = np.empty(n, np.bool_)
    for i in range(n):
        p[i], ok[i] = _correct(
            values[i], free[i], lo, hi, prog, noise, first, last, target, shape, bmax, out[i],
            levels,
        )  # fmt: skip
    return out, p, ok
