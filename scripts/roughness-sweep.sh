#!/usr/bin/env bash
# Yaw estimation against roughness on one tunnel: rough-triple-s's tunnel
# (triple-S, 120° bends, r = 2.5 m, seed 4) generated at roughness 0 … 0.4
# (`tunnel eval-yaw --roughness`), each evaluated with `tunnel eval-yaw` against
# the smooth axis and against the passage as built (CNN, geometric, multi-scan and
# the CNN's difference from the geometric estimate).
# Usage: scripts/roughness-sweep.sh [WEIGHTS.safetensors]
set -euo pipefail
cd "$(dirname "$0")/.."
weights=()
if [[ $# -ge 1 ]]; then weights=(--weights "$1"); fi
cargo build --release --quiet
bin=target/release/tunnel
for r in 0.0 0.1 0.2 0.3 0.4; do
  for label in axis passage; do
    echo "roughness $r, label $label"
    "$bin" eval-yaw --scenario rough-triple-s --roughness "$r" --label "$label" "${weights[@]}" |
      sed 's/^/  /'
  done
done
