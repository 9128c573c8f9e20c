"""search: contrastive BFS corrections, predict & prevent, explanations, lookup tables, the
closed loop that scores them, and the held-out choice of a model and its thresholds.

Public API (each name is imported on first use, so that ``stackfix`` starts without loading
numpy, pandas or bn for a command that does not need them):

* models: :class:`CorrectionModel`, :func:`learn` with one :class:`LearnConfig`,
  :func:`load_model`, :func:`blacklist`, :func:`default_intervals`, :func:`parse_intervals`,
  :class:`Goal`, :func:`parse_goal`, :class:`StateSpace`
* the scene (:class:`Scene`: the cubes' size and mass); the robot's execution noise:
  :class:`Noise`, :func:`parse_noise` (``"xy=2mm,drop=1mm"``), :func:`execute` (plans as a
  hand of that noise executes them, paired draws)
* options: :class:`SearchOptions` (its :meth:`~SearchOptions.flags` is the one flag rule),
  :class:`TieBreak`
* the query interface over models and tables (:class:`Source`, answering one action with an
  :class:`Answer` and many with :class:`Answers`): :class:`Query`,
  :func:`predict`, :func:`correct`, :func:`explanation`, :func:`correct_many`,
  :func:`load_source`, :func:`open_source`
* inference: :func:`success_grid` (exact, all states at once), :func:`sampled_probability`,
  :func:`support_grid`
* Algorithm 1: :func:`closest_success` (per state), :func:`nearest_success_grid` (all states);
  Algorithm 2: :func:`prevent`, :class:`Correction`; explanations: :func:`explain_change`
* tables: :class:`LookupTable`, :func:`build_table`, :func:`table_answers` (many actions)
* the closed loop: :func:`evaluate` (predict, correct, re-simulate, score), :class:`Evaluation`,
  :class:`Confusion`, :func:`evaluate_files`, :class:`DataSetSimulator` (a data set's physics),
  :func:`disagreement` (where two policies decide differently)
* the balance model (derived geometry nodes, logistic balance causes, least-move corrections):
  :class:`BalanceModel`, :class:`BalanceConfig`, :func:`learn_balance`, :func:`load_balance`,
  :func:`select_balance`, :class:`BalanceSelection`, :func:`least_alarms`,
  :func:`derived_variables`; :func:`sharpness` (false alarms at shares of failures caught)
* choosing on held-out training towers: :func:`select` (the recipe, ``stackfix choose``) with
  one :class:`SelectionConfig`, its steps :func:`choose_learner`, :func:`choose_thresholds`,
  :func:`final_model`, and the tools :func:`holdout`, :func:`prediction_scores`,
  :func:`compare_learners`, :func:`tradeoff`, :func:`choose`
* errors: :class:`SearchError` and subclasses

The code lives in four packages (``docs/design.md``, "The layout of search/"):
:mod:`search.core` (what every model kind shares: errors, options, goals, action checks, the
query engine and its protocols, opening a source file), :mod:`search.paper` (the paper's
discrete network and its lookup tables), :mod:`search.balance` (the balance model) and
:mod:`search.evaluation` (the closed loop, the held-out trade-off, comparisons);
:mod:`search.kinds` is the registry of model kinds, and :mod:`search.cli` the ``stackfix``
command.
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING

__all__ = [
    "ActionSpace",
    "Answer",
    "Answers",
    "BFSResult",
    "BalanceAnswer",
    "BalanceAnswers",
    "BalanceConfig",
    "BalanceModel",
    "BalancePolicy",
    "BalanceSelected",
    "BalanceSelection",
    "Confusion",
    "Correction",
    "CorrectionModel",
    "DEFAULT_EPSILON",
    "DISCRETIZATIONS",
    "DataSetSimulator",
    "Derived",
    "Disagreement",
    "Evaluation",
    "FingerprintError",
    "Goal",
    "InputError",
    "LearnConfig",
    "LearnReport",
    "LearnerChoice",
    "LookupTable",
    "ModelError",
    "Point",
    "Noise",
    "Scene",
    "Prediction",
    "Query",
    "RangeError",
    "SearchError",
    "SearchOptions",
    "Selected",
    "SelectionConfig",
    "Source",
    "StateSpace",
    "StoreBusyError",
    "StoreError",
    "TableAnswers",
    "TableError",
    "ThresholdChoice",
    "TieBreak",
    "blacklist",
    "build_table",
    "check_action",
    "check_actions",
    "choose",
    "choose_balance_thresholds",
    "choose_learner",
    "choose_thresholds",
    "closest_success",
    "compare_learners",
    "correct",
    "correct_many",
    "default_intervals",
    "derived_variables",
    "describe",
    "disagreement",
    "evaluate",
    "evaluate_files",
    "explain_change",
    "explanation",
    "final_model",
    "holdout",
    "learn",
    "learn_balance",
    "least_alarms",
    "load_balance",
    "load_model",
    "load_source",
    "nearest_success_grid",
    "open_source",
    "parse_goal",
    "parse_intervals",
    "parse_noise",
    "execute",
    "predict",
    "prediction_scores",
    "prevent",
    "sampled_probability",
    "select",
    "select_balance",
    "sharpness",
    "success_grid",
    "support_grid",
    "table_answers",
    "tradeoff",
]

_WHERE = {
    "BalanceModel": "search.balance.model",
    "BalanceConfig": "search.balance.config",
    "BalanceAnswer": "search.balance.answers",
    "BalanceAnswers": "search.balance.answers",
    "BalancePolicy": "search.balance.policy",
    "ActionSpace": "search.balance.space",
    "learn_balance": "search.balance.learning",
    "load_balance": "search.balance.io",
    "Derived": "search.balance.derived",
    "derived_variables": "search.balance.derived",
    "BalanceSelection": "search.balance.selection",
    "BalanceSelected": "search.balance.selection",
    "choose_balance_thresholds": "search.balance.selection",
    "select_balance": "search.balance.selection",
    "least_alarms": "search.balance.selection",
    "sharpness": "search.evaluation.sharpness",
    "SearchError": "search.core.errors",
    "InputError": "search.core.errors",
    "ModelError": "search.core.errors",
    "RangeError": "search.core.errors",
    "StoreBusyError": "search.core.errors",
    "StoreError": "search.core.errors",
    "TableError": "search.core.errors",
    "FingerprintError": "search.core.errors",
    "DEFAULT_EPSILON": "search.core.options",
    "SearchOptions": "search.core.options",
    "TieBreak": "search.core.options",
    "DISCRETIZATIONS": "search.paper.config",
    "LearnConfig": "search.paper.config",
    "default_intervals": "search.paper.config",
    "parse_intervals": "search.paper.config",
    "LearnReport": "search.paper.learning",
    "blacklist": "search.core.knowledge",
    "learn": "search.paper.learning",
    "CorrectionModel": "search.paper.model",
    "load_model": "search.paper.model",
    "Goal": "search.core.goal",
    "parse_goal": "search.core.goal",
    "StateSpace": "search.paper.space",
    "success_grid": "search.paper.inference",
    "sampled_probability": "search.paper.inference",
    "support_grid": "search.paper.inference",
    "BFSResult": "search.paper.bfs",
    "closest_success": "search.paper.bfs",
    "nearest_success_grid": "search.paper.bfs",
    "prevent": "search.paper.prevention",
    "Correction": "search.paper.correction",
    "explain_change": "search.paper.explain",
    "LookupTable": "search.paper.table.memory",
    "build_table": "search.paper.table.build",
    "check_action": "search.core.actions",
    "check_actions": "search.core.actions",
    "TableAnswers": "search.paper.batch",
    "table_answers": "search.paper.batch",
    "Query": "search.core.query",
    "Prediction": "search.core.query",
    "Noise": "search.core.noise",
    "Scene": "search.core.scene",
    "parse_noise": "search.core.noise",
    "execute": "search.evaluation.execution",
    "Source": "search.core.protocol",
    "Answer": "search.core.protocol",
    "Answers": "search.core.protocol",
    "predict": "search.core.query",
    "correct": "search.core.query",
    "explanation": "search.core.query",
    "correct_many": "search.core.query",
    "load_source": "search.core.sources",
    "open_source": "search.core.sources",
    "evaluate": "search.evaluation.closed_loop",
    "evaluate_files": "search.evaluation.files",
    "Evaluation": "search.evaluation.scoring",
    "Confusion": "search.evaluation.scoring",
    "DataSetSimulator": "search.evaluation.simulator",
    "disagreement": "search.evaluation.compare",
    "Disagreement": "search.evaluation.compare",
    "holdout": "search.evaluation.tradeoff",
    "prediction_scores": "search.evaluation.tradeoff",
    "compare_learners": "search.paper.selection",
    "tradeoff": "search.evaluation.tradeoff",
    "choose": "search.evaluation.tradeoff",
    "Point": "search.evaluation.tradeoff",
    "SelectionConfig": "search.paper.selection",
    "LearnerChoice": "search.paper.selection",
    "ThresholdChoice": "search.evaluation.tradeoff",
    "Selected": "search.paper.selection",
    "choose_learner": "search.paper.selection",
    "choose_thresholds": "search.paper.selection",
    "final_model": "search.paper.selection",
    "select": "search.paper.selection",
    "describe": "search.paper.selection",
}


def __getattr__(name: str):
    if name not in _WHERE:
        msg = f"module 'search' has no attribute {name!r}"
        raise AttributeError(msg)
    value = getattr(import_module(_WHERE[name]), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(__all__)


if TYPE_CHECKING:
    from search.balance.answers import BalanceAnswer, BalanceAnswers
    from search.balance.config import BalanceConfig
    from search.balance.derived import Derived, derived_variables
    from search.balance.io import load_balance
    from search.balance.learning import learn_balance
    from search.balance.model import BalanceModel
    from search.balance.policy import BalancePolicy
    from search.balance.selection import (
        BalanceSelected,
        BalanceSelection,
        choose_balance_thresholds,
        least_alarms,
        select_balance,
    )
    from search.balance.space import ActionSpace
    from search.core.actions import check_action, check_actions
    from search.core.errors import (
        FingerprintError,
        InputError,
        ModelError,
        RangeError,
        SearchError,
        StoreBusyError,
        StoreError,
        TableError,
    )
    from search.core.goal import Goal, parse_goal
    from search.core.knowledge import blacklist
    from search.core.noise import Noise, parse_noise
    from search.core.options import DEFAULT_EPSILON, SearchOptions, TieBreak
    from search.core.protocol import Answer, Answers, Source
    from search.core.query import Prediction, Query, correct, correct_many, explanation, predict
    from search.core.scene import Scene
    from search.core.sources import load_source, open_source
    from search.evaluation.closed_loop import evaluate
    from search.evaluation.compare import Disagreement, disagreement
    from search.evaluation.execution import execute
    from search.evaluation.files import evaluate_files
    from search.evaluation.scoring import Confusion, Evaluation
    from search.evaluation.sharpness import sharpness
    from search.evaluation.simulator import DataSetSimulator
    from search.evaluation.tradeoff import (
        Point,
        ThresholdChoice,
        choose,
        holdout,
        prediction_scores,
        tradeoff,
    )
    from search.paper.batch import TableAnswers, table_answers
    from search.paper.bfs import BFSResult, closest_success, nearest_success_grid
    from search.paper.config import DISCRETIZATIONS, LearnConfig, default_intervals, parse_intervals
    from search.paper.correction import Correction
    from search.paper.explain import explain_change
    from search.paper.inference import sampled_probability, success_grid, support_grid
    from search.paper.learning import LearnReport, learn
    from search.paper.model import CorrectionModel, load_model
    from search.paper.prevention import prevent
    from search.paper.selection import (
        LearnerChoice,
        Selected,
        SelectionConfig,
        choose_learner,
        choose_thresholds,
        compare_learners,
        describe,
        final_model,
        select,
    )
    from search.paper.space import StateSpace
    from search.paper.table.build import build_table
    from search.paper.table.memory import LookupTable
