"""One model for other towers: the committed 3-cube model on taller towers and other cubes.

The tower model ``benchmarks/results/models/e2_3stack.json`` (learned on 3-cube towers of 5 cm
cubes, every choice made on its held-out training towers) is applied, unchanged and without a
single tower of the new kind, to test towers of an unused seed per scene:

* 4 and 5 cubes of 5 cm (each level's cause from the learned cause of its type,
  ``search.balance.transfer.for_height``);
* 3 cubes of 4 cm and of 6 cm (the learned edges in the cube's own units, ``for_scene``);
* 3 cubes of 5 cm, the scene it was learned for, as the reference.

Every plan is corrected (whole plan, and online re-planning from each cube's outcome), every
corrected plan simulated, at the test data's physics. Then the curve of adaptation: the 3-cube
model adapted with 500 to 80,000 new 4-cube towers (``search.balance.adapt``), against a
4-cube model learned from scratch on 80,000. Each data set, model and evaluation is cached by
its inputs, so a rerun only redoes what changed.

    python benchmarks/transfer.py                       # 40,000 towers per scene, native
    python benchmarks/transfer.py --n 2000              # a quick look
"""

from __future__ import annotations

import argparse
import io
import json
import sys
import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

if __package__ in (None, ""):  # run as a script: make the repository root importable
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks.experiment_common import cached, dataset, identity_hash, pct, versions  # noqa: E402
from benchmarks.recipe import sharpness_of, source_p  # noqa: E402
from stackfix.files import atomic_write_text  # noqa: E402

#: (name, cubes, cube edge in m, test seed): seeds no other experiment uses.
SCENES = (
    ("3 cubes, 5 cm (learned)", 3, 0.05, 61),
    ("4 cubes, 5 cm", 4, 0.05, 62),
    ("5 cubes, 5 cm", 5, 0.05, 63),
    ("3 cubes, 4 cm", 3, 0.04, 64),
    ("3 cubes, 6 cm", 3, 0.06, 65),
)
MODES = ("plan", "online")
#: New towers the 3-cube model is adapted with (the prior) at each height of a curve, and the
#: seed they come from; the largest set also learns a model of that height from scratch.
CURVE = (0, 500, 2_000, 10_000, 80_000)
CURVE_SEEDS = {4: 72, 5: 73}
#: The sweep over tower heights (5 cm cubes): height -> test seed (3, 4, 5: the scenes above);
#: the gradient-boosted reference learns each height from its own training towers.
HEIGHTS = {1: 66, 2: 67, 3: 61, 4: 62, 5: 63, 6: 68}
HEIGHT_TRAIN_SEED = 74
HEIGHT_TRAIN_N = 2_000
PAPER_1STACK = Path("benchmarks/results/models/e2_paper_1stack.json")
#: The goals the issue set for a model learned on 3-cube towers (prevented, false alarms).
GOALS = {4: (0.99, 0.30), 5: (0.985, 0.30)}
SIZE_GOAL = 0.99  # prevented, zero-shot, on 4 and 6 cm cubes


def _args(argv: list[str] | None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=40_000, help="test towers per scene")
    ap.add_argument("--backend", default="native", help="native (default) or mjx")
    ap.add_argument("--batch", type=int, default=None)
    ap.add_argument("--workers", type=int, default=0)
    ap.add_argument("--model", type=Path, default=Path("benchmarks/results/models/e2_3stack.json"))
    ap.add_argument("--out-dir", type=Path, default=Path("data/transfer"))
    ap.add_argument("--results", type=Path, default=Path("benchmarks/results"))
    ap.add_argument("--no-curve", action="store_true", help="skip the adaptation curve")
    ap.add_argument(
        "--curve-heights",
        default=",".join(map(str, CURVE_SEEDS)),
        help="the heights with an adaptation curve (of 4, 5)",
    )
    ap.add_argument("--no-heights", action="store_true", help="skip the sweep over heights 1-6")
    ap.add_argument(
        "--height-train-n",
        type=int,
        default=HEIGHT_TRAIN_N,
        help="training towers per height for the gradient-boosted reference and the view of "
        "other thresholds",
    )
    ap.add_argument(
        "--curve",
        default=",".join(map(str, CURVE)),
        help="new towers per point of the curves (the largest also learns from scratch)",
    )
    args = ap.parse_args(argv)
    if args.n < 1:
        ap.error(f"--n={args.n}: expected a positive number of towers")
    try:
        args.curve_heights = tuple(int(v) for v in args.curve_heights.split(",") if v.strip())
    except ValueError:
        ap.error(f"--curve-heights={args.curve_heights!r}: expected heights, e.g. 4,5")
    if not set(args.curve_heights) <= set(CURVE_SEEDS):
        ap.error(f"--curve-heights: each of {sorted(CURVE_SEEDS)}")
    if args.height_train_n < 50:
        ap.error(f"--height-train-n={args.height_train_n}: expected at least 50 towers")
    try:
        args.curve = tuple(sorted({int(v) for v in args.curve.split(",") if v.strip()}))
    except ValueError:
        ap.error(f"--curve={args.curve!r}: expected whole numbers, e.g. 0,500,2000")
    if not args.curve or args.curve[0] < 0 or args.curve[-1] < 50:
        ap.error("--curve: numbers >= 0, the largest at least 50")
    if args.batch is None:
        from mjxstack.run import Job

        args.batch = Job.batch
    return args


