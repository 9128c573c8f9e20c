"""search: contrastive BFS corrections, predict & prevent, explanations, lookup tables, the
closed loop that scores them, and the held-out choice of a model and its thresholds.

Public API (each name is imported on first use, so that ``stackfix`` starts without loading
numpy, pandas or bn for a command that does not need them):

* models: :class:`CorrectionModel` (the paper's, also :class:`PaperModel`), :func:`learn`
  with one :class:`LearnConfig`,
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

#: Every public name, where it lives: a name is added here and only here (``__all__``, the
#: lazy import and ``dir(search)`` are made from it).
_PUBLIC: dict[str, tuple[str, ...]] = {
    "search.balance.answers": ("BalanceAnswer", "BalanceAnswers"),
    "search.balance.config": ("BalanceConfig",),
    "search.balance.derived": ("Derived", "derived_variables"),
    "search.balance.io": ("load_balance",),
    "search.balance.learning": ("learn_balance",),
    "search.balance.model": ("BalanceModel",),
    "search.balance.policy": ("BalancePolicy",),
    "search.balance.selection": (
        "BalanceSelected",
        "BalanceSelection",
        "choose_balance_thresholds",
        "least_alarms",
        "select_balance",
    ),
    "search.balance.space": ("ActionSpace",),
    "search.core.actions": ("check_action", "check_actions"),
    "search.core.errors": (
        "FingerprintError",
        "InputError",
        "ModelError",
        "RangeError",
        "SearchError",
        "StoreBusyError",
        "StoreError",
        "TableError",
    ),
    "search.core.goal": ("Goal", "parse_goal"),
    "search.core.knowledge": ("blacklist",),
    "search.core.noise": ("Noise", "parse_noise"),
    "search.core.options": ("DEFAULT_EPSILON", "SearchOptions", "TieBreak"),
    "search.core.protocol": ("Answer", "Answers", "Source"),
    "search.core.query": (
        "Prediction",
        "Query",
        "correct",
        "correct_many",
        "domain_notes",
        "explanation",
        "predict",
    ),
    "search.core.scene": ("Scene",),
    "search.core.sources": ("load_source", "open_source"),
    "search.evaluation.closed_loop": ("evaluate",),
    "search.evaluation.compare": ("Disagreement", "disagreement"),
    "search.evaluation.execution": ("execute",),
    "search.evaluation.files": ("evaluate_files",),
    "search.evaluation.scoring": ("Confusion", "Evaluation"),
    "search.evaluation.sharpness": ("sharpness",),
    "search.evaluation.simulator": ("DataSetSimulator",),
    "search.evaluation.tradeoff": (
        "Point",
        "ThresholdChoice",
        "choose",
        "holdout",
        "prediction_scores",
        "tradeoff",
    ),
    "search.paper.batch": ("TableAnswers", "table_answers"),
    "search.paper.bfs": ("BFSResult", "closest_success", "nearest_success_grid"),
    "search.paper.config": (
        "DISCRETIZATIONS",
        "LearnConfig",
        "default_intervals",
        "parse_intervals",
    ),
    "search.paper.correction": ("Correction",),
    "search.paper.explain": ("explain_change",),
    "search.paper.inference": ("sampled_probability", "success_grid", "support_grid"),
    "search.paper.learning": ("LearnReport", "learn"),
    "search.paper.model": ("CorrectionModel", "PaperModel", "load_model"),
    "search.paper.prevention": ("prevent",),
    "search.paper.selection": (
        "LearnerChoice",
        "Selected",
        "SelectionConfig",
        "choose_learner",
        "choose_thresholds",
        "compare_learners",
        "describe",
        "final_model",
        "select",
    ),
    "search.paper.space": ("StateSpace",),
    "search.paper.table.build": ("build_table",),
    "search.paper.table.memory": ("LookupTable",),
}

_WHERE = {name: module for module, names in _PUBLIC.items() for name in names}
__all__ = sorted(_WHERE)  # noqa: PLE0605 - made from _PUBLIC


def __getattr__(name: str):
    if name not in _WHERE:
        msg = f"module 'search' has no attribute {name!r}"
        raise AttributeError(msg)
    value = getattr(import_module(_WHERE[name]), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(__all__)
