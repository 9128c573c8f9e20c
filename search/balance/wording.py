"""The balance model's explanation in words: the weakest level of the stage most likely to fall
first, and each move of the correction."""

from __future__ import annotations

from search.balance.derived import ordinal
from stackfix.variables import cube_of, kind_of

__all__ = ["explain"]


def explain(model, given, corrected, changed, weakest, p0, p1, needs, epsilon) -> list[str]:
    """Why a plan fails (its weakest level, :meth:`search.BalanceModel.weakest_cause`) and what
    its correction moves, in sentences; a plan not flagged needs no correction."""
    goal = model.goal.variable
    if not needs:
        return [f"No correction needed: P({goal}) = {p0:.3g} > {epsilon:g}."]
    lines = []
    if weakest:
        sign = "+" if weakest["overhang_m"] >= 0 else "-"
        lines.append(
            f"After cube {weakest['stage']} is dropped, the centre of mass of "
            f"{weakest['cubes']} overhangs {weakest['below']} by "
            f"{abs(weakest['overhang_m']) * 1000:.1f} mm in {sign}{weakest['axis']} "
            f"(dropped from {weakest['drop_m'] * 1000:.0f} mm): that level balances with "
            f"probability {weakest['p']:.2g}, and P({goal}) = {p0:.3g}."
        )
    moves = []
    for t in changed:
        kind, cube = kind_of(t), cube_of(t)
        delta = corrected[t] - given[t]
        if kind == "dropOff":
            moves.append(
                f"drop the {ordinal(cube)} cube from {corrected[t] * 1000:.0f} mm instead "
                f"of {given[t] * 1000:.0f} mm"
            )
        else:
            axis = "x" if kind == "xOff" else "y"
            sign = "+" if delta > 0 else "-"
            moves.append(f"move cube {cube} {abs(delta) * 1000:.1f} mm in {sign}{axis}")
    if moves:
        lines.append("Correction: " + "; ".join(moves) + f" (P({goal}) = {p1:.3g} after it).")
    return lines