def _save(obj, path: Path) -> None:
    atomic_write_text(path, json.dumps(obj, indent=1) + "\n")


def _load(path: Path):
    return json.loads(path.read_text(encoding="utf-8"))


@dataclass(frozen=True)
class Run:
    """What every step of the driver shares: its options and the console it reports to."""

    args: argparse.Namespace
    console: Any

    @property
    def out(self) -> Path:
        return self.args.out_dir

    @property
    def sim(self) -> dict[str, Any]:
        """How corrected and new towers are simulated (backend, batch, workers)."""
        return {"backend": self.args.backend, "batch": self.args.batch,
                "workers": self.args.workers}  # fmt: skip

    def simulator(self, data_dir: Path, label: str):
        """Corrections simulated at the physics of the data set at ``data_dir``, kept in the
        driver's store."""
        import search

        return search.DataSetSimulator(
            data_dir, self.out / "resim", **self.sim, label=label, console=self.console
        )


@dataclass(frozen=True)
class Towers:
    """A data set of towers: its folder, its record, its towers by sample, the physics it was
    simulated at and its height."""

    dir: Path
    data: dict[str, Any]
    frame: Any
    physics: Any
    cubes: int

    def head(self, k: int) -> Towers:
        """The first ``k`` towers (the same folder and record: a prefix of its towers)."""
        return replace(self, frame=self.frame.head(k).reset_index(drop=True))


def scene_record(run: Run, model, name: str, cubes: int, size: float, seed: int) -> dict:
    """One scene: its test data set (simulated or found) and both modes' evaluations."""
    test = _scene_data(run, cubes, seed, run.args.n, "test", size)
    evaluations = {mode: _evaluation(run, model, f"{name}, {mode}", test, mode) for mode in MODES}
    return {"name": name, "cubes": cubes, "cube_size": size, "seed": seed, "data": test.data,
            "evaluations": evaluations}  # fmt: skip


def _evaluation(run: Run, model, label: str, test: Towers, mode: str = "plan") -> dict:
    """The closed loop of ``model`` on a scene's test towers, whole plan or ``mode`` (cached),
    the scene read from the physics as ``stackfix evaluate`` reads it."""
    import mjxstack
    import search

    inputs = {"test": test.data["identity_sha256"], "model": model.fingerprint, "mode": mode,
              "options": model.options.to_json(), "backend": run.args.backend}  # fmt: skip

    def build():
        towers = mjxstack.read_dataset(test.dir).sort_values("sample", kind="stable")
        simulate = run.simulator(test.dir, label)
        scene = search.Scene.from_json(test.physics.to_dict())
        return search.evaluate(model, towers, simulate, mode=mode, scene=scene).to_json()

    path = run.out / "eval" / f"{identity_hash(inputs)[:16]}.json"
    return cached(path, inputs, build, _save, _load)[0]


def _model_file(path: Path, inputs: dict, build):
    """A model made by ``build()``, kept at ``path`` for reruns."""
    import search

    def save(model, p):
        model.save(p)

    return cached(path, inputs, build, save, search.load_balance)[0]


def _tag(cubes: int) -> str:
    """The prefix of a curve's model files (none for 4 cubes, the first curve's names)."""
    return "" if cubes == 4 else f"c{cubes}-"


