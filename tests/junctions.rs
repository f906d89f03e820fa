//! Junctions: the generated T network flown on the CNN with each branch
//! chosen by `[junction] branch`, and the X crossing straight on, at 3 m/s.
//! A flight completes only by reaching the end of its route's axis, so a
//! completed flight took the chosen branch.

mod common;

use common::bounded::{MINUTE, Within};
use common::fly;

/// `tunnel gen --network PRESET --route ROUTE` into a fresh folder, and an
/// executive configuration choosing `route`: the `fly` arguments of the route
/// (mesh, axis, the start and distance gen prints, the configuration).
fn network(name: &str, preset: &str, route: &str) -> (std::path::PathBuf, Vec<String>) {
    let dir = std::env::temp_dir().join(format!("tunnel-junction-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (mesh, axis, config) = (dir.join("n.obj"), dir.join("n.csv"), dir.join("exec.toml"));
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_tunnel"))
        .args(["gen", "--network", preset, "--route", route, "--out"])
        .arg(&mesh)
        .arg("--axis")
        .arg(&axis)
        .output_within(MINUTE);
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        out.status.success(),
        "{text}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let fly_line = text
        .lines()
        .find_map(|l| l.strip_prefix("fly: "))
        .unwrap_or_else(|| panic!("gen printed no fly line: {text}"));
    std::fs::write(&config, format!("[junction]\nbranch = \"{route}\"\n")).unwrap();
    let mut args: Vec<String> = [
        "--mesh",
        mesh.to_str().unwrap(),
        "--axis",
        axis.to_str().unwrap(),
    ]
    .map(String::from)
    .to_vec();
    args.extend(fly_line.split_whitespace().map(String::from));
    args.extend(["--speed", "3", "--estimator", "cnn", "--config"].map(String::from));
    args.push(config.to_str().unwrap().to_string());
    (dir, args)
}

fn assert_took_its_route(name: &str, preset: &str, route: &str) {
    let (dir, args) = network(name, preset, route);
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let r = fly(name, &args);
    assert_eq!(r["completed"], true, "{preset} {route}: {r:#}");
    assert_eq!(r["collisions"], 0, "{r:#}");
    assert!(
        r["junction_frames"].as_u64().unwrap() > 0,
        "the junction was seen: {r:#}"
    );
    // Never turned round: the nose stayed within a right angle of the route.
    assert!(
        r["heading_error_rad"]["max"].as_f64().unwrap() < 1.5,
        "{r:#}"
    );
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn at_a_t_junction_the_left_branch_is_taken_when_chosen() {
    assert_took_its_route("t-left", "t", "left");
}

#[test]
fn at_a_t_junction_the_right_branch_is_taken_when_chosen() {
    assert_took_its_route("t-right", "t", "right");
}

#[test]
fn at_a_crossing_straight_on_is_kept() {
    assert_took_its_route("x-straight", "x", "straight");
}
