"""A d-separation oracle usable as the CI test of :func:`bn.pc_stable`.

With the true DAG's d-separation in place of a statistical test, PC must return the
true CPDAG exactly; this is the strongest check of the learning code there is.
"""

from __future__ import annotations

import networkx as nx

from bn.dag import check_dag

__all__ = ["dseparation_test"]


def dseparation_test(dag: nx.DiGraph):
    """A CI test for :func:`bn.pc_stable` that answers from the true DAG's d-separation.

    Parameters
    ----------
    dag
        The true DAG.

    Returns
    -------
    callable
        ``f(x, y, z) -> p``: 1.0 if ``x`` and ``y`` are d-separated by ``z`` in ``dag``, else 0.0.

    Examples
    --------
    >>> from bn.dag import parse_modelstring
    >>> dsep = dseparation_test(parse_modelstring("[A][B|A][C|B]"))
    >>> dsep("A", "C", ("B",)), dsep("A", "C")
    (1.0, 0.0)
    """
    check_dag(dag, "dag")
    g = dag.copy()

    def dsep(x: str, y: str, z: tuple[str, ...] = ()) -> float:
        return 1.0 if nx.is_d_separator(g, {x}, {y}, set(z)) else 0.0

    dsep.__name__ = "dsep"
    return dsep
