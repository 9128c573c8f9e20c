"""Compiled kernels for batches of CI tests, with no Python per row or per test.

A test ``x _||_ y | z`` needs the joint counts of the variables ``{x, y} | z``; tests of the
same variable set (``a _||_ b | c`` and ``a _||_ c | b``) share them. So the work is split in
two kernels:

* :func:`count_joints` counts the joint table of each variable set in one pass over the
  rows, the sets of a batch spread over the cores. A set's table is laid out with its first
  variable varying fastest (stride 1). Rows are first turned into cell codes (a vectorised
  pass per variable), then histogrammed into four copies of the table in turn: skewed data
  put runs of rows in one cell, and a single table would wait on each increment's store.
* :func:`joint_statistics` reduces a joint table to the x2 or G2 statistic of one test,
  reading it through the strides of x, y and the conditioning variables. The terms follow
  :func:`bn.citest.table_statistics` (bnlearn's rules: empty strata and zero-expectation
  cells contribute nothing) and strata are visited in the same order; only the summation
  order within a stratum differs, so the two agree to rounding.

Each kernel comes in two builds, parallel (the batch spread over numba's threads) and serial
(the calling thread alone, no hand-off to other threads); :mod:`bn.cores` says which a batch
uses. Both give the same numbers, bit for bit.

Numba compiles the kernels on first use and caches the machine code next to this file (or
in ``NUMBA_CACHE_DIR``); :mod:`bn` imports this module only when a data-driven test runs.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

__all__ = ["count_joints", "count_joints_serial", "joint_statistics", "joint_statistics_serial"]

#: tables of more cells than this are counted in one copy (four would not stay in cache)
SMALL_TABLE = 1 << 14


@njit(cache=True, nogil=True)
def _histogram(code, cells, out):
    """Add the counts of ``code`` (values in ``0 .. cells - 1``) to ``out``."""
    n = code.shape[0]
    if cells > SMALL_TABLE:
        for i in range(n):
            out[code[i]] += 1
        return
    # four copies of the table, the loop unrolled over them
    t = np.zeros(4 * cells, np.int64)
    m = n - n % 4
    for i in range(0, m, 4):
        t[code[i]] += 1
        t[cells + code[i + 1]] += 1
        t[2 * cells + code[i + 2]] += 1
        t[3 * cells + code[i + 3]] += 1
    for i in range(m, n):
        t[code[i]] += 1
    for k in range(4):
        for j in range(cells):
            out[j] += t[k * cells + j]


@njit(cache=True, nogil=True)
def _count_item(cols, card, sets, setlen, offsets, parts, item, partial):
    """Count block ``item % parts`` of the rows of set ``item // parts`` into ``partial``."""
    n = cols.shape[1]
    block = (n + parts - 1) // parts
    s, p = item // parts, item % parts
    lo, hi = p * block, min(n, (p + 1) * block)
    if lo >= hi:
        return
    m = hi - lo
    code = np.empty(m, np.uint32)
    first = cols[sets[s, 0], lo:hi]
    for i in range(m):
        code[i] = first[i]
    stride = card[sets[s, 0]]
    for k in range(1, setlen[s]):
        col = cols[sets[s, k], lo:hi]
        for i in range(m):
            code[i] += np.uint32(col[i]) * np.uint32(stride)
        stride *= card[sets[s, k]]
    cells = offsets[s + 1] - offsets[s]
    at = offsets[s] * parts + p * cells
    _histogram(code, cells, partial[at : at + cells])


@njit(cache=True, nogil=True)
def _sum_parts(offsets, parts, s, partial, out):
    """Add the ``parts`` partial tables of set ``s`` into ``out``."""
    cells = offsets[s + 1] - offsets[s]
    for p in range(parts):
        at = offsets[s] * parts + p * cells
        for j in range(cells):
            out[offsets[s] + j] += partial[at + j]


