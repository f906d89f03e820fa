#!/usr/bin/env bash
# Flies every goal of issue 5 with `tunnel fly` and prints one line per flight
# (the figures README's results table quotes), after 10 s of `tunnel noise`.
# Usage: scripts/flight-goals.sh [cnn|geometric|truth] [EXECUTIVE_CONFIG.toml]
set -euo pipefail
cd "$(dirname "$0")/.."
est="${1:-cnn}"
cfg=()
if [[ $# -ge 2 ]]; then cfg=(--config "$2"); fi
cargo build --release --quiet
bin=target/release/tunnel
out=$(mktemp -d)
run() {
  local name="$1"; shift
  # A flight that did not complete exits non-zero but still writes its report.
  "$bin" fly "$@" "${cfg[@]}" --estimator "$est" --report "$out/$name.json" --plot "$out/$name.svg" >/dev/null 2>&1 \
    || echo "$name: tunnel fly exited with status $?"
  [[ -f "$out/$name.json" ]] || { echo "$name: FAILED, no report"; return; }
  python3 - "$name" "$out/$name.json" <<'PY'
import json, sys
r = json.load(open(sys.argv[2]))
lat = r["latency_us"]
print(f'{sys.argv[1]:<22} completed={r["completed"]!s:<5} collisions={r["collisions"]} '
      f'dist={r["distance_m"]:.0f}m avg={r["avg_speed_mps"]:.2f}m/s '
      f'heading_max={r["heading_error_rad"]["max"]:.3f} rms={r["heading_error_rad"]["rms"]:.3f} '
      f'psi_slope={r.get("psi_estimate_slope") or float("nan"):.3f} cnn_slope={r.get("psi_cnn_slope") or float("nan"):.3f} '
      f'lat_max={r["lateral_error_m"]["max"]:.2f}m clear={r["min_clearance_m"]:.2f}m '
      f'laps={r["laps"]} spread={r["lap_spread_m"]} overruns={r["overruns"]} in_a_row={r.get("max_consecutive_overruns")} frames_in_a_row={r.get("max_consecutive_overrun_frames")} reasons={"+".join(r.get("watchdog_reasons", []))} timeouts={r.get("data_timeouts")} stalls={r.get("stalls")} cpu_max={r.get("overrun_cpu_max_us")} '
      f'latency_p50={lat["p50"]:.0f}us p99={lat["p99"]:.0f}us max={lat["max"]:.0f}us '
      f'hover={r["hover_frames"]} degraded={r["degraded_frames"]} junction={r.get("junction_frames")}')
PY
}
# The platform's noise right now, on the executive's CPU and priority of configs/fly-rt.toml:
# overruns and latency outliers below track it.
"$bin" noise --duration 10 --priority 80 --cpu 1 2>/dev/null | sed -n '2,8p' || echo "tunnel noise: not run"
for v in 3 4 5 6; do run "double-s@$v" --scenario double-s --speed "$v"; done
run "eight-10-laps@3" --scenario eight --speed 3
run "rough-triple-s" --scenario rough-triple-s
echo "reports and plots in $out"
