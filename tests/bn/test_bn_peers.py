"""Interchange with the peers themselves (pgmpy): needs the ``bench`` extra.

Deselected by default (``-m "not peers"`` in pyproject.toml): CI installs the ``dev`` extra only,
and the golden file ``data/asia.pgmpy.bif`` covers the reading side there. Run these with
``pip install -e '.[bench]' && python -m pytest -m peers``.
"""

import numpy as np
import pytest

import bn
from tests.bn.bnref import ref_dag, ref_data

pytestmark = pytest.mark.peers


def test_pgmpy_reads_our_bif_and_we_read_pgmpy(tmp_path):
    from pgmpy import readwrite as pgmpy_bif

    alarm = bn.fit(ref_dag("asia"), ref_data("asia"))  # small: pgmpy's parser is slow
    path = tmp_path / "asia.bif"
    bn.write_bif(alarm, path)
    theirs = pgmpy_bif.BIFReader(str(path)).get_model()
    cpd = theirs.get_cpds("D")
    ours = alarm.cpt("D")
    # pgmpy: variable first, then evidence in its listed order
    arr = cpd.values
    perm = [1 + list(cpd.variables[1:]).index(p) for p in alarm.parents("D")] + [0]
    np.testing.assert_allclose(np.transpose(arr, perm), ours, rtol=1e-12)
    out = tmp_path / "pgmpy.bif"
    writer = pgmpy_bif.BIFWriter(theirs)
    (writer.write if hasattr(writer, "write") else writer.write_bif)(str(out))
    _same_values = bn.read_bif(out)
    for n in alarm.nodes:
        a, b = alarm.cpt(n), _same_values.cpt(n)
        perm = [list(_same_values.parents(n)).index(p) for p in alarm.parents(n)] + [
            len(alarm.parents(n))
        ]
        np.testing.assert_allclose(np.transpose(b, perm), a, rtol=1e-9)
