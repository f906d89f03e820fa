//! The bus between processes: one writer per input (a killed plant is
//! replaced, a second live one is refused), runs that are never mixed (a
//! stopped executive's restart is taken up at once), and a private bus that
//! another user can neither open nor read.

mod common;
use common::proc::Proc;

use common::bounded::{FLIGHT, Within, wait_within};
use iceoryx2::prelude::*;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};
use tunnel_ipc::*;
use tunnel_tasks::synthetic::SyntheticTunnel;

fn tunnel() -> Command {
    Command::new(env!("CARGO_BIN_EXE_tunnel"))
}

fn prefix(test: &str) -> String {
    format!("e2e-sec/{}/{test}", std::process::id())
}

fn temp(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("tunnel-e2e-sec-{}-{name}", std::process::id()))
}

impl Proc {
    fn signal(&self, sig: libc::c_int) {
        // SAFETY: kill(2) on this test's own child.
        unsafe { libc::kill(self.0.id() as libc::pid_t, sig) };
    }
}

fn exec(prefix: &str, release: &str, extra: &[&str]) -> Proc {
    Proc(
        tunnel()
            .args(["exec", "--release", release, "--estimator", "geometric"])
            .args(["--prefix", prefix])
            .args(extra)
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap(),
    )
}

fn plant(prefix: &str, max_time: &str, extra: &[&str]) -> Command {
    let mut c = tunnel();
    c.args(["sim", "--scenario", "straight", "--prefix", prefix])
        .args(["--max-time", max_time])
        .args(extra)
        .stdout(Stdio::null());
    c
}

