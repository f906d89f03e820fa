#!/usr/bin/env python3
"""How close any causal linear filter over scans can bring the two per-scan
ψd measurements (the CNN's and the geometric estimator's) to the label: the
bound on what tuning the multi-scan estimate can reach.

Each file is a `tunnel eval-yaw --csv` file (columns `truth_rad`, `cnn_rad`,
`geometric_rad`, `geometric_residual_m`, `multi_scan_rad`, `gyro_yaw_rad`).
As the executive's filter does, the script tracks the axis heading in the
gyro's frame, h = ψgyro − ψd, with each scan's measurements z = ψgyro − ψd(est)
and the label's h = ψgyro − truth, and reports the RMSE in degrees of

- `cnn`, `geometric`, `multi-scan`: the CSV's own estimates;
- `mix`: the best fixed mix w·CNN + (1 − w)·geometric (the CNN alone where the
  fit gave none) over w = 0, 0.1, …, 1;
- `alpha-beta`: the best α-β filter (h and its rate ḣ with constant gains,
  the steady state of any two-state Kalman filter) run on each fixed mix, over
  a grid of w, α and β;
- `kalman`: the executive's filter (`tasks/src/multi_scan.rs`, gate and all)
  over a grid of its four uncertainties (`cnn_sigma_rad`,
  `geometric_sigma_rad`, `geometric_sigma_per_residual`, `turn_rate_noise`);
- `shipped`: that filter at the shipped settings, which reproduces
  `multi-scan` (the check that the script's filter is the executive's).

Every pose counts, as in `tunnel eval-yaw`'s report; `--skip N` leaves out the
first N while the filters settle. With several files the grids are searched on the first and the
best settings applied to the others as well (they should be the same tunnel
at other noise seeds: `tunnel eval-yaw --seed`). numpy comes with the test
environment:

    target/venv/bin/python scripts/filter-bound.py [--skip N] FIT.csv [TEST.csv ...]

docs/notebook/2026-12-13-cnn-on-rough-tunnels.md uses it on `rough-triple-s`
at roughness 0.2 and 0.4 against the passage label.
"""

import csv
import itertools
import math
import sys

import numpy as np

# The speed at which the eval takes its poses as the scans of a flight
# (`EVAL_SPEED_MPS`): two scans are their distance along the axis / this apart.
EVAL_SPEED_MPS = 3.0
# The executive's defaults the Kalman grid does not vary (`MultiScanConfig`).
HEADING_NOISE = 0.005
GATE_SIGMAS = 4.0
START_TURN_RATE_SIGMA_RADPS = 0.3

MIX_WEIGHTS = [w / 10 for w in range(11)]
ALPHAS = [1.0, 0.7, 0.5, 0.35, 0.25, 0.18, 0.12, 0.08]
BETAS = [0.0, 0.001, 0.003, 0.01, 0.03, 0.1]
SHIPPED = (0.035, 0.025, 0.35, 0.3)
KALMAN_GRID = {
    "cnn_sigma_rad": [0.025, 0.035, 0.05],
    "geometric_sigma_rad": [0.015, 0.025, 0.04],
    "geometric_sigma_per_residual": [0.0, 0.2, 0.35, 0.7],
    "turn_rate_noise": [0.3, 1.0, 3.0],
}


def load(path):
    """The CSV's columns as float arrays (NaN where a cell is empty)."""
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    need = ["s_m", "truth_rad", "cnn_rad", "geometric_rad", "geometric_residual_m", "gyro_yaw_rad"]
    missing = [k for k in need if not rows or k not in rows[0]]
    if missing:
        sys.exit(f"{path}: no column {', '.join(missing)} (a `tunnel eval-yaw --csv` file?)")
    return {k: np.array([float(r[k]) if r[k] else np.nan for r in rows]) for k in rows[0]}


def wrap(a):
    return (a + np.pi) % (2 * np.pi) - np.pi


class Scans:
    """One file's measurements of h and the label's h."""

    def __init__(self, data, skip):
        gyro = data["gyro_yaw_rad"]
        self.truth = gyro - data["truth_rad"]
        self.cnn = gyro - data["cnn_rad"]
        self.geometric = gyro - data["geometric_rad"]
        self.residual_m = np.nan_to_num(data["geometric_residual_m"], nan=1.0)
        self.multi = gyro - data["multi_scan_rad"]
        self.dt_s = float(np.mean(np.diff(data["s_m"]))) / EVAL_SPEED_MPS
        self.skip = skip

    def rmse_deg(self, h):
        e = wrap(h - self.truth)[self.skip :]
        return math.degrees(math.sqrt(np.nanmean(e**2)))

    def mix(self, w):
        return np.where(np.isnan(self.geometric), self.cnn, w * self.cnn + (1 - w) * self.geometric)


