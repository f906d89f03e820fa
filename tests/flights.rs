//! Whole flights through `tunnel fly`: plant and executive as two processes
//! over iceoryx2, lock-step, checked from the JSON report.

mod common;

use common::bounded::{FLIGHT, Within};
use common::json::{f64_at, u64_at};
use common::{assert_refused, fly, gen_tunnel, generated_straight};
use std::process::Command;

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
    // Lock-step frames come at the scan rate of simulated time, 60 Hz.
    let rate = r["frames"].as_f64().unwrap() / r["duration_s"].as_f64().unwrap();
    assert!(
        (rate - 60.0).abs() < 0.2,
        "{rate} frames per simulated second"
    );
    assert_lock_step_latency(&r);
    // Overruns (CPU time) and stalls (wall time alone) are timing on a shared
    // machine: reported, not asserted here.
    let overruns = r["overruns"].as_u64().expect("overruns");
    assert!(r["stalls"].is_u64(), "{r:#}");
    // The longest run of one task's overruns is counted among them.
    let in_a_row = r["max_consecutive_overruns"].as_u64().expect("in a row");
    assert!(in_a_row <= overruns, "{r:#}");
    assert_eq!(in_a_row == 0, overruns == 0, "{r:#}");
    assert!(r["data_timeouts"].is_u64(), "{r:#}");
    // Frames in a row with any overrun count at least one task's run.
    let frames_in_a_row = r["max_consecutive_overrun_frames"]
        .as_u64()
        .expect("frames");
    assert!(frames_in_a_row >= in_a_row, "{r:#}");
    // The watchdog only ever said: waiting for data, then recovering — unless
    // the platform made three frames in a row overrun.
    let reasons: Vec<&str> = r["watchdog_reasons"]
        .as_array()
        .expect("reasons")
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    if frames_in_a_row < 3 {
        assert_eq!(reasons, ["recovering", "startup"], "{r:#}");
    }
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
    assert_lock_step_latency(&r);
}

/// Lock-step latency (scan published → its command received by the plant, wall clock):
/// measured on every frame, and each answered scan was answered within the plant's command
/// timeout (1 s) or it would count as unanswered. The first answer may wait for the
/// executive to start (up to 30 s), so only the percentiles are bounded by the timeout. A
/// round trip is two iceoryx2 deliveries, two wake-ups and one frame: more than 10 µs.
fn assert_lock_step_latency(r: &serde_json::Value) {
    assert_eq!(u64_at(r, "unanswered_scans"), 0, "{r:#}");
    let lat = &r["latency_us"];
    let (p50, p99, max) = (f64_at(lat, "p50"), f64_at(lat, "p99"), f64_at(lat, "max"));
    assert!(
        10.0 < p50 && p50 <= p99 && p99 <= max,
        "latency percentiles: {lat}"
    );
    assert!(p99 < 1e6, "p99 {p99} µs beyond the 1 s command timeout");
}

