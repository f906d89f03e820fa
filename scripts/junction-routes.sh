#!/usr/bin/env bash
# Flies every junction route of docs/RESULTS.md ("Junctions, chambers and dead ends") at
# 3 m/s with `[junction] branch` set to the route, and prints one line per flight.
# Usage: scripts/junction-routes.sh [cnn|geometric|multi_scan] [PRESET:ROUTE ...]
# WEIGHTS=F.safetensors flies other CNN weights than the shipped ones.
set -euo pipefail
cd "$(dirname "$0")/.."
est="${1:-cnn}"
shift || true
routes=("$@")
if [[ ${#routes[@]} -eq 0 ]]; then
  routes=(t:left t:right y:left y:right x:straight x:left x:right gallery-45:straight
    gallery-45:left gallery-90:straight gallery-90:left chamber:straight chamber-ahead:straight)
fi
cargo build --release --quiet
bin=target/release/tunnel
out=$(mktemp -d)
for pr in "${routes[@]}"; do
  p="${pr%%:*}" r="${pr##*:}" d="$out/$p-$r"
  mkdir -p "$d"
  fly=$("$bin" gen --network "$p" --route "$r" --out "$d/n.obj" --axis "$d/n.csv" | sed -n 's/^fly: //p')
  printf '[junction]\nbranch = "%s"\n' "$r" > "$d/exec.toml"
  if [[ -n "${WEIGHTS:-}" ]]; then printf '[estimator]\nweights = "%s"\n' "$WEIGHTS" >> "$d/exec.toml"; fi
  # shellcheck disable=SC2086 # the fly line is a list of arguments
  "$bin" fly --mesh "$d/n.obj" --axis "$d/n.csv" $fly --speed 3 --estimator "$est" \
    --max-time 60 --config "$d/exec.toml" --report "$d/r.json" >/dev/null 2>&1 || true
  [[ -f "$d/r.json" ]] || { echo "$pr: FAILED, no report"; continue; }
  python3 - "$pr" "$d/r.json" <<'PY'
import json, sys
r = json.load(open(sys.argv[2]))
print(f'{sys.argv[1]:<24} completed={r["completed"]!s:<5} collisions={r["collisions"]} '
      f'dist={r["distance_m"]:.0f}m heading_max={r["heading_error_rad"]["max"]:.2f} '
      f'junction={r.get("junction_frames")} hover={r["hover_frames"]} degraded={r["degraded_frames"]} '
      f'reasons={"+".join(r.get("watchdog_reasons", []))}')
PY
done
echo "reports in $out"
