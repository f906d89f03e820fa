//! `tunnel gen`, `tunnel dataset` and `tunnel train` from the command line:
//! what they write, what they record, and what they refuse.

mod common;

use common::assert_refused;
use common::bounded::{FLIGHT, Within};
use std::process::{Command, Output};

fn tunnel(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_tunnel"))
        .args(args)
        .output_within(FLIGHT)
}

fn assert_ok(out: &Output) {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

fn json(path: &std::path::Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn scratch(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("tunnel-e2e-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn gen_writes_obj_and_refuses_another_format() {
    let dir = scratch("gen-format");
    let obj = dir.join("t.obj");
    let out = tunnel(&["gen", "--shape", "curve", "--out", obj.to_str().unwrap()]);
    assert_ok(&out);
    assert!(std::fs::read_to_string(&obj).unwrap().contains("\nf "));
    let stl = dir.join("t.stl");
    assert_refused(
        &["gen", "--shape", "curve", "--out", stl.to_str().unwrap()],
        ".obj",
    );
    assert!(!stl.exists(), "nothing written under the wrong name");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn gen_network_writes_the_route_and_refuses_a_route_it_lacks() {
    let dir = scratch("gen-network");
    let (obj, csv) = (dir.join("g.obj"), dir.join("g.csv"));
    let (o, c) = (obj.to_str().unwrap(), csv.to_str().unwrap());
    let args = [
        "gen",
        "--network",
        "gallery-90",
        "--route",
        "left",
        "--grid-m",
        "0.25",
    ];
    let out = tunnel(&[&args[..], &["--out", o, "--axis", c]].concat());
    let text = String::from_utf8_lossy(&out.stdout);
    assert_ok(&out);
    assert!(
        text.contains("fly: --start=5.000,0.000,0.000,0.000000 --distance"),
        "{text}"
    );
    assert!(
        text.contains("junctions at s (m along the route): 49.6 (Branch)"),
        "{text}"
    );
    assert!(std::fs::read_to_string(&obj).unwrap().contains("\nf "));
    let axis = std::fs::read_to_string(&csv).unwrap();
    let last = axis.lines().last().unwrap();
    assert!(
        last.starts_with("50") && last.contains(",50"),
        "route ends at {last}"
    );
    assert_refused(
        &["gen", "--network", "t", "--route", "straight", "--out", o],
        "its routes are left, right",
    );
    assert_refused(&["gen", "--network", "h", "--out", o], "gallery-45");
    assert_refused(
        &["gen", "--shape", "curve", "--route", "left", "--out", o],
        "--network PRESET",
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[cfg(feature = "training")]
#[test]
fn the_dataset_seed_reaches_the_manifest_of_weights_trained_on_it() {
    let dir = scratch("dataset-seed");
    let data = dir.join("ds");
    let d = data.to_str().unwrap();
    // A larger set written there before left a part this one does not write.
    std::fs::create_dir_all(&data).unwrap();
    let stale = data.join("part-0099.tyaw");
    std::fs::write(&stale, b"TYAW an earlier, larger set").unwrap();
    let out = tunnel(&[
        "dataset",
        "--samples",
        "60",
        "--per-tunnel",
        "30",
        "--seed",
        "7",
        "--out",
        d,
    ]);
    assert_ok(&out);
    let info = json(&data.join("dataset.json"));
    assert_eq!(info["seed"], 7);
    assert_eq!(info["samples"], 60);
    assert_eq!(info["label"], "axis");

    let weights = dir.join("w.safetensors");
    let w = weights.to_str().unwrap();
    let out = tunnel(&[
        "train", "--data", d, "--epochs", "1", "--batch", "16", "--out", w,
    ]);
    assert_ok(&out);
    let manifest = json(&dir.join("w.json"));
    assert_eq!(manifest["training"]["dataset_seed"], 7, "{manifest:#}");
    assert_eq!(manifest["training"]["dataset_samples"], 60, "{manifest:#}");
    assert!(!stale.exists(), "the earlier set's part was removed");

    for (extra, expect) in [
        (["--dataset-seed", "8"], "contradicts"),
        (["--epochs", "0"], "--epochs must be at least 1"),
        (
            ["--lr", "NaN"],
            "the learning rate (--lr) must be in (0, 1]",
        ),
        (
            ["--lr", "-0.001"],
            "the learning rate (--lr) must be in (0, 1]",
        ),
    ] {
        let args = [&["train", "--data", d, "--out", w][..], &extra[..]].concat();
        assert_refused(&args, expect);
    }
    // Outputs are judged before the training: a manifest's name would overwrite the
    // weights, and a folder is no file.
    let json_out = dir.join("w2.json");
    for (out, expect) in [
        (json_out.to_str().unwrap(), "must end in .safetensors"),
        (d, "must end in .safetensors"),
    ] {
        assert_refused(&["train", "--data", d, "--out", out], expect);
    }
    assert!(!json_out.exists());

    // A network set trains beside it as one set, and the manifest names both.
    let networks = dir.join("networks");
    let n = networks.to_str().unwrap();
    let made = ["dataset", "--kind", "networks", "--samples", "40"];
    let out = tunnel(
        &[
            &made[..],
            &["--per-tunnel", "20", "--seed", "7", "--out", n],
        ]
        .concat(),
    );
    assert_ok(&out);
    assert!(String::from_utf8_lossy(&out.stdout).contains("from 2 networks"));
    let info = json(&networks.join("dataset.json"));
    assert_eq!(info["kind"], "networks");
    let both = ["train", "--data", d, "--data", n, "--epochs", "1"];
    let out = tunnel(&[&both[..], &["--batch", "16", "--out", w]].concat());
    assert_ok(&out);
    let manifest = json(&dir.join("w.json"));
    let training = &manifest["training"];
    assert_eq!(training["dataset_samples"], 100, "{manifest:#}");
    assert_eq!(training["dataset_seed"], 7, "{manifest:#}");
    let method = training["method"].as_str().unwrap_or("");
    assert!(
        method.contains("(tunnels, seed 7, 60 samples)")
            && method.contains("(networks, seed 7, 40 samples)"),
        "{method}"
    );
    assert_refused(
        &[&made[..], &["--label", "passage", "--out", n]].concat(),
        "--kind networks takes --label axis only",
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_calibration_records_the_roughness_of_its_poses_and_refuses_a_bad_range() {
    let dir = scratch("calibrate-roughness");
    let weights = dir.join("w.safetensors");
    let shipped = concat!(env!("CARGO_MANIFEST_DIR"), "/models/weights/yaw_cnn");
    std::fs::copy(format!("{shipped}.safetensors"), &weights).unwrap();
    std::fs::copy(format!("{shipped}.json"), dir.join("w.json")).unwrap();
    let w = weights.to_str().unwrap();
    let calibrate = ["calibrate-yaw", "--weights", w, "--samples", "2000"];
    let out = tunnel(
        &[
            &calibrate[..],
            &[
                "--roughness-min",
                "0.1",
                "--roughness-max",
                "0.3",
                "--write",
            ],
        ]
        .concat(),
    );
    assert_ok(&out);
    let cal = &json(&dir.join("w.json"))["calibration"];
    let command = cal["command"].as_str().unwrap_or("");
    assert!(
        command.contains("--roughness-min 0.1 --roughness-max 0.3"),
        "{command}"
    );
    let method = cal["method"].as_str().unwrap_or("");
    assert!(method.contains("--roughness-max 0.3"), "{method}");
    assert_refused(
        &[
            &calibrate[..],
            &["--roughness-min", "0.3", "--roughness-max", "0.1"],
        ]
        .concat(),
        "must satisfy 0 ≤ min ≤ max ≤ 0.5",
    );
    std::fs::remove_dir_all(&dir).ok();
}
