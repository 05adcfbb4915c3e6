#!/usr/bin/env bash
# Copy an optimisation run's record into the repository (not its checkpoint or time series).
# usage: optimizations/collect.sh RUN_DIR NAME "COMMAND"
set -euo pipefail
src=$1; name=$2; cmd=$3
dst="$(dirname "$0")/$name"
mkdir -p "$dst"
cp "$src/history.csv" "$src/config.json" "$src/best.params" "$dst/"
cp "$src/best/summary.json" "$dst/best_summary.json"
printf '%s\n' "$cmd" > "$dst/command.txt"
