#!/usr/bin/env bash
# Every benchmark, in order: short speed benchmarks first, then the resumable reproduction,
# most informative jobs first.   bash bench/run_all.sh [EPOCHS]
# Results land in bench/results/ (summary in BENCHMARKS.md). Jobs whose results exist are
# skipped, so re-running completes an interrupted sitting. Run it alone on the machine: two
# torch processes on two cores oversubscribe the threads and slow each other down many times.
set -uo pipefail
cd "$(dirname "$0")"
PY=${PY:-../.venv/bin/python}
EPOCHS=${1:-40}
R="$PY reproduce.py"
[ -f results/render.json ] || $PY bench_render.py
[ -f results/features.json ] || $PY bench_features.py
[ -f results/record.json ] || $PY bench_record.py
[ -f results/train_cache_efficientnet_lite0_blocks_cpu.json ] || \
  $PY bench_train.py --epochs 2 --n-augmented 2 --backbone efficientnet_lite0_blocks
[ -f results/bf16_accuracy_efficientnet_lite0_blocks.json ] || $PY bench_bf16.py
$R table1
# The paper's recipe (augment=paper, the default), then Figure 4 on path1
$R table2 --configs default --paths path1,path2 --epochs "$EPOCHS"
$R fig4 --configs default --epochs "$EPOCHS"
# Our recipes (conf/augment/): wide = heading jitter ±0.3 rad; wide_smooth = that, plus an
# expert that rounds its corners (the best). All four paths, then perturbed starts.
for recipe in wide wide_smooth; do
  A=(--epochs "$EPOCHS" "--tag=-${recipe//_/-}" --extra "augment=$recipe")
  $R table2 --configs default "${A[@]}"
  $R robustness --configs default --seeds 3 "${A[@]}"
done
S=(--epochs "$EPOCHS" --tag=-wide-smooth --extra augment=wide_smooth)
$R fig4 --configs default "${S[@]}"
# The paper's backbone (VGG-16, random init: no ImageNet weights offline) on the same data
$R table2 --configs vgg16_random "${S[@]}"
# Video against lossless PNG frames (paper recipe)
$R table2 --configs default --paths path1 --epochs "$EPOCHS" --tag=-png --extra dataset.video=false
$R report
