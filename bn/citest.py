"""Conditional independence tests for discrete data: Pearson's X^2 (``x2``) and G^2 (``mi``).

The statistic is bnlearn's: the contingency table of (Z, X, Y) is built over the full
product of the levels of Z, strata with no observations are skipped, and so are cells
whose expected count is zero; ``df = (R - 1)(C - 1) * prod(levels of Z)`` with the
*declared* levels (empty strata still count). ``p`` is the chi-square survival function.

Counting is one ``np.bincount`` over a single integer code per row,
``(z * R + x) * C + y``; the Z code of a conditioning set is cached and extended one
variable at a time, because PC tests many sets that share a prefix.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from bn.data import DiscreteData
from bn.errors import DataError

__all__ = ["TESTS", "CITestResult", "CountingTest", "ci_test"]

TESTS = ("x2", "mi")


@dataclass(frozen=True)
class CITestResult:
    """Outcome of one test of ``x`` independent of ``y`` given ``z``."""

    x: str
    y: str
    z: tuple[str, ...]
    test: str
    statistic: float
    df: float
    p_value: float

    def independent(self, alpha: float = 0.05) -> bool:
        """bnlearn's decision rule: independent iff ``p_value > alpha``."""
        return self.p_value > alpha


def _check_test(test: str) -> str:
    if test not in TESTS:
        msg = f"unknown test {test!r}; known: {list(TESTS)}"
        raise DataError(msg)
    return test


def table_statistics(tables: Sequence[np.ndarray], test: str) -> np.ndarray:
    """Statistics of several ``(Q, R, C)`` count tables at once, shape ``(len(tables),)``.

    The strata of all tables are stacked into one zero-padded array (padding rows and
    columns have zero margins, so they are skipped like any zero-expectation cell) and
    the per-stratum terms are summed back per table: one pass of numpy calls for a whole
    batch of tests instead of one per test. Empty strata and zero-expectation cells
    contribute nothing, as in bnlearn.
    """
    if len(tables) == 1:
        stack = tables[0]
        starts = np.zeros(1, dtype=np.intp)
    else:
        qs = [t.shape[0] for t in tables]
        rm = max(t.shape[1] for t in tables)
        cm = max(t.shape[2] for t in tables)
        stack = np.zeros((sum(qs), rm, cm), dtype=np.int64)
        starts = np.zeros(len(tables), dtype=np.intp)
        o = 0
        for i, t in enumerate(tables):
            starts[i] = o
            stack[o : o + t.shape[0], : t.shape[1], : t.shape[2]] = t
            o += t.shape[0]
    t = stack.astype(np.float64)
    ni = t.sum(axis=2)
    nj = t.sum(axis=1)
    nk = ni.sum(axis=1)
    if test == "x2":
        # Empty strata: nk = inf makes every expectation 0, then skipped below.
        nk[nk == 0] = np.inf
        expected = ni[:, :, None] * (nj / nk[:, None])[:, None, :]
        diff = t - expected
        diff *= diff
        np.divide(diff, expected, out=diff, where=expected > 0)
        diff[expected == 0] = 0.0
        per_stratum = diff.sum(axis=(1, 2))
    else:
        outer = ni[:, :, None] * nj[:, None, :]
        ratio = t * nk[:, None, None]
        pos = t > 0
        np.divide(ratio, outer, out=ratio, where=pos)
        ratio[~pos] = 1.0
        np.log(ratio, out=ratio)
        ratio *= t
        per_stratum = 2.0 * ratio.sum(axis=(1, 2))
    return np.add.reduceat(per_stratum, starts)


def table_statistic(table: np.ndarray, test: str) -> float:
    """Statistic of one ``(Q, R, C)`` table of counts (strata first)."""
    return float(table_statistics([table], test)[0])


