"""The skeleton both experiment drivers follow: data sets, the paper's models, ours, a record.

A driver (``e1_single_stack.py``, ``e2_three_stack.py``) is a recipe of library calls on this
skeleton:

1. :func:`start`: simulate (or resume, or skip) the training and the test data sets;
2. :func:`paper_model` and :func:`table`: the paper's model(s), learned with the paper's
   intervals, and their lookup tables at the flag threshold;
3. :meth:`Run.simulator`: the test data's physics for the corrected plans, every call recorded;
4. :func:`ours`: our model, every choice made on held-out training towers by the steps of
   ``search.select`` (each kept, so a rerun does nothing), published with its thresholds;
5. :func:`figures`, :func:`model_record` and :meth:`Run.finish`: the figures, the record, the
   results page (``benchmarks/report_*.py``) and the console table.

Every step is cached by its inputs (``benchmarks.experiment_common.cached``).
"""

from __future__ import annotations

import argparse
import json
import shlex
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from benchmarks.experiment_common import (
    cached,
    dataset,
    dataset_identity,
    publish_model,
    versions,
    write_results,
)
from stackfix.files import atomic_write_text

__all__ = [
    "Ours",
    "PaperModel",
    "Run",
    "add_arguments",
    "balance_config",
    "balance_record",
    "CAUGHT",
    "check_arguments",
    "figures",
    "model_record",
    "ours",
    "paper_model",
    "reference_p",
    "refuse_repeats",
    "selection",
    "sharpness_of",
    "source_p",
    "start",
    "table",
    "table_stats",
]


# ----------------------------------------------------------------------------- options
def _typed(parse: Callable[[str], Any]) -> Callable[[str], Any]:
    """An argparse ``type`` from a library parser: its one-line message on a bad value."""

    def convert(text: str):
        from search import SearchError

        try:
            return parse(text)
        except SearchError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None

    convert.__name__ = parse.__name__
    return convert


def add_arguments(
    ap: argparse.ArgumentParser,
    *,
    experiment: str,
    unit: str,
    train_n: int,
    test_n: int,
    seeds: tuple[int, int],
    out_dir: str,
) -> None:
    """The options both experiment drivers take: sizes and seeds, simulator, our model.

    The defaults of the simulator and of our model's choice are the library's (``mjxstack``'s
    job, ``search.SelectionConfig.for_experiment``); every value is checked by the library's
    own rule.
    """
    import mjxstack
    from mjxstack.run import Job
    from search import DEFAULT_EPSILON, BalanceConfig, BalanceSelection, LearnConfig, SearchOptions
    from search.evaluation.tradeoff import parse_values

    grid = BalanceSelection.for_experiment(experiment)

    def epsilon(text):
        return SearchOptions.check("epsilon", text)

    def alpha(text):
        return LearnConfig.check("alpha", float(text))

    def max_sx(text):
        return None if text == "none" else LearnConfig.check("max_sx", int(text))

    def values(text):
        return parse_values(text)

    def share(text):
        return BalanceSelection(prevented=float(text)).prevented

    ap.add_argument("--train-n", type=int, default=train_n, help=f"training {unit}")
    ap.add_argument("--test-n", type=int, default=test_n, help=f"test {unit}")
    ap.add_argument("--train-seed", type=int, default=seeds[0])
    ap.add_argument("--test-seed", type=int, default=seeds[1])
    ap.add_argument(
        "--epsilon",
        type=_typed(epsilon),
        default=DEFAULT_EPSILON,
        help="the paper's models' flag threshold",
    )
    ap.add_argument(
        "--alpha", type=_typed(alpha), default=LearnConfig.alpha, help="PC-stable level"
    )
    ap.add_argument("--out-dir", type=Path, default=Path(out_dir))
    ap.add_argument("--results", type=Path, default=Path("benchmarks/results"))
    ap.add_argument("--backend", choices=mjxstack.BACKENDS, default=Job.backend)
    ap.add_argument("--batch", type=int, default=Job.batch)
    ap.add_argument("--workers", type=int, default=Job.workers, help="0: one per core (MJX)")
    ap.add_argument("--no-figure", action="store_true", help="skip the PNGs (matplotlib)")
    ours = (
        ("--max-sx", max_sx, BalanceConfig.max_sx, "PC-stable's largest conditioning set ('none')"),
        ("--epsilons", values, grid.epsilons, "flag thresholds of the held-out trade-off"),
        ("--targets", values, grid.targets, "correction targets of the held-out trade-off"),
        ("--prevented", share, grid.prevented, "share of held-out failures to prevent"),
        ("--tradeoff-n", int, grid.tradeoff_n, f"held-out training {unit} simulated"),
    )
    for flag, parse, default, text in ours:
        ap.add_argument(flag, type=_typed(parse), default=default, help=f"our model: {text}")
    ap.add_argument("--no-ours", action="store_true", help="only the paper's model(s)")


