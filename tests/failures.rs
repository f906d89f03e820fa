//! The watchdogs across process boundaries: a dead plant, garbage scans and a
//! dead executive all end in Hover, never in a panic.

mod common;
use common::proc::Proc;

use common::bounded::{MINUTE, Within, wait_within};
use iceoryx2::prelude::*;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};
use tunnel_ipc::*;
use tunnel_tasks::synthetic::SyntheticTunnel;

fn tunnel() -> Command {
    Command::new(env!("CARGO_BIN_EXE_tunnel"))
}

fn prefix(test: &str) -> String {
    format!("e2e/{}/{test}", std::process::id())
}

fn exec(prefix: &str) -> Proc {
    Proc(
        tunnel()
            .args([
                "exec",
                "--release",
                "data",
                "--estimator",
                "geometric",
                "--prefix",
                prefix,
            ])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap(),
    )
}

/// `tunnel sim` on the straight preset against the executive on `prefix`, for
/// `max_time` simulated seconds, recording to `record` if given.
fn straight_plant(prefix: &str, max_time: &str, record: Option<&std::path::Path>) -> Command {
    let mut c = tunnel();
    c.args(common::straight_plant_args(prefix, max_time))
        .stdout(Stdio::null());
    if let Some(r) = record {
        c.arg("--record").arg(r);
    }
    c
}

