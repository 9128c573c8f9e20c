"""A robot's queries to the balance model through the Python API: predict, and correct.

Times ``BalanceModel.p`` (P(goal) of one action) and ``BalanceModel.correct_one`` (the
prediction and, for a flagged plan, its least-move correction) on random actions of the E2
distribution, each action queried once after a warm-up (the compiled kernels loaded), and the
whole-plan and online forms; then ``BalanceModel.answers`` on many actions at once. With
``--noise`` every query is answered under that execution noise (P over the executed action, a
correction that reaches its target under it; the model's thresholds for it). A plain Python
loop of fixed work is timed beside them, to compare runs on a machine whose speed drifts.

    python benchmarks/balance_speed.py --model benchmarks/results/models/e2_3stack.json
    python benchmarks/balance_speed.py --noise xy=2mm,drop=1mm
"""

from __future__ import annotations

import argparse
import json
import time


def per_call(fn, items) -> float:
    t0 = time.perf_counter()
    for it in items:
        fn(it)
    return (time.perf_counter() - t0) / len(items)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", default="benchmarks/results/models/e2_3stack.json")
    ap.add_argument("--n", type=int, default=2000, help="actions queried one by one")
    ap.add_argument("--batch", type=int, default=40000, help="actions answered at once")
    ap.add_argument("--noise", default=None, help="execution noise, e.g. xy=2mm,drop=1mm")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()

    import search
    from mjxstack.experiments import experiment

    model = search.load_balance(args.model)
    noise = search.parse_noise(args.noise)
    opts = model.options_for(noise)
    exp = experiment("e2" if model.n_cubes == 3 else "e1")
    params = exp.sample(12345, 0, max(args.n, args.batch))
    names = model.treatments
    actions = [
        {t: float(params[i, j // 3, j % 3]) for j, t in enumerate(names)} for i in range(args.n)
    ]

    def p(a):
        return model.p(a, noise=noise)

    def correct(a, **kw):
        return model.correct_one(a, options=opts, **kw)

    for a in actions[:50]:  # load the compiled kernels
        p(a)
        correct(a)
    flagged = [a for a in actions if opts.flags(p(a))]
    fine = [a for a in actions if not opts.flags(p(a))]
    placed = ("xOff_1", "yOff_1", "dropOff_1")
    online = {"fixed": placed, "evidence": {"onTop_1": "1"}} if model.n_cubes > 1 else {}
    ref = per_call(lambda _: sum(j * j for j in range(40)), range(args.n))
    out = {
        "model": args.model,
        "noise": noise.label(),
        "options": opts.to_json(),
        "actions": args.n,
        "flagged": len(flagged),
        "p_us": 1e6 * per_call(p, actions),
        "correct_fine_us": 1e6 * per_call(correct, fine) if fine else None,
        "correct_flagged_us": 1e6 * per_call(correct, flagged) if flagged else None,
        "correct_flagged_online_us": (
            1e6 * per_call(lambda a: correct(a, **online), flagged) if flagged and online else None
        ),
        "reference_loop_us": 1e6 * ref,
    }
    values = {t: params[: args.batch, j // 3, j % 3] for j, t in enumerate(names)}
    t0 = time.perf_counter()
    ans = model.answers(values, options=opts)
    wall = time.perf_counter() - t0
    out["batch"] = {
        "actions": args.batch,
        "flagged": int(ans.needs.sum()),
        "wall_s": wall,
        "us_per_flagged": 1e6 * wall / max(1, int(ans.needs.sum())),
    }
    if args.json:
        print(json.dumps(out))
        return
    for k, v in out.items():
        print(f"{k}: {v:.1f}" if isinstance(v, float) else f"{k}: {v}")


if __name__ == "__main__":
    main()
