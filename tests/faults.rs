//! The fault campaign through the real `tunnel faults` binary: a subset that fits CI (both
//! scans stop, the IMU stops, a NaN/inf burst, the executive stopped with SIGTERM, the plant
//! killed, frozen scans, stamps 2 s back, every beam at range_max, a wrong declared tilt,
//! one LiDAR blind, a tunnel wider than the envelope), each injected by the bench and judged
//! against the safety case's table; every one of them ends in Hover.

mod common;

use common::bounded::{FLIGHT, Within};
use common::json::{array_at, bool_at, str_at, u64_at};
use std::process::Command;

/// The faults of the CI subset with the reason each must report.
const SUBSET: [(&str, &str); 11] = [
    ("scans-stop", "stale_scan"),
    ("imu-stops", "stale_imu"),
    ("nan-burst", "too_few_points"),
    ("exec-term", "stopped"),
    ("plant-kill", "stale_scan"),
    ("scans-frozen", "stale_scan"),
    ("stamps-back", "stale_scan"),
    ("ranges-at-max", "too_few_points"),
    ("wrong-tilt", "implausible_scan"),
    ("lidar-stops", "envelope"),
    ("wide-tunnel", "envelope"),
];

#[test]
fn the_ci_subset_of_the_campaign_passes_with_the_expected_reasons() {
    let dir = std::env::temp_dir().join(format!("tunnel-e2e-{}-faults", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (json, md) = (dir.join("faults.json"), dir.join("faults.md"));
    let only = SUBSET.map(|(f, _)| f).join(",");
    let out = Command::new(env!("CARGO_BIN_EXE_tunnel"))
        .args(["faults", "--only", &only, "--report"])
        .arg(&json)
        .arg("--markdown")
        .arg(&md)
        .output_within(FLIGHT);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let faults = array_at(&v, "faults");
    assert_eq!(faults.len(), SUBSET.len(), "{v:#}");
    assert_eq!(u64_at(&v, "failed"), 0);
    for (row, (name, reason)) in faults.iter().zip(SUBSET) {
        assert_eq!(str_at(row, "fault"), name);
        assert!(bool_at(row, "pass"), "{row:#}");
        assert_eq!(str_at(row, "mode_reached"), "hover", "{row:#}");
        assert!(str_at(row, "reason").contains(reason), "{row:#}");
        // Within 2 frames of being detectable: at most the watchdog's threshold + 2.
        assert!(u64_at(row, "frames") <= 5, "{row:#}");
        if name == "plant-kill" {
            assert!(
                row["collisions"].is_null(),
                "a dead plant cannot count collisions"
            );
        } else {
            assert_eq!(u64_at(row, "collisions"), 0, "{row:#}");
        }
    }
    let md = std::fs::read_to_string(&md).unwrap();
    for (name, _) in SUBSET {
        assert!(md.contains(&format!("| {name} |")), "{md}");
        assert!(stdout.contains(name), "{stdout}");
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn an_unknown_fault_is_refused_with_the_known_names() {
    common::assert_refused(
        &[
            "faults",
            "--only",
            "scans-stop,bogus",
            "--report",
            "r.json",
            "--markdown",
            "r.md",
        ],
        "wide-tunnel",
    );
}

/// An injection time beyond what a flight is built for is refused by name,
/// before any flight (not as the plant's `--max-time`, an option never given).
#[test]
fn an_injection_time_beyond_an_hour_is_refused_by_name() {
    common::assert_refused(
        &[
            "faults",
            "--only",
            "scans-stop",
            "--at",
            "1e9",
            "--report",
            "r.json",
            "--markdown",
            "r.md",
        ],
        "--at must be within 0.5..=3600 s",
    );
}
