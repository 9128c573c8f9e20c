"""The balance model as the registry reaches it (:class:`search.core.plugin.ModelKind`): its
files, learning with one :class:`search.BalanceConfig` of the options given, the held-out
choice of :func:`search.select_balance`, and what ``stackfix show`` prints of it.

Every part is imported when it is used, so the registry can hold this object without loading
numpy or bn.
"""

from __future__ import annotations

from typing import Any

from search.core.plugin import Flags, Learned, Shown, lazy, learn_record

__all__ = ["BALANCE", "BalanceKind"]


class BalanceKind:
    """Derived overhang nodes, logistic balance causes, least-move corrections
    (``--kind balance``)."""

    learn_steps = 4

    config = lazy("search.balance.config:BalanceConfig")
    learner = lazy("search.balance.learning:learn_balance")
    selection = lazy("search.balance.selection:BalanceSelection")
    select = lazy("search.balance.selection:select_balance")
    figure = lazy("search.balance.figure:plot_balance")

    def load(self, obj, source: str):
        from search.balance.io import balance_from_json

        return balance_from_json(obj, source)

    def check(self, option: str, value: Any) -> Any:
        """``--prior-sd`` checked (:func:`search.balance.adapt.check_prior_sd`); its other
        options are checked where they are used (:class:`search.BalanceConfig`,
        :class:`search.BalanceSelection`)."""
        if option == "--prior-sd":
            from search.balance.adapt import check_prior_sd

            return check_prior_sd(value)
        return value

    def _config(self, flags: Flags):
        from search.core.goal import parse_goal

        return self.config(
            flags.experiment,
            alpha=flags.get("--alpha", self.config.alpha),
            max_sx=flags.get("--max-sx", 2),
            goal=parse_goal(flags.get("--goal")) if "--goal" in flags else None,
            cubes=flags.get("--cubes"),
        )

    def learn(self, frame, flags: Flags, progress) -> Learned:
        config = self._config(flags)
        model, report = self.learner(
            frame, config, options=flags.options, progress=progress, scene=flags.scene
        )
        parents = {o: list(ps) for o, ps in report.parents.items()}
        record = {
            "kind": "balance",
            **learn_record(flags.experiment, report, model, parents=parents),
        }
        height = f" ({model.n_cubes} cubes)" if "--cubes" in flags else ""
        lines = (
            f"learned {flags.experiment}{height} balance model from {report.n_rows} rows",
            *(f"  {o} <- {', '.join(ps) or 'none'}" for o, ps in report.parents.items()),
            f"goal: {model.goal}; fingerprint {model.fingerprint[:12]}",
        )
        return Learned(model, record, lines)

    def choose(self, train, flags: Flags, simulate, progress) -> Learned:
        names = {
            "--epsilons": "epsilons",
            "--targets": "targets",
            "--tradeoff-n": "tradeoff_n",
            "--min-each": "min_each",
            "--prevented": "prevented",
            "--noise": "noises",
            "--noise-seed": "noise_seed",
        }
        given = {field: flags.get(o) for o, field in names.items() if o in flags}
        if "noises" in given:
            given["noises"] = tuple(given["noises"])
        selection = self.selection.for_experiment(flags.experiment, **given)
        config = self._config(flags)
        chosen = self.select(train, config, selection, simulate, progress=progress)
        lines = []
        for noise, choice in (
            (None, chosen.thresholds),
            *zip(selection.noises, chosen.noise_thresholds, strict=True),
        ):
            point = choice.chosen
            under = "" if noise is None else f" under noise {noise.label()}"
            lines.append(
                f"thresholds{under}: epsilon {point.epsilon:g}, target {point.target:g} "
                f"({100 * point.prevented:.2f}% prevented, {100 * point.false_alarm_rate:.1f}% "
                f"false alarms on {point.n:,} held-out towers, {point.baseline_failures:,} that "
                f"failed and {point.n - point.baseline_failures:,} that stood; rule: "
                f"{choice.rule})"
            )
        return Learned(chosen.model, chosen.to_json(), tuple(lines))

    def show(self, model, plot, flags: Flags) -> Shown:
        info = {
            "kind": "balance",
            "goal": str(model.goal),
            "treatments": {t: list(r) for t, r in model.ranges.items()},
            "parents": model.structure.get("parents", {}),
            "causes": [[c.to_json() for c in cs] for cs in model.stages],
            "options": model.options.to_json(),
            "height_options": {str(n): o.to_json() for n, o in model.height_options.items()},
            "scene": model.scene.to_json(),
            "fingerprint": model.fingerprint,
            "meta": model.meta,
        }
        if plot is not None:
            info |= {"plot": str(plot), "plot_panels": self.figure(model, plot).panels}
        ranges = ", ".join(f"{t} [{lo:g}, {hi:g}]" for t, (lo, hi) in model.ranges.items())
        lines = [
            f"answers for {model.scene.label()}, towers of {model.n_cubes}",
            f"treatments (range, m): {ranges}",
            "parents found by PC-stable:",
        ]
        lines += [f"  {o} <- {', '.join(ps) or 'none'}" for o, ps in info["parents"].items()]
        lines.append("balance causes (logistic CPDs; onTop_k = onTop_(k-1) AND its causes):")
        for cs in model.stages:
            for c in cs:
                w = ", ".join(f"{v:.4g}" for v in c.weights)
                lines.append(f"  {c.name} <- {', '.join(c.parents) or '-'}  [{w}]")
        opts = model.options
        lines.append(
            f"goal: {info['goal']}; flag at p <= {opts.epsilon:g}, correct to p > "
            f"{opts.target:g} by the least move; fingerprint {model.fingerprint[:12]}"
        )
        choices = model.meta.get("height_choices", {})
        for n, o in model.height_options.items():
            c = choices.get(str(n), {})
            on = f" (chosen on {c['towers']:,} towers: {c['failed']:,} failed, {c['stood']:,} "
            on = on + "stood)" if c else ""
            lines.append(
                f"towers of {n} cube(s): flag at p <= {o.epsilon:g}, correct to p > "
                f"{o.target:g}{on}"
            )
        return Shown(info, (), tuple(lines))

    def adapt_steps(self, flags: Flags) -> int:
        from search.balance.adapt import PRIOR_SDS

        return 3 if "--prior-sd" in flags else 5 + len(PRIOR_SDS)

    def adapt(self, model, frame, flags: Flags, simulate, progress) -> Learned:
        """:func:`search.balance.adapt.adapt_balance` with ``--prior-sd``, else
        :func:`~search.balance.adapt.choose_prior_sd`, or with ``--thresholds``
        :func:`~search.balance.adapt.adapt_and_choose`."""
        from search.balance.adapt import adapt_and_choose, adapt_balance, choose_prior_sd

        scene, choice = flags.scene, None
        if "--thresholds" in flags:
            adapted, done, choice = adapt_and_choose(
                model, frame, simulate, scene=scene, progress=progress,
                min_each=flags.get("--min-each"),
            )  # fmt: skip
        elif "--prior-sd" in flags:
            sd = flags.get("--prior-sd")
            adapted, done = adapt_balance(model, frame, scene=scene, prior_sd=sd, progress=progress)
        else:
            adapted, done = choose_prior_sd(model, frame, scene=scene, progress=progress)
        record = {
            "from_cubes": done.from_cubes,
            "cubes": done.n_cubes,
            "scene": scene.to_json(),
            "rows": done.n_rows,
            "dropped_rows": done.n_dropped,
            "prior_sd": done.prior_sd,
            "held_out": done.held_out,
            "options": adapted.options.to_json(),
            "thresholds": None if choice is None else choice.to_json(),
            "fingerprint": adapted.fingerprint,
        }
        return Learned(adapted, record, _adapt_lines(adapted, done, scene, choice))


