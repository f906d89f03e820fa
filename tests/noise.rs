//! `tunnel noise`: a short run writes consistent figures, bad arguments are clear errors.

use std::process::Command;

fn tunnel() -> Command {
    Command::new(env!("CARGO_BIN_EXE_tunnel"))
}

/// Runs `tunnel noise` with `args` and a `--report` of its own, asserts that it succeeded,
/// and returns its standard output and the report.
fn noise_report(name: &str, args: &[&str]) -> (String, serde_json::Value) {
    let path = std::env::temp_dir().join(format!("tunnel-{name}-{}.json", std::process::id()));
    let out = tunnel()
        .arg("noise")
        .args(args)
        .arg("--report")
        .arg(&path)
        .output()
        .expect("run tunnel noise");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let r = serde_json::from_slice(&std::fs::read(&path).expect("report")).expect("json");
    let _ = std::fs::remove_file(&path);
    (String::from_utf8_lossy(&out.stdout).into_owned(), r)
}

#[test]
fn a_short_run_reports_rates_that_shrink_with_the_threshold() {
    let (stdout, r) = noise_report("noise", &["--duration", "0.5", "--busy-ms", "5"]);
    assert!(stdout.contains("charged to the thread"), "{stdout}");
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
        (&["noise", "--trace-irqs"][..], "--cpu"),
        (&["noise", "--cpu", "99"][..], "--cpu 99"),
        (&["noise", "--priority", "0"][..], "--priority 0"),
    ] {
        let out = tunnel().args(args).output().expect("run tunnel noise");
        assert!(!out.status.success(), "{args:?} succeeded");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(message), "{args:?}: {err}");
    }
}

/// The one test that uses tracefs (`.ci/run` mounts it): the attribution covers the longest
/// charged interruptions, and the kernel's tracing state is put back afterwards.
#[test]
fn traced_run_attributes_guest_interrupt_time_and_restores_tracing() {
    let tracefs = std::path::Path::new("/sys/kernel/tracing");
    let read = |f: &str| std::fs::read_to_string(tracefs.join(f)).expect("tracefs readable");
    let before = (
        read("trace_clock"),
        read("tracing_on"),
        read("events/irq/enable"),
    );
    let (stdout, r) = noise_report(
        "noise-trace",
        &[
            "--duration",
            "1",
            "--busy-ms",
            "8",
            "--cpu",
            "0",
            "--trace-irqs",
        ],
    );
    let att = r["attribution"].as_array().expect("attribution");
    assert!(att.len() <= 32);
    let mut last = u64::MAX;
    for a in att {
        let (wall, charged, guest) = (
            a["wall_ns"].as_u64().expect("wall"),
            a["charged_ns"].as_u64().expect("charged"),
            a["guest_irq_ns"].as_u64().expect("guest"),
        );
        assert!(
            charged > 20_000 && charged <= last,
            "most charged first, over the threshold"
        );
        assert!(guest <= wall, "{a}");
        let handlers = a["handlers"].as_array().expect("handlers");
        assert!(
            guest == 0 || !handlers.is_empty(),
            "guest time needs a handler: {a}"
        );
        last = charged;
    }
    assert!(stdout.contains("guest interrupt handlers ran"), "{stdout}");
    let now = || {
        (
            read("trace_clock"),
            read("tracing_on"),
            read("events/irq/enable"),
        )
    };
    assert_eq!(now(), before);

    // Stopped by a signal midway: it stops at once and still restores tracing.
    let run = tunnel()
        .args(["noise", "--duration", "20", "--cpu", "0", "--trace-irqs"])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("run tunnel noise");
    std::thread::sleep(std::time::Duration::from_millis(1500));
    let start = std::time::Instant::now();
    // SAFETY: kill(2) on this test's own child.
    unsafe { libc::kill(run.id() as i32, libc::SIGINT) };
    let out = run.wait_with_output().expect("wait for tunnel noise");
    assert!(
        start.elapsed() < std::time::Duration::from_secs(3),
        "ran on"
    );
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("stopped by a signal"), "{err}");
    assert_eq!(now(), before, "tracing left as the interrupted run set it");
}
