#!/usr/bin/env bash
# The closed loop with the command-line tools only: simulate, learn, build the table,
# simulate test towers, correct and re-simulate them, score.
#
#   scripts/closed_loop.sh [EXPERIMENT] [TRAIN_N] [TEST_N] [OUT] [BACKEND]
#   scripts/closed_loop.sh e2 100000 4000 data/loop-e2        # MJX (the default backend)
#   scripts/closed_loop.sh e1 4000 1000 data/loop-e1 native   # native MuJoCo, quick
#
# EXPERIMENT is e1 (single stack) or e2 (three-cube tower). The model uses our learning
# options (equal-width intervals, stage-aware tests for towers, latent balance causes); replace the
# learn line by `stackfix learn ... --experiment e2` alone for the paper's model. Every step
# resumes or is redone quickly on a rerun.
set -euo pipefail
experiment=${1:-e1}
train_n=${2:-20000}
test_n=${3:-4000}
out=${4:-data/loop-$experiment}
backend=${5:-mjx}
mkdir -p "$out"
python -m mjxstack.rollout --experiment "$experiment" --n "$train_n" --seed 11 --out "$out/train" \
    --backend "$backend"
python -m mjxstack.rollout --experiment "$experiment" --n "$test_n" --seed 12 --out "$out/test" \
    --backend "$backend"
stage_aware=()  # stage-aware tests need towers of two cubes or more
if [ "$experiment" != e1 ]; then stage_aware=(--stage-aware); fi
stackfix learn "$out/train" --experiment "$experiment" --out "$out/model.json" \
    --intervals "xOff=10,yOff=10" --discretize interval "${stage_aware[@]}" --balance \
    --structure-intervals paper --max-sx 2 --target 0.95
stackfix table build "$out/model.json" --out "$out/table"
stackfix evaluate "$out/table" "$out/test" --work "$out/resim" --out "$out/evaluation.json" \
    --towers "$out/towers.csv"
