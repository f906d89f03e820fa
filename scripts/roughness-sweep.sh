#!/usr/bin/env bash
# Yaw estimation against roughness on one tunnel: rough-triple-s's tunnel
# (triple-S, 120° bends, r = 2.5 m, seed 4) generated at roughness 0 … 0.4,
# each evaluated with `tunnel eval-yaw` (CNN, geometric, and their difference).
# Usage: scripts/roughness-sweep.sh [WEIGHTS.safetensors]
set -euo pipefail
cd "$(dirname "$0")/.."
weights=()
if [[ $# -ge 1 ]]; then weights=(--weights "$1"); fi
cargo build --release --quiet
bin=target/release/tunnel
out=$(mktemp -d)
for r in 0.0 0.1 0.2 0.3 0.4; do
  "$bin" gen --shape triple-s --radius 2.5 --roughness "$r" --seed 4 --turn-deg 120 \
    --out "$out/t$r.obj" --axis "$out/t$r.csv" >/dev/null
  echo "roughness $r"
  "$bin" eval-yaw --mesh "$out/t$r.obj" --axis "$out/t$r.csv" "${weights[@]}" | sed 's/^/  /'
done
rm -rf "$out"