def balance_config(args: argparse.Namespace, experiment: str):
    """Our model's learning configuration (``search.BalanceConfig``) as the command line sets it."""
    from search import BalanceConfig

    return BalanceConfig(experiment, alpha=args.alpha, max_sx=args.max_sx)


def selection(args: argparse.Namespace, experiment: str):
    """Our model's held-out choice (``search.BalanceSelection``) as the command line sets it."""
    from search import BalanceSelection

    names = ("epsilons", "targets", "prevented", "tradeoff_n")
    return BalanceSelection.for_experiment(experiment, **{n: getattr(args, n) for n in names})


def refuse_repeats(ap: argparse.ArgumentParser, argv: list[str] | None) -> None:
    """The rule of every command of the project: an option given twice is refused, never
    silently replaced by the last value (argparse would keep the last)."""
    seen: set[str] = set()
    for tok in sys.argv[1:] if argv is None else argv:
        if tok == "--":
            break
        name = tok.split("=", 1)[0]
        if name.startswith("--"):
            if name in seen:
                ap.error(f"{name} given more than once; give it once")
            seen.add(name)


def check_arguments(
    ap: argparse.ArgumentParser,
    args: argparse.Namespace,
    experiment: str,
    sizes: tuple[str, ...] = ("train_n", "test_n"),
) -> None:
    """Refuse what the options cannot mean together, with argparse's usage line."""
    from search import SearchError

    if args.train_seed == args.test_seed:
        ap.error("--train-seed and --test-seed must differ (the paper tests on another seed)")
    for name in sizes:
        if getattr(args, name) < 2:
            ap.error(f"--{name.replace('_', '-')} must be >= 2")
    try:
        selection(args, experiment)
        balance_config(args, experiment)
    except SearchError as exc:
        ap.error(str(exc))


# ----------------------------------------------------------------------------- a run
@dataclass
class Run:
    """One driver run: its options, folders, data sets and the simulations it asked for."""

    args: argparse.Namespace
    experiment: str
    console: Any
    train_dir: Path
    test_dir: Path
    datasets: dict[str, dict[str, Any]]
    resimulations: list[dict[str, Any]] = field(default_factory=list)
    t0: float = field(default_factory=time.perf_counter)

    @property
    def results(self) -> Path:
        return self.args.results

    def simulator(self, label: str):
        """The test data's physics for corrected plans, kept in ``OUT/resim`` and recorded."""
        from search import DataSetSimulator

        return DataSetSimulator(
            self.test_dir,
            self.args.out_dir / "resim",
            backend=self.args.backend,
            batch=self.args.batch,
            workers=self.args.workers,
            label=label,
            console=self.console,
            calls=self.resimulations,
        )

    def head(self, script: str, argv: list[str] | None) -> dict[str, Any]:
        """The first fields of the result record: the command and the settings it ran with."""
        a = self.args
        cmd = argv if argv is not None else sys.argv[1:]
        return {
            "experiment": self.experiment,
            "command": f"python benchmarks/{script} " + shlex.join(cmd),
            "seeds": {"train": a.train_seed, "test": a.test_seed},
        }

    def settings(self) -> dict[str, Any]:
        a = self.args
        return {
            "epsilon": a.epsilon,
            "alpha": a.alpha,
            "backend": a.backend,
            "batch": a.batch,
            "workers": a.workers,
        }

    def finish(self, r: dict[str, Any], report) -> dict[str, Any]:
        """Complete the record, write the results page and print the console table.

        ``report`` is the experiment's report module (``notes``, ``render_markdown``,
        ``print_table``).
        """
        from rich.console import Console

        r["datasets"] = self.datasets
        r["resimulations"] = self.resimulations
        r["versions"] = versions()
        r["wall_s"] = time.perf_counter() - self.t0
        r["notes"] = report.notes(r)
        write_results(self.results, self.experiment, r, report.render_markdown(r))
        report.print_table(r, Console())
        return r


def _job(args: argparse.Namespace, experiment: str, out: Path, **kw):
    from mjxstack.run import Job

    simulator = {k: getattr(args, k) for k in ("backend", "batch", "workers")}
    return Job(out=str(out), experiment=experiment, **simulator, **kw)


