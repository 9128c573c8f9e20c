"""Conditional independence tests for discrete data: Pearson's X^2 (``x2``) and G^2 (``mi``).

The statistic is bnlearn's: the contingency table of (Z, X, Y) is built over the full
product of the levels of Z, strata with no observations are skipped, and so are cells
whose expected count is zero; ``df = (R - 1)(C - 1) * prod(levels of Z)`` with the
*declared* levels (empty strata still count). ``p`` is the chi-square survival function.

Counting is done by compiled kernels (:mod:`bn.kernels`): the joint table of a test's
variables is counted once in a pass over the rows and kept, since PC tests the same set of
variables for several pairs; a whole batch of tests is counted and reduced in two calls,
spread over the cores that other processes leave free (:mod:`bn.cores`).
:func:`table_statistics` is the numpy reference of the statistic
(used for tables with too many strata to count densely).
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from collections.abc import Sequence
from contextlib import contextmanager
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
    test counter does. Counting is done by the compiled kernels of :mod:`bn.kernels`: the
    joint table of each variable set is counted once and kept (up to ``table_cache_cells``
    cells), so ``a _||_ b | c`` and ``a _||_ c | b`` share one pass over the rows. Not
    thread-safe (it caches tables).
    """

    #: total cells of cached joint tables (8 bytes each)
    table_cache_cells = 2**23

    def __init__(self, data: DiscreteData, test: str = "x2") -> None:
        self.data = data
        self.test = _check_test(test)
        self.names = data.names
        self.card = [int(c) for c in data.cardinalities]
        self.n = data.n_rows
        self._card = np.array(self.card, dtype=np.int64)
        self._codes: np.ndarray | None = None
        # A dense table of more cells than this is mostly empty strata: only the observed
        # strata are counted (by numpy), and the table is not kept.
        self.dense_limit = 4 * self.n + 65536
        self._joints: OrderedDict[tuple[int, ...], np.ndarray] = OrderedDict()
        self._joint_cells = 0
        self._layouts: dict[tuple[int, ...], tuple[int, dict[int, int]]] = {}
        self.ntests = 0

    def _matrix(self) -> np.ndarray:
        """The codes as one ``(n_cols, n_rows)`` array, each column contiguous (built once)."""
        if self._codes is None:
            cols = [self.data.column(j) for j in range(self.data.n_cols)]
            dtype = np.result_type(*[c.dtype for c in cols])
            self._codes = np.stack([c.astype(dtype, copy=False) for c in cols])
        return self._codes

    def _cells(self, variables: Sequence[int]) -> int:
        cells = 1
        for v in variables:
            cells *= self.card[v]
        return cells

    def _count(self, keys: Sequence[tuple[int, ...]]) -> None:
        """Count and keep the joint tables of ``keys`` (sorted variable tuples, dense)."""
        from bn.kernels import count_joints, count_joints_serial

        if not keys:
            return
        width = max(len(k) for k in keys)
        sets = np.zeros((len(keys), width), dtype=np.int64)
        for s, key in enumerate(keys):
            sets[s, : len(key)] = key
        setlen = np.array([len(k) for k in keys], dtype=np.int64)
        offsets = np.zeros(len(keys) + 1, dtype=np.int64)
        np.cumsum([self._cells(k) for k in keys], out=offsets[1:])
        with _KERNEL_LOCK, _threads() as threads:
            parts = threads if len(keys) < 4 * threads else 1
            kernel = count_joints if threads > 1 else count_joints_serial
            flat = kernel(self._matrix(), self._card, sets, setlen, offsets, parts)
        for s, key in enumerate(keys):
            # a copy, so that evicting one table frees its memory
            self._joints[key] = flat[offsets[s] : offsets[s + 1]].copy()
            self._joint_cells += int(offsets[s + 1] - offsets[s])
        # Drop the oldest tables beyond the budget, never those just counted.
        while self._joint_cells > self.table_cache_cells and len(self._joints) > len(keys):
            _, old = self._joints.popitem(last=False)
            self._joint_cells -= old.size

    def _joint(self, key: tuple[int, ...]) -> np.ndarray:
        hit = self._joints.get(key)
        if hit is None:
            self._count([key])
            hit = self._joints[key]
        else:
            self._joints.move_to_end(key)
        return hit

    def table(self, x: int, y: int, z: Sequence[int] = ()) -> np.ndarray:
        """Counts of shape ``(Q, R, C)``: Z strata (first variable fastest; only the
        observed ones when the dense table would be too large), then X, then Y."""
        r, c = self.card[x], self.card[y]
        z = tuple(z)
        if self._cells((x, y, *z)) > self.dense_limit:
            return self._sparse_table(x, y, z)
        key = tuple(sorted((x, y, *z)))
        # The joint's C-order axes are its variables in reverse (the first varies fastest).
        arr = self._joint(key).reshape([self.card[v] for v in key[::-1]])
        axes = key[::-1]
        perm = [axes.index(v) for v in (*z[::-1], x, y)]
        return np.transpose(arr, perm).reshape(-1, r, c)

    def _sparse_table(self, x: int, y: int, z: tuple[int, ...]) -> np.ndarray:
        cols = self._matrix()
        code = np.zeros(self.n, dtype=np.int64)
        stride = 1
        for j in z:
            code += cols[j].astype(np.int64) * stride
            stride *= self.card[j]
        _, zc = np.unique(code, return_inverse=True)
        q = int(zc.max()) + 1 if self.n else 1
        r, c = self.card[x], self.card[y]
        cell = (zc.astype(np.int64) * r + cols[x]) * c + cols[y]
        return np.bincount(cell, minlength=q * r * c).reshape(q, r, c)

    def df(self, x: int, y: int, z: Sequence[int] = ()) -> float:
        return float((self.card[x] - 1) * (self.card[y] - 1) * self._cells(z))

    def run(self, x: int, y: int, z: Sequence[int] = ()) -> tuple[float, float, float]:
        """``(statistic, df, p_value)`` of one test; increments ``ntests``."""
        stats, dfs = self._batch([(x, y, tuple(z))])
        stat, df = float(stats[0]), float(dfs[0])
        return stat, df, float(_chi2_sf(df, stat))

    def pvalue(self, x: int, y: int, z: Sequence[int] = ()) -> float:
        return self.run(x, y, z)[2]

    def pvalues(self, tests: Sequence[tuple[int, int, tuple[int, ...]]]) -> np.ndarray:
        """p-values of a batch of independent tests ``(x, y, z)``; counts each one."""
        stats, dfs = self._batch(tests)
        return _chi2_sf(dfs, stats)

    def statistics(self, tests: Sequence[tuple[int, int, tuple[int, ...]]]) -> np.ndarray:
        """Statistics of a batch of tests ``(x, y, z)``; counts each one."""
        return self._batch(tests)[0]

    def _layout(self, key: tuple[int, ...]) -> tuple[int, dict[int, int]]:
        """Cells of the joint table of ``key`` and the stride of each of its variables."""
        hit = self._layouts.get(key)
        if hit is None:
            stride, acc = {}, 1
            for v in key:
                stride[v] = acc
                acc *= self.card[v]
            if len(self._layouts) >= 1 << 16:
                self._layouts.clear()
            hit = self._layouts[key] = (acc, stride)
        return hit

    def _batch(self, tests) -> tuple[np.ndarray, np.ndarray]:
        """Statistics and degrees of freedom of a batch of tests; counts each one.

        The joint tables not yet kept are counted in one kernel call, then every test's
        statistic is read off its joint in another.
        """
        from bn.kernels import joint_statistics, joint_statistics_serial

        self.ntests += len(tests)
        m = len(tests)
        stats = np.zeros(m, dtype=np.float64)
        card, limit, layout = self.card, self.dense_limit, self._layout
        width = max(1, max((len(t[2]) for t in tests), default=0))
        dfs, dense, keys, sparse = [], [], [], []
        # per dense test: x stride, y stride, x levels, y levels, len(z), then
        # (stride, levels) of each conditioning variable, padded to ``width``
        rows = []
        pad = [0, 1] * width
        for t, (x, y, z) in enumerate(tests):
            key = tuple(sorted((x, y, *z)))
            cells, stride = layout(key)
            r, c = card[x], card[y]
            dfs.append((r - 1) * (c - 1) * (cells // (r * c)))
            if cells > limit:
                sparse.append(t)
                continue
            dense.append(t)
            keys.append(key)
            row = [stride[x], stride[y], r, c, len(z)]
            for v in z:
                row += (stride[v], card[v])
            row += pad[: 2 * (width - len(z))]
            rows.append(row)
        dfs = np.array(dfs, dtype=np.float64)
        if sparse:
            tables = [self._sparse_table(*tests[t][:2], tuple(tests[t][2])) for t in sparse]
            stats[sparse] = table_statistics(tables, self.test)
        if not dense:
            return stats, dfs
        slot = dict.fromkeys(keys)
        # Hold the kept tables this batch needs before counting new ones, whose arrival may
        # evict old tables from the cache.
        held = {}
        for k in slot:
            if k in self._joints:
                self._joints.move_to_end(k)
                held[k] = self._joints[k]
        missing = [k for k in slot if k not in held]
        self._count(missing)
        held |= {k: self._joints[k] for k in missing}
        joints, start = [], 0
        for k in slot:
            joints.append(held[k])
            slot[k] = start
            start += held[k].size
        base = np.array([slot[k] for k in keys], dtype=np.int64)
        table = np.array(rows, dtype=np.int64)
        zs = table[:, 5:].reshape(len(dense), width, 2)
        with _KERNEL_LOCK, _threads() as threads:
            kernel = joint_statistics if threads > 1 else joint_statistics_serial
            stats[dense] = kernel(
                np.concatenate(joints),
                base,
                table[:, 0],
                table[:, 1],
                table[:, 2],
                table[:, 3],
                np.ascontiguousarray(zs[:, :, 0]),
                np.ascontiguousarray(zs[:, :, 1]),
                table[:, 4],
                _KIND[self.test],
            )
        return stats, dfs


_KIND = {"x2": 0, "mi": 1}
# Numba's default threading layer (workqueue) aborts the process when two threads launch
# parallel kernels at once; tests from several threads take turns.
_KERNEL_LOCK = threading.Lock()


@contextmanager
def _threads():
    """The threads of the next kernel call (:func:`bn.cores.kernel_threads`): numba's
    thread count set to them for the call, and set back after it."""
    import numba

    from bn.cores import kernel_threads

    limit = numba.get_num_threads()
    threads = kernel_threads(limit)
    if 1 < threads < limit:
        numba.set_num_threads(threads)
    try:
        yield threads
    finally:
        if 1 < threads < limit:
            numba.set_num_threads(limit)


def _chi2_sf(df, stat):
    """Chi-square survival function; scipy is imported on first use because it costs more
    start-up time than the rest of ``bn`` (and ``stackfix`` never tests on most paths)."""
    from scipy.special import chdtrc

    return chdtrc(df, stat)


def ci_test(
    data: DiscreteData, x: str, y: str, z: Sequence[str] = (), test: str = "x2"
) -> CITestResult:
    """Test ``x`` independent of ``y`` given ``z`` on discrete data, as bnlearn's ``ci.test``.

    Parameters
    ----------
    data
        The discrete data.
    x, y
        The two variables.
    z
        The conditioning set.
    test
        ``"x2"`` (Pearson's chi-square) or ``"mi"`` (the G-test).

    Returns
    -------
    CITestResult
        The statistic, its degrees of freedom and the p-value.

    Examples
    --------
    >>> from bn.data import read_csv
    >>> levels = dict.fromkeys("ASTLBEXD", ("no", "yes"))
    >>> data = read_csv("tests/bn/data/asia.codes.csv.gz", levels=levels, codes=True)
    >>> res = ci_test(data, "S", "L")
    >>> res.test, round(res.statistic, 2), res.df, res.independent()
    ('x2', 219.37, 1.0, False)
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