class CountingTest:
    """A data-driven CI test on column indices, counting the tests it runs.

    ``pvalue(x, y, z)`` takes column positions; ``ntests`` counts calls, as bnlearn's
    test counter does. Not thread-safe (it caches conditioning-set codes).
    """

    #: total bytes of cached conditioning codes (one array of n_rows int64 each)
    cache_bytes = 128 * 2**20
    #: total cells of cached contingency tables
    table_cache_cells = 2**23

    def __init__(self, data: DiscreteData, test: str = "x2") -> None:
        self.data = data
        self.test = _check_test(test)
        self.names = data.names
        self.card = [int(c) for c in data.cardinalities]
        self.n = data.n_rows
        # int32 arithmetic is about 3x faster than int64 here; codes of a dense table are
        # bounded by 4 * n_rows + 65536 (see table), wider ones go through np.unique.
        self._cols = [np.asarray(data.column(j), dtype=np.int32) for j in range(data.n_cols)]
        self._buf = np.empty(self.n, dtype=np.int32)
        self._zcache: OrderedDict[tuple[int, ...], np.ndarray] = OrderedDict()
        self._zmax = max(4, self.cache_bytes // max(1, 8 * self.n))  # int32 or int64 codes
        self._xy: OrderedDict[tuple[int, int], np.ndarray] = OrderedDict()
        self._xymax = max(4, self.cache_bytes // max(1, 4 * self.n))
        self._tables: OrderedDict[tuple[int, ...], tuple[tuple[int, ...], np.ndarray]] = (
            OrderedDict()
        )
        self._table_cells = 0
        self.ntests = 0

    def _zcode(self, z: tuple[int, ...]) -> np.ndarray:
        hit = self._zcache.get(z)
        if hit is not None:
            self._zcache.move_to_end(z)
            return hit
        if len(z) == 1:
            code = self._cols[z[0]]
        else:
            stride = 1
            for j in z[:-1]:
                stride *= self.card[j]
            dtype = np.int32 if stride * self.card[z[-1]] < 2**31 else np.int64
            code = self._cols[z[-1]].astype(dtype) * stride
            code += self._zcode(z[:-1])
        self._zcache[z] = code
        if len(self._zcache) > self._zmax:
            self._zcache.popitem(last=False)
        return code

    def _xycode(self, x: int, y: int) -> np.ndarray:
        key = (x, y)
        code = self._xy.get(key)
        if code is None:
            code = self._cols[x] * self.card[y] + self._cols[y]
            self._xy[key] = code
            if len(self._xy) > self._xymax:
                self._xy.popitem(last=False)
        return code

    def table(self, x: int, y: int, z: Sequence[int] = ()) -> np.ndarray:
        """Counts of shape ``(Q, R, C)``: observed Z strata (all of them when small), X, Y."""
        r, c = self.card[x], self.card[y]
        xy = self._xycode(x, y)
        if not z:
            return np.bincount(xy, minlength=r * c).reshape(1, r, c)
        z = tuple(z)
        key = tuple(sorted((x, y, *z)))
        hit = self._tables.get(key)
        if hit is not None:
            # The same variables were counted for another pair (e.g. x-y given z and x-z
            # given y): reuse the counts, reordering the axes.
            axes, arr = hit
            perm = [axes.index(v) for v in (*z[::-1], x, y)]
            return np.transpose(arr, perm).reshape(-1, r, c)
        q = 1
        for j in z:
            q *= self.card[j]
        zc = self._zcode(z)
        if q * r * c > 4 * self.n + 65536:
            # Too many strata for a dense table: keep only observed ones (empty strata
            # contribute nothing to the statistic; df still uses q).
            _, zc = np.unique(zc, return_inverse=True)
            q = int(zc.max()) + 1
            zc = zc.astype(np.int32)
            buf = self._buf
            np.multiply(zc, r * c, out=buf)
            buf += xy
            return np.bincount(buf, minlength=q * r * c).reshape(q, r, c)
        buf = self._buf
        np.multiply(zc, r * c, out=buf)
        buf += xy
        flat = np.bincount(buf, minlength=q * r * c)
        # C order: the last conditioning variable varies slowest, y fastest.
        arr = flat.reshape([self.card[j] for j in z[::-1]] + [r, c])
        self._remember(key, (*z[::-1], x, y), arr)
        return flat.reshape(q, r, c)

    def _remember(self, key, axes, arr) -> None:
        self._tables[key] = (axes, arr)
        self._table_cells += arr.size
        while self._table_cells > self.table_cache_cells and len(self._tables) > 1:
            _, (_, old) = self._tables.popitem(last=False)
            self._table_cells -= old.size

    def df(self, x: int, y: int, z: Sequence[int] = ()) -> float:
        q = 1
        for j in z:
            q *= self.card[j]
        return float((self.card[x] - 1) * (self.card[y] - 1) * q)

    def run(self, x: int, y: int, z: Sequence[int] = ()) -> tuple[float, float, float]:
        """``(statistic, df, p_value)`` of one test; increments ``ntests``."""
        self.ntests += 1
        stat = table_statistic(self.table(x, y, z), self.test)
        df = self.df(x, y, z)
        return stat, df, float(_chi2_sf(df, stat))

    def pvalue(self, x: int, y: int, z: Sequence[int] = ()) -> float:
        return self.run(x, y, z)[2]

    def pvalues(self, tests: Sequence[tuple[int, int, tuple[int, ...]]]) -> np.ndarray:
        """p-values of a batch of independent tests ``(x, y, z)``; counts each one."""
        self.ntests += len(tests)
        stats = table_statistics([self.table(x, y, z) for x, y, z in tests], self.test)
        dfs = np.array([self.df(x, y, z) for x, y, z in tests])
        return _chi2_sf(dfs, stats)


def _chi2_sf(df, stat):
    """Chi-square survival function; scipy is imported on first use because it costs more
    start-up time than the rest of ``bn`` (and ``stackfix`` never tests on most paths)."""
    from scipy.special import chdtrc

    return chdtrc(df, stat)


def ci_test(
    data: DiscreteData, x: str, y: str, z: Sequence[str] = (), test: str = "x2"
) -> CITestResult:
    """Test ``x`` independent of ``y`` given ``z`` on discrete data, as bnlearn's ``ci.test``.

    Returns a :class:`CITestResult` with ``statistic``, ``df`` and ``p_value``.
    """
    if isinstance(z, str):
        z = (z,)
    z = tuple(z)
    xi, yi = data.index(x), data.index(y)
    zi = tuple(data.index(v) for v in z)
    if xi == yi:
        msg = f"x and y must differ, got {x!r} twice"
        raise DataError(msg)
    overlap = {x, y} & set(z)
    if overlap:
        msg = f"conditioning set {list(z)} contains the tested variable(s) {sorted(overlap)}"
        raise DataError(msg)
    if len(set(z)) != len(z):
        msg = f"conditioning set {list(z)} has duplicates"
        raise DataError(msg)
    engine = CountingTest(data, test)
    stat, df, p = engine.run(xi, yi, zi)
    return CITestResult(x, y, z, test, stat, df, p)
