//! `tunnel eval-yaw` on the paper's bent tunnel, shortened: the report has
//! every figure the issue names, with values that can only come from a run.
//! (Needs the `training` feature, which the subcommand comes with.)

#![cfg(feature = "training")]

mod common;

use common::bounded::{FLIGHT, Within};
use common::generated_straight;
use std::ffi::OsStr;
use std::process::{Command, Output};

/// Runs `tunnel eval-yaw` with `args` and asserts that it succeeded.
fn eval_yaw<S: AsRef<OsStr>>(args: impl IntoIterator<Item = S>) -> Output {
    let out = Command::new(env!("CARGO_BIN_EXE_tunnel"))
        .arg("eval-yaw")
        .args(args)
        .output_within(FLIGHT);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// The JSON report `tunnel eval-yaw --report` wrote at `path`.
fn read_report(path: &std::path::Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(path).expect("report")).expect("json")
}

#[test]
fn a_short_bent_evaluation_reports_both_estimators_and_their_disagreement() {
    let dir = std::env::temp_dir().join(format!("tunnel-eval-yaw-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let (report, plot, csv) = (
        dir.join("eval.json"),
        dir.join("eval.svg"),
        dir.join("eval.csv"),
    );
    eval_yaw([
        "--scenario".as_ref(),
        "bent".as_ref(),
        "--samples".as_ref(),
        "60".as_ref(),
        "--report".as_ref(),
        report.as_os_str(),
        "--plot".as_ref(),
        plot.as_os_str(),
        "--csv".as_ref(),
        csv.as_os_str(),
    ]);
    let r = read_report(&report);
    assert_eq!(r["samples"], 60);
    // The report names the weights it is of: the shipped ones, by their manifest's hash.
    let manifest = concat!(env!("CARGO_MANIFEST_DIR"), "/models/weights/yaw_cnn.json");
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(manifest).unwrap()).unwrap();
    assert_eq!(r["weights_sha256"], manifest["sha256"], "{r:#}");
    assert!(
        r["weights"]
            .as_str()
            .unwrap()
            .ends_with("yaw_cnn.safetensors")
    );
    for key in ["cnn", "geometric", "multi_scan", "cnn_vs_geometric"] {
        let e = &r[key];
        let (rmse, max, bias) = (
            e["rmse_deg"].as_f64().expect("rmse"),
            e["max_abs_deg"].as_f64().expect("max"),
            e["bias_deg"].as_f64().expect("bias"),
        );
        // Real estimates on a smooth held-out tunnel: small but not exact.
        assert!(rmse > 0.0 && rmse < 10.0, "{key}: rmse {rmse}");
        assert!(max >= rmse && bias.abs() <= rmse + 1e-9, "{key}: {e}");
    }
    assert_eq!(r["cnn"]["failures"], 0);
    let svg = std::fs::read_to_string(&plot).expect("plot");
    assert!(svg.contains("<svg") && svg.contains("CNN rmse"));
    // The CSV holds every pose in order along the axis, and the report's CNN
    // figures are computed from exactly those rows.
    let text = std::fs::read_to_string(&csv).expect("csv");
    let mut lines = text.lines();
    assert_eq!(
        lines.next(),
        Some(
            "s_m,truth_rad,roll_rad,pitch_rad,lateral_m,cnn_rad,geometric_rad,cnn_raw_rad,multi_scan_rad,wall_distance_m,geometric_residual_m,gyro_yaw_rad"
        )
    );
    let rows: Vec<Vec<f64>> = lines
        .map(|l| {
            l.split(',')
                .map(|v| {
                    if v.is_empty() {
                        f64::NAN
                    } else {
                        v.parse().expect("number")
                    }
                })
                .collect()
        })
        .collect();
    assert_eq!(rows.len(), 60);
    assert!(
        rows.windows(2).all(|w| w[1][0] > w[0][0]),
        "stations increase"
    );
    let sq: f64 = rows
        .iter()
        .map(|r| (r[5] - r[1]).to_degrees().powi(2))
        .sum();
    let rmse = (sq / 60.0).sqrt();
    let reported = r["cnn"]["rmse_deg"].as_f64().expect("rmse");
    assert!(
        (rmse - reported).abs() < 1e-6,
        "csv {rmse} vs report {reported}"
    );
    // The raw output is the network's own, before the manifest's calibration.
    assert!(
        rows.iter().all(|r| r[7].is_finite()) && rows.iter().any(|r| r[7] != r[5]),
        "cnn_raw_rad is the uncalibrated output"
    );
    // The scan's radius as the executive measures it: about the bent
    // tunnel's 2 m, varying with the pose.
    assert!(
        rows.iter().all(|r| (1.5..3.0).contains(&r[9])) && rows.iter().any(|r| r[9] != rows[0][9]),
        "wall_distance_m is the scan's own"
    );
    // The fit's residual is given wherever the geometric ψd is, and the gyro's
    // yaw is the axis heading plus ψd (plus a small drift), so the poses'
    // axis headings are recovered from it: the bent tunnel turns.
    assert!(
        rows.iter()
            .all(|r| r[6].is_finite() == r[10].is_finite() && (!r[10].is_finite() || r[10] >= 0.0)),
        "geometric_residual_m where geometric_rad is"
    );
    let heading = |r: &Vec<f64>| r[11] - r[1];
    let turned = heading(&rows[59]) - heading(&rows[0]);
    assert!(
        turned.abs() > 0.3,
        "the gyro's yaw follows the bend: {turned}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// The goals on smooth held-out tunnels: the multi-scan estimate within 1.0°
/// RMSE and better than the CNN per scan; the CNN, as the executive reads it,
/// with a slope of 1 ± 0.05 against ψd near zero (the raw network's is about
/// 0.9 there, which is why the output calibration is fitted on smooth walls).
#[test]
fn on_smooth_held_out_tunnels_the_multi_scan_is_within_a_degree_and_the_cnn_has_slope_one() {
    let dir = std::env::temp_dir().join(format!("tunnel-eval-multi-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    for scenario in ["bent", "double-s"] {
        let path = dir.join(format!("{scenario}.json"));
        eval_yaw([
            "--scenario".as_ref(),
            scenario.as_ref(),
            "--report".as_ref(),
            path.as_os_str(),
        ]);
        let r = read_report(&path);
        let rmse = |key: &str| r[key]["rmse_deg"].as_f64().expect("rmse");
        assert_eq!(r["multi_scan"]["failures"], 0, "{scenario}");
        assert!(
            rmse("multi_scan") <= 1.0 && rmse("multi_scan") < rmse("cnn"),
            "{scenario}: multi-scan {}°, CNN {}°",
            rmse("multi_scan"),
            rmse("cnn")
        );
        let slope_small = |key: &str| r[key]["slope_small"].as_f64().expect("slope");
        assert!(
            (slope_small("cnn") - 1.0).abs() <= 0.05,
            "{scenario}: CNN slope near zero {} (raw {})",
            slope_small("cnn"),
            slope_small("cnn_raw")
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// On a network the report splits the poses near its junctions from the
/// rest; a crossing's openings are where the CNN errs most.
#[test]
fn a_network_evaluation_reports_the_error_near_junctions_apart() {
    let dir = std::env::temp_dir().join(format!("tunnel-eval-net-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let path = dir.join("x.json");
    eval_yaw([
        "--network".as_ref(),
        "x".as_ref(),
        "--route".as_ref(),
        "straight".as_ref(),
        "--samples".as_ref(),
        "300".as_ref(),
        "--report".as_ref(),
        path.as_os_str(),
    ]);
    let r = read_report(&path);
    let (near, away) = (&r["near_junctions"], &r["away_from_junctions"]);
    let poses = |e: &serde_json::Value| e["poses"].as_u64().expect("poses");
    assert!(poses(near) > 20 && poses(away) > 100, "{r:#}");
    assert_eq!(poses(near) + poses(away), 300);
    let rmse = |e: &serde_json::Value, key: &str| e[key]["rmse_deg"].as_f64().expect("rmse");
    assert!(
        rmse(near, "cnn") > 2.0 * rmse(away, "cnn"),
        "near {}° away {}°",
        rmse(near, "cnn"),
        rmse(away, "cnn")
    );
    // A tube has no junctions to split by.
    let tube = dir.join("bent.json");
    eval_yaw([
        "--scenario".as_ref(),
        "bent".as_ref(),
        "--samples".as_ref(),
        "20".as_ref(),
        "--report".as_ref(),
        tube.as_os_str(),
    ]);
    let t = read_report(&tube);
    assert!(t["near_junctions"].is_null() && t["away_from_junctions"].is_null());
    let _ = std::fs::remove_dir_all(&dir);
}

/// On the rough tunnel the estimators follow the passage as built better than the
/// generator's smooth axis; `--label passage` needs a generated tunnel.
#[test]
fn the_passage_label_is_closer_to_both_estimators_on_the_rough_tunnel() {
    let dir = std::env::temp_dir().join(format!("tunnel-eval-passage-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let run = |label: &str| -> serde_json::Value {
        let path = dir.join(format!("{label}.json"));
        eval_yaw([
            "--scenario".as_ref(),
            "rough-triple-s".as_ref(),
            "--samples".as_ref(),
            "400".as_ref(),
            "--label".as_ref(),
            label.as_ref(),
            "--report".as_ref(),
            path.as_os_str(),
        ]);
        read_report(&path)
    };
    let (axis, passage) = (run("axis"), run("passage"));
    assert_eq!(
        (axis["label"].as_str(), passage["label"].as_str()),
        (Some("axis"), Some("passage"))
    );
    for key in ["cnn", "geometric"] {
        let (a, p) = (
            axis[key]["rmse_deg"].as_f64().expect("rmse"),
            passage[key]["rmse_deg"].as_f64().expect("rmse"),
        );
        assert!(p < a - 0.5, "{key}: passage {p}° vs axis {a}°");
    }
    // The estimates are the same; only the label moved.
    assert_eq!(axis["cnn_vs_geometric"], passage["cnn_vs_geometric"]);
    let out = Command::new(env!("CARGO_BIN_EXE_tunnel"))
        .args([
            "eval-yaw", "--mesh", "a.obj", "--axis", "a.csv", "--label", "passage",
        ])
        .output_within(FLIGHT);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--label passage needs --scenario"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn an_axis_that_does_not_run_inside_the_mesh_is_refused() {
    let (mesh, axis) = generated_straight("foreign-axis");
    let dir = mesh.parent().unwrap().to_path_buf();
    let (m, a) = (mesh.to_str().unwrap(), axis.to_str().unwrap());
    // Its own axis is accepted.
    eval_yaw(["--mesh", m, "--axis", a, "--samples", "20"]);
    // The same axis 10 m to the side runs beside the tunnel, not in it.
    let shifted = dir.join("beside.csv");
    let text: String = std::fs::read_to_string(&axis)
        .unwrap()
        .lines()
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
            format!("{},{},{}\n", v[0], v[1] + 10.0, v[2])
        })
        .collect();
    std::fs::write(&shifted, text).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_tunnel"))
        .args(["eval-yaw", "--mesh", m, "--axis", shifted.to_str().unwrap()])
        .output_within(FLIGHT);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("does not run inside the mesh"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}

/// `--roughness` regenerates the scenario's tunnel with other walls (what
/// `scripts/roughness-sweep.sh` sweeps); a roughness the generator refuses is named.
#[test]
fn a_scenario_regenerated_at_another_roughness_is_evaluated_on_those_walls() {
    let dir = std::env::temp_dir().join(format!("tunnel-eval-rough-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let rmse_at = |roughness: &str| {
        let path = dir.join(format!("r{roughness}.json"));
        eval_yaw([
            "--scenario".as_ref(),
            "rough-triple-s".as_ref(),
            "--roughness".as_ref(),
            roughness.as_ref(),
            "--samples".as_ref(),
            "200".as_ref(),
            "--report".as_ref(),
            path.as_os_str(),
        ]);
        read_report(&path)["geometric"]["rmse_deg"]
            .as_f64()
            .expect("rmse")
    };
    // The scenario's own walls are roughness 0.4; smooth ones fit a circle.
    let (smooth, own) = (rmse_at("0"), rmse_at("0.4"));
    assert!(smooth < 1.5 && own > 2.0 * smooth, "{smooth}° vs {own}°");
    let out = Command::new(env!("CARGO_BIN_EXE_tunnel"))
        .args([
            "eval-yaw",
            "--scenario",
            "rough-triple-s",
            "--roughness",
            "0.7",
        ])
        .output_within(FLIGHT);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("roughness = 0.7"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// `scripts/filter-bound.py` (docs/notebook/2026-12-13-cnn-on-rough-tunnels.md)
/// reads the CSV as the eval wrote it: its per-scan figures are the report's,
/// its filter at the shipped settings reproduces the executive's multi-scan
/// estimate, and each searched bound is at least as good as what it contains
/// (the α-β grid holds the fixed mix, the Kalman grid the shipped settings).
#[test]
fn the_filter_bound_script_reproduces_the_multi_scan_estimate_from_the_csv() {
    let dir = std::env::temp_dir().join(format!("tunnel-eval-bound-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let (report, csv) = (dir.join("eval.json"), dir.join("eval.csv"));
    eval_yaw([
        "--scenario".as_ref(),
        "bent".as_ref(),
        "--samples".as_ref(),
        "300".as_ref(),
        "--report".as_ref(),
        report.as_os_str(),
        "--csv".as_ref(),
        csv.as_os_str(),
    ]);
    let r = read_report(&report);
    let script = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scripts/filter-bound.py");
    let out = Command::new("python3")
        .arg(&script)
        .arg(&csv)
        .output_within(FLIGHT);
    assert!(
        out.status.success(),
        "filter-bound.py (numpy from tests/requirements.txt, which scripts/test installs): {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    let last = text.lines().last().expect("a figures line");
    let figures: Vec<f64> = last
        .rsplit(": ")
        .next()
        .expect("figures")
        .split(" / ")
        .map(|v| v.trim().parse().expect("a figure"))
        .collect();
    let [cnn, _geometric, multi, mix, alpha_beta, kalman, shipped] = figures[..] else {
        panic!("seven figures: {last}");
    };
    let reported = |key: &str| r[key]["rmse_deg"].as_f64().expect("rmse");
    assert!((cnn - reported("cnn")).abs() < 0.006, "{last}");
    assert!((multi - reported("multi_scan")).abs() < 0.006, "{last}");
    assert!(
        (shipped - multi).abs() < 0.1,
        "the script's filter is the executive's: {last}"
    );
    assert!(
        alpha_beta <= mix + 0.005 && kalman <= shipped + 0.005,
        "{last}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
