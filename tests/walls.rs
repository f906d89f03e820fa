//! Stopping before a wall across the passage: flights into the end cap of a
//! generated straight tunnel, flown without an axis (progress is the net
//! distance along the start heading), with the executive's `[ahead]` settings,
//! on the CNN (the geometric estimator's fit fails near a cap, which hovers
//! by itself).

mod common;

use common::{fly_to_its_end, gen_tunnel};

/// A 50 m straight tunnel of `radius` closed at both ends, and an executive
/// configuration with `ahead` as its `[ahead]` section, in a fresh folder.
fn capped(name: &str, radius: &str, ahead: &str) -> (std::path::PathBuf, std::path::PathBuf) {
    let dir = std::env::temp_dir().join(format!("tunnel-walls-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (mesh, axis) = (dir.join("t.obj"), dir.join("t.csv"));
    gen_tunnel(
        &["--shape", "straight", "--length", "50", "--radius", radius],
        &mesh,
        &axis,
    );
    let config = dir.join("exec.toml");
    std::fs::write(&config, format!("[ahead]\n{ahead}\n")).unwrap();
    (mesh, config)
}

/// Flies at `speed` from x = 5 m toward the cap at x = 50 m, for at most 25 s.
fn into_the_cap(name: &str, radius: &str, speed: &str, ahead: &str) -> serde_json::Value {
    into_the_cap_from(name, radius, speed, ahead, &["--start", "5,0,0,0"])
}

/// As [`into_the_cap`], with the `tunnel fly` arguments `extra`, which give
/// the `--start` pose.
fn into_the_cap_from(
    name: &str,
    radius: &str,
    speed: &str,
    ahead: &str,
    extra: &[&str],
) -> serde_json::Value {
    let (mesh, config) = capped(name, radius, ahead);
    let args = [
        "--mesh",
        mesh.to_str().unwrap(),
        "--distance",
        "54",
        "--speed",
        speed,
        "--estimator",
        "cnn",
        "--config",
        config.to_str().unwrap(),
        "--max-time",
        "25",
    ];
    let args = [&args[..], extra].concat();
    let (status, report) = fly_to_its_end(name, &args);
    assert!(!status.success(), "54 m cannot be flown in a 50 m tunnel");
    std::fs::remove_dir_all(mesh.parent().unwrap()).ok();
    report
}

fn reasons(r: &serde_json::Value) -> Vec<&str> {
    r["watchdog_reasons"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect()
}

#[test]
fn an_end_cap_is_stopped_before_and_the_uav_hovers_there() {
    let r = into_the_cap("stop", "3", "3", "enabled = true");
    assert_eq!(r["collisions"], 0, "{r:#}");
    // At rest before the cap for 3 s: the flight ends there, not at its time limit.
    assert_eq!(r["ended_by"], "stopped before a wall", "{r:#}");
    assert!(reasons(&r).contains(&"wall_ahead"), "{r:#}");
    // Within a few metres of the cap, never within the margin.
    let d = r["distance_m"].as_f64().unwrap();
    assert!((40.0..44.6).contains(&d), "{r:#}");
    assert!(r["min_clearance_m"].as_f64().unwrap() > 0.5, "{r:#}");
}

#[test]
fn an_end_cap_met_off_the_axis_is_stopped_before_and_hovered_at() {
    // 1 m right of the axis, circle C's centre lies outside the rings'
    // corridor. Centring on it there (as past a junction, where a wall may
    // stand beside the passage) chased a C that the cap's points made
    // flicker: the turns ended the stop, and the UAV flew on and stopped
    // again 0.46 m from the cap. In a plain tunnel the stop hovers.
    let r = into_the_cap_from(
        "stop-off-axis",
        "3",
        "3",
        "enabled = true",
        &["--start", "5,-1,0,0"],
    );
    assert_eq!(r["collisions"], 0, "{r:#}");
    assert_eq!(r["ended_by"], "stopped before a wall", "{r:#}");
    assert!(reasons(&r).contains(&"wall_ahead"), "{r:#}");
    assert!(r["min_clearance_m"].as_f64().unwrap() > 0.5, "{r:#}");
}

#[test]
fn a_cap_seen_closing_is_stopped_before_though_the_nose_swings_as_it_comes_near() {
    // A 4 m tunnel at 2 m/s from 25 m before the cap, noise seed 2: the
    // CNN's ψd swings as the cap comes into the rings, and each turn of more
    // than 10° started the reach history again; the wall was never judged,
    // and the UAV hit the cap. Seen closing, it is remembered.
    let extra = ["--start", "25,0,0,0", "--seed", "2"];
    let r = into_the_cap_from("stop-swinging", "4", "2", "enabled = true", &extra);
    assert_eq!(r["collisions"], 0, "{r:#}");
    assert_eq!(r["ended_by"], "stopped before a wall", "{r:#}");
    assert!(r["min_clearance_m"].as_f64().unwrap() > 0.5, "{r:#}");
}

#[test]
fn without_the_stop_the_same_flight_hits_the_cap() {
    let r = into_the_cap("off", "3", "3", "enabled = false");
    assert_eq!(r["collisions"], 1, "{r:#}");
    assert_eq!(r["ended_by"], "crash", "{r:#}");
}

#[test]
fn flying_no_faster_than_the_rings_see_stops_from_6_mps_in_a_2_m_tunnel() {
    // The stop alone cannot: the rings see the cap 1.5 m ahead, less than the
    // braking distance from 6 m/s (RESULTS.md, "Stopping before walls").
    // From 30 m before the cap, so that at the 2 m/s the rings allow the UAV
    // is at rest before it for the bench's 3 s within the 25 s limit.
    let extra = ["--start", "20,0,0,0"];
    let r = into_the_cap_from("sight", "2", "6", "sight_limited = true", &extra);
    assert_eq!(r["collisions"], 0, "{r:#}");
    assert_eq!(r["ended_by"], "stopped before a wall", "{r:#}");
    assert!(reasons(&r).contains(&"wall_ahead"), "{r:#}");
}

#[test]
fn facing_the_cap_of_a_tunnel_beyond_the_envelope_the_uav_is_not_turned() {
    // 2 m from the cap of a 12 m tunnel, 3 m off the axis, 0.3 rad: the
    // geometric fit's best ψ lies beyond its ±60° search (the cap, not the
    // tunnel, in both rings). Taken at the search's edge, the fit would be
    // 1.4 rad off and turn the UAV by 1.1 rad; refused, the frame hovers on
    // the start heading.
    let (mesh, config) = capped("cap-12", "12", "enabled = true");
    let axis = mesh.with_extension("csv");
    let args = [
        "--mesh",
        mesh.to_str().unwrap(),
        "--axis",
        axis.to_str().unwrap(),
        "--start",
        "2,3,0,0.3",
        "--distance",
        "40",
        "--speed",
        "3",
        "--estimator",
        "geometric",
        "--config",
        config.to_str().unwrap(),
        "--max-time",
        "4",
    ];
    let (_, r) = fly_to_its_end("cap-12", &args);
    std::fs::remove_dir_all(mesh.parent().unwrap()).ok();
    assert_eq!(r["collisions"], 0, "{r:#}");
    assert_eq!(r["hover_frames"], r["frames"], "{r:#}");
    let heading = r["heading_error_rad"]["max"].as_f64().unwrap();
    assert!((0.29..0.31).contains(&heading), "{r:#}");
}
