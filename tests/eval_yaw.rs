//! `tunnel eval-yaw` on the paper's bent tunnel, shortened: the report has
//! every figure the issue names, with values that can only come from a run.

use std::process::Command;

#[test]
fn a_short_bent_evaluation_reports_both_estimators_and_their_disagreement() {
    let dir = std::env::temp_dir().join(format!("tunnel-eval-yaw-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let (report, plot) = (dir.join("eval.json"), dir.join("eval.svg"));
    let out = Command::new(env!("CARGO_BIN_EXE_tunnel"))
        .args([
            "eval-yaw",
            "--scenario",
            "bent",
            "--samples",
            "60",
            "--report",
        ])
        .arg(&report)
        .arg("--plot")
        .arg(&plot)
        .output()
        .expect("run tunnel eval-yaw");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let r: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&report).expect("report")).expect("json");
    assert_eq!(r["samples"], 60);
    for key in ["cnn", "geometric", "cnn_vs_geometric"] {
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
    let _ = std::fs::remove_dir_all(&dir);
}