fn open_board(bus: &Bus<ipc::Service>) -> OutputReader<ipc::Service> {
    let start = Instant::now();
    loop {
        if let Ok(b) = bus.open_output_board() {
            return b;
        }
        assert!(
            start.elapsed() < Duration::from_secs(20),
            "the executive never came up"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Every distinct command seen on the board while `until` is false.
fn watch(
    board: &OutputReader<ipc::Service>,
    limit: Duration,
    mut until: impl FnMut(&CommandSample) -> bool,
) -> Vec<CommandSample> {
    let start = Instant::now();
    let mut seen: Vec<CommandSample> = Vec::new();
    while start.elapsed() < limit {
        let c = board.command();
        if seen.last().is_none_or(|l| l.seq != c.seq) {
            seen.push(c);
            if until(&c) {
                break;
            }
        }
        std::thread::sleep(Duration::from_micros(500));
    }
    seen
}

#[test]
fn killing_the_plant_makes_the_executive_hover_within_two_frames() {
    let p = prefix("kill-plant");
    let _exec = exec(&p);
    let bus = Bus::<ipc::Service>::open("observer", &p).unwrap();
    let board = open_board(&bus);
    let mut plant = Proc(straight_plant(&p, "60", None).spawn().unwrap());
    // Fly until the executive is Nominal, then kill the plant outright.
    let seen = watch(&board, Duration::from_secs(20), |c| {
        c.mode() == Some(Mode::Nominal) && c.scan_seqs[0] > 60
    });
    assert_eq!(
        seen.last().unwrap().mode(),
        Some(Mode::Nominal),
        "never reached Nominal"
    );
    plant.0.kill().unwrap();
    wait_within(&mut plant.0, MINUTE, "the killed plant");
    let after = watch(&board, Duration::from_secs(5), |c| {
        c.mode() == Some(Mode::Hover)
    });
    let hover = after.last().unwrap();
    assert_eq!(
        hover.mode(),
        Some(Mode::Hover),
        "no hover after the plant died"
    );
    assert!(
        hover.reason().contains(Reason::STALE_SCAN),
        "{}",
        hover.reason()
    );
    // The first command that answered the last scan, and the hover after it.
    let last_scan = hover.scan_seqs[0];
    let answered = after
        .iter()
        .chain(seen.iter())
        .filter(|c| c.scan_seqs[0] == last_scan)
        .map(|c| c.seq)
        .min()
        .unwrap();
    assert!(
        hover.seq - answered <= 2,
        "hover {} frames after the last scan",
        hover.seq - answered
    );
}

#[test]
fn all_nan_scans_make_the_executive_hover_and_it_keeps_running() {
    let p = prefix("nan");
    let mut exec = exec(&p);
    let bus = Bus::<ipc::Service>::open("fake-plant", &p).unwrap();
    let board = open_board(&bus);
    let scans = Mount::BOTH.map(|m| bus.publisher(&m.topic()).unwrap());
    let imu = bus.publisher(&IMU_TOPIC).unwrap();
    let notifier = bus.notifier(SCAN).unwrap();
    let good = SyntheticTunnel::circle(2.0).scan();
    let mut nan = good;
    nan.top.ranges_m = [f32::NAN; MAX_BEAMS];
    nan.bottom.ranges_m = [f32::NAN; MAX_BEAMS];
    let mut stamp = 1_000_000_000u64;
    let mut last = CommandSample::hover(0, 0, [0, 0], 0);
    for k in 1..=240u64 {
        let mut s = ImuSample::zeroed();
        s.seq = k;
        stamp += 16_666_667;
        s.stamp_ns = stamp;
        s.accel_mps2 = [0.0, 0.0, 9.806_65];
        imu.send_copy(s).unwrap();
        let mut scan = if k <= 120 { good } else { nan };
        scan.seq = k;
        scan.stamp_ns = stamp;
        for (p, s) in scans.iter().zip(scan.split(0)) {
            p.send_copy(s).unwrap();
        }
        notifier.notify().unwrap();
        let start = Instant::now();
        while board.command().scan_seqs[0] < k && start.elapsed() < Duration::from_secs(5) {
            std::thread::sleep(Duration::from_micros(200));
        }
        last = board.command();
        assert_eq!(last.scan_seqs[0], k, "frame {k} unanswered");
        if k == 120 {
            assert_eq!(last.mode(), Some(Mode::Nominal), "{}", last.reason());
        }
        if k > 121 {
            assert_eq!(last.mode(), Some(Mode::Hover), "frame {k}");
            assert_eq!(
                [last.vx_mps, last.vy_mps, last.vz_mps, last.yaw_rate_radps],
                [0.0; 4]
            );
        }
    }
    assert!(
        last.reason().contains(Reason::TOO_FEW_POINTS),
        "{}",
        last.reason()
    );
    assert!(exec.0.try_wait().unwrap().is_none(), "the executive died");
}

#[test]
fn stopping_the_executive_makes_the_plant_hover_on_its_own_watchdog() {
    let p = prefix("kill-exec");
    let mut exec = exec(&p);
    let record =
        std::env::temp_dir().join(format!("tunnel-e2e-{}-kill-exec.json", std::process::id()));
    let bus = Bus::<ipc::Service>::open("observer", &p).unwrap();
    let board = open_board(&bus);
    let mut plant = Proc(straight_plant(&p, "12", Some(&record)).spawn().unwrap());
    let seen = watch(&board, Duration::from_secs(20), |c| {
        c.mode() == Some(Mode::Nominal) && c.scan_seqs[0] > 120
    });
    assert_eq!(seen.last().unwrap().mode(), Some(Mode::Nominal));
    exec.0.kill().unwrap();
    wait_within(&mut exec.0, MINUTE, "the killed executive");
    let status = wait_within(&mut plant.0, MINUTE, "the plant without an executive");
    assert!(status.success());
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&record).unwrap()).unwrap();
    std::fs::remove_file(&record).ok();
    assert_eq!(v["report"]["collisions"], 0);
    assert!(
        v["report"]["plant_held_s"].as_f64().unwrap() > 5.0,
        "{:#}",
        v["report"]
    );
    let rows = v["rows"].as_array().unwrap();
    let tail = &rows[rows.len() - 120..];
    assert!(
        tail.iter().all(|r| r["plant_hold"] == true),
        "the plant is not holding"
    );
    let speed_max = tail
        .iter()
        .map(|r| r["speed_mps"].as_f64().unwrap())
        .fold(0.0, f64::max);
    assert!(
        speed_max < 0.05,
        "the plant still moves at {speed_max} m/s while holding"
    );
}

/// Runs `tunnel sim` on the straight preset for `seconds` of simulated time
/// against the executive on `prefix`; its flight record.
fn sim_record(prefix: &str, name: &str, seconds: &str) -> serde_json::Value {
    let record =
        std::env::temp_dir().join(format!("tunnel-e2e-{}-{name}.json", std::process::id()));
    let status = straight_plant(prefix, seconds, Some(&record)).status_within(MINUTE);
    assert!(status.success());
    let v = serde_json::from_str(&std::fs::read_to_string(&record).unwrap()).unwrap();
    std::fs::remove_file(&record).ok();
    v
}

#[test]
fn a_running_executive_takes_up_a_restarted_plant() {
    let p = prefix("restart");
    let mut exec = exec(&p);
    // Two plant runs one after the other: the second starts its clocks (scan
    // and IMU stamps, sequence numbers) from the beginning again.
    for run in ["first", "second"] {
        let v = sim_record(&p, &format!("restart-{run}"), "4");
        let r = &v["report"];
        assert!(r["distance_m"].as_f64().unwrap() > 6.0, "{run}: {r:#}");
        assert!(r["hover_frames"].as_u64().unwrap() < 10, "{run}: {r:#}");
    }
    assert!(exec.0.try_wait().unwrap().is_none(), "the executive died");
}

/// The pids of `pid`'s children whose command line contains `word`.
fn children_running(pid: u32, word: &str) -> Vec<u32> {
    let list =
        std::fs::read_to_string(format!("/proc/{pid}/task/{pid}/children")).unwrap_or_default();
    list.split_whitespace()
        .filter_map(|c| c.parse().ok())
        .filter(|c: &u32| {
            std::fs::read(format!("/proc/{c}/cmdline"))
                .is_ok_and(|b| b.split(|x| *x == 0).any(|a| a == word.as_bytes()))
        })
        .collect()
}

/// `tunnel fly` on the straight preset in real time (about 20 s, so the test
/// acts mid-flight), with its executive and plant children's pids once both run.
fn fly_with_children(report: &std::path::Path) -> (Proc, u32, u32) {
    let fly = Proc(
        tunnel()
            .args([
                "fly",
                "--scenario",
                "straight",
                "--estimator",
                "geometric",
                "--realtime",
                "--report",
            ])
            .arg(report)
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap(),
    );
    let start = Instant::now();
    loop {
        let (e, s) = (
            children_running(fly.0.id(), "exec"),
            children_running(fly.0.id(), "sim"),
        );
        if let ([e], [s]) = (&e[..], &s[..]) {
            // Let the flight get going.
            std::thread::sleep(Duration::from_millis(500));
            return (fly, *e, *s);
        }
        assert!(
            start.elapsed() < Duration::from_secs(20),
            "the children never started"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn alive(pid: u32) -> bool {
    // A zombie (exited, not yet reaped) counts as gone.
    std::fs::read_to_string(format!("/proc/{pid}/stat")).is_ok_and(|s| {
        !s.rsplit(')')
            .next()
            .unwrap_or("")
            .trim_start()
            .starts_with('Z')
    })
}

#[test]
fn the_bench_ends_the_flight_when_its_executive_dies() {
    let report =
        std::env::temp_dir().join(format!("tunnel-e2e-{}-exec-dies.json", std::process::id()));
    let (mut fly, exec, sim) = fly_with_children(&report);
    // SAFETY: kill(2) on a pid this test found among its own grandchildren.
    unsafe { libc::kill(exec as i32, libc::SIGKILL) };
    let start = Instant::now();
    let status = wait_within(&mut fly.0, MINUTE, "the bench without its executive");
    assert!(
        start.elapsed() < Duration::from_secs(15),
        "the bench flew on"
    );
    assert!(!status.success(), "a lost executive is a failed flight");
    assert!(!alive(sim), "the plant was left running");
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    std::fs::remove_file(&report).ok();
    assert_eq!(r["completed"], false, "{r:#}");
    assert!(
        r["ended_by"].as_str().unwrap().contains("executive lost"),
        "{r:#}"
    );
}

#[test]
fn a_signal_to_the_bench_stops_both_of_its_processes() {
    let report =
        std::env::temp_dir().join(format!("tunnel-e2e-{}-fly-term.json", std::process::id()));
    let (mut fly, exec, sim) = fly_with_children(&report);
    // SAFETY: kill(2) on this test's own child.
    unsafe { libc::kill(fly.0.id() as i32, libc::SIGTERM) };
    let status = wait_within(&mut fly.0, MINUTE, "the signalled bench");
    assert!(!status.success());
    let start = Instant::now();
    while (alive(exec) || alive(sim)) && start.elapsed() < Duration::from_secs(5) {
        std::thread::sleep(Duration::from_millis(20));
    }
    assert!(!alive(exec) && !alive(sim), "a child outlived the bench");
    // The report says how far the flight got.
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    std::fs::remove_file(&report).ok();
    assert_eq!(r["completed"], false, "{r:#}");
    assert_eq!(r["ended_by"], "signal", "{r:#}");
    assert!(r["frames"].as_u64().unwrap() > 0, "{r:#}");
}

#[test]
fn an_executive_started_after_the_plant_gets_its_first_scan() {
    let p = prefix("late-exec");
    let record =
        std::env::temp_dir().join(format!("tunnel-e2e-{}-late-exec.json", std::process::id()));
    let start = Instant::now();
    let mut plant = Proc(straight_plant(&p, "3", Some(&record)).spawn().unwrap());
    // The plant has published its first scan (and waits for the answer)
    // before the executive subscribes.
    std::thread::sleep(Duration::from_millis(2000));
    let _exec = exec(&p);
    assert!(wait_within(&mut plant.0, MINUTE, "the plant").success());
    assert!(
        start.elapsed() < Duration::from_secs(20),
        "the plant waited out its start-up timeout"
    );
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&record).unwrap()).unwrap();
    std::fs::remove_file(&record).ok();
    assert!(
        v["report"]["distance_m"].as_f64().unwrap() > 3.0,
        "{:#}",
        v["report"]
    );
}

#[test]
fn a_hung_command_is_killed_with_what_it_started_and_fails_by_name() {
    // A child that starts a grandchild holding the pipes, then hangs.
    let marker = format!("tunnel-e2e-{}-hung", std::process::id());
    let mut cmd = Command::new("bash");
    cmd.args([
        "-c",
        &format!("echo started; exec -a {marker} sleep 30 & wait"),
    ]);
    let started = Instant::now();
    let failure = std::panic::catch_unwind(std::panic::AssertUnwindSafe(move || {
        cmd.output_within(Duration::from_millis(300));
    }))
    .expect_err("a hung command passed");
    let message = failure.downcast_ref::<String>().expect("a message");
    assert!(message.contains("still ran after 300ms"), "{message}");
    assert!(message.contains("started"), "its output is lost: {message}");
    assert!(message.contains("backtraces of pid"), "{message}");
    assert!(started.elapsed() < Duration::from_secs(10), "the wait hung");
    let left = Command::new("pgrep")
        .args(["-f", &marker])
        .output_within(MINUTE);
    assert!(!left.status.success(), "the grandchild outlived the kill");
}

#[test]
fn an_executive_that_hears_no_sweep_says_where_it_listens() {
    // Alone on a prefix no plant or driver uses (time-triggered, 60 Hz).
    let p = prefix("no-sweep");
    let out = tunnel()
        .args(["exec", "--prefix", &p, "--frames", "130"])
        .env_remove("RUST_LOG")
        .output_within(MINUTE);
    assert!(out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    let notice = format!("frame 120: no LiDAR sweep yet on \"{p}/scan/top\"");
    assert_eq!(err.matches(&notice).count(), 1, "{err}");
}
