//! Whole flights through `tunnel fly`: plant and executive as two processes
//! over iceoryx2, lock-step, checked from the JSON report.

use std::process::Command;

fn fly(name: &str, args: &[&str]) -> serde_json::Value {
    let report =
        std::env::temp_dir().join(format!("tunnel-e2e-{}-{name}.json", std::process::id()));
    let out = Command::new(env!("CARGO_BIN_EXE_tunnel"))
        .arg("fly")
        .args(args)
        .arg("--report")
        .arg(&report)
        .output()
        .expect("run tunnel fly");
    assert!(
        out.status.success(),
        "tunnel fly failed: {}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(&report).expect("report written");
    std::fs::remove_file(&report).ok();
    serde_json::from_str(&text).expect("report is JSON")
}

#[test]
fn a_straight_flight_completes_without_collision() {
    let r = fly(
        "straight",
        &["--scenario", "straight", "--estimator", "geometric"],
    );
    assert_eq!(r["completed"], true, "{r:#}");
    assert_eq!(r["collisions"], 0, "{r:#}");
    assert!(r["distance_m"].as_f64().unwrap() >= 50.0);
    assert!(r["min_clearance_m"].as_f64().unwrap() > 0.4, "{r:#}");
    assert!(r["avg_speed_mps"].as_f64().unwrap() > 2.0, "{r:#}");
    // Overruns (CPU time) and stalls (wall time alone) are timing on a shared
    // machine: reported, not asserted here.
    assert!(r["overruns"].is_u64(), "{r:#}");
    assert!(r["stalls"].is_u64(), "{r:#}");
}

#[test]
fn an_s_flight_completes_without_collision() {
    let r = fly(
        "double-s",
        &[
            "--scenario",
            "double-s",
            "--estimator",
            "geometric",
            "--speed",
            "3",
        ],
    );
    assert_eq!(r["completed"], true, "{r:#}");
    assert_eq!(r["collisions"], 0, "{r:#}");
    assert!(
        r["heading_error_rad"]["max"].as_f64().unwrap() < 0.2,
        "{r:#}"
    );
    assert!(r["frames"].as_u64().unwrap() > 1000);
    assert!(r["latency_us"]["p99"].as_f64().unwrap() > 0.0);
}

#[test]
fn bad_course_arguments_are_clear_errors() {
    let out = Command::new(env!("CARGO_BIN_EXE_tunnel"))
        .args(["fly", "--scenario", "nine"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("unknown scenario") && err.contains("rough-triple-s"),
        "{err}"
    );
}

#[test]
fn the_shipped_cnn_flies_a_fresh_clone_through_the_straight_tunnel() {
    // The default estimator is the CNN with the weights in models/weights/,
    // cross-checked by the geometric estimator.
    let r = fly("straight-cnn", &["--scenario", "straight"]);
    assert_eq!(r["yaw_estimator"], "cnn");
    assert_eq!(r["completed"], true, "{r:#}");
    assert_eq!(r["collisions"], 0, "{r:#}");
    assert!(
        r["heading_error_rad"]["max"].as_f64().unwrap() < 0.1,
        "{r:#}"
    );
}
