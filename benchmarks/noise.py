"""Under the robot's execution noise: thresholds chosen for it, and the closed loop scored.

A robot places a cube with an error of a millimetre or two. For each noise level (standard
deviations of every executed xOff/yOff, and 1 mm of every dropOff):

1. the held-out choice of our model's flag threshold and target under that noise
   (``search.balance.selection.threshold_choice``: the model learned on four fifths of the
   training towers, the closed loop on the first 10,000 held-out ones, every plan, corrected or
   not, executed with the noise and simulated), stored in the committed model
   (``benchmarks/results/models/<model>.json``, ``noise_options``);
2. on the test towers, every plan executed with the same draws of the hand (a noise seed the
   choice never used): the noisy uncorrected baseline, the paper's model, our model as chosen
   without noise, ours under the noise (whole plan) and ours online, re-planning each cube
   from where the placed cubes really landed;
3. ``benchmarks/results/noise_<experiment>.json``, the section of ``<experiment>.md`` (the same
   text, re-rendered by ``report_e2``/``report_e1``) and a figure of prevented against sigma.

Every step resumes: data sets and simulations (content-addressed stores), choices and
evaluations (cached by their inputs).

    python benchmarks/noise.py --experiment e2       # 800k training, 40k test towers
    python benchmarks/noise.py --experiment e1
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

if __package__ in (None, ""):  # run as a script: make the repository root importable
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks import recipe  # noqa: E402
from benchmarks.experiment_common import cached, identity_hash, versions  # noqa: E402
from benchmarks.noise_report import render_section, splice, write_figure  # noqa: E402
from stackfix.files import atomic_write_text  # noqa: E402

#: Per experiment: data sets as its driver makes them, the models, the noise levels (xy in m)
#: and which of them are scored on every test tower (the others on the first --curve-n).
SETUP: dict[str, dict[str, Any]] = {
    "e2": {
        "train_n": 800_000,
        "test_n": 40_000,
        "seeds": (3, 4),
        "out_dir": "data/e2",
        "ours": "e2_3stack.json",
        "paper": "e2_paper_3stack.json",
        "paper_name": "3-Stack-Model_g",
        "ours_name": "3-Stack-Model_g (ours)",
        "levels": (0.0005, 0.001, 0.002, 0.003),
        "full": (0.001, 0.002),
    },
    "e1": {
        "train_n": 40_000,
        "test_n": 40_000,
        "seeds": (1, 2),
        "out_dir": "data/e1",
        "ours": "e1.json",
        "paper": "e1_paper.json",
        "paper_name": "1-Stack-Model_u",
        "ours_name": "1-Stack-Model_u (ours)",
        "levels": (0.001, 0.002),
        "full": (0.001, 0.002),
    },
}
DROP_SD = 0.001  # m, at every noise level
HELD_OUT_SEED = 11  # the hand's draws on held-out training towers (choices)
TEST_SEED = 12  # the hand's draws on the test towers (figures only)


def _args(argv: list[str] | None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--experiment", choices=sorted(SETUP), default="e2")
    ap.add_argument("--curve-n", type=int, default=10_000, help="test towers of the other levels")
    ap.add_argument("--backend", default="mjx")
    ap.add_argument("--workers", type=int, default=0)
    ap.add_argument("--batch", type=int, default=None)
    ap.add_argument("--results", type=Path, default=Path("benchmarks/results"))
    ap.add_argument("--train-n", type=int, help="training towers (default: the experiment's)")
    ap.add_argument("--test-n", type=int, help="test towers (default: the experiment's)")
    ap.add_argument("--out-dir", type=Path, help="data folder (default: the experiment's)")
    args = ap.parse_args(argv)
    setup = SETUP[args.experiment]
    args.train_n = args.train_n or setup["train_n"]
    args.test_n = args.test_n or setup["test_n"]
    args.train_seed, args.test_seed = setup["seeds"]
    args.out_dir = args.out_dir or Path(setup["out_dir"])
    if args.batch is None:
        from mjxstack.run import Job

        args.batch = Job.batch
    return args


def _levels(setup):
    from search import Noise

    return [Noise(xy=x, drop=DROP_SD) for x in setup["levels"]]


def choose_levels(run, setup, model_path: Path) -> dict[str, Any]:
    """Step 1: each level's held-out choice, stored in the committed model."""
    import search
    from search.balance.selection import held_out_model, threshold_choice

    ours = search.load_balance(model_path)
    config = search.BalanceConfig(**{**ours.meta["config"], "goal": None})
    levels = _levels(setup)
    selection = search.BalanceSelection.for_experiment(
        run.experiment, noises=tuple(levels), noise_seed=HELD_OUT_SEED
    )
    train = recipe.train_frame(run.train_dir)
    held = None
    simulate = search.DataSetSimulator(
        run.train_dir,
        run.args.out_dir / "resim-held-out",
        backend=run.args.backend,
        batch=run.args.batch,
        workers=run.args.workers,
        label="held-out training towers",
        console=run.console,
        calls=run.resimulations,
    )
    choices = {}
    for noise in levels:
        inputs = {
            "step": "noise choice",
            "train": run.datasets["train"]["identity_sha256"],
            "config": config.to_json(),
            "selection": selection.to_json(),
            "noise": noise.to_json(),
        }

        def build(noise=noise):
            nonlocal held
            if held is None:
                held = held_out_model(train, config, selection, run.console.print)
            choice = threshold_choice(held.model, held.sample, selection, simulate, noise)
            return {"noise": noise.to_json(), "fit": held.fit, **choice.to_json()}

        path = run.args.out_dir / "noise" / f"choice-{noise.label()}.json"
        rec, _ = cached(path, inputs, build, _save_json, _load_json)
        choices[noise.label()] = rec
    model = ours
    for noise in levels:
        c = choices[noise.label()]["chosen"]
        opts = search.SearchOptions(epsilon=c["epsilon"], target=c["target"], noise=noise)
        model = model.with_noise_options(opts)
    recipe.publish_model(model, model_path)
    return {"selection": selection.to_json(), "choices": choices, "model": str(model_path)}