@njit(cache=True, nogil=True, parallel=True)
def count_joints(cols, card, sets, setlen, offsets, parts):
    """Joint counts of variable sets ``sets[s, :setlen[s]]``, concatenated.

    ``cols`` is ``(n_cols, n_rows)`` with each column contiguous and ``card`` the declared
    levels. Set ``s`` occupies ``out[offsets[s]:offsets[s + 1]]``, its first variable
    varying fastest. The rows of each set are split in ``parts`` blocks counted in
    parallel, so a batch of one set still uses every core.
    """
    n_sets = sets.shape[0]
    partial = np.zeros(offsets[-1] * parts, np.int64)
    for item in prange(n_sets * parts):
        _count_item(cols, card, sets, setlen, offsets, parts, item, partial)
    out = np.zeros(offsets[-1], np.int64)
    for s in prange(n_sets):
        _sum_parts(offsets, parts, s, partial, out)
    return out


@njit(cache=True, nogil=True)
def count_joints_serial(cols, card, sets, setlen, offsets, parts):
    """:func:`count_joints` in the calling thread alone (the same counts)."""
    n_sets = sets.shape[0]
    partial = np.zeros(offsets[-1] * parts, np.int64)
    for item in range(n_sets * parts):
        _count_item(cols, card, sets, setlen, offsets, parts, item, partial)
    out = np.zeros(offsets[-1], np.int64)
    for s in range(n_sets):
        _sum_parts(offsets, parts, s, partial, out)
    return out


@njit(cache=True, nogil=True)
def _statistic(joints, base, sx, sy, rx, cy, zstride, zcard, zlen, kind, t):
    """The statistic of test ``t`` (see :func:`joint_statistics`)."""
    r, c, d = rx[t], cy[t], zlen[t]
    ni = np.empty(r, np.float64)
    nj = np.empty(c, np.float64)
    obs = np.empty(r * c, np.float64)
    digit = np.zeros(max(d, 1), np.int64)
    q = 1
    for k in range(d):
        q *= zcard[t, k]
    total = 0.0
    at = base[t]
    for _ in range(q):
        for i in range(r):
            ni[i] = 0.0
        for j in range(c):
            nj[j] = 0.0
        nk = 0.0
        for i in range(r):
            for j in range(c):
                v = float(joints[at + i * sx[t] + j * sy[t]])
                obs[i * c + j] = v
                ni[i] += v
                nj[j] += v
                nk += v
        if nk > 0.0:
            for i in range(r):
                if ni[i] == 0.0:
                    continue
                for j in range(c):
                    if nj[j] == 0.0:
                        continue
                    o = obs[i * c + j]
                    if kind == 0:
                        e = ni[i] * (nj[j] / nk)
                        if e > 0.0:
                            dev = o - e
                            total += dev * dev / e
                    elif o > 0.0:
                        total += 2.0 * o * np.log(o * nk / (ni[i] * nj[j]))
        # next stratum: mixed-radix increment, first conditioning variable fastest
        for k in range(d):
            digit[k] += 1
            at += zstride[t, k]
            if digit[k] < zcard[t, k]:
                break
            at -= digit[k] * zstride[t, k]
            digit[k] = 0
    return total


@njit(cache=True, nogil=True, parallel=True)
def joint_statistics(joints, base, sx, sy, rx, cy, zstride, zcard, zlen, kind):
    """Statistic of each test ``t`` from its joint table at ``joints[base[t]:]``.

    x has ``rx[t]`` levels at stride ``sx[t]``, y ``cy[t]`` at ``sy[t]``, and conditioning
    variable ``k`` ``zcard[t, k]`` levels at ``zstride[t, k]``; strata are visited with the
    first conditioning variable fastest. ``kind`` 0 is x2, 1 is G2.
    """
    n_tests = base.shape[0]
    stats = np.zeros(n_tests, np.float64)
    for t in prange(n_tests):
        stats[t] = _statistic(joints, base, sx, sy, rx, cy, zstride, zcard, zlen, kind, t)
    return stats


@njit(cache=True, nogil=True)
def joint_statistics_serial(joints, base, sx, sy, rx, cy, zstride, zcard, zlen, kind):
    """:func:`joint_statistics` in the calling thread alone (the same statistics: each test
    is summed by one thread, in one order, either way)."""
    n_tests = base.shape[0]
    stats = np.zeros(n_tests, np.float64)
    for t in range(n_tests):
        stats[t] = _statistic(joints, base, sx, sy, rx, cy, zstride, zcard, zlen, kind, t)
    return stats
