import networkx as nx
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import bn
from tests.bn.bnref import DATASETS, ref_dag, ref_data, ref_json, true_cpdag


@pytest.mark.parametrize("name", DATASETS)
def test_pc_stable_equals_bnlearn(name):
    ref = ref_json(f"{name}.pc-stable-x2-a0.05.json")
    res = bn.pc_stable(ref_data(name), alpha=ref["alpha"], test=ref["test"])
    assert set(res.cpdag.edges) == {tuple(a) for a in ref["arcs"]}
    assert set(res.directed_arcs()) == {tuple(a) for a in ref["directed.arcs"]}
    assert {frozenset(e) for e in res.undirected_edges()} == {
        frozenset(e) for e in ref["undirected.edges"]
    }
    assert res.ntests == ref["ntests"]
    assert [s.message for s in res.skipped] == ref["warnings"]
    assert list(res.nodes) == ref["nodes"]


def test_sepsets_hold_the_separating_test():
    data = ref_data("asia")
    res = bn.pc_stable(data)
    assert res.sepsets
    for key, s in res.sepsets.items():
        assert key == frozenset((s.x, s.y))
        assert not res.skeleton.has_edge(s.x, s.y)
        assert s.p_value > 0.05
        # the stored set really separates at the stored p-value
        p = bn.ci_test(data, s.x, s.y, s.z).p_value
        q = bn.ci_test(data, s.y, s.x, s.z).p_value
        assert s.p_value in (pytest.approx(p, rel=1e-12), pytest.approx(q, rel=1e-12))
    # every non-adjacent pair has a sepset
    n = len(data.names)
    assert len(res.sepsets) + res.skeleton.number_of_edges() == n * (n - 1) // 2


@pytest.mark.parametrize("name", DATASETS)
def test_dseparation_oracle_recovers_true_cpdag(name):
    dag = ref_dag(name)
    names = ref_data(name).names
    res = bn.pc_stable(names, test=bn.dseparation_test(dag))
    assert set(res.cpdag.edges) == true_cpdag(dag)
    assert not res.skipped


@st.composite
def random_dags(draw):
    n = draw(st.integers(3, 9))
    names = [f"N{i}" for i in range(n)]
    order = draw(st.permutations(names))
    g = nx.DiGraph()
    g.add_nodes_from(names)
    for i in range(n):
        for j in range(i + 1, n):
            if draw(st.floats(0, 1)) < 0.35:
                g.add_edge(order[i], order[j])
    return g


@settings(max_examples=60, deadline=None)
@given(random_dags())
def test_oracle_on_random_dags(dag):
    res = bn.pc_stable(list(dag.nodes), test=bn.dseparation_test(dag), bnlearn_sizes=False)
    assert set(res.cpdag.edges) == true_cpdag(dag)
    ext = bn.cextend(res.cpdag)
    assert true_cpdag(ext) == true_cpdag(dag)


def test_bnlearn_neighbourhood_bookkeeping_is_reproduced_by_default():
    # bnlearn 5.2.1 stores max(|nbr1|, |nbr2|) after removing shared neighbours at level 1, so
    # it never reaches level 2 for N1 - N3, whose only separating set {N0, N2} lies on N3's
    # side: it keeps a spurious N1 - N3 edge. We reproduce that by default (answers equal to
    # bnlearn's) and give the textbook answer with bnlearn_sizes=False.
    dag = nx.DiGraph()
    dag.add_nodes_from(["N0", "N1", "N2", "N3"])
    dag.add_edges_from([("N0", "N2"), ("N0", "N3"), ("N1", "N2"), ("N2", "N3")])
    oracle = bn.dseparation_test(dag)
    quirky = bn.pc_stable(list(dag.nodes), test=oracle)
    textbook = bn.pc_stable(list(dag.nodes), test=oracle, bnlearn_sizes=False)
    assert set(textbook.cpdag.edges) == true_cpdag(dag)
    assert {("N1", "N3"), ("N3", "N1")} & set(quirky.cpdag.edges)
    assert set(quirky.cpdag.edges) != true_cpdag(dag)


def test_true_cpdag_helper_on_a_known_graph():
    # a -> c <- b, c -> d: all directed; e - f: undirected
    g = nx.DiGraph([("a", "c"), ("b", "c"), ("c", "d"), ("e", "f")])
    assert true_cpdag(g) == {("a", "c"), ("b", "c"), ("c", "d"), ("e", "f"), ("f", "e")}