def curve(run: Run, model, scene: dict[str, Any]) -> dict[str, Any]:
    """The 3-cube model adapted with more and more towers of the scene's height, against a
    model of that height learned from scratch on the most of them; every model flags and
    corrects with the 3-cube model's thresholds, on the scene's test towers."""
    import mjxstack
    import search
    from mjxstack.run import Job
    from search.balance.adapt import choose_prior_sd

    physics = mjxstack.default_physics()
    cubes, n_new = scene["cubes"], max(run.args.curve)
    seed, tag, goal = CURVE_SEEDS[cubes], _tag(cubes), f"onTop_{cubes}"
    out = run.out / f"train-c{cubes}-seed{seed}-n{n_new}"
    job = Job(out=str(out), experiment="e2", n=n_new, seed=seed, cubes=cubes, **run.sim)
    data = dataset(job, f"new {cubes}-cube towers", run.console)
    new = Towers(out, data, mjxstack.read_dataset(out).sort_values("sample", kind="stable"),
                 physics, cubes)  # fmt: skip
    test_dir = Path(scene["data"]["path"])
    test = Towers(test_dir, scene["data"],
                  mjxstack.read_dataset(test_dir).sort_values("sample", kind="stable"),
                  physics, cubes)  # fmt: skip
    points = []
    for k in run.args.curve:
        inputs = {"model": model.fingerprint, "train": data["identity_sha256"], "rows": k}
        if k == 0:
            adapted, chosen = model.for_height(cubes), None
        else:

            def build(k=k):
                return choose_prior_sd(model, new.head(k).frame)[0]

            path = run.out / "models" / f"adapted-{tag}{k}.json"
            adapted = _model_file(path, inputs, build)
            chosen = adapted.meta["adapted"]["prior_sd"]
        ev = _evaluation(run, adapted, f"adapted with {k:,}", test)
        p = source_p(adapted, test.frame)
        ref = _reference(run, new.head(k), test.frame, k)
        sharp = {"ours": sharpness_of(p, test.frame, goal), "reference": ref}
        point = {"new_towers": k, "prior_sd": chosen, "evaluation": ev, "sharpness": sharp,
                 "log_loss": _log_loss(adapted, test.frame)}  # fmt: skip
        if k > 0:
            point["rechosen"] = _rechosen(run, model, new.head(k), k, test)
        if 0 < k < n_new:
            point["scratch"] = _scratch(run, model, new.head(k), k, test)
        points.append(point)
    inputs = {"train": data["identity_sha256"], "rows": n_new, "options": model.options.to_json()}

    def scratch_build():
        config = search.BalanceConfig("e2", cubes=cubes)
        return search.learn_balance(new.frame, config, options=model.options)[0]

    path = run.out / "models" / f"scratch-{tag}{n_new}.json"
    scratch = _model_file(path, inputs, scratch_build)
    ev = _evaluation(run, scratch, "learned from scratch", test)
    p = source_p(scratch, test.frame)
    sharp, scratch_loss = (
        {"ours": sharpness_of(p, test.frame, goal)},
        _log_loss(scratch, test.frame),
    )
    inputs = {"train": data["identity_sha256"], "rows": n_new, "step": "select_balance"}

    def chosen_build():
        selection = search.BalanceSelection.for_experiment("e2")
        return search.select_balance(new.frame, search.BalanceConfig("e2", cubes=cubes),
                                     selection, _simulator(run, out, "scratch")).model  # fmt: skip

    try:
        own = _model_file(run.out / "models" / f"scratch-{tag}{n_new}-chosen.json", inputs,
                          chosen_build)  # fmt: skip
    except search.InputError as exc:  # too few held-out towers stood or failed to choose on
        rechosen = {"refused": str(exc)}
    else:
        own_ev = _evaluation(run, own, "from scratch, own thresholds", test)
        rechosen = {"options": own.options.to_json(), "evaluation": own_ev}
    return {"cubes": cubes, "seed": seed, "points": points,
            "scratch": {"new_towers": n_new, "evaluation": ev, "sharpness": sharp,
                        "log_loss": scratch_loss,
                        "rechosen": rechosen}}  # fmt: skip


