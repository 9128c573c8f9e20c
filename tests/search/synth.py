"""The tests' synthetic stacking data: :mod:`search.evaluation.synthetic`'s."""

from __future__ import annotations

from search.evaluation.synthetic import rule_towers as stack_frame
from search.evaluation.synthetic import stacks_and_physics

__all__ = ["stack_frame", "stacks_and_physics"]