def alpha_beta(z, dt_s, alpha, beta):
    """h and ḣ with constant gains, scans `dt_s` apart; h coasts on ḣ through
    a missing z."""
    h, rate, out = z[0], 0.0, np.empty(len(z))
    for k, zk in enumerate(z):
        h += rate * dt_s
        if not np.isnan(zk):
            v = wrap(zk - h)
            h += alpha * v
            rate += beta * v / dt_s
        out[k] = h
    return out


def kalman(scans, cnn_sigma_rad, geometric_sigma_rad, geometric_sigma_per_residual, turn_rate_noise):
    """The executive's filter: predict (h, ḣ), update with each measurement
    that passes the gate."""
    sg = np.hypot(geometric_sigma_rad, geometric_sigma_per_residual * scans.residual_m)
    dt = scans.dt_s
    f = np.array([[1.0, dt], [0.0, 1.0]])
    q = turn_rate_noise**2
    noise = np.array(
        [
            [HEADING_NOISE**2 * dt + q * dt**3 / 3, q * dt**2 / 2],
            [q * dt**2 / 2, q * dt],
        ]
    )
    x, p, out = None, None, np.empty(len(scans.truth))
    for k in range(len(out)):
        if x is not None:
            x, p = f @ x, f @ p @ f.T + noise
        for z, s in ((scans.cnn[k], cnn_sigma_rad), (scans.geometric[k], sg[k])):
            if np.isnan(z):
                continue
            if x is None:
                x, p = np.array([z, 0.0]), np.diag([s**2, START_TURN_RATE_SIGMA_RADPS**2])
                continue
            innovation_var = p[0, 0] + s**2
            v = wrap(z - x[0])
            if v * v > GATE_SIGMAS**2 * innovation_var:
                continue
            gain = p[:, 0] / innovation_var
            x, p = x + gain * v, p - np.outer(gain, p[0, :])
        out[k] = x[0] if x is not None else np.nan
    return out


def best(score, grid):
    """The grid point of least score, and the score."""
    return min(((score(*g), g) for g in grid), key=lambda t: t[0])


def main(argv):
    skip = 0
    if len(argv) >= 2 and argv[0] == "--skip":
        skip, argv = int(argv[1]), argv[2:]
    if not argv:
        sys.exit(__doc__)
    files = [Scans(load(p), skip) for p in argv]
    fit = files[0]
    mix = best(lambda w: fit.rmse_deg(fit.mix(w)), [(w,) for w in MIX_WEIGHTS])
    ab = best(
        lambda w, a, b: fit.rmse_deg(alpha_beta(fit.mix(w), fit.dt_s, a, b)),
        itertools.product(MIX_WEIGHTS, ALPHAS, BETAS),
    )
    kf = best(lambda *g: fit.rmse_deg(kalman(fit, *g)), itertools.product(*KALMAN_GRID.values()))
    print("settings searched on", argv[0])
    print(f"  mix        w = {mix[1][0]:.1f}")
    print(f"  alpha-beta w = {ab[1][0]:.1f}, α = {ab[1][1]}, β = {ab[1][2]}")
    print("  kalman     " + ", ".join(f"{k} = {v}" for k, v in zip(KALMAN_GRID, kf[1])))
    print("file: cnn / geometric / multi-scan / mix / alpha-beta / kalman / shipped, rmse °")
    for path, s in zip(argv, files):
        figures = [
            s.rmse_deg(s.cnn),
            s.rmse_deg(s.geometric),
            s.rmse_deg(s.multi),
            s.rmse_deg(s.mix(*mix[1])),
            s.rmse_deg(alpha_beta(s.mix(ab[1][0]), s.dt_s, *ab[1][1:])),
            s.rmse_deg(kalman(s, *kf[1])),
            s.rmse_deg(kalman(s, *SHIPPED)),
        ]
        print(f"  {path}: " + " / ".join(f"{v:.2f}" for v in figures))


if __name__ == "__main__":
    main(sys.argv[1:])