def _scene_data(run: Run, cubes: int, seed: int, n: int, role: str, size: float = 0.05) -> Towers:
    """A data set of ``n`` towers of ``cubes`` cubes of edge ``size`` m at the default physics
    (simulated once, then found)."""
    import mjxstack
    from mjxstack.run import Job

    name = "test" if role == "test" else "train"
    out = run.out / f"{name}-c{cubes}-s{round(size * 1000)}mm-seed{seed}-n{n}"
    physics = mjxstack.default_physics().replace(cube_size=size)
    job = Job(out=str(out), experiment="e2", n=n, seed=seed, cubes=cubes, physics=physics,
              **run.sim)  # fmt: skip
    data = dataset(job, f"{cubes} cube(s) of {size * 100:g} cm: {role} rollouts", run.console)
    frame = mjxstack.read_dataset(out).sort_values("sample", kind="stable")
    return Towers(out, data, frame, physics, cubes)


def _paper_p(paper, test, cubes: int):
    """P(tower stands) under the paper's one-cube model used per cube: the product of every
    cube's P(onTop) with its offsets read as cube 1's (no history)."""
    import numpy as np
    import pandas as pd

    p = np.ones(len(test))
    for k in range(1, cubes + 1):
        cube = pd.DataFrame({f"{v}_1": test[f"{v}_{k}"] for v in ("xOff", "yOff", "dropOff")})
        p *= source_p(paper, cube)
    return p


def height_record(run: Run, model, paper, cubes: int) -> dict[str, Any]:
    """One height of the sweep: ours zero-shot, the paper's one-cube model per cube (the only
    way the paper's models answer another height) and the gradient-boosted reference learned
    on ``--height-train-n`` towers of that height."""
    import search
    from benchmarks import reference

    scene = _scene_data(run, cubes, HEIGHTS[cubes], run.args.n, "test")
    data, test = scene.data, scene.frame
    goal = f"onTop_{cubes}"
    ours = _evaluation(run, model, f"{cubes} cube(s), ours", scene)
    inputs = {"test": data["identity_sha256"], "model": paper.fingerprint, "mode": "per-cube",
              "backend": run.args.backend}  # fmt: skip

    def paper_build():
        simulate = run.simulator(scene.dir, f"{cubes} cube(s), paper")
        return search.evaluate(paper, test, simulate).to_json()

    path = run.out / "eval" / f"{identity_hash(inputs)[:16]}.json"
    paper_ev = cached(path, inputs, paper_build, _save, _load)[0]
    sharp = {
        "ours": sharpness_of(source_p(model.for_height(cubes), test), test, goal),
        "paper": sharpness_of(_paper_p(paper, test, cubes), test, goal),
        "reference": None,
    }
    if reference.available():
        training = _scene_data(run, cubes, HEIGHT_TRAIN_SEED, run.args.height_train_n,
                               "training")  # fmt: skip
        train = training.frame
        inputs = {"train": training.data["identity_sha256"], "test": data["identity_sha256"],
                  "step": "gbm-height"}  # fmt: skip

        def gbm():
            clf = reference.fit(train, cubes, goal)
            return sharpness_of(reference.predict(clf, test, cubes), test, goal)

        path = run.out / "eval" / f"gbm-{identity_hash(inputs)[:16]}.json"
        sharp["reference"] = cached(path, inputs, gbm, _save, _load)[0]
    return {"cubes": cubes, "seed": HEIGHTS[cubes], "data": data, "ours": ours,
            "paper": paper_ev, "sharpness": sharp}  # fmt: skip


#: Flag thresholds of the zero-shot view (prediction only, on training towers).
VIEW_EPSILONS = (0.9, 0.95, 0.97, 0.98, 0.99)


def threshold_view(run: Run, model) -> list[dict[str, Any]]:
    """What other flag thresholds would do zero-shot at 4, 5 and 6 cubes: the share of
    failures flagged and of standing towers flagged, on the reference's training towers
    (``HEIGHT_TRAIN_SEED``; never the test towers), no correction simulated."""
    import search

    rows = []
    for cubes in (4, 5, 6):
        train = _scene_data(run, cubes, HEIGHT_TRAIN_SEED, run.args.height_train_n,
                            "training").frame  # fmt: skip
        scores = search.prediction_scores(model.for_height(cubes), train, VIEW_EPSILONS)[
            "by_epsilon"
        ]
        rows.append({
            "cubes": cubes, "towers": len(train),
            "points": [{"epsilon": q["epsilon"], "caught": 1 - q["missed_failure_rate"],
                        "false_alarms": q["false_alarm_rate"]} for q in scores],
        })  # fmt: skip
    return rows


