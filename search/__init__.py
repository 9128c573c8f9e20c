"""search: contrastive BFS corrections, predict & prevent, explanations, lookup tables, and
the closed loop that scores them.

Public API (each name is imported on first use, so that ``stackfix`` starts without loading
numpy, pandas or bn for a command that does not need them):

* models: :class:`CorrectionModel`, :func:`learn`, :func:`load_model`, :func:`blacklist`,
  :func:`default_intervals`, :func:`parse_intervals`, :class:`Goal`, :func:`parse_goal`
* inference: :func:`success_grid` (exact, all states at once), :func:`sampled_probability`
* Algorithm 1: :func:`closest_success` (per state), :func:`nearest_success_grid` (all states),
  :class:`TieBreak`; Algorithm 2: :func:`prevent`, :class:`Correction`
* explanations: :func:`explain_change`; tables: :class:`LookupTable`, :func:`build_table`,
  :func:`table_answers` (many actions at once)
* the closed loop: :func:`evaluate` (predict, correct, re-simulate, score), :class:`Evaluation`,
  :class:`Confusion`, :func:`evaluate_files`; :func:`load_source` (a model or a table file)
* choosing on held-out training towers: :func:`holdout`, :func:`prediction_scores`,
  :func:`tradeoff`, :func:`choose`; options: :class:`SearchOptions`
* errors: :class:`SearchError` and subclasses
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING

__all__ = [
    "DEFAULT_EPSILON",
    "BFSResult",
    "Confusion",
    "Correction",
    "CorrectionModel",
    "Evaluation",
    "FingerprintError",
    "Goal",
    "DISCRETIZATIONS",
    "InputError",
    "LearnConfig",
    "LearnReport",
    "LookupTable",
    "ModelError",
    "Point",
    "SearchOptions",
    "SearchError",
    "StateSpace",
    "TableAnswers",
    "TableError",
    "TieBreak",
    "blacklist",
    "build_table",
    "choose",
    "compare_learners",
    "closest_success",
    "default_intervals",
    "evaluate",
    "evaluate_files",
    "explain_change",
    "holdout",
    "learn",
    "load_model",
    "load_source",
    "nearest_success_grid",
    "parse_goal",
    "parse_intervals",
    "prediction_scores",
    "prevent",
    "sampled_probability",
    "success_grid",
    "support_grid",
    "table_answers",
    "tradeoff",
]

_WHERE = {
    "DEFAULT_EPSILON": "search.options",
    "BFSResult": "search.bfs",
    "Confusion": "search.closed_loop",
    "Correction": "search.correction",
    "Evaluation": "search.closed_loop",
    "evaluate": "search.closed_loop",
    "evaluate_files": "search.closed_loop",
    "load_source": "search.sources",
    "CorrectionModel": "search.model",
    "FingerprintError": "search.errors",
    "Goal": "search.goal",
    "InputError": "search.errors",
    "LearnReport": "search.learning",
    "LookupTable": "search.table",
    "ModelError": "search.errors",
    "SearchError": "search.errors",
    "StateSpace": "search.space",
    "TableAnswers": "search.batch",
    "table_answers": "search.batch",
    "Point": "search.selection",
    "SearchOptions": "search.options",
    "choose": "search.selection",
    "compare_learners": "search.selection",
    "holdout": "search.selection",
    "prediction_scores": "search.selection",
    "support_grid": "search.inference",
    "tradeoff": "search.selection",
    "TableError": "search.errors",
    "TieBreak": "search.options",
    "blacklist": "search.learning",
    "build_table": "search.table",
    "closest_success": "search.bfs",
    "default_intervals": "search.learn_config",
    "DISCRETIZATIONS": "search.learn_config",
    "LearnConfig": "search.learn_config",
    "explain_change": "search.explain",
    "learn": "search.learning",
    "load_model": "search.model",
    "nearest_success_grid": "search.bfs",
    "parse_goal": "search.goal",
    "parse_intervals": "search.learn_config",
    "prevent": "search.prevention",
    "sampled_probability": "search.inference",
    "success_grid": "search.inference",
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
    from search.batch import TableAnswers, table_answers
    from search.bfs import BFSResult, closest_success, nearest_success_grid
    from search.closed_loop import Confusion, Evaluation, evaluate, evaluate_files
    from search.correction import Correction
    from search.errors import FingerprintError, InputError, ModelError, SearchError, TableError
    from search.explain import explain_change
    from search.goal import Goal, parse_goal
    from search.inference import sampled_probability, success_grid, support_grid
    from search.learn_config import DISCRETIZATIONS, LearnConfig, default_intervals, parse_intervals
    from search.learning import LearnReport, blacklist, learn
    from search.model import CorrectionModel, load_model
    from search.options import DEFAULT_EPSILON, SearchOptions, TieBreak
    from search.prevention import prevent
    from search.selection import (
        Point,
        choose,
        compare_learners,
        holdout,
        prediction_scores,
        tradeoff,
    )
    from search.sources import load_source
    from search.space import StateSpace
    from search.table import LookupTable, build_table
