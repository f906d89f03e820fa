//! `tunnel noise`: a short run writes consistent figures, bad arguments are clear errors.

use std::process::Command;

fn tunnel() -> Command {
    Command::new(env!("CARGO_BIN_EXE_tunnel"))
}

#[test]
fn a_short_run_reports_rates_that_shrink_with_the_threshold() {
    let path = std::env::temp_dir().join(format!("tunnel-noise-{}.json", std::process::id()));
    let out = tunnel()
        .args(["noise", "--duration", "0.5", "--busy-ms", "5", "--report"])
        .arg(&path)
        .output()
        .expect("run tunnel noise");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("charged to the thread"), "{stdout}");
    let r: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&path).expect("report")).expect("json");
    let _ = std::fs::remove_file(&path);
    // 30 frames of 5 ms in 0.5 s.
    let busy = r["busy_s"].as_f64().expect("busy_s");
    assert!((0.1..0.5).contains(&busy), "busy {busy} s");
    let rates = r["rates"].as_array().expect("rates");
    assert_eq!(rates.len(), 5);
    for pair in rates.windows(2) {
        for key in ["interruptions_per_busy_s", "charged_per_busy_s"] {
            assert!(
                pair[1][key].as_f64() <= pair[0][key].as_f64(),
                "{key} grows with the threshold"
            );
        }
    }
    for row in rates {
        assert!(row["charged_per_busy_s"].as_f64() <= row["interruptions_per_busy_s"].as_f64());
    }
    assert!(r["max_charged_us"].as_f64() <= r["max_interruption_us"].as_f64());
}

#[test]
fn bad_arguments_are_clear_errors() {
    for (args, message) in [
        (&["noise", "--duration", "0"][..], "--duration"),
        (&["noise", "--busy-ms", "20"][..], "--busy-ms"),
        (&["noise", "--busy-ms", "nan"][..], "--busy-ms"),
    ] {
        let out = tunnel().args(args).output().expect("run tunnel noise");
        assert!(!out.status.success(), "{args:?} succeeded");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(message), "{args:?}: {err}");
    }
}
