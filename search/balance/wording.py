"""The balance model's explanation in words: the weakest level of the stage most likely to fall
first, and each move of the correction."""

from __future__ import annotations

from search.balance.derived import ordinal
from stackfix.variables import cube_of, treatment_of

__all__ = ["explain"]


def explain(
    model, given, corrected, changed, weakest, p0, p1, needs, epsilon, noise=None, exact=None
) -> list[str]:
    """Why a plan fails (its weakest level, :meth:`search.BalanceModel.weakest_cause`; under
    noise the edge most likely crossed, :func:`search.balance.why.weakest_edge`) and what its
    correction moves, in sentences; a plan not flagged needs no correction."""
    goal = model.goal.variable
    noisy = noise is not None and not noise.is_zero
    under = f" under execution noise {noise.label()}" if noisy else ""
    if not needs:
        return [f"No correction needed: P({goal}) = {p0:.3g} > {epsilon:g}{under}."]
    lines = []
    if weakest and noisy:
        lines.append(_noisy_reason(goal, weakest, p0, exact, epsilon, noise))
    elif weakest:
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
        kind, cube = treatment_of(t), cube_of(t)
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
        lines.append(
            "Correction: " + "; ".join(moves) + f" (P({goal}) = {p1:.3g}{under} after it)."
        )
    return lines


def _noisy_reason(goal, weakest, p0, exact, epsilon, noise) -> str:
    """The sentence of a plan flagged under noise: whether it stands as planned, and which edge
    the execution error most likely crosses."""
    over = weakest["overhang_m"]
    sd = weakest["overhang_sd_m"]
    side = f"{weakest['direction']}{weakest['axis']}"
    lean = f"{abs(over) * 1000:.1f} mm in {'+' if over >= 0 else '-'}{weakest['axis']}"
    head = (
        f"Stands as planned (P({goal}) = {exact:.3g} with every cube exactly where planned), "
        f"but not with the robot's error ({noise.label()}): "
        if exact is not None and exact > epsilon
        else f"P({goal}) = {exact:.3g} as planned, and with the robot's error ({noise.label()}): "
    )
    return (
        head + f"an error of {sd * 1000:.1f} mm (one standard deviation) at the centre of mass "
        f"of {weakest['cubes']} over {weakest['below']} (planned {lean}) tips it over the "
        f"{side} edge with probability {weakest['p_cross']:.2g} after cube {weakest['stage']} "
        f"is dropped; P({goal}) = {p0:.3g} under the error."
    )
