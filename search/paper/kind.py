"""The paper's kind of model as the registry reaches it (:class:`search.core.plugin.ModelKind`):
its files, learning with one :class:`search.LearnConfig` of the options given, the held-out
choice of :func:`search.select`, and what ``stackfix show`` prints of it.

Every part is imported when it is used, so the registry can hold this object without loading
numpy or bn.
"""

from __future__ import annotations

from typing import Any

from search.core.plugin import Flags, Learned, Shown, TextTable, lazy, learn_record

__all__ = ["PAPER", "PaperKind"]


class PaperKind:
    """The paper's discrete network and its lookup tables (``--kind paper``)."""

    learn_steps = 5

    config = lazy("search.paper.config:LearnConfig")
    learner = lazy("search.paper.learning:learn")
    selection = lazy("search.paper.selection:SelectionConfig")
    select = lazy("search.paper.selection:select")
    figure = lazy("search.paper.figure:plot_model")

    def load(self, obj, source: str):
        from search.paper.model import model_from_json

        return model_from_json(obj, source)

    def check(self, option: str, value: Any) -> Any:
        """The value of one of its options: ``--grid`` parsed (:func:`search.paper.selection.
        parse_grid`), ``--iss`` and ``--discretize`` checked as :meth:`search.LearnConfig.check`
        does; the others are checked where they are used."""
        if option == "--grid":
            from search.paper.selection import parse_grid

            return parse_grid(value)
        from search.paper.config import LearnConfig

        field = {"--iss": "iss", "--discretize": "discretization"}.get(option)
        return value if field is None else LearnConfig.check(field, value)

    def learn(self, frame, flags: Flags, progress) -> Learned:
        from search.core.goal import parse_goal
        from search.paper.config import LearnConfig, parse_intervals

        exp = flags.experiment
        coarse = None
        if "--structure-intervals" in flags:
            text = flags.get("--structure-intervals")
            coarse = parse_intervals("" if text == "paper" else text, exp)
        config = LearnConfig(
            exp,
            parse_intervals(flags.get("--intervals"), exp),
            discretization=flags.get("--discretize", LearnConfig.discretization),
            candidates=flags.get("--candidates"),
            structure_intervals=coarse,
            alpha=flags.get("--alpha", LearnConfig.alpha),
            max_sx=flags.get("--max-sx"),
            iss=flags.get("--iss", LearnConfig.iss),
            goal=parse_goal(flags.get("--goal")) if "--goal" in flags else None,
            stage_aware=bool(flags.get("--stage-aware", False)),
            balance=bool(flags.get("--balance", False)),
        )
        model, report = self.learner(frame, config, options=flags.options, progress=progress)
        record = learn_record(
            exp,
            report,
            model,
            intervals=report.intervals,
            arcs=[list(a) for a in report.arcs],
            latent=list(model.latent),
        )
        lines = (
            f"learned {exp} model from {report.n_rows} rows "
            f"({report.dropped.get('outcomes', 0)} dropped for non-finite simulations (<NA> "
            f"outcomes), {report.dropped.get('treatments', 0)} for missing offsets)",
            f"arcs ({len(report.arcs)}): " + ", ".join(f"{u} -> {v}" for u, v in report.arcs),
            f"goal: {model.goal}; fingerprint {model.fingerprint[:12]}",
        )
        return Learned(model, record, lines)

    def choose(self, train, flags: Flags, simulate, progress) -> Learned:
        names = {
            "--grid": "grid",
            "--drop-intervals": "drop_intervals",
            "--max-sx": "max_sx",
            "--epsilon": "epsilon",
            "--epsilons": "epsilons",
            "--targets": "targets",
            "--min-supports": "min_supports",
            "--tradeoff-n": "tradeoff_n",
            "--min-each": "min_each",
        }
        given = {field: flags.get(o) for o, field in names.items() if o in flags}
        selection = self.selection.for_experiment(flags.experiment, **given)
        chosen = self.select(train, selection, simulate, progress=progress)
        point, learner = chosen.thresholds.chosen, chosen.learner
        lines = (
            f"learner: {learner.chosen_name} (held-out log loss "
            f"{learner.scores[learner.chosen]['log_loss']:.4f}, {len(learner.scores)} "
            "candidates)",
            f"thresholds: epsilon {point.epsilon:g}, target {point.target:g}, least support "
            f"{point.min_support} ({100 * point.prevented:.2f}% prevented, "
            f"{100 * point.false_alarm_rate:.1f}% false alarms on {point.n:,} held-out towers, "
            f"{point.baseline_failures:,} that failed and {point.n - point.baseline_failures:,} "
            "that stood)",
        )
        record = {"selection": selection.to_json(), **chosen.to_json()}
        return Learned(chosen.model, record, lines)

    def show(self, model, plot, flags: Flags) -> Shown:
        net = model.network
        info = {
            "goal": str(model.goal),
            "treatments": {t: list(model.space.labels[i]) for i, t in enumerate(model.treatments)},
            "outcomes": {o: list(net.levels(o)) for o in model.outcomes},
            "parents": {n: list(net.parents(n)) for n in net.nodes},
            "latent": list(model.latent),
            "options": model.options.to_json(),
            "fingerprint": model.fingerprint,
            "meta": model.meta,
        }
        if plot is not None:
            drawn = self.figure(model, plot, counts=bool(flags.get("--counts", False)))
            info |= {"plot": str(plot), "plot_panels": drawn.panels}
        rows = tuple(
            (n, "  ".join(labs))
            for n, labs in [*info["treatments"].items(), *info["outcomes"].items()]
        )
        lines = ["DAG:", *(f"  {n} <- {', '.join(ps)}" for n, ps in info["parents"].items() if ps)]
        if model.latent:
            lines.append(f"latent causes (never observed): {', '.join(model.latent)}")
        opts = model.options
        lines.append(
            f"goal: {info['goal']}; flag at p <= {opts.epsilon:g}, correct to p > "
            f"{opts.target:g} on >= {opts.min_support} rows ({opts.tie_break.value} tie-break); "
            f"fingerprint {model.fingerprint[:12]}"
        )
        table = TextTable("variables", ("variable", "intervals / levels"), rows)
        return Shown(info, (table,), tuple(lines))

    def adapt_steps(self, flags: Flags) -> int:
        return 1

    def adapt(self, model, frame, flags: Flags, simulate, progress) -> Learned:
        from search.core.errors import InputError

        msg = "the paper's model cannot be adapted; adapt takes a balance model"
        raise InputError(msg)


#: The paper's kind (:data:`search.kinds.KINDS`).
PAPER = PaperKind()
