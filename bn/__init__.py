"""Discrete Bayesian networks with answers equal to R bnlearn 5.2.1 (and faster).

Data (:class:`DiscreteData`, :func:`read_csv`, :func:`discretize`), conditional
independence tests (:func:`ci_test`), structure learning (:func:`pc_stable`,
:func:`cextend`), parameter learning (:func:`fit` -> :class:`DiscreteBN`; AND-gated
outcomes of latent causes with table or logistic CPDs: :func:`fit_and_gate`,
:func:`fit_logistic_and`), inference
(:func:`logic_sampling`, :func:`exact_query`, :func:`sample`) and model files
(:func:`save`, :func:`load`, :func:`write_bif`, :func:`read_bif`).
"""

from bn.citest import CITestResult, ci_test
from bn.dag import ancestral_nodes, modelstring, parse_modelstring, topological_order
from bn.data import DiscreteData, read_csv
from bn.discretize import (
    MAX_CANDIDATES,
    Discretizer,
    discretize,
    interval_breaks,
    quantile_breaks,
    supervised_breaks,
)
from bn.errors import (
    BNError,
    DataError,
    DiscretizationError,
    InferenceError,
    ModelFileError,
    StructureError,
)
from bn.extend import cextend
from bn.fit import fit
from bn.inference import LogicSamplingResult, exact_query, logic_sampling, sample
from bn.io import load, read_bif, save, write_bif
from bn.latent import AndGate, fit_and_gate
from bn.logistic import LogisticAnd, LogisticCause, and_probability, fit_logistic_and
from bn.model import DiscreteBN
from bn.oracle import dseparation_test
from bn.pc import PCResult, Sepset, pc_stable

__all__ = [
    "MAX_CANDIDATES",
    "AndGate",
    "BNError",
    "CITestResult",
    "DataError",
    "DiscreteBN",
    "DiscreteData",
    "DiscretizationError",
    "Discretizer",
    "InferenceError",
    "LogicSamplingResult",
    "LogisticAnd",
    "LogisticCause",
    "ModelFileError",
    "PCResult",
    "Sepset",
    "StructureError",
    "ancestral_nodes",
    "and_probability",
    "cextend",
    "ci_test",
    "discretize",
    "dseparation_test",
    "exact_query",
    "fit",
    "fit_and_gate",
    "fit_logistic_and",
    "interval_breaks",
    "load",
    "logic_sampling",
    "modelstring",
    "parse_modelstring",
    "pc_stable",
    "quantile_breaks",
    "read_bif",
    "read_csv",
    "sample",
    "save",
    "supervised_breaks",
    "topological_order",
    "write_bif",
]
