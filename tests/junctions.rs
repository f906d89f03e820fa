//! Junctions: the generated T network flown on the CNN with each branch
//! chosen by `[junction] branch`, the X crossing straight on, and the T's
//! left branch on the geometric estimator (whose fit no junction leaves
//! valid: the junction's heading stands in), at 3 m/s; and a running
//! executive, configured straight on, taking the left branch of a T that a
//! mission planner commands on the bus (`tunnel branch`); a chamber with a
//! dead-end pocket ahead on the CNN, the geometric estimator at a fork and
//! through a chamber (coasting over its mouth), the CNN through both
//! chambers at noise seeds that once failed them, and the CNN and the
//! multi-scan estimate into the 90° gallery.
//! A flight completes only by reaching the end of its route's axis, so a
//! completed flight took the chosen branch.

mod common;

use common::bounded::{FLIGHT, MINUTE, Within, wait_within};
use common::fly;
use common::proc::spawn_tunnel as spawn;
use std::path::PathBuf;
use std::process::Command;
use std::time::{Duration, Instant};

/// `tunnel gen --network PRESET --route ROUTE` into a fresh folder: the
/// folder and the course arguments of the route (mesh, axis, the start and
/// distance gen prints), for `tunnel fly` and `tunnel sim` alike.
fn route(name: &str, preset: &str, route: &str) -> (PathBuf, Vec<String>) {
    let dir = std::env::temp_dir().join(format!("tunnel-junction-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (mesh, axis) = (dir.join("n.obj"), dir.join("n.csv"));
    let out = Command::new(env!("CARGO_BIN_EXE_tunnel"))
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
    let mut args: Vec<String> = [
        "--mesh",
        mesh.to_str().unwrap(),
        "--axis",
        axis.to_str().unwrap(),
    ]
    .map(String::from)
    .to_vec();
    args.extend(fly_line.split_whitespace().map(String::from));
    (dir, args)
}

/// Removes the fly line's `--branch B` from `args` (the course alone, as `tunnel sim`
/// takes it).
fn without_branch(args: &mut Vec<String>) {
    if let Some(i) = args.iter().position(|a| a == "--branch") {
        args.drain(i..i + 2);
    }
}

/// The route's `fly` arguments at 3 m/s on `estimator`, with an executive
/// configuration choosing `route` (`[junction] branch`) in place of the fly
/// line's `--branch`.
fn network(name: &str, preset: &str, route_name: &str, estimator: &str) -> (PathBuf, Vec<String>) {
    let (dir, mut args) = route(name, preset, route_name);
    without_branch(&mut args);
    let config = dir.join("exec.toml");
    std::fs::write(&config, format!("[junction]\nbranch = \"{route_name}\"\n")).unwrap();
    args.extend(["--speed", "3", "--estimator", estimator, "--config"].map(String::from));
    args.push(config.to_str().unwrap().to_string());
    (dir, args)
}

fn assert_took_its_route(name: &str, preset: &str, route: &str, estimator: &str) {
    assert_took_its_route_flying(name, preset, route, estimator, &[]);
}

/// As [`assert_took_its_route`], with `extra` arguments to `tunnel fly`.
fn assert_took_its_route_flying(
    name: &str,
    preset: &str,
    route: &str,
    estimator: &str,
    extra: &[&str],
) {
    let (dir, args) = network(name, preset, route, estimator);
    let mut args: Vec<&str> = args.iter().map(String::as_str).collect();
    args.extend_from_slice(extra);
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

/// The route flown at noise seed `seed`, within 60 s.
fn assert_took_its_route_at_seed(
    name: &str,
    preset: &str,
    route: &str,
    estimator: &str,
    seed: &str,
) {
    let extra = ["--seed", seed, "--max-time", "60"];
    assert_took_its_route_flying(name, preset, route, estimator, &extra);
}

#[test]
fn at_a_t_junction_the_left_branch_is_taken_when_chosen() {
    assert_took_its_route("t-left", "t", "left", "cnn");
}

#[test]
fn at_a_t_junction_the_right_branch_is_taken_when_chosen() {
    assert_took_its_route("t-right", "t", "right", "cnn");
}

#[test]
fn the_fly_line_gen_prints_takes_the_route_s_branch() {
    let (dir, mut args) = route("t-right-line", "t", "right");
    assert!(
        args.windows(2).any(|w| w == ["--branch", "right"]),
        "{args:?}"
    );
    args.extend(["--speed", "3"].map(String::from));
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let r = fly("t-right-line", &args);
    assert_eq!(r["completed"], true, "{r:#}");
    assert_eq!(r["collisions"], 0, "{r:#}");
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn a_dead_end_is_stopped_before_and_the_flight_ends_there() {
    // The rings see the cap about 1.5 m ahead in this 2 m tunnel: the stop
    // holds from 2 m/s (RESULTS.md, "Stopping before walls").
    let (dir, mut args) = route("dead-end", "dead-end", "straight");
    args.extend(["--speed", "2", "--max-time", "60"].map(String::from));
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let (status, r) = common::fly_to_its_end("dead-end", &args);
    assert!(!status.success(), "a dead end is not the end of the route");
    assert_eq!(r["collisions"], 0, "{r:#}");
    assert_eq!(r["ended_by"], "stopped before a wall", "{r:#}");
    assert_eq!(r["completed"], false, "{r:#}");
    std::fs::remove_dir_all(dir).ok();
}

/// A UAV started 57° off the axis of a plain passage sees the passage behind
/// it beside its nose, as an opening on that side. With that side's branch
/// chosen, the turn into it flew the UAV back (-8.9 m in 10 s on the CNN,
/// -0.7 m on the geometric estimator): an opening behind the heading of
/// travel is no branch, and the UAV turns onto the axis and flies on.
#[test]
fn a_start_yawed_off_the_axis_does_not_take_the_passage_behind_for_a_branch() {
    let (dir, args) = route("yawed-start", "dead-end", "straight");
    let course = &args[..4]; // --mesh M --axis A
    for (estimator, start, branch) in [
        ("cnn", "10,0,0,1.0", "left"),
        ("geometric", "10,0,0,-1.0", "right"),
    ] {
        let name = format!("yawed-start-{estimator}");
        let start = format!("--start={start}");
        let mut fly_args: Vec<&str> = course.iter().map(String::as_str).collect();
        fly_args.extend([start.as_str(), "--distance", "20", "--max-time", "12"]);
        fly_args.extend(["--estimator", estimator, "--branch", branch]);
        let r = fly(&name, &fly_args);
        assert_eq!(r["completed"], true, "{estimator}: {r:#}");
        assert_eq!(r["collisions"], 0, "{r:#}");
        assert!(r["distance_m"].as_f64().unwrap() >= 19.9, "{r:#}");
    }
    std::fs::remove_dir_all(dir).ok();
}

/// A `tunnel branch` timeout that no clock holds is refused, not a panic.
#[test]
fn a_branch_timeout_beyond_a_day_is_refused() {
    common::assert_refused(
        &[
            "branch",
            "left",
            "--prefix",
            "junction-timeout",
            "--timeout",
            "1e30",
        ],
        "--timeout must be a positive number of seconds up to 86400",
    );
}

#[test]
fn at_a_crossing_straight_on_is_kept() {
    assert_took_its_route("x-straight", "x", "straight", "cnn");
}

#[test]
fn with_the_geometric_estimator_the_left_branch_of_a_t_is_taken() {
    assert_took_its_route("t-left-geometric", "t", "left", "geometric");
}

#[test]
fn through_a_chamber_the_uav_does_not_enter_the_pocket_ahead_at_speed() {
    // The pocket leaves the chamber's far wall 30° left of ahead and ends
    // 15 m in: after the junction the UAV flies no faster than the rings can
    // stop from, and takes the passage on.
    assert_took_its_route("chamber-ahead", "chamber-ahead", "straight", "cnn");
}

#[test]
fn in_a_chamber_a_cnn_reading_the_pocket_as_the_passage_does_not_steer() {
    // Near the far wall the fit is invalid and the CNN alone reads the
    // pocket 30° left as the passage: the section rotated by its ψd drew the
    // UAV into the pocket (noise seed 2, to the pocket's end at 73 m). Past
    // the chamber's mouth the heading of travel stands in for it.
    assert_took_its_route_at_seed("chamber-ahead-2", "chamber-ahead", "straight", "cnn", "2");
}

#[test]
fn past_a_chamber_the_uav_is_centred_and_flies_on_at_the_speed_it_can_stop_from() {
    // Out of the chamber 0.6 m high in the exit, the top ring met the
    // ceiling within 1.3 m, less when pitched: the speed the rings can stop
    // from fell to 0 and back each second (noise seed 4: the 60 s limit at
    // 87 m of 106). Past a junction the UAV is held at C's centre, and a
    // braking pitch no longer shortens the sight an earlier scan had.
    assert_took_its_route_at_seed("chamber-4", "chamber", "straight", "cnn", "4");
}

#[test]
fn at_a_chamber_s_exit_seen_off_its_axis_the_uav_centres_and_flies_on() {
    // Noise seed 2 on the multi-scan estimate: 0.9 m right of the exit's
    // axis, the rings' corridor met the chamber's far wall beside the mouth
    // and the stop hovered, which commands no centring: at rest there for
    // 3 s, the flight ended at 60 m of 106. With C's centre outside the
    // corridor the stop now holds forward flight only while the UAV centres.
    assert_took_its_route_at_seed(
        "chamber-multi-scan-2",
        "chamber",
        "straight",
        "multi_scan",
        "2",
    );
}

#[test]
fn at_a_fork_the_geometric_estimator_never_turns_back() {
    // Slowed after the fork, its fits of both passages turned the heading
    // round scan by scan until it was held within 100° of the entry heading.
    assert_took_its_route("y-right-geometric", "y", "right", "geometric");
}

#[test]
fn from_a_fork_s_septum_the_geometric_estimator_turns_along_the_branch() {
    // Stopped at the septum (noise seed 2), the 30° branch opens abreast: the
    // turn was chosen 90° left, its openings held the heading 60° across the
    // branch, and the UAV flew it sideways, turned back and was at 63 m at the
    // time limit. A fit of the branch beside the way in now turns it along.
    assert_took_its_route_at_seed("y-left-geometric-2", "y", "left", "geometric", "2");
}

#[test]
fn a_gallery_turned_into_at_its_first_scan_keeps_the_way_in_as_its_entry() {
    // The 45° gallery turned into at the first scan that saw it (noise seed
    // 1): its view dropped out for a scan, the entry heading was forgotten
    // and retaken on the branch's, and the bound of 100° from it let a fit of
    // the passage behind turn the UAV back (−4 m).
    assert_took_its_route_at_seed(
        "g45-left-geometric-1",
        "gallery-45",
        "left",
        "geometric",
        "1",
    );
}

#[test]
fn at_a_fork_s_septum_a_section_narrow_across_the_branch_does_not_hold_the_uav() {
    // Noise seed 4 on the multi-scan estimate: stopped at the septum with the
    // branch's heading 83° left of the nose, the section across it was
    // narrower than the UAV, and Hover (`NARROW`) kept the nose from turning
    // until the time limit. While turning it is only a stop.
    assert_took_its_route_at_seed("y-left-multi-scan-4", "y", "left", "multi_scan", "4");
}

#[test]
fn with_the_geometric_estimator_a_chamber_is_flown_through() {
    // Its fit goes invalid at the chamber's mouth before the openings are
    // seen: the UAV coasts on the heading of travel instead of hovering there.
    assert_took_its_route("chamber-geometric", "chamber", "straight", "geometric");
}

#[test]
fn at_the_90_degree_gallery_the_cnn_is_not_held_by_a_stop_its_pitch_made() {
    // Braking at the mouth pitches the nose up and the rings' reach falls
    // as if a wall came; hovering, the reach grows back, and the stop ends.
    assert_took_its_route("g90-left", "gallery-90", "left", "cnn");
}

#[test]
fn with_the_multi_scan_estimate_the_90_degree_gallery_s_left_branch_is_taken() {
    // The same mouth on the multi-scan estimate, gated against the scans
    // the mouth skews.
    assert_took_its_route("g90-left-multi-scan", "gallery-90", "left", "multi_scan");
}

#[test]
fn a_branch_commanded_on_the_bus_is_taken_by_a_running_executive() {
    let (dir, mut course) = route("bus-left", "t", "left");
    without_branch(&mut course);
    let prefix = format!("junction-branch-{}", std::process::id());
    // Configured straight on: at a T that ends in a wall (it hovers there).
    let config = dir.join("exec.toml");
    std::fs::write(
        &config,
        "[control]\nvmax_mps = 3.0\nvmin_mps = 3.0\n[health]\ndegraded_speed_mps = 3.0\n",
    )
    .unwrap();
    let summary = dir.join("exec-summary.json");
    let mut exec = spawn(&[
        "exec",
        "--prefix",
        &prefix,
        "--release",
        "data",
        "--config",
        config.to_str().unwrap(),
        "--summary",
        summary.to_str().unwrap(),
    ]);
    // The planner's choice, taken by the executive before the plant flies,
    // once it waits for the plant's first scan.
    std::thread::sleep(Duration::from_secs(2));
    let started = Instant::now();
    let out = loop {
        let out = Command::new(env!("CARGO_BIN_EXE_tunnel"))
            .args(["branch", "left", "--prefix", &prefix, "--timeout", "20"])
            .output_within(MINUTE);
        if out.status.success() || started.elapsed() > Duration::from_secs(20) {
            break out;
        }
    };
    let said = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success() && said.contains("taken by"),
        "{said}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // The plant starts well after the planner's process has ended: the
    // executive took the command while it was still offered, before any frame
    // (left in its queue, it was not received once the tool had ended).
    std::thread::sleep(Duration::from_secs(1));
    let record = dir.join("flight.json");
    let mut sim: Vec<&str> = vec!["sim", "--prefix", &prefix, "--max-time", "60"];
    sim.extend(course.iter().map(String::as_str));
    sim.extend(["--record", record.to_str().unwrap()]);
    let mut plant = spawn(&sim);
    wait_within(&mut plant.0, FLIGHT, "the plant");
    let text = std::fs::read_to_string(&record).expect("the plant wrote its record");
    let flight: serde_json::Value = serde_json::from_str(&text).unwrap();
    let r = &flight["report"];
    // Completed only at the end of the left branch's axis.
    assert_eq!(r["completed"], true, "{r:#}");
    assert_eq!(r["collisions"], 0, "{r:#}");
    // Stopped by SIGINT: a planner that came and went, a plant that ended and
    // the signal waking the executive's wait are no IPC errors.
    // SAFETY: kill(2) on our own child's pid.
    unsafe { libc::kill(exec.0.id() as i32, libc::SIGINT) };
    wait_within(&mut exec.0, FLIGHT, "the executive");
    let text = std::fs::read_to_string(&summary).expect("the executive wrote its summary");
    let s: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(s["summary"]["ipc_errors"], 0, "{:#}", s["summary"]);
    std::fs::remove_dir_all(dir).ok();
}