def _save_json(obj, path: Path) -> None:
    atomic_write_text(path, json.dumps(obj, indent=1) + "\n")


def _load_json(path: Path):
    return json.loads(path.read_text(encoding="utf-8"))


def score_levels(run, setup, model_path: Path, paper_path: Path) -> dict[str, Any]:
    """Step 2: the closed loop on the test towers at every level, four policies."""
    import mjxstack
    import search

    ours = search.load_balance(model_path)
    paper = search.build_table(search.load_model(paper_path))
    test = mjxstack.read_dataset(run.test_dir).sort_values("sample", kind="stable")
    policies = {
        "paper": (paper, None, None),
        "ours, chosen without noise": (ours, None, None),
        "ours": (ours, "noise", None),
        "ours online": (ours, "noise", "online"),
    }
    out: dict[str, Any] = {}
    for noise in _levels(setup):
        n = len(test) if noise.xy in setup["full"] else min(run.args.curve_n, len(test))
        frame = test.head(n).reset_index(drop=True)
        level = {}
        for name, (source, assumed, mode) in policies.items():
            if mode == "online" and ours.n_cubes == 1:
                continue  # one cube: online is the whole plan
            inputs = {
                "step": "noise evaluation",
                "test": run.datasets["test"]["identity_sha256"],
                "n": n,
                "source": source.fingerprint,
                "options": source.options.to_json(),
                "noise_options": [o.to_json() for o in getattr(source, "noise_options", ())],
                "assumed": noise.to_json() if assumed else None,
                "execution": noise.to_json(),
                "seed": TEST_SEED,
                "mode": mode,
            }

            def build(source=source, assumed=assumed, mode=mode, frame=frame, noise=noise):
                ev = search.evaluate(
                    source,
                    frame,
                    run.simulator(f"test towers, noise {noise.label()}"),
                    mode=mode,
                    noise=noise if assumed else None,
                    execution=noise,
                    noise_seed=TEST_SEED,
                    progress=run.console.print,
                )
                return ev.to_json()

            key = identity_hash(inputs)[:16]
            path = run.args.out_dir / "noise" / f"eval-{key}.json"
            level[name], _ = cached(path, inputs, build, _save_json, _load_json)
        out[noise.label()] = {"xy": noise.xy, "drop": noise.drop, "n": n, "policies": level}
    return out


def main(argv: list[str] | None = None) -> dict[str, Any]:
    t0 = time.perf_counter()
    args = _args(argv)
    setup = SETUP[args.experiment]
    run = recipe.start(args, args.experiment)
    models = args.results / "models"
    model_path, paper_path = models / setup["ours"], models / setup["paper"]
    record: dict[str, Any] = {
        "experiment": args.experiment,
        "command": "python benchmarks/noise.py "
        + " ".join(argv if argv is not None else sys.argv[1:]),
        "seeds": {"train": args.train_seed, "test": args.test_seed},
        "noise_seeds": {"held_out": HELD_OUT_SEED, "test": TEST_SEED},
        "drop_sd": DROP_SD,
        "setup": {k: list(v) if isinstance(v, tuple) else v for k, v in setup.items()},
    }
    record["choice"] = choose_levels(run, setup, model_path)
    record["levels"] = score_levels(run, setup, model_path, paper_path)
    main_rec = json.loads((args.results / f"{args.experiment}.json").read_text(encoding="utf-8"))
    record["noise_free"] = {
        "paper": main_rec["evaluations"][setup["paper_name"]],
        "ours": main_rec["evaluations"][setup["ours_name"]],
        "ours online": main_rec["evaluations"].get(f"{setup['ours_name']} online"),
    }
    record["datasets"] = run.datasets
    record["resimulations"] = run.resimulations
    record["versions"] = versions()
    record["wall_s"] = time.perf_counter() - t0
    atomic_write_text(
        args.results / f"noise_{args.experiment}.json", json.dumps(record, indent=2) + "\n"
    )
    figure = write_figure(record, args.results / f"noise_{args.experiment}.png")
    record["figure"] = figure
    page = args.results / f"{args.experiment}.md"
    atomic_write_text(page, splice(page.read_text(encoding="utf-8"), render_section(record)))
    print(render_section(record))
    return record


if __name__ == "__main__":
    main()
