#!/usr/bin/env bash
# Every benchmark, in order: short speed benchmarks first, then the resumable reproduction.
#   bash bench/run_all.sh [EPOCHS]     (results in bench/results/, summary in BENCHMARKS.md)
set -uo pipefail
cd "$(dirname "$0")"
PY=${PY:-../.venv/bin/python}
EPOCHS=${1:-40}
$PY bench_render.py
$PY bench_features.py
$PY bench_record.py
$PY bench_train.py --epochs 2 --n-augmented 2
$PY reproduce.py table1
$PY reproduce.py table2 --configs default --epochs "$EPOCHS"
$PY reproduce.py fig4 --configs default --epochs "$EPOCHS"
$PY reproduce.py table2 --configs vgg16_random --paths path1 --epochs "$EPOCHS"
$PY reproduce.py table2 --configs default --paths path1 --epochs "$EPOCHS" --tag -png --extra dataset.video=false
$PY reproduce.py robustness --configs default --seeds 3 --epochs "$EPOCHS"
$PY reproduce.py report