def _view_lines(rows, n_train: int) -> list[str]:
    if not rows:
        return []
    lines = [
        "",
        "### Zero-shot, other flag thresholds",
        "",
        "The zero-shot rows flag with the 3-cube model's own threshold (epsilon 0.99, chosen for "
        "99.5% of held-out 3-cube failures); a taller tower that stands is nearer an edge more "
        "often, so the same threshold flags more of them. What other thresholds would do, on "
        f"the {n_train:,} training towers of each height (seed {HEIGHT_TRAIN_SEED}, never "
        "the test towers; failures flagged / standing towers flagged, no correction "
        "simulated). Choosing one needs towers of that height: `stackfix adapt --thresholds` "
        "(the curve's last column).",
        "",
        "| cubes | " + " | ".join(f"epsilon {e:g}" for e in VIEW_EPSILONS) + " |",
        "|---|" + "---|" * len(VIEW_EPSILONS),
    ]
    for r in rows:
        cells = [f"{pct(q['caught'], 2)} / {pct(q['false_alarms'])}" for q in r["points"]]
        lines.append(f"| {r['cubes']} | " + " | ".join(cells) + " |")
    return lines


def height_figure(rows: list[dict[str, Any]], path: Path, n_train: int) -> None:
    """Prevented, false alarms at the chosen thresholds and false alarms at 99% of the
    failures caught, against tower height, for ours, the paper's and the reference."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from stackfix.files import atomic_write_bytes

    h = [r["cubes"] for r in rows]
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.6), constrained_layout=True)
    styles = {"ours": ("C0", "o", "ours (3-cube model, zero-shot)"),
              "paper": ("C3", "s", "paper's 1-cube model, per cube")}  # fmt: skip
    for key, (color, marker, label) in styles.items():
        axes[0].plot(h, [100 * r[key]["prevented"] for r in rows], marker=marker, color=color,
                     label=label)  # fmt: skip
        axes[1].plot(h, [100 * r[key]["false_alarm_rate"] for r in rows], marker=marker,
                     color=color, label=label)  # fmt: skip
        axes[2].plot(h, [100 * r["sharpness"][key]["false_alarms_at_99%"] for r in rows],
                     marker=marker, color=color, label=label)  # fmt: skip
    ref = [(r["cubes"], r["sharpness"]["reference"]) for r in rows if r["sharpness"]["reference"]]
    if ref:
        axes[2].plot(
            [c for c, _ in ref],
            [100 * s["false_alarms_at_99%"] for _, s in ref],
            marker="^",
            color="C2",
            label=f"gradient boosting ({n_train:,} towers of each height)",
        )
    titles = ("failures prevented (%)", "false alarms at the chosen thresholds (%)",
              "false alarms at 99% of failures caught (%)")  # fmt: skip
    for ax, title in zip(axes, titles, strict=True):
        ax.set_title(title, fontsize=10)
        ax.set_xlabel("cubes in the tower")
        ax.set_xticks(h)
        ax.grid(alpha=0.3)
    axes[2].legend(fontsize=8)
    axes[0].legend(fontsize=8)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=120)
    plt.close(fig)
    atomic_write_bytes(path, buf.getvalue())


def _scratch(run: Run, model, new: Towers, k: int, test: Towers):
    """A model of ``new.cubes`` learned from scratch on the first ``k`` new towers (no prior),
    with the 3-cube model's thresholds: what the prior is worth at ``k`` towers."""
    import search

    inputs = {"train": new.data["identity_sha256"], "rows": k,
              "options": model.options.to_json()}  # fmt: skip

    def build():
        config = search.BalanceConfig("e2", cubes=new.cubes)
        return search.learn_balance(new.frame, config, options=model.options)[0]

    m = _model_file(run.out / "models" / f"scratch-{_tag(new.cubes)}{k}.json", inputs, build)
    ev = _evaluation(run, m, f"from scratch on {k:,}", test)
    p = source_p(m, test.frame)
    goal = f"onTop_{new.cubes}"
    return {"evaluation": ev, "sharpness": {"ours": sharpness_of(p, test.frame, goal)},
            "log_loss": _log_loss(m, test.frame)}  # fmt: skip


def _log_loss(model, test) -> float:
    """Mean log loss of the model's P(goal) on the test towers, as the held-out choice scores
    it (:func:`search.prediction_scores`)."""
    import search

    return search.prediction_scores(model, test, ())["log_loss"]


