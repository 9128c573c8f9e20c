"""A balance model bound to fixed variables, evidence and options (what a lookup table is to a
table model)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from search.core.errors import InputError
from search.core.noise import Noise
from search.core.options import HoldsOptions, SearchOptions

if TYPE_CHECKING:
    from search.balance.answers import BalanceAnswers
    from search.balance.model import BalanceModel
    from search.balance.space import ActionSpace

__all__ = ["BalancePolicy"]


@dataclass(frozen=True)
class BalancePolicy(HoldsOptions):
    """A balance model bound to fixed variables, evidence and options: what a lookup table is
    to a table model (:meth:`BalanceModel.policy`), answering many actions at once."""

    model: BalanceModel
    options: SearchOptions
    fixed: tuple[str, ...] = ()
    evidence: dict[str, str] = field(default_factory=dict)
    observation: Noise | None = None  # the camera the fixed treatments were seen through

    kind = "balance"

    @property
    def space(self) -> ActionSpace:
        return self.model.space

    def with_options(self, *, epsilon: float | None = None) -> BalancePolicy:
        return BalancePolicy(
            self.model, self.options.replace(epsilon=epsilon), self.fixed, self.evidence,
            self.observation,
        )  # fmt: skip

    def answers(self, values, clip: bool = False, *, fixed=None, evidence=None) -> BalanceAnswers:
        if (fixed and tuple(fixed) != self.fixed) or (evidence and dict(evidence) != self.evidence):
            msg = "this policy answers for its own fixed variables and evidence only"
            raise InputError(msg)
        return self.model.answers(
            values, clip, fixed=self.fixed, evidence=self.evidence, options=self.options,
            observation=self.observation,
        )  # fmt: skip
