#!/usr/bin/env bash
# Reproduce both experiments of the paper at its full scale, and our models beside them.
#
#   scripts/reproduce_paper.sh            # E1 (40k/40k drops), then E2 (800k/40k towers)
#
# Resumable: data sets, re-simulations, models, tables and figures on disk are reused, so an
# interrupted run continues where it stopped. Results go to benchmarks/results/ (JSON and
# Markdown with the paper's figures beside ours, PNGs, the chosen models under models/).
# On this 2-core machine: E1 about 10 minutes, E2 about 3 hours (the 800,000 training towers
# alone take about 1 h 50 min with MJX).
set -euo pipefail
cd "$(dirname "$0")/.."
python benchmarks/e1_single_stack.py "$@"
python benchmarks/e2_three_stack.py --train-n 800000 "$@"
