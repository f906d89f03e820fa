//! `tunnel certify`: short certification runs produce every evidence file with
//! consistent numbers, fail on an impossible budget, and name what the
//! real-time setup could not apply instead of failing. No assertion depends on
//! how fast this machine is: only on counts, orderings and exact arithmetic.

mod common;

use common::bounded::{FLIGHT, Within};
use common::json::{bool_at, f64_at, str_at};
use common::noise::assert_noise_figures;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn tunnel() -> Command {
    Command::new(env!("CARGO_BIN_EXE_tunnel"))
}

/// The check called `name` in a certify report.
fn check(r: &serde_json::Value, name: &str) -> serde_json::Value {
    r["checks"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["name"] == name)
        .unwrap_or_else(|| panic!("no check {name:?}"))
        .clone()
}

fn scratch(test: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("certify-test-{}-{test}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Runs a certification that writes its JSON to `report`; it must complete,
/// and exit with success exactly when its verdict is a pass.
fn run_certify(cmd: &mut Command, report: &Path) -> (Output, Value) {
    let out = cmd.output_within(FLIGHT);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(report.is_file(), "no report: {}\n{stderr}", out.status);
    let r = read_json(report);
    assert_eq!(
        out.status.success(),
        bool_at(&r, "pass"),
        "exit {} with verdict pass = {}\n{stderr}",
        out.status,
        r["pass"]
    );
    // A verdict that is not PASS exits non-zero: 1 for FAIL, 2 for INCOMPLETE.
    let verdict = str_at(&r, "verdict");
    match verdict {
        "PASS" => assert_eq!(out.status.code(), Some(0), "{stderr}"),
        "FAIL" => {
            assert_eq!(out.status.code(), Some(1), "{stderr}");
            assert!(stderr.contains("FAILED its checks"), "{stderr}");
        }
        "INCOMPLETE" => {
            assert_eq!(out.status.code(), Some(2), "{stderr}");
            assert!(stderr.contains("INCOMPLETE"), "{stderr}");
        }
        other => panic!("verdict {other:?}"),
    }
    (out, r)
}

/// The status of real-time setup step `step` ("applied", "failed" or "not_requested").
fn step_status<'a>(rt: &'a Value, step: &str) -> &'a str {
    let status = str_at(&rt[step], "status");
    assert!(
        ["applied", "failed", "not_requested"].contains(&status),
        "rt.{step}: {status}"
    );
    status
}

/// Whether `tool` is an executable on PATH.
fn on_path(tool: &str) -> bool {
    std::env::var_os("PATH")
        .is_some_and(|p| std::env::split_paths(&p).any(|d| d.join(tool).is_file()))
}

