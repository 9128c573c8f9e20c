"""The toy kind's plugin (:class:`search.core.plugin.ModelKind`): learning by logistic
regression of each stage's outcome on its cube's offsets, a held-out choice of the flag
threshold in the closed loop, and what ``show`` prints."""

from __future__ import annotations

import numpy as np

from search.core.errors import InputError, ModelError
from search.core.options import SearchOptions
from search.core.plugin import Flags, Learned, Shown, TextTable
from tests.search.toykind.model import ToyModel

__all__ = ["TOY", "fit"]

#: The flag thresholds the held-out choice tries.
EPSILONS = (0.3, 0.5, 0.8)


def _height(frame) -> int:
    n = sum(1 for c in frame.columns if str(c).startswith("xOff_"))
    if n < 1:
        msg = "the training data have no xOff_1 column"
        raise ModelError(msg)
    return n


def fit(frame) -> tuple[int, tuple[float, ...], int]:
    """``(height, weights, rows)``: the weights of the largest likelihood (Newton's method,
    a small ridge), each stage's rows those that reached it."""
    n = _height(frame)
    xs, ys = [], []
    reached = np.ones(len(frame), dtype=bool)
    for k in range(1, n + 1):
        top = frame[f"onTop_{k}"].to_numpy(dtype=float)
        rows = reached & np.isfinite(top)
        feats = [np.abs(frame[f"{a}_{k}"].to_numpy(float)) for a in ("xOff", "yOff")]
        feats.append(frame[f"dropOff_{k}"].to_numpy(float))
        xs.append(np.column_stack([np.ones(rows.sum()), *(f[rows] for f in feats)]))
        ys.append(top[rows])
        reached = rows & (top == 1)
    x, y = np.concatenate(xs), np.concatenate(ys)
    scale = np.maximum(x.std(axis=0), 1e-9)
    scale[0] = 1.0
    z = x / scale
    w = np.zeros(4)
    for _ in range(50):
        p = 1.0 / (1.0 + np.exp(-(z @ w)))
        grad = z.T @ (y - p) - 1e-3 * w
        hess = (z * (p * (1 - p))[:, None]).T @ z + 1e-3 * np.eye(4)
        step = np.linalg.solve(hess, grad)
        w += step
        if np.abs(step).max() < 1e-10:
            break
    return n, tuple(float(v) for v in w / scale), len(frame)


class ToyKind:
    learn_steps = 2

    def load(self, obj, source):
        return ToyModel.from_json(obj, source)

    def check(self, option, value):
        return value

    def learn(self, frame, flags: Flags, progress) -> Learned:
        progress("fitting the logistic stages")
        n, weights, rows = fit(frame)
        model = ToyModel(n, weights, flags.options or SearchOptions(), {"n_rows": rows})
        record = {"kind": "toy", "rows": rows, "weights": list(weights),
                  "fingerprint": model.fingerprint}  # fmt: skip
        return Learned(model, record, (f"learned a toy model of {n} cube(s) from {rows} rows",))

    def choose(self, train, flags: Flags, simulate, progress) -> Learned:
        from search.evaluation.closed_loop import evaluate
        from search.evaluation.tradeoff import holdout

        fit_rows, held = holdout(train)
        n, weights, _ = fit(fit_rows)
        scores = {}
        for eps in EPSILONS:
            opts = SearchOptions(epsilon=eps, target=max(eps, 0.9))
            ev = evaluate(ToyModel(n, weights, opts), held, simulate)
            scores[eps] = (ev.prevented, -ev.false_alarm_rate)
        best = max(EPSILONS, key=lambda e: scores[e])
        n, weights, rows = fit(train)
        options = SearchOptions(epsilon=best, target=max(best, 0.9))
        model = ToyModel(n, weights, options, {"n_rows": rows, "chosen_on": len(held)})
        record = {"epsilon": best, "scores": {str(e): list(s) for e, s in scores.items()}}
        line = (
            f"epsilon {best:g}: {100 * scores[best][0]:.1f}% prevented on {len(held)} "
            "held-out towers"
        )
        return Learned(model, record, (line,))

    def show(self, model, plot, flags: Flags) -> Shown:
        record = {"kind": "toy", "n_cubes": model.n_cubes, "weights": list(model.weights),
                  "options": model.options.to_json(), "fingerprint": model.fingerprint}  # fmt: skip
        if plot is not None:
            import matplotlib

            matplotlib.use("Agg")
            import matplotlib.pyplot as plt

            x = np.linspace(-0.03, 0.03, 61)
            vals = {"xOff_1": x, "yOff_1": 0 * x, "dropOff_1": 0 * x + 0.01}
            fig, ax = plt.subplots()
            ax.plot(x, model.stage_p(vals, 1))
            fig.savefig(plot)
            plt.close(fig)
            record["plot"] = str(plot)
        names = ("intercept", "|xOff|", "|yOff|", "dropOff")
        rows = tuple((n, f"{w:.4g}") for n, w in zip(names, model.weights, strict=True))
        table = TextTable("weights", ("term", "weight"), rows)
        return Shown(record, (table,), (f"goal: {model.goal}",))

    def adapt_steps(self, flags):
        return 1

    def adapt(self, model, frame, flags, simulate, progress):
        msg = "a toy model cannot be adapted"
        raise InputError(msg)


TOY = ToyKind()