def _adapt_lines(adapted, done, scene, choice) -> tuple[str, ...]:
    """What ``stackfix adapt`` says of an adaptation (the command adds where it went)."""
    if done.prior_sd == 0:
        lines = [
            f"the {done.from_cubes}-cube model, transferred to {done.n_cubes}-cube towers of "
            f"{scene.label()}, predicts the held-out new towers best: its causes kept"
        ]
    else:
        how = (
            f"chosen on {done.held_out['held_out']:,} held-out towers"
            if done.held_out
            else "as given"
        )
        lines = [
            f"adapted the {done.from_cubes}-cube model to {done.n_cubes}-cube towers of "
            f"{scene.label()} from {done.n_rows:,} rows (prior sd {done.prior_sd:g}, {how})"
        ]
    if done.held_out:
        losses = ", ".join(f"{k} {v:.4f}" for k, v in done.held_out["log_loss"].items())
        lines.append(f"held-out log loss by prior sd: {losses}")
    if choice is not None:
        c = choice.chosen
        stood = c.n - c.baseline_failures
        lines.append(
            f"thresholds: epsilon {c.epsilon:g}, target {c.target:g} ({100 * c.prevented:.2f}% "
            f"prevented, {100 * c.false_alarm_rate:.1f}% false alarms on {c.n:,} held-out new "
            f"towers, {c.baseline_failures:,} that failed and {stood:,} that stood; rule: "
            f"{choice.rule})"
        )
        dropped = adapted.meta.get("adapted", {}).get("noise_levels_dropped")
        if dropped:
            lines.append(
                f"the thresholds of noise levels {', '.join(dropped)} were chosen on the source "
                "model's towers: dropped (a query under noise answers with these; choose them "
                "for the new towers with stackfix choose --noise)"
            )
    lines.append(f"goal: {adapted.goal}; fingerprint {adapted.fingerprint[:12]}")
    return tuple(lines)


#: The balance kind (:data:`search.kinds.KINDS`).
BALANCE = BalanceKind()