#[test]
fn bad_course_arguments_are_clear_errors() {
    for (args, expect) in [
        (&["--scenario", "nine"][..], "rough-triple-s"),
        (
            &["--scenario", "eight", "--laps", "0"],
            "--laps must be at least 1",
        ),
        (&["--scenario", "straight", "--laps", "2"], "closed circuit"),
        (
            &["--scenario", "straight", "--speed", "-1"],
            "--speed must be a positive",
        ),
        (
            &["--scenario", "straight", "--max-time", "0"],
            "--max-time must be",
        ),
        (
            &["--scenario", "straight", "--speed", "100"],
            "--speed 100 m/s is not a speed the executive flies",
        ),
        (
            &[
                "--scenario",
                "straight",
                "--kill",
                "exec",
                "--kill-at",
                "9",
                "--max-time",
                "5",
            ],
            "--kill-at 9 s comes after the flight's --max-time 5 s",
        ),
        // Longer than a day: refused, not an allocation the plant cannot make.
        (
            &["--scenario", "straight", "--max-time", "1e9"],
            "at most 86400",
        ),
        (&["--mesh", "none.obj", "--start", "1,2,3"], "x,y,z,yaw"),
    ] {
        assert_refused(&[&["fly"][..], args].concat(), expect);
    }
    assert_refused(
        &["sim", "--scenario", "straight", "--max-time", "NaN"],
        "--max-time must be",
    );
    assert_refused(
        &["sim", "--scenario", "straight", "--max-time", "1e9"],
        "at most 86400",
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

#[test]
fn an_imported_tunnel_flies_from_a_start_given_as_x_y_z_yaw() {
    let (mesh, axis) = generated_straight("imported");
    let (m, a) = (mesh.to_str().unwrap(), axis.to_str().unwrap());
    // A negative number in the start (the yaw) is a value, not a flag.
    let r = fly(
        "imported",
        &[
            "--mesh",
            m,
            "--axis",
            a,
            "--start",
            "5,0.3,-0.2,-0.1",
            "--distance",
            "20",
            "--estimator",
            "geometric",
        ],
    );
    assert_eq!(r["completed"], true, "{r:#}");
    assert_eq!(r["collisions"], 0, "{r:#}");
    assert!(r["distance_m"].as_f64().unwrap() >= 20.0, "{r:#}");
    // A start beside the tunnel is refused before anything flies.
    assert_refused(
        &["fly", "--mesh", m, "--axis", a, "--start", "5,8,0,0"],
        "not inside the tunnel",
    );
    // Inside the tunnel but closer to its wall than the airframe's radius (0.4 m).
    assert_refused(
        &["fly", "--mesh", m, "--axis", a, "--start", "5,1.75,0,0"],
        "closer than the airframe's radius (0.40 m)",
    );
    std::fs::remove_dir_all(mesh.parent().unwrap()).ok();
}

/// `text` with the three numbers (separated by `sep`) of every line starting with `prefix`
/// moved by `offset`.
fn moved(text: &str, prefix: &str, sep: char, offset: [f64; 3]) -> String {
    let mut out = String::new();
    for line in text.lines() {
        match line.strip_prefix(prefix) {
            Some(rest) => {
                let v: Vec<f64> = rest.split(sep).map(|w| w.trim().parse().unwrap()).collect();
                let p: Vec<String> = (0..3).map(|k| (v[k] + offset[k]).to_string()).collect();
                out.push_str(prefix);
                out.push_str(&p.join(&sep.to_string()));
            }
            None => out.push_str(line),
        }
        out.push('\n');
    }
    out
}

#[test]
fn a_mesh_far_from_its_origin_is_flown_shifted_and_warned_of_once() {
    let (mesh, axis) = generated_straight("far");
    let offset = [500_000.0, 4_000_000.0, 300.0];
    let (far_mesh, far_axis) = (
        mesh.with_file_name("far.obj"),
        axis.with_file_name("far.csv"),
    );
    let obj = std::fs::read_to_string(&mesh).unwrap();
    std::fs::write(&far_mesh, moved(&obj, "v ", ' ', offset)).unwrap();
    let csv = std::fs::read_to_string(&axis).unwrap();
    std::fs::write(&far_axis, moved(&csv, "", ',', offset)).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_tunnel"))
        .args(["fly", "--mesh"])
        .arg(&far_mesh)
        .arg("--axis")
        .arg(&far_axis)
        .args(["--start", "500005,4000000,300,0", "--distance", "10"])
        .args(["--estimator", "geometric"])
        .output_within(FLIGHT);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert_eq!(err.matches("km from its origin").count(), 1, "{err}");
    // Not a terminal: the warning is plain text, without colour codes.
    assert!(!err.contains('\u{1b}'), "{err:?}");
    std::fs::remove_dir_all(mesh.parent().unwrap()).ok();
}

#[test]
fn a_real_time_flight_reports_its_latency() {
    let (mesh, axis) = generated_straight("realtime");
    let r = fly(
        "realtime",
        &[
            "--mesh",
            mesh.to_str().unwrap(),
            "--axis",
            axis.to_str().unwrap(),
            "--start",
            "5,0,0,0",
            "--distance",
            "4",
            "--estimator",
            "geometric",
            "--realtime",
        ],
    );
    assert_eq!(r["completed"], true, "{r:#}");
    // Scan stamp → command sent: the executive's frame time at least, at
    // most the scan's wait for the next frame plus that frame (a generous
    // bound for this shared machine).
    let lat = &r["latency_us"];
    let (p50, max) = (lat["p50"].as_f64().unwrap(), lat["max"].as_f64().unwrap());
    assert!(p50 > 10.0 && p50 <= max && max < 100_000.0, "{lat:#}");
    std::fs::remove_dir_all(mesh.parent().unwrap()).ok();
}

#[test]
fn a_config_file_chooses_the_estimator_unless_the_command_line_does() {
    let dir = std::env::temp_dir().join(format!("tunnel-e2e-{}-fly-config", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let cfg = dir.join("geo.toml");
    std::fs::write(
        &cfg,
        "[estimator]\nprimary = \"geometric\"\ncross_check = false\n",
    )
    .unwrap();
    let c = cfg.to_str().unwrap();
    let common = ["--scenario", "straight", "--max-time", "3", "--config", c];
    // A 3 s flight does not reach the end of the tunnel: it exits non-zero,
    // with its report written.
    for (extra, expect) in [
        (&[][..], "geometric"),
        (&["--estimator", "truth"][..], "truth"),
    ] {
        let report = dir.join(format!("{expect}.json"));
        let out = Command::new(env!("CARGO_BIN_EXE_tunnel"))
            .arg("fly")
            .args(common)
            .args(extra)
            .arg("--report")
            .arg(&report)
            .output_within(FLIGHT);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains("did not complete"), "{err}");
        let r: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
        assert_eq!(r["yaw_estimator"], expect, "{extra:?}");
        assert_eq!(r["completed"], false);
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_config_file_s_speed_limits_hold_unless_the_command_line_sets_a_speed() {
    let dir = std::env::temp_dir().join(format!("tunnel-e2e-{}-fly-speed", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let cfg = dir.join("slow.toml");
    std::fs::write(&cfg, "[control]\nvmax_mps = 1.5\nvmin_mps = 1.0\n").unwrap();
    let c = cfg.to_str().unwrap();
    let course = ["--scenario", "straight", "--max-time", "12", "--config", c];
    for (extra, slowest, fastest) in [(&[][..], 0.8, 1.55), (&["--speed", "3"][..], 2.5, 3.1)] {
        let (_, r) = common::fly_to_its_end("fly-speed", &[&course[..], extra].concat());
        let avg = f64_at(&r, "avg_speed_mps");
        assert!((slowest..=fastest).contains(&avg), "{extra:?}: {avg} m/s");
        assert_eq!(r["collisions"], 0, "{r:#}");
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn an_imported_axis_must_lead_from_the_start_and_a_circuit_flies_laps() {
    let (mesh, axis) = generated_straight("axis-checks");
    let dir = mesh.parent().unwrap().to_path_buf();
    let (m, a) = (mesh.to_str().unwrap(), axis.to_str().unwrap());
    // The same axis written from the far end.
    let reversed = dir.join("reversed.csv");
    let mut lines: Vec<String> = std::fs::read_to_string(&axis)
        .unwrap()
        .lines()
        .map(String::from)
        .collect();
    lines.reverse();
    std::fs::write(&reversed, lines.join("\n")).unwrap();
    let r = reversed.to_str().unwrap();
    assert_refused(
        &["fly", "--mesh", m, "--axis", r, "--start", "5,0,0,0"],
        "points against the axis",
    );
    // Square to the axis: the hint is to head within 90° of it, not to turn
    // round (which would be as square the other way).
    assert_refused(
        &["fly", "--mesh", m, "--axis", a, "--start=5,0,0,1.5708"],
        "90° from it: the axis runs toward 0° there (yaw 0.0000 flies along it)",
    );
    assert_refused(
        &[
            "fly",
            "--mesh",
            m,
            "--axis",
            a,
            "--start",
            "5,0,0,0",
            "--distance",
            "100",
        ],
        "runs past the end of the axis",
    );
    assert_refused(
        &[
            "fly", "--mesh", m, "--axis", a, "--start", "5,0,0,0", "--laps", "1",
        ],
        "closed circuit",
    );

    // A square circuit from a node list: its axis file comes back to its start,
    // so it is a circuit and flies laps.
    let nodes = dir.join("loop.toml");
    let square = [(0, 0), (40, 0), (40, 40), (0, 40)]
        .map(|(x, y)| format!("[[node]]\nx = {x}.0\ny = {y}.0\nz = 0.0\n"))
        .concat();
    std::fs::write(&nodes, format!("closed = true\n{square}")).unwrap();
    let (loop_mesh, loop_axis) = (dir.join("loop.obj"), dir.join("loop.csv"));
    gen_tunnel(
        &["--shape", "nodes", "--nodes", nodes.to_str().unwrap()],
        &loop_mesh,
        &loop_axis,
    );
    let r = fly(
        "loop-laps",
        &[
            "--mesh",
            loop_mesh.to_str().unwrap(),
            "--axis",
            loop_axis.to_str().unwrap(),
            "--start",
            "0,0,0,0",
            "--laps",
            "1",
            "--estimator",
            "geometric",
        ],
    );
    assert_eq!(r["completed"], true, "{r:#}");
    assert_eq!(r["laps"], 1, "{r:#}");
    assert_eq!(r["collisions"], 0, "{r:#}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn without_an_axis_progress_is_the_net_distance_along_the_start_heading() {
    let (mesh, _axis) = generated_straight("no-axis");
    let r = fly(
        "no-axis",
        &[
            "--mesh",
            mesh.to_str().unwrap(),
            "--start",
            "5,0.3,0,0.2",
            "--distance",
            "20",
            "--estimator",
            "geometric",
        ],
    );
    assert_eq!(r["completed"], true, "{r:#}");
    assert_eq!(r["ended_by"], "end condition", "{r:#}");
    let d = r["distance_m"].as_f64().unwrap();
    // Along the start heading (0.2 rad off the tunnel): 20 m of it is about 19.6 m of
    // tunnel, never the path flown, which the centring manoeuvre makes longer.
    assert!((20.0..20.5).contains(&d), "{r:#}");
    std::fs::remove_dir_all(mesh.parent().unwrap()).ok();
}