fn open_board(bus: &Bus<ipc::Service>, not_epoch: Option<u64>) -> OutputReader<ipc::Service> {
    let start = Instant::now();
    loop {
        if let Ok(b) = bus.open_output_board()
            && Some(b.epoch()) != not_epoch
        {
            return b;
        }
        assert!(
            start.elapsed() < Duration::from_secs(20),
            "no executive came up"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Waits until the board's command satisfies `until`; that command.
fn wait_for(
    board: &OutputReader<ipc::Service>,
    limit: Duration,
    what: &str,
    mut until: impl FnMut(&CommandSample) -> bool,
) -> CommandSample {
    let start = Instant::now();
    loop {
        let c = board.command();
        if until(&c) {
            return c;
        }
        assert!(start.elapsed() < limit, "{what}: last command {c:?}");
        std::thread::sleep(Duration::from_micros(500));
    }
}

#[test]
fn a_killed_plant_is_replaced_at_once_and_a_second_live_plant_is_refused() {
    let p = prefix("replace");
    let summary = temp("replace-summary.json");
    let summary_arg = summary.to_str().unwrap();
    let exec = exec(&p, "data", &["--summary", summary_arg]);
    let bus = Bus::<ipc::Service>::open("observer", &p).unwrap();
    let board = open_board(&bus, None);
    let mut first = Proc(plant(&p, "60", &[]).spawn().unwrap());
    let flying = wait_for(&board, Duration::from_secs(20), "first plant", |c| {
        c.mode() == Some(Mode::Nominal) && c.scan_seqs[0] > 60
    });
    first.0.kill().unwrap();
    wait_within(&mut first.0, FLIGHT, "the first plant");
    // A restarted plant takes the dead one's publisher slots (dead-node
    // cleanup) and is flown on: its scans count from 1 again.
    let _second = Proc(plant(&p, "60", &[]).spawn().unwrap());
    let taken_up = wait_for(&board, Duration::from_secs(20), "second plant", |c| {
        c.scan_seqs[0] < flying.scan_seqs[0] && c.scan_seqs[0] > 0
    });
    assert!(taken_up.scan_seqs[0] < 30, "{taken_up:?}");
    wait_for(
        &board,
        Duration::from_secs(20),
        "second plant Nominal",
        |c| c.mode() == Some(Mode::Nominal) && c.scan_seqs[0] > taken_up.scan_seqs[0],
    );
    // A third plant while the second runs: refused when it connects.
    let third = plant(&p, "2", &[])
        .stderr(Stdio::piped())
        .output_within(FLIGHT);
    let err = String::from_utf8_lossy(&third.stderr);
    assert!(!third.status.success(), "a second live plant was accepted");
    assert!(err.contains("ExceedsMaxSupportedPublishers"), "{err}");
    // The second plant still flies.
    let before = board.command().scan_seqs[0];
    wait_for(&board, Duration::from_secs(10), "flying on", |c| {
        c.mode() == Some(Mode::Nominal) && c.scan_seqs[0] > before + 30
    });
    // An orderly stop: the last command is Hover, reason STOPPED, and the
    // executive saw each LiDAR's writer change once.
    exec.signal(libc::SIGTERM);
    let last = wait_for(&board, Duration::from_secs(10), "stop", |c| {
        c.reason().contains(Reason::STOPPED)
    });
    assert_eq!(last.mode(), Some(Mode::Hover));
    assert_eq!(
        [last.vx_mps, last.vy_mps, last.vz_mps, last.yaw_rate_radps],
        [0.0; 4]
    );
    let start = Instant::now();
    while !summary.exists() && start.elapsed() < Duration::from_secs(10) {
        std::thread::sleep(Duration::from_millis(20));
    }
    std::thread::sleep(Duration::from_millis(200));
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&summary).unwrap()).unwrap();
    std::fs::remove_file(&summary).ok();
    // Each LiDAR's service changed writer once.
    assert_eq!(v["summary"]["scan_writer_changes"], 2, "{:#}", v["summary"]);
}

#[test]
fn a_stopped_executive_is_followed_at_once_by_its_restart() {
    let p = prefix("restart-exec");
    let record = temp("restart-exec.json");
    // Real time, so the flight lasts long enough for the restart.
    let mut first = exec(&p, "time", &[]);
    let mut plant = Proc(
        plant(
            &p,
            "16",
            &["--realtime", "--record", record.to_str().unwrap()],
        )
        .spawn()
        .unwrap(),
    );
    let bus = Bus::<ipc::Service>::open("observer", &p).unwrap();
    let board = open_board(&bus, None);
    let epoch_a = board.epoch();
    let a = wait_for(&board, Duration::from_secs(20), "first run", |c| {
        c.mode() == Some(Mode::Nominal) && c.seq > 150
    });
    first.signal(libc::SIGTERM);
    let stop = wait_for(&board, Duration::from_secs(5), "stop", |c| {
        c.reason().contains(Reason::STOPPED)
    });
    assert_eq!((stop.mode(), stop.epoch), (Some(Mode::Hover), epoch_a));
    // An orderly stop: the first run exits by itself.
    assert!(wait_within(&mut first.0, FLIGHT, "the first run").success());
    // The new run starts while this observer still holds the ended run's
    // board, as a slow reader would: it claims the board once let go.
    let _second = exec(&p, "time", &[]);
    std::thread::sleep(Duration::from_millis(300));
    drop(board);
    let board = open_board(&bus, Some(epoch_a));
    let b = wait_for(&board, Duration::from_secs(20), "second run", |c| {
        c.mode() == Some(Mode::Nominal)
    });
    assert_ne!(b.epoch, epoch_a);
    assert!(b.seq < a.seq, "the new run counts from 1 again");
    drop(board);
    assert!(wait_within(&mut plant.0, FLIGHT, "the plant").success());
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&record).unwrap()).unwrap();
    std::fs::remove_file(&record).ok();
    let rows = v["rows"].as_array().unwrap();
    // The plant held on the stop, then flew the new run's commands although
    // their seq were below the old run's.
    let stop_row = rows
        .iter()
        .position(|r| r["mode"] == Mode::Hover as u8)
        .expect("the plant held on the stop");
    let after = &rows[stop_row..];
    let resumed = after
        .iter()
        .position(|r| r["mode"] == Mode::Nominal as u8)
        .expect("the plant never flew the new run");
    let progress = |r: &serde_json::Value| r["progress_m"].as_f64().unwrap();
    let gained = progress(rows.last().unwrap()) - progress(&after[resumed]);
    assert!(gained > 2.0, "flew {gained} m on the new run");
    // Taken up at once: within 2 s (120 scans) of the new run's first
    // Nominal being possible, not after the old run's seq is passed.
    assert!(resumed < 240, "{resumed} scans between stop and new run");
}

/// Whether this test runs as root with `runuser` at hand (CI does).
fn root_with_runuser() -> bool {
    // SAFETY: geteuid has no preconditions.
    let root = unsafe { libc::geteuid() } == 0;
    root && ["/usr/sbin/runuser", "/sbin/runuser", "/usr/bin/runuser"]
        .iter()
        .any(|p| Path::new(p).exists())
}