def test_callable_test_receives_names_and_may_return_a_result_object():
    data = ref_data("learning.test")
    seen = []

    def test(x, y, z):
        seen.append((x, y, z))
        return bn.ci_test(data, x, y, z)

    res = bn.pc_stable(data, test=test)
    ref = bn.pc_stable(data)
    assert set(res.cpdag.edges) == set(ref.cpdag.edges)
    assert res.ntests_run == len(seen) == ref.ntests_run
    assert all(isinstance(x, str) and isinstance(z, tuple) for x, _, z in seen)


def test_max_sx_limits_conditioning_sets():
    data = ref_data("asia")
    seen = []

    def test(x, y, z):
        seen.append(len(z))
        return bn.ci_test(data, x, y, z)

    bn.pc_stable(data, test=test, max_sx=1)
    assert max(seen) == 1
    alarm = ref_data("alarm")
    res = bn.pc_stable(alarm, max_sx=1)
    full = bn.pc_stable(alarm)
    assert max(len(s.z) for s in full.sepsets.values()) > 1
    assert max(len(s.z) for s in res.sepsets.values()) == 1
    assert {frozenset(e) for e in res.skeleton.edges} > {frozenset(e) for e in full.skeleton.edges}


def test_blacklist_and_whitelist():
    data = ref_data("learning.test")
    base = bn.pc_stable(data)
    assert base.cpdag.has_edge("A", "B") and base.cpdag.has_edge("B", "A")
    res = bn.pc_stable(data, blacklist=[("A", "B"), ("B", "A")])
    assert not res.skeleton.has_edge("A", "B")
    res = bn.pc_stable(data, blacklist=[("B", "A")])
    assert res.cpdag.has_edge("A", "B") and not res.cpdag.has_edge("B", "A")
    res = bn.pc_stable(data, whitelist=[("C", "F")])
    assert res.skeleton.has_edge("C", "F")
    assert res.cpdag.has_edge("C", "F") and not res.cpdag.has_edge("F", "C")


@pytest.mark.parametrize(
    ("kwargs", "exc", "match"),
    [
        ({"alpha": 1.5}, bn.DataError, "alpha must be in"),
        ({"test": "nope"}, bn.DataError, "unknown test 'nope'"),
        ({"max_sx": -1}, bn.DataError, "max_sx"),
        ({"blacklist": [("A", "Q")]}, bn.StructureError, "unknown node 'Q'"),
        ({"blacklist": [("A", "B")], "whitelist": [("A", "B")]}, bn.StructureError, "both"),
    ],
)
def test_bad_arguments(kwargs, exc, match):
    with pytest.raises(exc, match=match):
        bn.pc_stable(ref_data("learning.test"), **kwargs)


def test_statistical_test_needs_data():
    with pytest.raises(bn.DataError, match="DiscreteData"):
        bn.pc_stable(["A", "B"], test="x2")


def test_pc_stable_is_bit_identical_on_one_thread_and_on_every_thread(monkeypatch):
    import bn.cores

    data = ref_data("alarm")
    runs = {}
    for threads in (1, 2):
        monkeypatch.setattr(bn.cores, "kernel_threads", lambda n, t=threads: min(n, t))
        res = bn.pc_stable(data)
        runs[threads] = (
            sorted(res.cpdag.edges),
            {k: (v.z, v.p_value) for k, v in res.sepsets.items()},
            res.ntests,
        )
    assert runs[1] == runs[2]


def _stat(path, busy_ticks):
    """A /proc/stat of two CPUs, CPU 0 with ``busy_ticks`` of user time."""
    path.write_text(
        f"cpu  {busy_ticks} 0 0 1000 0 0 0 0 0 0\n"
        f"cpu0 {busy_ticks} 0 0 500 0 0 0 0 0 0\ncpu1 0 0 0 500 0 0 0 0 0 0\n"
    )


def test_a_batch_runs_on_the_calling_thread_alone_while_another_process_keeps_a_core(
    tmp_path, monkeypatch
):
    import time

    from bn.cores import WINDOW_S, FreeCores, kernel_threads

    monkeypatch.setattr("os.sched_getaffinity", lambda _pid: {0, 1})
    stat = tmp_path / "stat"
    _stat(stat, 0)
    cores = FreeCores(str(stat))
    tick = cores._tick
    assert kernel_threads(2, cores) == 2  # nothing seen yet: every thread
    # another process kept CPU 0 busy for the whole window; this process did nothing
    t0 = time.monotonic()
    time.sleep(WINDOW_S * 1.5)
    _stat(stat, int((time.monotonic() - t0) * tick) + 1)
    assert kernel_threads(2, cores) == 1
    assert cores() < 1.5
    # the other process stopped: both cores are free again
    time.sleep(WINDOW_S * 1.5)
    assert kernel_threads(2, cores) == 2
