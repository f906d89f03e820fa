//! Every executive configuration shipped in `configs/` (quoted by README and
//! the scripts) and the package's `deploy/` files load and validate, and set
//! what their comments promise.

mod common;

use common::bounded::{FLIGHT, Within};
use std::path::Path;

use tunnel_bridge::file::BridgeFile;
use tunnel_executive::config::Config;

fn load(name: &str) -> Config {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("configs")
        .join(name);
    Config::from_file(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

#[test]
fn every_shipped_config_loads() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs");
    let mut n = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            let cfg =
                Config::from_file(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            cfg.validate()
                .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            n += 1;
        }
    }
    assert!(n >= 2, "only {n} configs in {}", dir.display());
    // The package's own (`deploy/`, installed as /etc/tunnel/tunnel.toml).
    let deployed = Path::new(env!("CARGO_MANIFEST_DIR")).join("deploy/tunnel.toml");
    let cfg = Config::from_file(&deployed).unwrap_or_else(|e| panic!("deploy/tunnel.toml: {e}"));
    cfg.validate().unwrap();
    assert!(cfg.rt.required && cfg.ipc.root_path.is_some());
    // The bridge's, read by the code `tunnel bridge --config` runs, on the executive's bus.
    let bridge = BridgeFile::read(&deployed.with_file_name("bridge.toml")).unwrap();
    assert_eq!(bridge.ipc.prefix.as_ref(), Some(&cfg.ipc.prefix));
    assert_eq!(bridge.ipc.root_path.as_ref(), cfg.ipc.root_path.as_ref());
}

#[test]
fn rt_configs_ask_for_fifo_pinning_and_locked_memory() {
    for name in ["certify.toml", "fly-rt.toml"] {
        let rt = load(name).rt;
        assert_eq!(
            (rt.priority, rt.cpu, rt.mlockall),
            (Some(80), Some(1), true),
            "{name}"
        );
        // Best effort on machines without the privilege or the CPU.
        assert!(!rt.required, "{name}");
    }
    assert!(load("certify.toml").frame.align_to_scan);
}

#[test]
fn the_executive_refuses_an_out_of_range_configuration_naming_the_key() {
    let dir = std::env::temp_dir().join(format!("tunnel-configs-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for (name, text, key) in [
        ("kp.toml", "[attitude]\nkp = nan\n", "attitude.kp"),
        (
            "stale.toml",
            "[health]\nstale_scan_frames = 4294967295\n",
            "health.stale_scan_frames",
        ),
        (
            "disagree.toml",
            "[health]\ndisagree_rad = 1e9\n",
            "health.disagree_rad",
        ),
        (
            "dt.toml",
            "[control]\nmax_dt_s = 0.001\n",
            "control.max_dt_s",
        ),
        (
            "section.toml",
            "[section]\nmax_gap_bins = 360\n",
            "section.max_gap_bins",
        ),
    ] {
        let path = dir.join(name);
        std::fs::write(&path, text).unwrap();
        // Were it accepted, one time-triggered frame would run and exit.
        let prefix = format!("configs-test/{}/{name}", std::process::id()).replace(".toml", "");
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_tunnel"))
            .arg("exec")
            .arg("--config")
            .arg(&path)
            .args(["--frames", "1", "--release", "time", "--prefix", &prefix])
            .output_within(FLIGHT);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{name} was accepted");
        assert!(stderr.contains(&format!("{key}: ")), "{name}: {stderr}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