def start(args: argparse.Namespace, experiment: str) -> Run:
    """Make the folders and the training and test data sets (simulated, resumed or found)."""
    from rich.console import Console

    console = Console(stderr=True)
    t0 = time.perf_counter()
    args.out_dir.mkdir(parents=True, exist_ok=True)
    args.results.mkdir(parents=True, exist_ok=True)
    train_dir = args.out_dir / f"train-s{args.train_seed}-n{args.train_n}-{args.backend}"
    test_dir = args.out_dir / f"test-s{args.test_seed}-n{args.test_n}-{args.backend}"
    datasets = {
        "train": dataset(
            _job(args, experiment, train_dir, n=args.train_n, seed=args.train_seed),
            "train rollouts",
            console,
        ),
        "test": dataset(
            _job(args, experiment, test_dir, n=args.test_n, seed=args.test_seed),
            "test rollouts",
            console,
        ),
    }
    console.print("learning the models (PC-stable, BDeu)...")
    return Run(args, experiment, console, train_dir, test_dir, datasets, t0=t0)


# ----------------------------------------------------------------------------- models
@dataclass(frozen=True)
class PaperModel:
    """One of the paper's models: what it is learned from and where it is kept.

    ``rows`` is the number of first training towers (by sample index) it learns from (None:
    all); with ``first_cube`` it learns from cube 1's columns alone (the experiment's first
    stacking action, experiment e1's variables).
    """

    name: str
    experiment: str
    file: str
    published: str
    rows: int | None = None
    first_cube: bool = False


def train_frame(train_dir: Path, rows: int | None = None):
    """The training towers in sample order, the first ``rows`` of them if given."""
    from mjxstack import read_dataset

    frame = read_dataset(train_dir)
    if rows is None:
        return frame
    frame = frame.sort_values("sample", kind="stable")
    return frame.head(rows).reset_index(drop=True)


def paper_model(run: Run, spec: PaperModel):
    """The paper's model ``spec``, learned with the paper's intervals (cached) and published in
    ``RESULTS/models/``; returns ``(model, reused, path, published name)``."""
    import search
    from stackfix.variables import cube_vars

    args = run.args

    def build():
        frame = train_frame(run.train_dir, spec.rows)
        if spec.first_cube:
            frame = frame[[*cube_vars(1), "onTop_1"]]
        return search.learn(frame, search.LearnConfig(spec.experiment, alpha=args.alpha))[0]

    inputs = {
        "step": "learn",
        "model": spec.name,
        "train": dataset_identity(run.train_dir),
        "experiment": spec.experiment,
        "intervals": search.default_intervals(spec.experiment),
        "alpha": args.alpha,
        "rows": spec.rows,
    }
    path = args.out_dir / spec.file
    model, reused = cached(path, inputs, build, lambda m, p: m.save(p), search.load_model)
    published = publish_model(model, run.results / "models" / spec.published)
    return model, reused, path, published


def table(args: argparse.Namespace, model, filename: str, own_options: bool = False):
    """The model's lookup table: at ``--epsilon`` (the paper's models) or with the options the
    model stores (ours); returns ``(table, reused, path)``."""
    import search

    eps = None if own_options else args.epsilon
    inputs = {
        "step": "table",
        "model": model.fingerprint,
        "epsilon": eps,
        "options": model.options.to_json(),
    }
    path = args.out_dir / filename
    tab, reused = cached(
        path,
        inputs,
        lambda: search.build_table(model, epsilon=eps),
        lambda t, p: t.save(p),
        search.LookupTable.load,
    )
    return tab, reused, path


def table_stats(tab) -> dict[str, Any]:
    """Largest p over the states and the share of states above epsilon (no correction)."""
    import numpy as np

    p = np.asarray(tab.p)
    return {
        "n_states": tab.n_states,
        "p_max": float(np.nanmax(p)),
        "share_above_epsilon": float(np.mean(~tab.options.flags(p))),
    }


def model_record(model, name: str) -> dict[str, Any]:
    """A model as the results record it: arcs, goal, intervals and edges, and its meta."""
    net = model.network
    arcs = sorted([p, n] for n in net.nodes for p in net.parents(n))
    return {
        "name": name,
        "fingerprint": model.fingerprint,
        "arcs": arcs,
        "goal": str(model.goal),
        "intervals": {t: list(model.discretizer.labels(t)) for t in model.treatments},
        "edges": {t: [float(v) for v in model.discretizer.edges(t)] for t in model.treatments},
        "meta": dict(model.meta),
    }


def figures(args: argparse.Namespace, models: dict[str, tuple[Any, Path]]):
    """The model figures (``search.paper.figure.plot_model``), each redrawn only when its model or
    the drawing changed; returns ``({name: file name}, all reused)``."""
    if args.no_figure:
        return {}, False
    from search.paper.figure import FIGURE_VERSION, plot_model

    names, all_reused = {}, True
    for name, (model, png) in models.items():
        _, reused = cached(
            png,
            {"step": "figure", "model": model.fingerprint, "style": FIGURE_VERSION},
            lambda m=model: m,
            lambda m, p: plot_model(m, p),
            lambda p: None,
        )
        names[name] = png.name
        all_reused &= reused
    return names, all_reused