#[test]
fn another_user_can_neither_open_nor_read_the_private_bus() {
    // Another user exists only for root to switch to: this test needs root and runuser
    // (`scripts/test` runs as root in CI); it fails rather than skip without them.
    assert!(
        root_with_runuser(),
        "this test runs the probe as another user: it needs root and runuser"
    );
    let p = prefix("private");
    let dir = temp("private");
    std::fs::create_dir_all(&dir).unwrap();
    let root = dir.join("iceoryx2");
    let cfg = dir.join("exec.toml");
    std::fs::write(
        &cfg,
        format!("[ipc]\nroot_path = {:?}\n", root.to_str().unwrap()),
    )
    .unwrap();
    let _exec = exec(&p, "data", &["--config", cfg.to_str().unwrap()]);
    // This process is the plant, on the private bus.
    let start = Instant::now();
    let bus = loop {
        if root.exists()
            && let Ok(b) = Bus::<ipc::Service>::open_at("plant", &p, Some(&root))
            && b.open_output_board().is_ok()
        {
            break b;
        }
        assert!(start.elapsed() < Duration::from_secs(20), "no executive");
        std::thread::sleep(Duration::from_millis(20));
    };
    let board = bus.open_output_board().unwrap();
    let scans = Mount::BOTH.map(|m| bus.publisher(&m.topic()).unwrap());
    let imu = bus.publisher(&IMU_TOPIC).unwrap();
    let notifier = bus.notifier(SCAN).unwrap();
    let good = SyntheticTunnel::circle(2.0).scan();
    let fly = |from: u64, to: u64| {
        for k in from..=to {
            let stamp = 1_000_000_000 + k * 16_666_667;
            let mut s = ImuSample::zeroed();
            (s.seq, s.stamp_ns, s.accel_mps2) = (k, stamp, [0.0, 0.0, 9.806_65]);
            imu.send_copy(s).unwrap();
            let mut scan = good;
            (scan.seq, scan.stamp_ns) = (k, stamp);
            for (p, s) in scans.iter().zip(scan.split(0)) {
                p.send_copy(s).unwrap();
            }
            notifier.notify().unwrap();
            let t = Instant::now();
            while board.command().scan_seqs[0] < k && t.elapsed() < Duration::from_secs(5) {
                std::thread::sleep(Duration::from_micros(200));
            }
            assert_eq!(board.command().scan_seqs[0], k, "frame {k} unanswered");
        }
        board.command()
    };
    assert_eq!(fly(1, 120).mode(), Some(Mode::Nominal));
    // The probe (`src/bin/bus_probe.rs`) runs as nobody from a copy that
    // nobody can execute.
    let probe_bin = std::env::temp_dir().join(format!("tunnel-probe-{}", std::process::id()));
    std::fs::copy(env!("CARGO_BIN_EXE_tunnel-bus-probe"), &probe_bin).unwrap();
    let out = Command::new("runuser")
        .args(["-u", "nobody", "--"])
        .arg(&probe_bin)
        .env("TUNNEL_PROBE_ROOT", &root)
        .env("TUNNEL_PROBE_PREFIX", &p)
        .output_within(FLIGHT);
    std::fs::remove_file(&probe_bin).ok();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{text}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(text.contains("PROBE bus refused"), "{text}");
    assert!(text.contains("PROBE root unreadable"), "{text}");
    assert!(
        text.contains("PROBE readable shm objects of root: 0"),
        "{text}"
    );
    // The executive flew on, undisturbed.
    assert_eq!(fly(121, 180).mode(), Some(Mode::Nominal));
    drop((board, scans, imu, notifier, bus));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn another_user_on_the_shared_bus_is_told_it_belongs_to_its_owner() {
    // As above: root switches to nobody; without root and runuser this fails.
    assert!(
        root_with_runuser(),
        "this test runs `tunnel branch` as another user: it needs root and runuser"
    );
    // Opening a bus as root makes iceoryx2's shared root (/tmp/iceoryx2/) root's.
    let p = prefix("shared");
    let _bus = Bus::<ipc::Service>::open("owner", &p).unwrap();
    let bin = temp("branch-bin");
    std::fs::copy(env!("CARGO_BIN_EXE_tunnel"), &bin).unwrap();
    let out = Command::new("runuser")
        .args(["-u", "nobody", "--"])
        .arg(&bin)
        .args(["branch", "left", "--prefix", &p, "--timeout", "1"])
        .env_remove("RUST_BACKTRACE")
        .output_within(FLIGHT);
    std::fs::remove_file(&bin).ok();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{err}");
    assert!(
        err.contains("is not writable by this process's uid 65534")
            && err.contains("belongs to the user that owns it"),
        "{err}"
    );
}