def _simulator(run: Run, data_dir: Path, label: str):
    return run.simulator(data_dir, f"held-out ({label})")


def _rechosen(run: Run, model, new: Towers, k: int, test: Towers):
    """The model adapted with the first ``k`` new towers and its thresholds chosen again on
    their held-out fifth (:func:`search.balance.adapt.adapt_and_choose`), scored on the test
    towers."""
    import search
    from search.balance.adapt import adapt_and_choose

    inputs = {"model": model.fingerprint, "train": new.data["identity_sha256"], "rows": k,
              "step": "adapt_and_choose"}  # fmt: skip

    def build():
        selection = search.BalanceSelection.for_experiment("e2")
        simulate = _simulator(run, new.dir, f"{k:,}")
        return adapt_and_choose(model, new.frame, simulate, selection=selection)[0]

    try:
        m = _model_file(run.out / "models" / f"adapted-{_tag(new.cubes)}{k}-chosen.json",
                        inputs, build)  # fmt: skip
    except search.InputError as exc:  # too few held-out towers stood or failed to choose on
        return {"refused": str(exc)}
    ev = _evaluation(run, m, f"adapted with {k:,}, thresholds re-chosen", test)
    return {"options": m.options.to_json(), "evaluation": ev}


def _reference(run: Run, new: Towers, test, k: int):
    """The gradient-boosted reference trained on the first ``k`` new towers: its sharpness on
    the test towers (None with no towers, or without scikit-learn)."""
    from benchmarks import reference

    if k == 0 or not reference.available():
        return None
    inputs = {"train": new.data["identity_sha256"], "rows": k, "test": len(test), "step": "gbm"}
    cubes = new.cubes

    def build():
        run.console.print(f"reference ({reference.NAME}) on {k:,} new towers...")
        clf = reference.fit(new.frame, cubes, f"onTop_{cubes}")
        return sharpness_of(reference.predict(clf, test, cubes), test, f"onTop_{cubes}")

    path = run.out / "eval" / f"gbm-{identity_hash(inputs)[:16]}.json"
    return cached(path, inputs, build, _save, _load)[0]


def _rechosen_cell(rec) -> str:
    if not rec:
        return "-"
    if "refused" in rec:
        return "refused: too few held-out towers"
    o, ev = rec["options"], rec["evaluation"]
    return (
        f"{o['epsilon']:g}, {o['target']:g}; {pct(ev['prevented'], 2)}, "
        f"{pct(ev['false_alarm_rate'])}"
    )


def _sharp(rec) -> str:
    return "n/a" if rec is None else pct(rec.get("false_alarms_at_99%"))


def _goal(scene: dict[str, Any]) -> str:
    ev = scene["evaluations"]["plan"]
    if scene["cubes"] in GOALS:
        want, alarms = GOALS[scene["cubes"]]
        met = ev["prevented"] >= want and ev["false_alarm_rate"] <= alarms
        return f">= {pct(want)} at <= {pct(alarms, 0)}: {'met' if met else '**not met**'}"
    if scene["cube_size"] != 0.05:
        met = ev["prevented"] >= SIZE_GOAL
        return f">= {pct(SIZE_GOAL, 0)}: {'met' if met else '**not met**'}"
    return "the reference"


