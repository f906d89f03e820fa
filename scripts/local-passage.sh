#!/usr/bin/env bash
# How far the yaw estimators follow the rough tunnel's *local passage* rather
# than the generator's smooth axis (the label). rough-triple-s's tunnel
# (triple-S, 120° bends, r = 2.5 m, roughness 0.4, seed 4) is generated with
# open ends, `tunnel eval-yaw --csv` gives every pose, and for each pose the
# label is shifted by the angle between the smooth axis and the line through
# the centroids of the mesh's vertex rings over a window of the given length
# centred on the pose. Prints, per window: the RMS of that shift, and the CNN
# and geometric RMSE against the shifted label.
# Usage: scripts/local-passage.sh [WEIGHTS.safetensors]
set -euo pipefail
cd "$(dirname "$0")/.."
weights=()
if [[ $# -ge 1 ]]; then weights=(--weights "$1"); fi
cargo build --release --quiet
bin=target/release/tunnel
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
"$bin" gen --shape triple-s --radius 2.5 --roughness 0.4 --seed 4 --turn-deg 120 --open-ends \
  --out "$out/t.obj" --axis "$out/t.csv" >/dev/null
"$bin" eval-yaw --mesh "$out/t.obj" --axis "$out/t.csv" "${weights[@]}" --csv "$out/eval.csv"
python3 - "$out/t.obj" "$out/t.csv" "$out/eval.csv" <<'PY'
import csv, math, sys
obj, axis_csv, eval_csv = sys.argv[1:4]
SEGMENTS = 48  # vertices per ring (the generator's default); rings are stored in order
verts = [tuple(map(float, l.split()[1:4])) for l in open(obj) if l.startswith("v ")]
rings = len(verts) // SEGMENTS
centroids = [tuple(sum(verts[k * SEGMENTS + j][i] for j in range(SEGMENTS)) / SEGMENTS
                   for i in range(2)) for k in range(rings)]
axis = [tuple(map(float, l.split(",")[:2])) for l in open(axis_csv)]
def length(p):
    return sum(math.dist(a, b) for a, b in zip(p, p[1:]))
L = length(axis)
def heading(points, step, s0, s1):
    i = max(0, min(len(points) - 1, round(s0 / step)))
    j = max(0, min(len(points) - 1, round(s1 / step)))
    (ax, ay), (bx, by) = points[i], points[j]
    return math.atan2(by - ay, bx - ax)
def wrap(a):
    return (a + math.pi) % (2 * math.pi) - math.pi
rows = list(csv.DictReader(open(eval_csv)))
def rms(x):
    return math.sqrt(sum(v * v for v in x) / len(x))
def err(key, label):
    return [math.degrees(float(r[key]) - t) for r, t in zip(rows, label) if r[key]]
truth = [float(r["truth_rad"]) for r in rows]
print(f"label = smooth axis: cnn {rms(err('cnn_rad', truth)):.2f}°  geometric {rms(err('geometric_rad', truth)):.2f}°")
print("local passage over   label shift rms   cnn rmse   geometric rmse")
for w in (1, 2, 3, 4, 6, 8):
    shift = []
    for r in rows:
        s = float(r["s_m"])
        shift.append(wrap(heading(axis, L / (len(axis) - 1), s - w / 2, s + w / 2)
                          - heading(centroids, L / (rings - 1), s - w / 2, s + w / 2)))
    label = [t + d for t, d in zip(truth, shift)]
    print(f"  {w} m {rms([math.degrees(d) for d in shift]):17.2f}° {rms(err('cnn_rad', label)):9.2f}° {rms(err('geometric_rad', label)):11.2f}°")
PY
