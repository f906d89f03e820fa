//! Helpers shared by the end-to-end tests of the `tunnel` command line.

#![allow(dead_code)]

pub mod bounded;
pub mod json;
pub mod noise;
pub mod proc;

use bounded::Within;

/// `tunnel sim` arguments: the straight scenario's plant on `prefix` for
/// `max_time_s` simulated seconds.
pub fn straight_plant_args<'a>(prefix: &'a str, max_time_s: &'a str) -> [&'a str; 7] {
    [
        "sim",
        "--scenario",
        "straight",
        "--prefix",
        prefix,
        "--max-time",
        max_time_s,
    ]
}

/// `tunnel fly ARGS --report R`, which must succeed; the report as JSON (`name` keeps the
/// report file of parallel tests apart).
pub fn fly(name: &str, args: &[&str]) -> serde_json::Value {
    let (status, report) = fly_to_its_end(name, args);
    assert!(status.success(), "tunnel fly {args:?} failed:\n{report:#}");
    report
}

/// `tunnel fly ARGS --report R`, which may end without completing (a crash, the time
/// limit): its exit status and report.
pub fn fly_to_its_end(name: &str, args: &[&str]) -> (std::process::ExitStatus, serde_json::Value) {
    let report =
        std::env::temp_dir().join(format!("tunnel-e2e-{}-{name}.json", std::process::id()));
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_tunnel"))
        .arg("fly")
        .args(args)
        .arg("--report")
        .arg(&report)
        .output_within(bounded::FLIGHT);
    let text = std::fs::read_to_string(&report).unwrap_or_else(|e| {
        panic!(
            "tunnel fly {args:?} wrote no report ({e}): {}\n{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        )
    });
    std::fs::remove_file(&report).ok();
    (
        out.status,
        serde_json::from_str(&text).expect("report is JSON"),
    )
}

/// A straight flight with two UST-10LX 10 ms apart on the geometric estimator.
pub fn fly_ust10lx(name: &str, args: &[&str]) -> serde_json::Value {
    let mut all = vec![
        "--scenario",
        "straight",
        "--speed",
        "3",
        "--lidar",
        "ust10lx",
    ];
    all.extend(["--lidar-phase-ms", "10", "--estimator", "geometric"]);
    all.extend_from_slice(args);
    fly(name, &all)
}

/// Runs `tunnel ARGS` and checks it fails with `expect` in its error output.
pub fn assert_refused(args: &[&str], expect: &str) {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_tunnel"))
        .args(args)
        .output_within(bounded::MINUTE);
    assert!(!out.status.success(), "{args:?} succeeded");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains(expect), "{args:?}: {err}");
}

/// `tunnel gen ARGS --out MESH --axis AXIS`, which must succeed.
pub fn gen_tunnel(args: &[&str], mesh: &std::path::Path, axis: &std::path::Path) {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_tunnel"))
        .arg("gen")
        .args(args)
        .arg("--out")
        .arg(mesh)
        .arg("--axis")
        .arg(axis)
        .output_within(bounded::MINUTE);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// A straight 2 m tunnel written by `tunnel gen` into a fresh folder named
/// after `name`: (mesh, axis).
pub fn generated_straight(name: &str) -> (std::path::PathBuf, std::path::PathBuf) {
    let dir = std::env::temp_dir().join(format!("tunnel-e2e-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (mesh, axis) = (dir.join("t.obj"), dir.join("t.csv"));
    gen_tunnel(&["--shape", "straight", "--radius", "2"], &mesh, &axis);
    (mesh, axis)
}
