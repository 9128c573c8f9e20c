"""The closed loop, scored: predict every test tower, correct the flagged plans, re-simulate them.

``evaluate(source, test, simulate)`` answers the question a user of this project asks: *if the
robot had used this model, how many of these towers would have stood?* It takes a model or a
lookup table, a test data set (the plans and their simulated outcomes without correction) and a
simulator for given plans, and returns an :class:`Evaluation`: failure rates before and after,
failures prevented, false alarms, missed failures, failures the corrections caused, failures by
stage and the confusion matrix of the prediction.

Three ways to use a model, chosen by ``mode``:

* ``"plan"`` (offline, the paper's): the whole plan of a tower is predicted and, if flagged,
  corrected at once before the first cube is dropped;
* ``"online"`` (history-aware): before cube k is dropped, the cubes already placed are fixed at
  their executed values and their outcomes are evidence (``onTop_j = 1`` for j < k); a flagged
  plan's correction moves cubes k..N, cube k is executed and the corrected rest is the plan
  from then on, re-planned when what was observed flags it again (without the hand's error
  the online policy executes exactly the whole plan's correction). Towers that have fallen
  are not corrected further;
* ``"per-cube"``: a one-cube model applied to every cube of a taller tower on its own (cube k's
  offsets looked up as if they were cube 1's: no history). Chosen automatically when a one-cube
  model meets taller towers.

Only towers whose plan changed are re-simulated: the others keep their outcome, because a
simulated outcome is a deterministic function of the plan. ``simulate`` is the one contact with
the physics (``mjxstack.resimulate`` in practice; any function of the plans in tests), so this
module is pure: the same inputs give the same :class:`Evaluation`. A non-finite simulation
(``onTop = <NA>``) counts as a failure.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import replace
from typing import Any

import numpy as np
import pandas as pd

from search.core.errors import InputError
from search.core.noise import Noise, parse_noise
from search.core.scene import Scene
from search.evaluation.scoring import (
    Evaluation,
    StageDecision,
    _changed,
    _on_top,
    score,
    test_plans,
)
from stackfix.variables import CUBE_TREATMENTS, cube_vars, treatment_names

__all__ = ["MODES", "Simulator", "evaluate"]

MODES = ("plan", "online", "per-cube")

#: ``simulate(plans)``: plans is a frame of ``xOff_i, yOff_i, dropOff_i`` (i = 1..N) and
#: ``sample``; the answer holds ``sample`` and ``onTop_1..N`` for exactly those samples.
Simulator = Callable[[pd.DataFrame], pd.DataFrame]


# ----------------------------------------------------------------------------- policies
class _Tables:
    """The lookup tables a policy needs, per (fixed variables, evidence); built once each."""

    def __init__(self, source, build: Callable[..., Any] | None, noise=None, camera=None) -> None:
        self.source, self.build = source, build
        self.options = None if noise is None or noise.is_zero else source.options_for(noise)
        # the cubes placed are seen through this camera (only a source that answers under
        # noise is asked about it)
        self.camera = {} if camera is None or camera.is_zero else {"observation": camera}
        self._cache: dict[tuple, Any] = {}

    @property
    def space(self):
        return self.source.space

    def get(self, fixed: Sequence[str] = (), evidence: Mapping[str, str] | None = None):
        evidence = dict(evidence or {})
        key = (tuple(fixed), tuple(sorted(evidence.items())))
        if key not in self._cache:
            camera = self.camera if fixed else {}  # only placed cubes are seen
            self._cache[key] = self.source.policy(
                self.options, fixed=fixed, evidence=evidence, build=self.build, **camera
            )
        return self._cache[key]


def _source_cubes(space) -> int:
    cubes = {int(n.rsplit("_", 1)[1]) for n in space.names}
    return max(cubes)


# ----------------------------------------------------------------------------- the loop
def evaluate(
    source,
    test: pd.DataFrame,
    simulate: Simulator,
    *,
    mode: str | None = None,
    build_table: Callable[..., Any] | None = None,
    progress: Callable[[str], None] | None = None,
    noise: Noise | str | None = None,
    execution: Noise | str | None = None,
    noise_seed: int = 0,
    scene: Scene | None = None,
    observation: Noise | str | None = None,
    force: bool = False,
) -> Evaluation:
    """Score a model or lookup table on a test data set in the closed loop.

    Parameters
    ----------
    source
        A :class:`search.LookupTable`, a :class:`search.CorrectionModel` or a
        :class:`search.BalanceModel`.
    test
        The uncorrected test towers: ``xOff_i, yOff_i, dropOff_i, onTop_i`` (i = 1..N) and
        ``sample`` (a data set read with ``mjxstack.read_dataset``).
    simulate
        The simulator for corrected plans (see :data:`Simulator`).
    mode
        ``"plan"`` (default for a model of the towers' height), ``"online"`` or ``"per-cube"``
        (default, and the only mode, for a one-cube model on taller towers).
    build_table
        ``build_table(model, fixed=..., evidence=..., options=..., progress=...)`` for the tables
        a model source needs; default :func:`search.build_table` with the model's stored options.
    progress
        Called with a short description before each step.
    noise
        The execution noise the policy answers under (:class:`search.Noise`; a balance
        model's flag threshold and target chosen for it come with it). Default: none.
    execution
        The noise the robot's hand executes every plan with, corrected or not, with the same
        draws for a tower whatever its plan (:func:`search.evaluation.execution.execute`, seeded
        by ``noise_seed``): the baseline is then the uncorrected plans executed with it (all
        simulated), and online decisions see the cubes where they really landed.
    noise_seed
        The seed of the execution's draws.
    scene
        The cubes of the test towers (:class:`search.Scene`; None: the source's own). A
        balance model answers towers of any height and cube (:meth:`search.BalanceModel.at`).
    observation
        Online, the error of the camera the robot sees each placed cube through (its own
        paired draws, seeded by ``noise_seed``): the policy re-plans from where it believes
        the cubes are (:func:`search.evaluation.execution.observe`) with what the camera
        leaves unknown in P. Needs ``mode="online"`` and the hand's error (``execution``).
    force
        Score towers the source was measured to answer wrongly (outside its domain,
        :meth:`search.core.protocol.Source.outside`) instead of refusing them, as the queries do.

    Returns
    -------
    Evaluation
        Its ``towers`` frame holds, per test tower, the flag, whether the plan changed, the
        corrected plan (and, under execution noise, the executed one) and the outcomes before
        and after.

    Examples
    --------
    >>> import pandas as pd
    >>> from search.paper.synthetic import E1_SIZES, random_model
    >>> model = random_model(1, E1_SIZES, seed=11)
    >>> test = pd.DataFrame({"xOff_1": [0.0, 0.027], "yOff_1": [0.0, 0.0], "dropOff_1": 0.01})
    >>> test["onTop_1"], test["sample"] = [1, 0], [0, 1]
    >>> from search.evaluation.synthetic import stacks_and_physics
    >>> _, physics = stacks_and_physics(10)
    >>> ev = evaluate(model, test, physics)
    >>> ev.baseline_failures, ev.failures, ev.changed
    (1, 1, 1)
    """
    step = progress or (lambda _text: None)
    plans, base, n_cubes = test_plans(test)
    policy_noise, hand = parse_noise(noise), parse_noise(execution)
    camera = parse_noise(observation)
    if not camera.is_zero and (mode != "online" or hand.is_zero):
        msg = (
            "an observation error is of cubes placed by a hand with an error, seen online: "
            "give mode='online' (--online) and the hand's error (--execution-noise)"
        )
        raise InputError(msg)
    notes = source.outside(treatment_names(n_cubes), scene, policy_noise)
    refused = [text for text, no in notes if no]
    if refused and not force:
        raise InputError(refused[0])
    # the source for the towers' height and cubes (a one-cube source stays one: per cube)
    height = n_cubes if _source_cubes(source.space) > 1 else 1
    source = source.at(treatment_names(height), scene)
    tables = _Tables(source, build_table, policy_noise, camera)
    mode = _mode(source, n_cubes, mode)
    plan = {t: plans[t].to_numpy(dtype=np.float64) for t in plans.columns if t != "sample"}
    samples = plans["sample"].to_numpy()
    resim = _Resimulator(simulate, samples, n_cubes)
    run = _Hand(hand, noise_seed, samples, camera)
    if not hand.is_zero:
        step(f"executing every uncorrected plan with the hand's error ({hand.label()})")
        base = resim(run(plan), np.ones(len(samples), dtype=bool), base)
    if mode == "online":
        new_plan, after, flagged, first, unreached, stages = _online(
            tables, plan, base, n_cubes, resim, step, run
        )
    else:
        if mode == "plan":
            step("predicting and correcting every plan")
            ans = tables.get().answers(plan)
            new_plan, flagged = ans.corrected, ans.needs
            unreached, first, stages = int((ans.needs & ~ans.reached).sum()), ~ans.needs, ()
        else:
            new_plan, flagged, first, unreached, stages = _per_cube(tables.get(), plan, n_cubes)
        step("re-simulating the corrected plans")
        after = resim(run(new_plan), _changed(plan, new_plan), base)
    conditions = {}
    if not (policy_noise.is_zero and hand.is_zero):
        conditions = {
            "noise": policy_noise.to_json(),
            "execution_noise": hand.to_json(),
            "noise_seed": int(noise_seed),
        }
        if not camera.is_zero:
            conditions["observation_noise"] = camera.to_json()
    ev = score(
        mode, test, samples, base, plan, new_plan, after, flagged, first, unreached, stages,
        conditions,
    )  # fmt: skip
    if notes:
        ev = replace(ev, notes=tuple(text for text, _ in notes))
    if not hand.is_zero and ev.towers is not None:
        for t, v in run(new_plan).items():
            ev.towers[f"executed_{t}"] = v
    return ev


def _mode(source, n_cubes: int, mode: str | None) -> str:
    """The mode a source is used in on towers of ``n_cubes`` (see :func:`evaluate`)."""
    src_cubes = _source_cubes(source.space)
    names = list(source.space.names)
    if src_cubes == 1 and n_cubes > 1:
        if mode not in (None, "per-cube"):
            msg = f"a one-cube model on towers of {n_cubes} cubes is used per cube, not {mode!r}"
            raise InputError(msg)
        return "per-cube"
    if src_cubes != n_cubes:
        msg = (
            f"the model covers {src_cubes} cube(s) but the test towers have {n_cubes}; "
            "use a model of the same height, or a one-cube model per cube"
        )
        raise InputError(msg)
    mode = mode or "plan"
    if mode not in ("plan", "online"):
        msg = f"unknown mode {mode!r}; known: {list(MODES)}"
        raise InputError(msg)
    if sorted(names) != sorted(treatment_names(n_cubes)):
        msg = f"the model's treatments {names} are not the towers' offsets"
        raise InputError(msg)
    return mode


class _Hand:
    """Plans as the robot executes them: with the hand's error of each tower (the same draws
    whatever the plan), or exactly."""

    def __init__(self, noise: Noise, seed: int, samples: np.ndarray, camera=None) -> None:
        self.noise, self.seed, self.samples = noise, seed, samples
        self.camera = camera or Noise()
        if not noise.is_zero:
            from search.evaluation.execution import errors

            errors(["xOff_1"], samples[:1], noise, seed)  # the seed and samples checked once

    def __call__(self, plan: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
        if self.noise.is_zero:
            return dict(plan)
        from search.evaluation.execution import execute

        return execute(plan, self.samples, self.noise, self.seed)

    def seen(self, landed: Mapping[str, np.ndarray], commanded: Mapping[str, np.ndarray]):
        """Where the robot believes the placed cubes are (exactly where they landed without a
        camera's error)."""
        if self.camera.is_zero:
            return dict(landed)
        from search.evaluation.execution import observe

        return observe(landed, commanded, self.samples, self.noise, self.camera, self.seed)


class _Resimulator:
    """Simulates the towers whose plan changed; the others keep their known outcomes."""

    def __init__(self, simulate: Simulator, samples: np.ndarray, n_cubes: int) -> None:
        self.simulate, self.samples, self.n_cubes = simulate, samples, n_cubes

    def __call__(
        self, new: Mapping[str, np.ndarray], rows: np.ndarray, known: np.ndarray
    ) -> np.ndarray:
        """Outcomes ``known`` with the towers at ``rows`` (bool mask) simulated under ``new``."""
        out = known.copy()
        rows = np.flatnonzero(rows)
        if len(rows) == 0:
            return out
        frame = pd.DataFrame({t: new[t][rows] for t in new})
        frame["sample"] = self.samples[rows]
        sim = self.simulate(frame)
        if not isinstance(sim, pd.DataFrame):
            msg = (
                "the simulator must answer a pandas DataFrame (sample, onTop_1..), got "
                f"{type(sim).__name__}"
            )
            raise InputError(msg)
        missing = [f"onTop_{i}" for i in range(1, self.n_cubes + 1) if f"onTop_{i}" not in sim]
        if missing or "sample" not in sim:
            msg = f"the simulator's answer lacks column(s) {missing or ['sample']}"
            raise InputError(msg)
        pos = pd.Series(np.arange(len(sim)), index=sim["sample"].to_numpy())
        if pos.index.has_duplicates or not np.isin(frame["sample"], pos.index).all():
            msg = "the simulator's answer does not hold each re-simulated sample exactly once"
            raise InputError(msg)
        order = pos.loc[frame["sample"].to_numpy()].to_numpy()
        out[rows] = _on_top(sim.iloc[order].reset_index(drop=True), self.n_cubes, "the simulator")
        return out


def _per_cube(table, plan: dict[str, np.ndarray], n_cubes: int):
    """A one-cube table on every cube of the plan, each cube as if it were cube 1."""
    new = {t: v.copy() for t, v in plan.items()}
    flagged = np.zeros(len(plan["xOff_1"]), dtype=bool)
    stages = []
    unreached = 0
    for k in range(1, n_cubes + 1):
        ans = table.answers({f"{kind}_1": plan[f"{kind}_{k}"] for kind in CUBE_TREATMENTS})
        for kind in CUBE_TREATMENTS:
            new[f"{kind}_{k}"] = ans.corrected[f"{kind}_1"]
        flagged |= ans.needs
        u = int((ans.needs & ~ans.reached).sum())
        unreached += u
        stages.append(
            StageDecision(k, len(flagged), int(ans.needs.sum()), int(ans.any_changed.sum()), u)
        )
    return new, flagged, ~flagged, unreached, tuple(stages)


def _online(tables: _Tables, plan, base, n_cubes: int, resim: _Resimulator, step, run=None):
    """Cube by cube: correct the rest of the plan given the cubes placed (where they really
    landed, under the hand's error) and their outcomes, execute cube k, re-simulate the towers
    it changed. A correction moves the cubes not yet placed; the corrected plan is the plan
    from then on (the cubes above keep their correction: re-planned only when what was
    observed flags it again), so without an error of the hand the online policy executes
    exactly the whole plan's correction.

    Under the hand's error a placed cube can have landed past the end of a range the model
    answers for (a drop of 100.5 mm against 100): the query reads it at the nearest end."""
    executed = run is not None and not run.noise.is_zero
    run_seen = run.seen if run is not None else (lambda landed, _commanded: dict(landed))
    run = run or dict
    cur = {t: v.copy() for t, v in plan.items()}
    done = run(cur)  # every cube as executed so far (those not yet placed: as planned)
    on_top = base.copy()
    flagged = np.zeros(len(base), dtype=bool)
    first = None
    unreached = 0
    stages = []
    for k in range(1, n_cubes + 1):
        placed = [t for j in range(1, k) for t in cube_vars(j)]
        evidence = {f"onTop_{j}": "1" for j in range(1, k)}
        step(f"cube {k}: predicting and correcting with the executed history")
        table = tables.get(placed, evidence)
        standing = on_top[:, k - 2] if k > 1 else np.ones(len(base), dtype=bool)
        believed = run_seen({t: done[t] for t in placed}, {t: cur[t] for t in placed})
        seen = {t: (believed[t] if t in placed else cur[t]) for t in cur}
        ans = table.answers(seen, clip=executed)
        if first is None:
            first = ~ans.needs
        needs = standing & ans.needs
        flagged |= needs
        # the corrected rest of the plan is the plan from now on: cube k is executed, the
        # cubes above it keep their correction until an observation flags the plan again
        for t in (t for j in range(k, n_cubes + 1) for t in cube_vars(j)):
            cur[t] = np.where(needs, ans.corrected[t], cur[t])
        for t in cube_vars(k):  # a tower that fell before cube k: cube k is never placed
            cur[t] = np.where(standing, cur[t], plan[t])
        prev = {t: done[t] for t in cube_vars(k)}
        done = {t: v for t, v in run(cur).items() if t in cube_vars(k)} | {
            t: v for t, v in done.items() if t not in cube_vars(k)
        }
        moved = _changed(prev, {t: done[t] for t in cube_vars(k)})
        u = int((needs & ~ans.reached).sum())
        unreached += u
        stages.append(StageDecision(k, int(standing.sum()), int(needs.sum()), int(moved.sum()), u))
        if moved.any():
            step(f"cube {k}: re-simulating {int(moved.sum())} towers")
            on_top = resim(done, moved, on_top)
    return cur, on_top, flagged, first, unreached, tuple(stages)
