#!/usr/bin/env python3
"""What one tunnel's calibration would do to others: the forward fit of
`tunnel calibrate-yaw` (the raw CNN output against the true ψd, odd and
piecewise linear over its default knots), made on the poses of FIT and
inverted, applied to the raw outputs of each TEST, with the near-zero slope
(|ψd| < 0.11 rad) and the RMSE before and after; and the near-zero slope of
the raw outputs FIT was fitted on.

Every file is a `tunnel eval-yaw --csv` file (columns `truth_rad`,
`cnn_raw_rad`, `wall_distance_m`) or a `tunnel calibrate-yaw --csv` file
(`truth_rad`, `raw_rad`, `wall_distance_m`; fitted on the latter's 200 000
poses it gives the shipped calibration's knots). `--band LO HI` fits only on
the poses of FIT whose scan radius (`wall_distance_m`) is in [LO, HI) m.
numpy comes with the test environment:

    target/venv/bin/python scripts/band-calibration.py [--band LO HI] FIT.csv TEST.csv [TEST.csv ...]

docs/notebook/2026-12-24-cnn-slope.md uses it to compare calibrations by
tunnel radius.
"""

import csv
import sys

import numpy as np

KNOTS_RAD = np.radians([0.0, 2.0, 4.0, 6.3, 10.0, 15.0, 22.0, 30.0])
SMALL_PSI_RAD = 0.11


def load(path, band=None):
    """(truth, raw) in radians, one entry per pose (those in `band`, m)."""
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    if band is not None:
        lo, hi = band
        rows = [r for r in rows if lo <= float(r["wall_distance_m"]) < hi]
    if not rows:
        sys.exit(f"{path}: no poses")
    truth = np.array([float(r["truth_rad"]) for r in rows])
    column = "cnn_raw_rad" if "cnn_raw_rad" in rows[0] else "raw_rad"
    raw = np.array([float(r[column]) for r in rows])
    return truth, raw


def hats(a):
    """Hat functions of |a| over the knots after 0 (g(0) = 0); the last one
    continues as a ramp beyond its knot."""
    a = np.abs(a)
    out = np.zeros((len(a), len(KNOTS_RAD) - 1))
    for j in range(1, len(KNOTS_RAD)):
        k0, k1 = KNOTS_RAD[j - 1], KNOTS_RAD[j]
        up = (a - k0) / (k1 - k0)
        if j + 1 < len(KNOTS_RAD):
            k2 = KNOTS_RAD[j + 1]
            down = (k2 - a) / (k2 - k1)
            out[:, j - 1] = np.where((a >= k0) & (a <= k1), up, np.where((a > k1) & (a <= k2), down, 0.0))
        else:
            out[:, j - 1] = np.where(a >= k0, up, 0.0)
    return out


def forward_fit(truth, raw):
    """The raw output at each knot, by least squares on (|ψd|, sign(ψd)·raw)
    over the poses within the last knot."""
    inside = np.abs(truth) <= KNOTS_RAD[-1]
    g, *_ = np.linalg.lstsq(hats(truth[inside]), np.sign(truth[inside]) * raw[inside], rcond=None)
    raw_at_knots = np.concatenate([[0.0], g])
    if np.any(np.diff(raw_at_knots) <= 0):
        sys.exit(f"the fitted map is not increasing: {np.degrees(raw_at_knots).round(3)}°")
    return raw_at_knots


def calibrate(raw_at_knots, raw):
    """The inverse of the forward fit, its last segment continued."""
    a = np.abs(raw)
    out = np.interp(a, raw_at_knots, KNOTS_RAD)
    beyond = a > raw_at_knots[-1]
    last = (KNOTS_RAD[-1] - KNOTS_RAD[-2]) / (raw_at_knots[-1] - raw_at_knots[-2])
    out[beyond] = KNOTS_RAD[-1] + (a[beyond] - raw_at_knots[-1]) * last
    return np.sign(raw) * out


def near_zero_slope(truth, estimate):
    small = np.abs(truth) < SMALL_PSI_RAD
    return np.polyfit(truth[small], estimate[small], 1)[0]


def rmse_deg(truth, estimate):
    return np.degrees(np.sqrt(np.mean((estimate - truth) ** 2)))


def main():
    args = sys.argv[1:]
    band = None
    if args[:1] == ["--band"]:
        if len(args) < 3:
            sys.exit(__doc__)
        band, args = (float(args[1]), float(args[2])), args[3:]
    if len(args) < 2:
        sys.exit(__doc__)
    fit_truth, fit_raw = load(args[0], band)
    raw_at_knots = forward_fit(fit_truth, fit_raw)
    where = f" (scan radius in [{band[0]}, {band[1]}) m: {len(fit_truth)} poses)" if band else ""
    print(
        f"fitted on {args[0]}{where}: near-zero slope raw {near_zero_slope(fit_truth, fit_raw):.3f}; "
        f"raw at the knots {np.degrees(raw_at_knots).round(3)}°"
    )
    for path in args[1:]:
        truth, raw = load(path)
        cal = calibrate(raw_at_knots, raw)
        print(
            f"{path}: near-zero slope raw {near_zero_slope(truth, raw):.3f} -> {near_zero_slope(truth, cal):.3f}, "
            f"rmse raw {rmse_deg(truth, raw):.2f}° -> {rmse_deg(truth, cal):.2f}°"
        )


if __name__ == "__main__":
    main()
