"""Write ``data/asia.pgmpy.bif`` with pgmpy: the golden file of the BIF reading test.

Run once with the ``bench`` extra (pgmpy) installed: ``python tests/bn/make_pgmpy_bif.py``.
The network is the true asia DAG with the CPTs R bnlearn fitted (``asia.fit-bayes-iss1.json``),
so the reading test can compare what ``bn.read_bif`` finds in pgmpy's layout with bnlearn's
numbers. Not part of the test run (pgmpy is not a test dependency).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from pgmpy.factors.discrete import TabularCPD
from pgmpy.models import DiscreteBayesianNetwork
from pgmpy.readwrite import BIFWriter

DATA = Path(__file__).resolve().parent / "data"


def main() -> None:
    ref = json.loads((DATA / "asia.fit-bayes-iss1.json").read_text())
    net = DiscreteBayesianNetwork([tuple(a) for a in ref["arcs"]])
    for node, cpt in ref["cpts"].items():
        parents, states = cpt["parents"], cpt["states"]
        # bnlearn: column-major, node state fastest, then the parents (first fastest):
        # prob[node, p1, ..., pk].
        prob = np.asarray(cpt["prob"]).reshape(cpt["dim"], order="F")
        # pgmpy: rows are the node's states, columns the configurations of the evidence
        # variables with the *last* one fastest. The evidence is given in the reverse of
        # bnlearn's parent order (so the reader must map the order), i.e. (pk, ..., p1):
        # columns in C order over (pk, ..., p1).
        values = np.transpose(prob, [0, *range(len(parents), 0, -1)])
        net.add_cpds(
            TabularCPD(
                node,
                len(states),
                values.reshape(len(states), -1),
                evidence=list(reversed(parents)) or None,
                evidence_card=[len(cpt["parent.states"][p]) for p in reversed(parents)] or None,
                state_names={node: states, **{p: cpt["parent.states"][p] for p in parents}},
            )
        )
    net.check_model()
    BIFWriter(net).write_bif(str(DATA / "asia.pgmpy.bif"))


if __name__ == "__main__":
    main()
