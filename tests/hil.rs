//! Hardware in the loop over real protocols on loopback: the plant serves two UST-10LX
//! over SCIP 2.0 and emulates PX4 over MAVLink; two `tunnel lidar` drivers, the
//! executive and `tunnel bridge` are the processes that fly (`tunnel fly --hil`). Killing
//! the executive or the bridge mid-flight ends in hover, then the autopilot's failsafe.

mod common;

use serde_json::Value;

#[test]
fn the_whole_loop_flies_over_scip_and_mavlink() {
    let r = common::fly_ust10lx("hil", &["--hil"]);
    assert_eq!(r["completed"], true, "{r:#}");
    assert_eq!(r["collisions"], 0, "{r:#}");
    // The vehicle moved on the bridge's setpoints: nothing else commands it.
    assert!(r["avg_speed_mps"].as_f64().unwrap() > 2.0, "{r:#}");
    assert!(
        r["heading_error_rad"]["max"].as_f64().unwrap() < 0.1,
        "{r:#}"
    );
    // Sensor to flight-controller link: a sweep waits for the next 60 Hz frame (≤ 16.7
    // ms), the frame computes, the bridge sends.
    let e2e = &r["bridge"]["scan_to_setpoint_us"];
    assert!(e2e["count"].as_u64().unwrap() > 300, "{r:#}");
    assert!(e2e["p50"].as_f64().unwrap() < 25_000.0, "{r:#}");
    assert!(
        r["bridge"]["timesync_rtt_us"].as_f64().unwrap() < 10_000.0,
        "{r:#}"
    );
}

const KILL_AT_S: f64 = 4.0;

/// PX4's `COM_OF_LOSS_T` as docs/DEPLOYING.md asks for it. With PX4's default (1 s) a
/// bridge killed at 4 s on the double-S at 4 m/s flies its last setpoint into the wall
/// (docs/RESULTS.md, "A killed bridge").
const OFFBOARD_LOSS_S: f64 = 0.5;

/// A double-S at 4 m/s through every protocol with `process` killed at [`KILL_AT_S`].
fn fly_and_kill(process: &str) -> Value {
    let kill_at = KILL_AT_S.to_string();
    let loss = OFFBOARD_LOSS_S.to_string();
    common::fly(
        &format!("hil-kill-{process}"),
        &[
            "--scenario",
            "double-s",
            "--speed",
            "4",
            "--lidar",
            "ust10lx",
            "--lidar-phase-ms",
            "10",
            "--hil",
            "--kill",
            process,
            "--kill-at",
            &kill_at,
            "--offboard-loss-s",
            &loss,
            "--max-time",
            "8",
        ],
    )
}

/// What the autopilot flew from the kill on: (seconds after the kill, phase).
fn phases_after_kill(r: &Value) -> Vec<(f64, String)> {
    r["autopilot"]["phases"]
        .as_array()
        .expect("the report has the autopilot's phases")
        .iter()
        .map(|p| {
            (
                p["t_s"].as_f64().unwrap() - KILL_AT_S,
                p["flown"].to_string(),
            )
        })
        .filter(|(t, _)| *t >= 0.0)
        .collect()
}

/// The vehicle ended at rest in the autopilot's position hold, untouched by the walls.
fn assert_held_safely(r: &Value) {
    assert_eq!(r["collisions"], 0, "{r:#}");
    assert_eq!(r["autopilot"]["stats"]["failsafes"], 1, "{r:#}");
    assert!(r["final_speed_mps"].as_f64().unwrap() < 0.3, "{r:#}");
}

#[test]
fn a_killed_executive_ends_in_the_bridges_hover_then_the_autopilots_failsafe() {
    let r = fly_and_kill("exec");
    assert_held_safely(&r);
    let p = phases_after_kill(&r);
    // The bridge's watchdog: the command is stale 0.2 s after the kill, hover streams for
    // the 1 s hold, then nothing; PX4's loss timeout (0.5 s) ends in position hold.
    assert_eq!(
        p.iter().map(|x| x.1.as_str()).collect::<Vec<_>>(),
        ["\"zero-setpoints\"", "\"hold-offboard-lost\""],
        "{r:#}"
    );
    assert!((0.15..0.4).contains(&p[0].0), "hover {:.3} s after", p[0].0);
    assert!(
        (1.5..2.0).contains(&p[1].0),
        "failsafe {:.3} s after",
        p[1].0
    );
}

#[test]
fn a_killed_bridge_ends_in_the_autopilots_failsafe() {
    let r = fly_and_kill("bridge");
    assert_held_safely(&r);
    let p = phases_after_kill(&r);
    // No bridge, no hover: PX4 flies the last setpoint until its loss timeout (0.5 s),
    // then holds position.
    assert_eq!(p.len(), 1, "{r:#}");
    assert_eq!(p[0].1, "\"hold-offboard-lost\"", "{r:#}");
    assert!(
        (0.45..0.8).contains(&p[0].0),
        "failsafe {:.3} s after",
        p[0].0
    );
    assert!(r["bridge"].is_null(), "a killed bridge writes no figures");
}