fn read_json(p: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

const QUANTITIES: [&str; 5] = [
    "release_jitter_us",
    "frame_time_us",
    "scan_age_us",
    "processing_latency_us",
    "ipc_latency_us",
];

fn assert_monotone(what: &str, p: &Value) {
    let keys = ["min", "p50", "p99", "p999", "p9999", "max"];
    let v: Vec<f64> = keys
        .iter()
        .map(|k| {
            p[*k]
                .as_f64()
                .unwrap_or_else(|| panic!("{what} lacks {k}: {p}"))
        })
        .collect();
    assert!(
        v.windows(2).all(|w| w[0] <= w[1]),
        "{what} percentiles not monotone: {p}"
    );
}

#[test]
fn a_short_run_writes_every_file_with_consistent_numbers() {
    // The OS floor and the stressor are part of what this run proves: their absence is a
    // failure to set up the machine (scripts/test installs both), not a reason to skip.
    for (tool, package) in [("cyclictest", "rt-tests"), ("stress-ng", "stress-ng")] {
        assert!(
            on_path(tool),
            "{tool} is not installed: install {package} (scripts/test does)"
        );
    }
    let d = scratch("short");
    let cfg = d.join("certify.toml");
    // Frame phase aligned 4 ms after each scan; the RT setup is best effort.
    std::fs::write(
        &cfg,
        "[frame]\nalign_to_scan = true\nscan_phase_offset_us = 4000\n[rt]\npriority = 80\nmlockall = true\n",
    )
    .unwrap();
    let (report, md, hlog, plot) = (
        d.join("r.json"),
        d.join("r.md"),
        d.join("hlog"),
        d.join("p.svg"),
    );
    let (out, r) = run_certify(
        tunnel()
            .args([
                "certify",
                "--duration",
                "3",
                "--estimator",
                "geometric",
                "--load",
                "cpu",
                "--load-tool",
                "stress-ng",
            ])
            .args([
                "--config".as_ref(),
                cfg.as_os_str(),
                "--report".as_ref(),
                report.as_os_str(),
                "--markdown".as_ref(),
                md.as_os_str(),
                "--hlog".as_ref(),
                hlog.as_os_str(),
                "--plot".as_ref(),
                plot.as_os_str(),
            ]),
        &report,
    );

    // Frames: exactly duration × rate, and the measured duration agrees: one
    // period per frame and per slipped release, plus the one-time shift (less
    // than a period) that aligns the frame clock to the scans.
    let frames = r["frames"].as_u64().unwrap();
    assert_eq!(frames, 180);
    assert_eq!(r["expected_frames"], 180);
    let slips = r["cycle_slips"].as_u64().unwrap();
    let span = r["duration_s"].as_f64().unwrap() * 60.0;
    let extra = span - (frames + slips) as f64;
    assert!(
        (-0.01..1.0).contains(&extra),
        "duration {span} periods, frames {frames}, slips {slips}"
    );
    for k in ["deadline_misses", "overruns", "frame_overruns"] {
        assert!(r[k].is_u64(), "{k}");
    }

    // Every quantity: monotone percentiles; per-frame ones counted once per frame.
    for q in QUANTITIES {
        assert_monotone(q, &r[q]);
    }
    assert_eq!(r["release_jitter_us"]["count"], frames);
    assert_eq!(r["frame_time_us"]["count"], frames);
    assert_eq!(r["processing_latency_us"]["count"], r["fresh_scan_frames"]);
    assert!(r["ipc_latency_us"]["count"].as_u64().unwrap() > 0);
    // Processing is part of the frame.
    assert!(
        r["processing_latency_us"]["max"].as_f64().unwrap()
            <= r["frame_time_us"]["max"].as_f64().unwrap()
    );

    let tasks = r["tasks"].as_array().unwrap();
    assert_eq!(tasks.len(), 11);
    for t in tasks {
        assert_monotone(t["name"].as_str().unwrap(), t);
        assert!(t["budget_us"].as_u64().unwrap() > 0);
        // pass is about CPU time only: stalls (wall time alone) never fail a task.
        assert_eq!(t["pass"].as_bool().unwrap(), t["overruns"] == 0, "{t}");
        assert!(t["stalls"].is_u64(), "{t}");
        // CPU time is measured inside the wall-time interval.
        let cpu_max = t["cpu_max_us"].as_f64().unwrap();
        assert!(cpu_max <= t["max"].as_f64().unwrap() + 1.0, "{t}");
        assert!(
            cpu_max > 0.0 || t["count"] == 0,
            "a task that ran used CPU time: {t}"
        );
    }
    let sum = |k: &str| tasks.iter().map(|t| t[k].as_u64().unwrap()).sum::<u64>();
    assert_eq!(r["stalls"].as_u64().unwrap(), sum("stalls"));
    assert_eq!(
        r["overruns"].as_u64().unwrap(),
        sum("overruns") + r["frame_overruns"].as_u64().unwrap()
    );
    let budget_check = check(&r, "task executions over budget");
    assert_eq!(
        budget_check["value"].as_f64().unwrap(),
        sum("overruns") as f64
    );
    assert!(
        r["checks"]
            .as_array()
            .unwrap()
            .iter()
            .all(|c| !c["name"].as_str().unwrap().contains("stall")),
        "stalls are evidence, not a check"
    );
    assert_eq!(tasks[0]["name"], "attitude");
    assert_eq!(tasks[0]["count"], frames, "attitude runs every frame");

    // The RT section says what was obtained, consistently.
    let rt = &r["rt"];
    for k in [
        "policy",
        "priority",
        "mlockall",
        "cpus",
        "kernel_release",
        "preempt_rt",
        "not_applied",
    ] {
        assert!(!rt[k].is_null(), "rt.{k} missing: {rt}");
    }
    assert_eq!(
        step_status(rt, "scheduling") == "applied",
        str_at(rt, "policy") == "SCHED_FIFO",
        "{rt}"
    );
    assert_eq!(
        step_status(rt, "memory_lock") == "applied",
        bool_at(rt, "mlockall"),
        "{rt}"
    );

    // Frame phase: after the first scan every release lies exactly 4 ms after a scan stamp.
    let phase = &r["frame_phase"];
    assert_eq!(phase["align_to_scan"], true);
    assert!(
        phase["on_phase_fraction"].as_f64().unwrap() >= 0.9,
        "{phase}"
    );
    assert!(r["fresh_scan_frames"].as_u64().unwrap() > 0);

    // The load ran for the whole run and was stopped.
    assert_eq!(r["load"]["kind"], "cpu");
    assert_eq!(r["load"]["tool"], "stress-ng");
    assert_eq!(r["load"]["ran_to_end"], true);

    // cyclictest: run under the same conditions (scripts/test installs it).
    let c = &r["cyclictest"];
    let (min, avg, max) = (
        c["min_us"].as_f64().unwrap(),
        c["avg_us"].as_f64().unwrap(),
        c["max_us"].as_f64().unwrap(),
    );
    assert!(min <= avg && avg <= max, "{c}");
    assert_eq!(c["interval_us"], 16_667);
    assert_eq!(c["duration_s"], 3);
    assert_eq!(
        str_at(c, "policy"),
        str_at(rt, "policy"),
        "same policy as the executive"
    );
    let cycles = c["cycles"].as_f64().unwrap();
    assert!((cycles - 180.0).abs() <= 18.0, "cyclictest loops {cycles}");
    let q = &r["jitter_vs_cyclictest"];
    let ratio = r["release_jitter_us"]["mean"].as_f64().unwrap() / avg.max(1.0);
    assert!(
        (q["avg_ratio"].as_f64().unwrap() - ratio).abs() < 1e-9,
        "{q}"
    );
    assert!(hlog.join("cyclictest.hlog").is_file());
    assert!(
        r["checks"]
            .as_array()
            .unwrap()
            .iter()
            .any(|c| c["name"] == "release jitter max / cyclictest max")
    );

    // With every check run, pass is the conjunction of the checks.
    let checks = r["checks"].as_array().unwrap();
    assert_eq!(r["skipped"].as_array().unwrap().len(), 0);
    assert_eq!(
        r["pass"].as_bool().unwrap(),
        checks.iter().all(|c| c["pass"] == true)
    );

    // One .hlog per quantity, readable, with exactly the report's counts.
    for (file, key) in [
        ("release_jitter", "release_jitter_us"),
        ("frame_time", "frame_time_us"),
        ("scan_age", "scan_age_us"),
        ("processing_latency", "processing_latency_us"),
        ("ipc_latency", "ipc_latency_us"),
    ] {
        let log =
            tunnel_timing::read_hlog(&std::fs::read(hlog.join(format!("{file}.hlog"))).unwrap())
                .unwrap();
        assert!(log.start_time.is_some());
        assert!(
            log.intervals.len() >= 3,
            "{file}: {} intervals",
            log.intervals.len()
        );
        assert!(log.intervals.iter().all(|i| i.tag.as_deref() == Some(file)));
        let n: u64 = log.intervals.iter().map(|i| i.histogram.len()).sum();
        assert_eq!(n, r[key]["count"].as_u64().unwrap(), "{file}");
        let max_ns = log
            .intervals
            .iter()
            .map(|i| i.histogram.max())
            .max()
            .unwrap();
        assert!(
            (max_ns as f64 / 1e3 - r[key]["max"].as_f64().unwrap()).abs() < 1.0,
            "{file}"
        );
    }
    for t in tasks {
        assert!(
            hlog.join(format!("task_{}.hlog", t["name"].as_str().unwrap()))
                .is_file()
        );
    }

    // The platform's noise measured after cyclictest (3 s here): 180 frames released,
    // each spinning at least tunnel noise's default 2 ms of wall time; certify gives the
    // whole run 5 s beyond its duration. Then every relation its figures must satisfy.
    let noise = &r["platform_noise"];
    assert!(noise.is_object(), "{}", r["platform_noise_note"]);
    let busy = f64_at(noise, "busy_s");
    assert!(
        (180.0 * 2e-3 - 1e-9..3.0 + 5.0).contains(&busy),
        "busy {busy} s of 3 s"
    );
    assert_noise_figures(noise);

    // Markdown and plot for the reviewer.
    let text = std::fs::read_to_string(&md).unwrap();
    assert!(
        text.contains("## Platform noise") && text.contains("| 200 µs |"),
        "{text}"
    );
    let verdict = str_at(&r, "verdict");
    assert!(
        text.starts_with(&format!("# Jitter and latency certification: {verdict}")),
        "{text}"
    );
    assert!(text.contains("| release jitter |") && text.contains("| fusion |"));
    assert!(text.contains("| cpu max | overruns | stalls |"), "{text}");
    assert_eq!(
        String::from_utf8_lossy(&out.stdout),
        text,
        "stdout is the Markdown report"
    );
    let svg = std::fs::read_to_string(&plot).unwrap();
    assert!(svg.contains("<svg") && svg.contains("99.9%") && svg.contains("release jitter"));
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn an_impossible_budget_fails_and_unapplied_rt_steps_are_named() {
    let d = scratch("budget");
    let cfg = d.join("certify.toml");
    // CPU 999 does not exist here; FIFO and mlockall lack their capabilities.
    std::fs::write(
        &cfg,
        "[budgets]\nfusion_us = 1\n[rt]\npriority = 80\ncpu = 999\nmlockall = true\n",
    )
    .unwrap();
    let report = d.join("r.json");
    let (_, r) = run_certify(
        tunnel()
            .args([
                "certify",
                "--duration",
                "2",
                "--estimator",
                "geometric",
                "--skip-os-floor",
                "--drop-privileges",
            ])
            .args(["--load", "memory", "--load-tool", "built-in"])
            .arg("--config")
            .arg(&cfg)
            .arg("--report")
            .arg(&report),
        &report,
    );
    assert_eq!(r["frames"], 120);
    assert_eq!(r["pass"], false);
    let fusion = r["tasks"]
        .as_array()
        .unwrap()
        .iter()
        .find(|t| t["name"] == "fusion")
        .unwrap()
        .clone();
    assert_eq!(fusion["budget_us"], 1);
    assert_eq!(fusion["pass"], false);
    assert!(fusion["overruns"].as_u64().unwrap() > 0);
    // Every fusion execution is over 1 µs of wall time: by its CPU time
    // (overrun) or by the platform alone (stall).
    assert_eq!(
        fusion["overruns"].as_u64().unwrap() + fusion["stalls"].as_u64().unwrap(),
        fusion["count"].as_u64().unwrap(),
        "{fusion}"
    );
    assert!(fusion["cpu_max_us"].as_f64().unwrap() > 1.0, "{fusion}");
    assert!(r["overruns"].as_u64().unwrap() >= fusion["overruns"].as_u64().unwrap());
    let budget_check = check(&r, "task executions over budget");
    assert_eq!(budget_check["pass"], false);

    let rt = &r["rt"];
    let not_applied = rt["not_applied"].as_array().unwrap();
    let affinity = not_applied
        .iter()
        .find(|n| n["step"] == "affinity")
        .expect("CPU 999 is named");
    assert!(
        affinity["reason"].as_str().unwrap().contains("999"),
        "{affinity}"
    );
    assert_eq!(rt["affinity"]["status"], "failed");
    // Whatever the limits allow without the capabilities, the report is consistent.
    let fifo = step_status(rt, "scheduling") == "applied";
    assert_eq!(fifo, str_at(rt, "policy") == "SCHED_FIFO", "{rt}");
    assert_eq!(
        !fifo,
        not_applied.iter().any(|n| n["step"] == "scheduling"),
        "{rt}"
    );
    assert_eq!(rt["requested_priority"], 80);
    let locked = step_status(rt, "memory_lock") == "applied";
    assert_eq!(locked, bool_at(rt, "mlockall"), "{rt}");
    assert_eq!(
        !locked,
        not_applied.iter().any(|n| n["step"] == "memory_lock"),
        "{rt}"
    );
    assert!(r["cyclictest"].is_null());
    assert!(
        r["cyclictest_note"]
            .as_str()
            .unwrap()
            .contains("skipped by request")
    );
    // The skip was asked for: listed as such, and the verdict is the checks'.
    let skipped = r["skipped"].as_array().unwrap();
    assert_eq!(skipped.len(), 1, "{skipped:?}");
    assert!(str_at(&skipped[0], "check").contains("OS floor"));
    assert_eq!(skipped[0]["by_request"], true);
    assert_eq!(r["verdict"], "FAIL");
    assert_eq!(r["load"]["tool"], "built-in");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn without_cyclictest_on_path_the_verdict_is_incomplete_never_pass() {
    let d = scratch("no-floor");
    // An empty PATH: no cyclictest (the children start from the executable's own path).
    let empty = d.join("bin");
    std::fs::create_dir_all(&empty).unwrap();
    let report = d.join("r.json");
    let md = d.join("r.md");
    let (out, r) = run_certify(
        tunnel()
            .env("PATH", &empty)
            .args(["certify", "--duration", "2", "--estimator", "geometric"])
            // Loose limits: only the floor's absence may keep this from a PASS
            // (frame-time checks on a shared machine are not what is tested).
            .args(["--max-frame-time-p999-us", "1e6"])
            .args(["--max-processing-p999-us", "1e6"])
            .arg("--report")
            .arg(&report)
            .arg("--markdown")
            .arg(&md),
        &report,
    );
    assert!(!out.status.success(), "a run without its OS floor passed");
    assert_eq!(r["pass"], false);
    assert!(r["cyclictest"].is_null());
    let skipped = r["skipped"].as_array().unwrap();
    assert_eq!(skipped.len(), 1, "{skipped:?}");
    assert!(str_at(&skipped[0], "check").contains("OS floor"));
    assert!(str_at(&skipped[0], "why").contains("not installed"));
    assert_eq!(skipped[0]["by_request"], false);
    let checks_pass = r["checks"]
        .as_array()
        .unwrap()
        .iter()
        .all(|c| c["pass"] == true);
    // Not a failure of a check: INCOMPLETE (a check that failed on this
    // machine makes it FAIL, which is not a PASS either).
    let want = if checks_pass { "INCOMPLETE" } else { "FAIL" };
    assert_eq!(r["verdict"], want);
    let text = std::fs::read_to_string(&md).unwrap();
    assert!(text.starts_with(&format!("# Jitter and latency certification: {want}")));
    if checks_pass {
        assert!(text.contains("the verdict is INCOMPLETE"), "{text}");
    }
    let _ = std::fs::remove_dir_all(&d);
}

/// `tunnel certify --duration 30 --estimator geometric ARGS`, to its end.
fn certify_30s_geometric(args: &[&str]) -> std::process::Output {
    tunnel()
        .args(["certify", "--duration", "30", "--estimator", "geometric"])
        .args(args)
        .output_within(FLIGHT)
}

#[test]
fn bad_requests_are_clear_errors() {
    let out = tunnel()
        .args(["certify", "--duration", "0", "--estimator", "geometric"])
        .output_within(FLIGHT);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--duration"));
    // A plant that fails (here on an unknown scenario) ends the run at once,
    // its own message first, rather than leaving the executive running.
    let out = certify_30s_geometric(&["--skip-os-floor", "--scenario", "nonsense"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{err}");
    assert!(
        err.contains("unknown scenario \"nonsense\"")
            && err.contains(
                "the plant process exited with exit status: 1 before the executive finished"
            ),
        "{err}"
    );
    // Beyond what a run keeps in memory: refused by name before anything starts
    // (it had panicked, or aborted on a 96 GB allocation).
    for huge in ["100000000", "18446744073709551615"] {
        let out = tunnel()
            .args(["certify", "--duration", huge, "--estimator", "geometric"])
            .output_within(FLIGHT);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{err}");
        assert!(
            err.contains("--duration must be within 1..=25200 s"),
            "{err}"
        );
    }

    let d = scratch("errors");
    let cfg = d.join("cnn.toml");
    std::fs::write(
        &cfg,
        "[estimator]\nweights = \"/nonexistent/yaw_cnn.safetensors\"\n",
    )
    .unwrap();
    let out = tunnel()
        .args([
            "certify",
            "--duration",
            "1",
            "--estimator",
            "cnn",
            "--config",
        ])
        .arg(&cfg)
        .output_within(FLIGHT);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("/nonexistent/yaw_cnn.safetensors") && err.contains("--estimator geometric"),
        "{err}"
    );
    // Outputs that cannot be written are refused before the run, in well under
    // the run's duration.
    let afile = d.join("afile");
    std::fs::write(&afile, "x").unwrap();
    let missing = d.join("missing/r.json");
    for (flag, path, expect) in [
        ("--hlog", &afile, "not a folder"),
        ("--report", &missing, "does not exist"),
        ("--markdown", &missing, "does not exist"),
        ("--plot", &d, "is a folder"),
    ] {
        let start = std::time::Instant::now();
        let out = certify_30s_geometric(&[flag, path.to_str().unwrap()]);
        assert!(!out.status.success(), "{flag}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(flag) && err.contains(expect), "{flag}: {err}");
        assert!(
            start.elapsed() < std::time::Duration::from_secs(10),
            "{flag}: ran first"
        );
    }
    let _ = std::fs::remove_dir_all(&d);
}

/// The children of process `pid`, from /proc (parent pid in `stat`).
fn children_of(pid: u32) -> Vec<u32> {
    std::fs::read_dir("/proc")
        .unwrap()
        .filter_map(|e| e.ok()?.file_name().to_str()?.parse::<u32>().ok())
        .filter(|c| stat_field(*c, 1).is_some_and(|ppid| ppid == pid.to_string()))
        .collect()
}

/// Field `k` after the command name of /proc/PID/stat (0: state, 1: parent pid).
fn stat_field(pid: u32, k: usize) -> Option<String> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    let rest = stat.rsplit_once(')')?.1;
    rest.split_whitespace().nth(k).map(str::to_string)
}

/// Running (a zombie, exited and not yet reaped, is not).
fn alive(pid: u32) -> bool {
    stat_field(pid, 0).is_some_and(|s| s != "Z")
}

#[test]
fn a_signal_stops_the_run_and_everything_it_started() {
    let d = scratch("signal");
    let report = d.join("r.json");
    let run = tunnel()
        .args([
            "certify",
            "--duration",
            "30",
            "--estimator",
            "geometric",
            "--load",
            "cpu",
        ])
        .arg("--report")
        .arg(&report)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Once the plant, the executive and the stressor run (three children).
    let start = std::time::Instant::now();
    let children = loop {
        let c = children_of(run.id());
        if c.len() >= 3 {
            break c;
        }
        assert!(
            start.elapsed() < std::time::Duration::from_secs(20),
            "children: {c:?}"
        );
        std::thread::sleep(std::time::Duration::from_millis(50));
    };
    std::thread::sleep(std::time::Duration::from_secs(1));
    // SAFETY: kill(2) on this test's own child.
    unsafe { libc::kill(run.id() as i32, libc::SIGINT) };
    let out = run.wait_with_output().unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("stopped by a signal"));
    std::thread::sleep(std::time::Duration::from_millis(200));
    let left: Vec<u32> = children.into_iter().filter(|c| alive(*c)).collect();
    assert!(
        left.is_empty(),
        "still running after the run stopped: {left:?}"
    );
    assert!(!report.exists(), "no report for a run that was stopped");
    let _ = std::fs::remove_dir_all(&d);
}