def _curve_lines(c) -> list[str]:
    """One adaptation curve's section."""
    lines: list[str] = []
    h = c.get("cubes", 4)
    ref = c["scratch"]["evaluation"]
    lines += [
        "",
        f"## With a few {h}-cube towers: the 3-cube model as the prior",
        "",
        f"The 3-cube model adapted with the first N new {h}-cube towers (seed {c['seed']}; "
        "`stackfix adapt`: every cause fitted again with the transferred weights as the "
        "prior's mean, its strength chosen on a held-out fifth of the N by log loss, the "
        f"transferred model itself kept when no strength predicts better), against a {h}-cube "
        f"model learned from scratch on {c['scratch']['new_towers']:,} of them; every "
        f"model flags and corrects with the 3-cube model's thresholds, on the {h}-cube test "
        "towers above (whole plan); the last column chooses them again on the held-out fifth "
        "of the N (`stackfix adapt --thresholds`; from scratch: `stackfix choose --kind "
        "balance`), every correction simulated, the rule of the 3-cube model's choice.",
        "",
        f"| new {h}-cube towers | prior sd chosen | prevented | false alarms | new failures "
        "| prevented minus scratch | false alarms at 99% caught: ours / gradient boosting "
        "| thresholds re-chosen on the new towers: epsilon, target; prevented, false alarms |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for pt in c["points"]:
        ev = pt["evaluation"]
        sd = (
            "-"
            if pt["prior_sd"] is None
            else ("kept" if pt["prior_sd"] == 0 else f"{pt['prior_sd']:g}")
        )
        gap = 100 * (ev["prevented"] - ref["prevented"])
        lines.append(
            f"| {pt['new_towers']:,} | {sd} | {pct(ev['prevented'], 2)} | "
            f"{pct(ev['false_alarm_rate'])} | {ev['new_failures']} | {gap:+.2f} points | "
            f"{_sharp(pt['sharpness']['ours'])} / {_sharp(pt['sharpness']['reference'])} | "
            f"{_rechosen_cell(pt.get('rechosen'))} |"
        )
    lines.append(
        f"| {c['scratch']['new_towers']:,}, from scratch | - | {pct(ref['prevented'], 2)} | "
        f"{pct(ref['false_alarm_rate'])} | {ref['new_failures']} | 0 | "
        f"{_sharp(c['scratch']['sharpness']['ours'])} / - | "
        f"{_rechosen_cell(c['scratch'].get('rechosen'))} |"
    )
    lines += _prior_lines(c)
    lines += [
        "",
        "The gradient-boosted reference (scikit-learn's `HistGradientBoostingClassifier` on "
        "the offsets and overhangs, nothing tuned) needs towers of the new height to exist at "
        "all; it predicts, it does not correct, so it is compared by its false alarms at 99% "
        "of the failures caught.",
    ]
    return lines


def _prior_lines(c) -> list[str]:
    """What the 3-cube model is worth as a prior: with and without it at each number of new
    towers (every model with the 3-cube model's thresholds)."""
    rows = [(pt, pt["scratch"]) for pt in c["points"] if pt.get("scratch")]
    last, h = c["scratch"], c.get("cubes", 4)
    if not rows or "log_loss" not in last:
        return []
    lines = [
        "",
        f"What the prior is worth: the same new {h}-cube towers with the 3-cube model as the "
        f"prior (`stackfix adapt`) and without it (a {h}-cube model learned from scratch on them "
        f"alone, `stackfix learn --kind balance --cubes {h}`): the log loss of P(onTop_{h}) and "
        "the false "
        "alarms at 99% of the failures caught on the test towers (prediction), and the closed "
        "loop with the 3-cube model's thresholds (prevention; a model learned from few towers "
        "is unsure of every tower and flags them all). The paper's authors report, for their "
        "transferred priors, up to 50% better prediction and prevention with few new "
        "experiments.",
        "",
        f"| new {h}-cube towers | log loss: with / without the prior | lower by | false alarms at "
        "99% caught: with / without | closed loop with / without: prevented, false alarms |",
        "|---|---|---|---|---|",
    ]
    for pt, sc in [*rows, (c["points"][-1], last)]:
        a, b = pt["evaluation"], sc["evaluation"]
        lines.append(
            f"| {pt['new_towers']:,} | {pt['log_loss']:.4f} / {sc['log_loss']:.4f} | "
            f"{pct(1 - pt['log_loss'] / sc['log_loss'], 0)} | "
            f"{_sharp(pt['sharpness']['ours'])} / {_sharp(sc['sharpness']['ours'])} | "
            f"{pct(a['prevented'], 2)}, {pct(a['false_alarm_rate'])} / "
            f"{pct(b['prevented'], 2)}, {pct(b['false_alarm_rate'])} |"
        )
    return lines


def _height_lines(rows, n_train: int) -> list[str]:
    if not rows:
        return []
    lines = [
        "",
        "## Any height: 1 to 6 cubes",
        "",
        "Test towers of each height (5 cm cubes, an unused seed each; 3, 4 and 5 are the scenes "
        "above), whole plan. Ours: the committed 3-cube model, zero-shot, its own thresholds. "
        "The paper's: its one-cube model (`e2_paper_1stack.json`) on every cube as if it were "
        "the first, the only way its models answer another height. The gradient-boosted "
        f"reference is learned from {n_train:,} training towers of each height (seed "
        f"{HEIGHT_TRAIN_SEED}); it predicts and does not correct, so it is compared by its false "
        "alarms at 99% of the failures caught (the paper's P: the product of its per-cube P).",
        "",
        "![prevented against height](transfer_height.png)",
        "",
        "| cubes | failures uncorrected | ours: prevented, false alarms | paper's per cube: "
        "prevented, false alarms | false alarms at 99% caught: ours / paper's / gradient "
        "boosting |",
        "|---|---|---|---|---|",
    ]
    for r in rows:
        o, q, sh = r["ours"], r["paper"], r["sharpness"]
        lines.append(
            f"| {r['cubes']} | {o['baseline']['failures']:,} "
            f"({pct(o['baseline']['failure_rate'])}) | {pct(o['prevented'], 2)}, "
            f"{pct(o['false_alarm_rate'])} | {pct(q['prevented'], 2)}, "
            f"{pct(q['false_alarm_rate'])} | {_sharp(sh['ours'])} / {_sharp(sh['paper'])} / "
            f"{_sharp(sh['reference'])} |"
        )
    return lines


def render(record: dict[str, Any]) -> str:
    """The results page: one row per scene and mode."""
    lines = [
        "# One model for other towers: the 3-cube model, zero-shot",
        "",
        f"Model: `{record['model']}` (fingerprint {record['fingerprint'][:12]}), learned on "
        "3-cube towers of 5 cm cubes; not a tower of any scene below was seen by it or by any "
        f"of its choices. {record['n']:,} test towers per scene (an unused seed each), every "
        f"corrected plan simulated ({record['backend']} MuJoCo, the default physics with the "
        "scene's cube).",
        "",
        "| scene | mode | failures uncorrected | after | prevented | false alarms | new failures "
        "| goal |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for s in record["scenes"]:
        for mode in MODES:
            ev = s["evaluations"][mode]
            goal = _goal(s) if mode == "plan" else ""
            lines.append(
                f"| {s['name']} | {mode} | {ev['baseline']['failures']:,} "
                f"({pct(ev['baseline']['failure_rate'])}) | {ev['failures']:,} | "
                f"{pct(ev['prevented'], 2)} | {pct(ev['false_alarm_rate'])} | "
                f"{ev['new_failures']} | {goal} |"
            )
    curves = record.get("curves") or ([record["curve"]] if record.get("curve") else [])
    for c in curves:
        lines += _curve_lines(c)
    n_train = record.get("height_train_n", HEIGHT_TRAIN_N)
    lines += _height_lines(record.get("heights"), n_train)
    lines += _view_lines(record.get("threshold_view"), n_train)
    lines += [
        "",
        f"Command: `{record['command']}`; wall time {record['wall_s']:.0f} s (the steps already "
        f"in `{record.get('out_dir', 'data/transfer')}` reused).",
        f"Package versions: {', '.join(f'{k} {v}' for k, v in record['versions'].items())}.",
        "",
    ]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> dict[str, Any]:
    from rich.console import Console

    import search

    t0 = time.perf_counter()
    args = _args(argv)
    run = Run(args, Console(stderr=True))
    model = search.load_balance(args.model)
    scenes = [scene_record(run, model, *scene) for scene in SCENES]
    curves = [
        curve(run, model, s)
        for s in scenes
        if not args.no_curve and s["cubes"] in args.curve_heights and s["cube_size"] == 0.05
    ]
    heights = None
    if not args.no_heights:
        paper = search.load_model(PAPER_1STACK)
        heights = [height_record(run, model, paper, h) for h in sorted(HEIGHTS)]
        height_figure(heights, args.results / "transfer_height.png", args.height_train_n)
    view = None if args.no_heights else threshold_view(run, model)
    record = {
        "command": "python benchmarks/transfer.py "
        + " ".join(argv if argv is not None else sys.argv[1:]),
        "model": str(args.model),
        "fingerprint": model.fingerprint,
        "n": args.n,
        "backend": args.backend,
        "out_dir": str(args.out_dir),
        "height_train_n": args.height_train_n,
        "scenes": scenes,
        "curves": curves,
        "heights": heights,
        "threshold_view": view,
        "versions": versions(),
        "wall_s": time.perf_counter() - t0,
    }
    args.results.mkdir(parents=True, exist_ok=True)
    atomic_write_text(args.results / "transfer.json", json.dumps(record, indent=1) + "\n")
    page = render(record)
    atomic_write_text(args.results / "transfer.md", page)
    print(page)
    return record


if __name__ == "__main__":
    main()
