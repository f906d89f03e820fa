//! `tunnel preflight` on this machine: every check prints its line, a reachable and an
//! unreachable sensor are told apart, weights that are not their manifest's fail, and
//! the exit status is non-zero exactly when a required check fails.

mod common;

use common::bounded::{FLIGHT, Within};
use std::net::TcpListener;
use std::path::Path;
use std::process::{Command, Output};

const CHECKS: [&str; 12] = [
    "kernel",
    "isolated-cpu",
    "irq-affinity",
    "rt-priority",
    "memlock",
    "clock-source",
    "weights",
    "lidar-top",
    "lidar-bottom",
    "autopilot",
    "bus-root",
    "noise",
];

/// Runs `tunnel preflight` with `config` and the given addresses (no environment defaults).
fn preflight(config: &Path, top: &str, bottom: &str, fc: &str) -> Output {
    Command::new(env!("CARGO_BIN_EXE_tunnel"))
        .args(["preflight", "--noise-s", "0.5", "--config"])
        .arg(config)
        .args(["--lidar-top", top, "--lidar-bottom", bottom, "--fc", fc])
        .env_remove("TUNNEL_LIDAR_TOP")
        .env_remove("TUNNEL_LIDAR_BOTTOM")
        .env_remove("TUNNEL_FC")
        .output_within(FLIGHT)
}

/// The status word (PASS, FAIL, WARN) and kind of each check's line.
fn statuses(out: &Output) -> Vec<(String, String, String)> {
    let stdout = String::from_utf8_lossy(&out.stdout);
    CHECKS
        .iter()
        .map(|name| {
            let line = stdout
                .lines()
                .find(|l| l.split_whitespace().nth(1) == Some(name))
                .unwrap_or_else(|| panic!("no line for {name} in:\n{stdout}"));
            let w: Vec<&str> = line.split_whitespace().collect();
            (name.to_string(), w[0].to_string(), w[2].to_string())
        })
        .collect()
}

fn status_of<'a>(s: &'a [(String, String, String)], name: &str) -> &'a str {
    &s.iter().find(|(n, _, _)| n == name).unwrap().1
}

fn write_config(dir: &Path, weights: &Path) -> std::path::PathBuf {
    use std::os::unix::fs::DirBuilderExt;
    let path = dir.join("exec.toml");
    let root = dir.join("bus");
    if !root.exists() {
        std::fs::DirBuilder::new()
            .mode(0o750)
            .create(&root)
            .unwrap();
    }
    let text = format!(
        "[rt]\npriority = 80\ncpu = 1\nmlockall = true\n\n[estimator]\nweights = {:?}\n\n[ipc]\nroot_path = {:?}\n",
        weights.display().to_string(),
        root.display().to_string()
    );
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn preflight_reports_every_check_and_fails_on_a_required_one() {
    let dir = std::env::temp_dir().join(format!("tunnel-preflight-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let shipped = Path::new(env!("CARGO_MANIFEST_DIR")).join("models/weights");
    let config = write_config(&dir, &shipped.join("yaw_cnn.safetensors"));
    // A listening "sensor" and "autopilot", and a port nobody listens on.
    let open = TcpListener::bind("127.0.0.1:0").unwrap();
    let closed = TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap();
    let open_addr = open.local_addr().unwrap().to_string();
    let out = preflight(
        &config,
        &open_addr,
        &closed.to_string(),
        &format!("tcpout:{open_addr}"),
    );
    let s = statuses(&out);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(status_of(&s, "lidar-top"), "PASS", "{stdout}");
    assert_eq!(status_of(&s, "lidar-bottom"), "FAIL", "{stdout}");
    assert_eq!(status_of(&s, "autopilot"), "PASS", "{stdout}");
    assert_eq!(status_of(&s, "weights"), "PASS", "{stdout}");
    assert_eq!(status_of(&s, "bus-root"), "PASS", "{stdout}");
    // The kernel line says what the kernel is.
    let rt = std::fs::read_to_string("/sys/kernel/realtime").is_ok_and(|v| v.trim() == "1");
    assert_eq!(status_of(&s, "kernel"), if rt { "PASS" } else { "FAIL" });
    // Required failures are FAIL, recommended ones WARN, each failure with its fix.
    for (name, status, kind) in &s {
        assert!(
            matches!(status.as_str(), "PASS" | "FAIL" | "WARN"),
            "{name}: {status}"
        );
        assert_eq!(
            status == "WARN",
            kind == "recommended" && status != "PASS",
            "{name}"
        );
    }
    let failures = s.iter().filter(|(_, st, _)| st != "PASS").count();
    assert_eq!(stdout.matches("fix: ").count(), failures, "{stdout}");
    // lidar-bottom is required and failed.
    assert_eq!(out.status.code(), Some(1), "{stdout}");

    // Weights whose bytes are not their manifest's fail (the manifest copied beside).
    let bad = dir.join("yaw_cnn.safetensors");
    let mut bytes = std::fs::read(shipped.join("yaw_cnn.safetensors")).unwrap();
    let last = bytes.len() - 1;
    bytes[last] ^= 1;
    std::fs::write(&bad, bytes).unwrap();
    std::fs::copy(shipped.join("yaw_cnn.json"), dir.join("yaw_cnn.json")).unwrap();
    let config = write_config(&dir, &bad);
    let out = preflight(
        &config,
        &open_addr,
        &open_addr,
        &format!("tcpout:{open_addr}"),
    );
    let s = statuses(&out);
    assert_eq!(status_of(&s, "weights"), "FAIL");
    assert_eq!(status_of(&s, "lidar-bottom"), "PASS");
    assert_eq!(out.status.code(), Some(1));
    let _ = std::fs::remove_dir_all(&dir);
}
