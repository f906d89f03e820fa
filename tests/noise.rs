//! `tunnel noise`: a short run writes consistent figures, bad arguments are clear errors.

mod common;

use common::bounded::{FLIGHT, Within};
use common::json::{array_at, f64_at, u64_at};
use common::noise::assert_noise_figures;
use std::path::Path;
use std::process::Command;

/// Where the traced test finds tracefs.
const TRACEFS: &str = "/sys/kernel/tracing";

fn tunnel() -> Command {
    Command::new(env!("CARGO_BIN_EXE_tunnel"))
}

/// Runs `tunnel noise` with `args` and a `--report` of its own, asserts that it succeeded,
/// and returns its standard output, the report and how long it ran (wall time, s).
fn noise_report(name: &str, args: &[&str]) -> (String, serde_json::Value, f64) {
    let path = std::env::temp_dir().join(format!("tunnel-{name}-{}.json", std::process::id()));
    let start = std::time::Instant::now();
    let out = tunnel()
        .arg("noise")
        .args(args)
        .arg("--report")
        .arg(&path)
        .output_within(FLIGHT);
    let ran_s = start.elapsed().as_secs_f64();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let r = serde_json::from_slice(&std::fs::read(&path).expect("report")).expect("json");
    let _ = std::fs::remove_file(&path);
    (String::from_utf8_lossy(&out.stdout).into_owned(), r, ran_s)
}

#[test]
fn a_short_run_reports_rates_that_shrink_with_the_threshold() {
    let (stdout, r, ran_s) = noise_report("noise", &["--duration", "0.5", "--busy-ms", "5"]);
    assert!(stdout.contains("charged to the thread"), "{stdout}");
    // 30 frames are released in 0.5 s at 60 Hz; each spins until its first clock read at or
    // past 5 ms. Spinning is wall time, so a preempted frame spins longer, but never longer
    // than the process ran.
    let busy = f64_at(&r, "busy_s");
    assert!(
        busy >= 30.0 * 5e-3 - 1e-9 && busy < ran_s,
        "busy {busy} s in a run of {ran_s} s"
    );
    assert_noise_figures(&r);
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
        let out = tunnel().args(args).output_within(FLIGHT);
        assert!(!out.status.success(), "{args:?} succeeded");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(message), "{args:?}: {err}");
    }
}

/// tracefs, mounted and writable by this process; otherwise the test fails saying what to
/// set up (`scripts/test` does it). Never a skip: a skipped test proves nothing.
fn usable_tracefs() -> &'static Path {
    let root = Path::new(TRACEFS);
    // SAFETY: getuid(2) cannot fail.
    let uid = unsafe { libc::getuid() };
    let needs_root = "tracing interrupt handlers needs root, or tracefs mounted with this uid \
                      (scripts/test mounts it so when it mounts it through sudo)";
    match std::fs::metadata(root.join("trace_clock")) {
        Ok(_) => {}
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => panic!(
            "tracefs is not mounted at {TRACEFS}; this test records interrupt handlers through \
             it: mount it as root (mount -t tracefs nodev {TRACEFS}) or run scripts/test"
        ),
        Err(e) => panic!("{TRACEFS} is not readable by uid {uid} ({e}): {needs_root}"),
    }
    let file = std::ffi::CString::new(format!("{TRACEFS}/tracing_on")).expect("no NUL");
    // SAFETY: access(2) on a NUL-terminated path that outlives the call.
    let writable = unsafe { libc::access(file.as_ptr(), libc::W_OK) } == 0;
    assert!(
        writable,
        "{TRACEFS} is not writable by uid {uid}: {needs_root}"
    );
    root
}

/// The one test that uses tracefs (`scripts/test` mounts it): the attribution covers the
/// longest charged interruptions, and the kernel's tracing state is put back afterwards.
#[test]
fn traced_run_attributes_guest_interrupt_time_and_restores_tracing() {
    let tracefs = usable_tracefs();
    let read = |f: &str| {
        std::fs::read_to_string(tracefs.join(f))
            .unwrap_or_else(|e| panic!("reading {TRACEFS}/{f}: {e}"))
    };
    let before = (
        read("trace_clock"),
        read("tracing_on"),
        read("events/irq/enable"),
    );
    let (stdout, r, _) = noise_report(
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
    assert_noise_figures(&r);
    let att = array_at(&r, "attribution");
    assert!(att.len() <= 32);
    let mut last = u64::MAX;
    for a in att {
        let (wall, charged, guest) = (
            u64_at(a, "wall_ns"),
            u64_at(a, "charged_ns"),
            u64_at(a, "guest_irq_ns"),
        );
        assert!(
            charged > 20_000 && charged <= last,
            "most charged first, over the threshold"
        );
        assert!(guest <= wall, "{a}");
        let handlers = array_at(a, "handlers");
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
