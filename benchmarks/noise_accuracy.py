"""How exact the balance model's P under execution noise is: its integration against Monte Carlo.

``BalanceModel.p(plan, noise=...)`` integrates the model over the executed action by
assumed-density filtering (:mod:`search.balance.noise_kernels`). Here the same expectation is
estimated by Monte Carlo (``--draws`` executed actions per plan, the hand's draws with the drop
floor, each answered exactly by the model) for plans of the experiment's distribution whose P
under the noise lies in (0.001, 0.99999), at each sigma; reported: the absolute error of P
(largest, mean, 95th percentile) and the ratio of the failure probabilities (1 - P) at the
5th, 50th and 95th percentiles. The Monte Carlo's own standard error is printed beside.

    python benchmarks/noise_accuracy.py --model benchmarks/results/models/e2_3stack.json
"""

from __future__ import annotations

import argparse
import json

import numpy as np


def monte_carlo(model, plan: dict[str, float], noise, draws: int, rng) -> tuple[float, float]:
    """P(goal) over ``draws`` executed actions, and its standard error."""
    from search.core.noise import DROP_FLOOR

    vals = {}
    for t in model.treatments:
        v = plan[t] + noise.sd_of(t) * rng.standard_normal(draws)
        vals[t] = np.maximum(v, DROP_FLOOR) if t.startswith("dropOff") else v
    p = model.p_values(vals)
    return float(p.mean()), float(p.std() / np.sqrt(draws))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", default="benchmarks/results/models/e2_3stack.json")
    ap.add_argument("--plans", type=int, default=300, help="plans per sigma")
    ap.add_argument("--draws", type=int, default=200_000, help="Monte Carlo draws per plan")
    ap.add_argument("--sigmas", default="0.5,1,2,3", help="xy standard deviations (mm)")
    ap.add_argument("--drop", type=float, default=1.0, help="drop standard deviation (mm)")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()

    import search
    from mjxstack.experiments import experiment

    model = search.load_balance(args.model)
    exp = experiment("e2" if model.n_cubes == 3 else "e1")
    rng = np.random.default_rng(2026)
    params = exp.sample(777, 0, 50 * args.plans)
    names = model.treatments
    out = {"model": args.model, "draws": args.draws, "levels": []}
    for sigma in (float(s) for s in args.sigmas.split(",")):
        noise = search.Noise(xy=sigma / 1000, drop=args.drop / 1000)
        got, want, se = [], [], []
        for i in range(params.shape[0]):
            plan = {t: float(params[i, j // 3, j % 3]) for j, t in enumerate(names)}
            p = model.p(plan, noise=noise)
            if not 0.001 < p < 0.99999:
                continue
            m, s = monte_carlo(model, plan, noise, args.draws, rng)
            got.append(p)
            want.append(m)
            se.append(s)
            if len(got) == args.plans:
                break
        g, w = np.array(got), np.array(want)
        err = g - w
        ratio = (1 - g) / (1 - w)
        out["levels"].append(
            {
                "noise": noise.label(),
                "plans": len(g),
                "abs_error_max": float(np.abs(err).max()),
                "abs_error_mean": float(np.abs(err).mean()),
                "abs_error_p95": float(np.percentile(np.abs(err), 95)),
                "bias_mean": float(err.mean()),
                "failure_ratio_p5_p50_p95": [float(np.percentile(ratio, q)) for q in (5, 50, 95)],
                "monte_carlo_se_max": float(max(se)),
            }
        )
    if args.json:
        print(json.dumps(out))
        return
    for lv in out["levels"]:
        print(json.dumps(lv))


if __name__ == "__main__":
    main()