# ----------------------------------------------------------------------------- ours
def _cached_json(path: Path, inputs: dict, build) -> dict[str, Any]:
    """A JSON record rebuilt only when its inputs changed."""
    rec, _ = cached(
        path,
        inputs,
        build,
        lambda r, p: atomic_write_text(p, json.dumps(r, indent=1) + "\n"),
        lambda p: json.loads(Path(p).read_text()),
    )
    return rec


@dataclass(frozen=True)
class Ours:
    """Our model's choices (their records) and the model learned with them."""

    held_out: dict[str, Any]
    thresholds: dict[str, Any]
    config: Any
    options: Any
    model: Any
    reused: bool


def ours(run: Run, train, identity: str, model_path: Path, *, label: str) -> Ours:
    """``search.select_balance``'s steps, each cached: the balance model learned on the
    training towers not held out, the closed-loop trade-off on the held-out ones (simulated
    with the test data's physics) and the setting chosen by ``search.least_alarms``, then the
    model learned on every training tower with it, published at ``model_path``."""
    import search

    sel = selection(run.args, run.experiment)
    config = balance_config(run.args, run.experiment)
    say = lambda s: run.console.print(s, highlight=False)  # noqa: E731

    def choose():
        held, thr = search.choose_balance_thresholds(
            train, config, sel, run.simulator(label), progress=say
        )
        return {"held_out": held, "thresholds": thr.to_json()}

    rec = _cached_json(
        run.args.out_dir / "ours-choice.json",
        {
            "step": "choose thresholds",
            "train": identity,
            "config": config.to_json(),
            "selection": sel.to_json(),
            "experiment": run.experiment,
        },
        choose,
    )
    chosen = search.ThresholdChoice.from_json(rec["thresholds"]).chosen
    options = search.SearchOptions(epsilon=chosen.epsilon, target=chosen.target)
    model, reused = final_model(model_path, train, config, options, identity)
    return Ours(rec["held_out"], rec["thresholds"], config, options, model, reused)


def final_model(path: Path, train, config, options, identity: str):
    """The balance model of ``config`` learned on every training tower with ``options``,
    kept at ``path``; returns ``(model, reused)``."""
    import search

    inputs = {
        "step": "final model",
        "train": identity,
        "config": config.to_json(),
        "options": options.to_json(),
    }
    return cached(
        path,
        inputs,
        lambda: search.learn_balance(train, config, options=options)[0],
        lambda m, p: m.save(p),
        search.load_balance,
    )


def balance_record(model, name: str) -> dict[str, Any]:
    """A balance model as the results record it: the parents PC-stable found, each stage's
    causes and their weights, the goal, the options and its meta."""
    return {
        "name": name,
        "fingerprint": model.fingerprint,
        "goal": str(model.goal),
        "parents": model.structure.get("parents", {}),
        "causes": [[c.to_json() for c in causes] for causes in model.stages],
        "options": model.options.to_json(),
        "meta": dict(model.meta),
    }


# ----------------------------------------------------------------------------- sharpness
#: The shares of failures caught at which predictors are compared.
CAUGHT = (0.99, 0.995)


def source_p(source, frame):
    """P(goal) of every tower of ``frame`` under a model, a table or a balance model."""
    import numpy as np

    space = source.space
    values = {n: frame[n].to_numpy(dtype=np.float64) for n in space.names}
    return np.asarray(source.p_of(space.states_of(values)), dtype=np.float64)


def reference_p(run: Run, train, test, identity: str, n_cubes: int, goal: str, tag: str):
    """The black-box reference's P(goal) on the test towers (``benchmarks.reference``),
    trained on ``train``; None without scikit-learn. Cached by the training towers."""
    import numpy as np

    from benchmarks import reference

    if not reference.available():
        return None
    import sklearn

    path = run.args.out_dir / f"reference-{tag}.npy"
    inputs = {
        "step": "reference",
        "train": identity,
        "test": dataset_identity(run.test_dir),
        "rows": len(train),
        "sklearn": sklearn.__version__,
        "goal": goal,
    }

    def build():
        run.console.print(f"reference ({reference.NAME}) on {len(train):,} training rows...")
        clf = reference.fit(train, n_cubes, goal)
        return reference.predict(clf, test, n_cubes)

    p, _ = cached(path, inputs, build, lambda a, q: np.save(q, a), np.load)
    return p


def sharpness_of(p, test, goal: str) -> dict[str, Any]:
    """``search.sharpness`` of ``p`` on the test towers (a missing outcome is a failure)."""
    import search

    stood = (test[goal] == 1).fillna(False).to_numpy(dtype=bool)
    return search.sharpness(p, stood, CAUGHT)
