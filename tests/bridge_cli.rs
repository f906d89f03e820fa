//! `tunnel bridge` refuses what it cannot run with, naming the reason: a `[bridge]` value
//! out of range, an unknown `[bridge]` key, a missing `--fc`, an unreachable endpoint, a
//! recording into a folder that does not exist (`tunnel lidar` likewise).

mod common;

fn config(name: &str, text: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("tunnel-bridge-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn bad_configurations_and_arguments_are_refused_by_name() {
    let fc = ["bridge", "--fc", "udpout:127.0.0.1:9", "--config"];
    let bad = config("bad.toml", "[bridge]\nmin_rate_hz = 1.0\n");
    common::assert_refused(
        &[&fc[..], &[bad.to_str().unwrap()]].concat(),
        "[bridge] min_rate_hz = 1: must be 2.5..=1000 Hz",
    );
    let unknown = config("unknown.toml", "[bridge]\nhold = 2.0\n");
    common::assert_refused(
        &[&fc[..], &[unknown.to_str().unwrap()]].concat(),
        "unknown field `hold`",
    );
    let typed = config("typed.toml", "[bridge]\nhold_s = \"long\"\n");
    common::assert_refused(&[&fc[..], &[typed.to_str().unwrap()]].concat(), "hold_s");
    let section = config("section.toml", "[frame]\nrate_hz = 60.0\n");
    common::assert_refused(
        &[&fc[..], &[section.to_str().unwrap()]].concat(),
        "unknown field `frame`",
    );
    common::assert_refused(&["bridge"], "--fc");
    common::assert_refused(
        &["bridge", "--fc", "nonsense:1"],
        "cannot connect to the flight controller at \"nonsense:1\"",
    );
    common::assert_refused(
        &["bridge", "--bench", "--duration", "-1"],
        "--duration must be a positive number",
    );
    let nowhere = "/nonexistent-tunnel-folder/wire.mcap";
    let folder = "the folder /nonexistent-tunnel-folder does not exist";
    common::assert_refused(
        &["bridge", "--fc", "udpout:127.0.0.1:9", "--record", nowhere],
        &format!("--record {nowhere}: {folder}"),
    );
    common::assert_refused(
        &[
            "lidar",
            "--mount",
            "top",
            "--addr",
            "127.0.0.1:9",
            "--record",
            nowhere,
        ],
        &format!("--record {nowhere}: {folder}"),
    );
}
