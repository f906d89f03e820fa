//! The checks of `tunnel preflight`, one function each: what it found and, when it
//! fails, how to fix it.

use std::net::{SocketAddr, TcpStream, ToSocketAddrs, UdpSocket};
use std::path::Path;
use std::time::Duration;

use tunnel_executive::config::Config;
use tunnel_timing::noise::{NoiseConfig, measure_until};
use tunnel_timing::rt::{self, RtConfig, StepStatus};

/// What one check found.
#[derive(Debug)]
pub struct Outcome {
    /// Whether the check passed.
    pub pass: bool,
    /// What was found.
    pub detail: String,
    /// How to fix a failure (empty when it passed).
    pub fix: String,
}

fn pass(detail: impl Into<String>) -> Outcome {
    Outcome {
        pass: true,
        detail: detail.into(),
        fix: String::new(),
    }
}

fn fail(detail: impl Into<String>, fix: impl Into<String>) -> Outcome {
    Outcome {
        pass: false,
        detail: detail.into(),
        fix: fix.into(),
    }
}

/// The running kernel is PREEMPT_RT.
pub fn kernel() -> Outcome {
    let (release, version) = rt::uname();
    if rt::is_preempt_rt(&version) {
        pass(format!("{release} is PREEMPT_RT"))
    } else {
        fail(
            format!("{release} ({version}) is not PREEMPT_RT"),
            "install and boot a PREEMPT_RT kernel (Debian: linux-image-rt-arm64 or linux-image-rt-amd64)",
        )
    }
}

/// The CPUs of a kernel CPU list (`0-2,5`); `None` when it does not parse.
pub fn parse_cpu_list(s: &str) -> Option<Vec<usize>> {
    let mut cpus = Vec::new();
    for part in s.trim().split(',').filter(|p| !p.is_empty()) {
        let (a, b) = part.split_once('-').unwrap_or((part, part));
        let (a, b): (usize, usize) = (a.parse().ok()?, b.parse().ok()?);
        if b < a || b - a > rt::CPU_SET_CAPACITY {
            return None;
        }
        cpus.extend(a..=b);
    }
    Some(cpus)
}

/// `rt.cpu` is set and isolated from the scheduler (`isolcpus`).
pub fn isolated_cpu(cfg: &Config) -> Outcome {
    let Some(cpu) = cfg.rt.cpu else {
        return fail(
            "rt.cpu is not set",
            "set rt.cpu to the CPU kept for the executive",
        );
    };
    let isolated = std::fs::read_to_string("/sys/devices/system/cpu/isolated").unwrap_or_default();
    match parse_cpu_list(&isolated) {
        Some(l) if l.contains(&cpu) => pass(format!("CPU {cpu} is isolated")),
        _ => fail(
            format!(
                "CPU {cpu} is not isolated (isolated: {:?})",
                isolated.trim()
            ),
            format!(
                "add isolcpus={cpu} nohz_full={cpu} rcu_nocbs={cpu} to the kernel command line"
            ),
        ),
    }
}

/// No device interrupt may be delivered to `rt.cpu`.
pub fn irq_affinity(cfg: &Config) -> Outcome {
    let Some(cpu) = cfg.rt.cpu else {
        return fail(
            "rt.cpu is not set",
            "set rt.cpu to the CPU kept for the executive",
        );
    };
    let mut onto = Vec::new();
    let mut irqs = 0;
    for entry in std::fs::read_dir("/proc/irq")
        .into_iter()
        .flatten()
        .flatten()
    {
        let path = entry.path().join("smp_affinity_list");
        let Ok(list) = std::fs::read_to_string(&path) else {
            continue;
        };
        irqs += 1;
        if parse_cpu_list(&list).is_some_and(|l| l.contains(&cpu)) {
            onto.push(entry.file_name().to_string_lossy().into_owned());
        }
    }
    onto.sort_by_key(|n| n.parse::<u32>().unwrap_or(u32::MAX));
    if onto.is_empty() {
        pass(format!(
            "none of {irqs} interrupts may be delivered to CPU {cpu}"
        ))
    } else {
        fail(
            format!(
                "{} of {irqs} interrupts may be delivered to CPU {cpu}: {}",
                onto.len(),
                onto.join(" ")
            ),
            format!(
                "irqaffinity=<the other CPUs> on the kernel command line, or write them to /proc/irq/N/smp_affinity_list (not {cpu})"
            ),
        )
    }
}

/// SCHED_FIFO at `rt.priority` on `rt.cpu` can be obtained (on a thread of its own).
pub fn rt_priority(cfg: &Config) -> Outcome {
    let Some(priority) = cfg.rt.priority else {
        return fail(
            "rt.priority is not set",
            "set rt.priority (80 on the vehicle)",
        );
    };
    let ask = RtConfig {
        priority: Some(priority),
        cpu: cfg.rt.cpu,
        mlockall: false,
        required: false,
    };
    let report = std::thread::spawn(move || rt::apply(&ask)).join();
    let Ok(Ok(report)) = report else {
        return fail(
            "the real-time setup could not be tried",
            "run tunnel preflight again",
        );
    };
    match (&report.scheduling, &report.affinity) {
        (StepStatus::Applied, StepStatus::Applied | StepStatus::NotRequested) => {
            pass(format!("SCHED_FIFO {priority} on CPUs {:?}", report.cpus))
        }
        _ => fail(
            report.warnings.join("; "),
            "run as the service does (User=tunnel with AmbientCapabilities=CAP_SYS_NICE and LimitRTPRIO), or give the user CAP_SYS_NICE / an rtprio limit; rt.cpu must exist",
        ),
    }
}

/// `mlockall` can be obtained.
pub fn memlock(cfg: &Config) -> Outcome {
    if !cfg.rt.mlockall {
        return fail("rt.mlockall is false", "set rt.mlockall = true");
    }
    let ask = RtConfig {
        mlockall: true,
        ..RtConfig::default()
    };
    let outcome = match rt::apply(&ask) {
        Ok(r) if r.mlockall => pass("mlockall(MCL_CURRENT | MCL_FUTURE) succeeded"),
        Ok(r) => fail(
            r.warnings.join("; "),
            "run as the service does (AmbientCapabilities=CAP_IPC_LOCK, LimitMEMLOCK=infinity), or raise the user's memlock limit",
        ),
        Err(e) => fail(e.to_string(), "raise the memlock limit"),
    };
    // SAFETY: plain syscall; unlocks this process's pages again.
    unsafe { libc::munlockall() };
    outcome
}

/// The clock source is the CPU's own counter (TSC, the ARM generic timer).
pub fn clock_source() -> Outcome {
    let dir = Path::new("/sys/devices/system/clocksource/clocksource0");
    let read = |f: &str| {
        std::fs::read_to_string(dir.join(f))
            .unwrap_or_default()
            .trim()
            .to_string()
    };
    let (current, available) = (read("current_clocksource"), read("available_clocksource"));
    if matches!(current.as_str(), "tsc" | "arch_sys_counter") {
        pass(current)
    } else {
        fail(
            format!("{current:?} (available: {available})"),
            "clocksource=tsc (x86) on the kernel command line; aarch64 boards use arch_sys_counter",
        )
    }
}

/// The weights load and their SHA-256 is the manifest's.
pub fn weights(cfg: &Config) -> Outcome {
    let path = &cfg.estimator.weights;
    match tunnel_models::weights::load_weights(path) {
        Ok(_) => pass(format!(
            "{} matches its manifest (SHA-256, architecture, shapes)",
            path.display()
        )),
        Err(e) => fail(
            e.to_string(),
            "reinstall the package, or set estimator.weights to a safetensors file with its yaw_cnn.json beside it",
        ),
    }
}

/// The first address `addr` resolves to.
fn resolve(addr: &str) -> Result<SocketAddr, String> {
    addr.to_socket_addrs()
        .map_err(|e| format!("{addr:?}: {e}"))?
        .next()
        .ok_or_else(|| format!("{addr:?} resolves to no address"))
}

/// A TCP connection to the LiDAR at `addr` opens within a second.
pub fn lidar(addr: Option<&str>, mount: &str) -> Outcome {
    let var = format!("TUNNEL_LIDAR_{}", mount.to_uppercase());
    let Some(addr) = addr else {
        return fail(
            "no address",
            format!("set {var} in /etc/default/tunnel (or --lidar-{mount})"),
        );
    };
    let fix =
        format!("check the sensor's power, cable and IP address, and {var} in /etc/default/tunnel");
    match resolve(addr).and_then(|a| {
        TcpStream::connect_timeout(&a, Duration::from_secs(1)).map_err(|e| format!("{a}: {e}"))
    }) {
        Ok(_) => pass(format!("connected to {addr}")),
        Err(e) => fail(e, fix),
    }
}

/// The configured iceoryx2 root (`[ipc] root_path`) exists and is private to
/// this user (the service runs preflight as the executive's user). A missing one
/// would be made by the first process, but at boot it is tmpfiles' to make;
/// without `root_path` the bus is the shared /tmp/iceoryx2/, for the bench only.
pub fn bus_root(cfg: &Config) -> Outcome {
    let Some(root) = &cfg.ipc.root_path else {
        return fail(
            "no [ipc] root_path: the shared /tmp/iceoryx2/, which any local user can write",
            "set [ipc] root_path to the flight user's directory (docs/SECURITY.md, \"Deployment set-up\")",
        );
    };
    let fix = format!(
        "make it as docs/SECURITY.md says (install -d -o tunnel -g tunnel -m 0750 {})",
        root.display()
    );
    if !root.exists() {
        return fail(format!("{} does not exist", root.display()), fix);
    }
    match tunnel_ipc::root::check_private(root) {
        Ok(()) => pass(format!(
            "{} is this user's, written by no one else",
            root.display()
        )),
        Err(e) => fail(e.to_string(), fix),
    }
}

/// The autopilot's link opens: the serial port, a TCP connection, or a route to its UDP
/// address (UDP has no connection: no answer is awaited).
pub fn autopilot(fc: Option<&str>) -> Outcome {
    let fix = "check the autopilot's power and wiring, and TUNNEL_FC in /etc/default/tunnel";
    let Some(fc) = fc else {
        return fail("no link", "set TUNNEL_FC in /etc/default/tunnel (or --fc)");
    };
    let result = if let Some(rest) = fc.strip_prefix("serial:") {
        let port = rest.rsplit_once(':').map_or(rest, |(p, _)| p);
        open_serial(port).map(|()| format!("{port} opens for reading and writing"))
    } else if let Some(addr) = fc.strip_prefix("tcpout:") {
        resolve(addr).and_then(|a| {
            TcpStream::connect_timeout(&a, Duration::from_secs(1))
                .map(|_| format!("connected to {a}"))
                .map_err(|e| format!("{a}: {e}"))
        })
    } else if let Some(addr) = fc.strip_prefix("udpout:") {
        resolve(addr).and_then(|a| {
            let bind: SocketAddr = if a.is_ipv4() { "0.0.0.0:0" } else { "[::]:0" }
                .parse()
                .map_err(|_| "bind".to_string())?;
            UdpSocket::bind(bind)
                .and_then(|s| s.connect(a))
                .map(|()| format!("a route to {a} exists (UDP: no answer awaited)"))
                .map_err(|e| format!("{a}: {e}"))
        })
    } else if let Some(addr) = fc.strip_prefix("udpin:") {
        resolve(addr).and_then(|a| {
            UdpSocket::bind(a)
                .map(|_| format!("{a} can be bound to wait for the autopilot's datagrams"))
                .map_err(|e| format!("{a}: {e}"))
        })
    } else if let Some(addr) = fc.strip_prefix("tcpin:") {
        resolve(addr).and_then(|a| {
            std::net::TcpListener::bind(a)
                .map(|_| format!("{a} can be bound to wait for the autopilot's connection"))
                .map_err(|e| format!("{a}: {e}"))
        })
    } else {
        let forms = tunnel_bridge::link::FC_URL_FORMS.join(", ");
        return fail(
            format!("{fc:?} is none of {forms}"),
            "write TUNNEL_FC (or --fc) in one of those forms, as `tunnel bridge --fc` takes it",
        );
    };
    match result {
        Ok(d) => pass(d),
        Err(e) => fail(e, fix),
    }
}

fn open_serial(port: &str) -> Result<(), String> {
    use std::os::unix::fs::OpenOptionsExt;
    std::fs::OpenOptions::new()
        .read(true)
        .write(true)
        .custom_flags(libc::O_NOCTTY | libc::O_NONBLOCK)
        .open(port)
        .map(|_| ())
        .map_err(|e| format!("{port}: {e}"))
}

/// Interruptions of a busy SCHED_FIFO thread on the executive's CPU for `duration_s`
/// (`tunnel noise`): passes with at most one interruption longer than 200 µs per busy
/// second and none longer than 1 ms.
pub fn noise(cfg: &Config, duration_s: f64) -> Outcome {
    let ask = RtConfig {
        priority: cfg.rt.priority,
        cpu: cfg.rt.cpu,
        mlockall: false,
        required: false,
    };
    let ncfg = NoiseConfig {
        duration_ns: (duration_s * 1e9) as u64,
        busy_ns: 2_000_000,
        period_ns: 16_666_667,
        threshold_ns: 20_000,
    };
    let run = std::thread::spawn(move || {
        let rt = rt::apply(&ask).map_err(|e| e.to_string())?;
        measure_until(&ncfg, || false)
            .map(|r| (rt.cpus, r.figures()))
            .map_err(|e| e.to_string())
    })
    .join();
    let fix = "isolate the CPU and steer interrupts off it (docs/DEPLOYING.md, \"Keeping the executive's CPU to itself\"), then tunnel noise --cpu N --priority P --trace-irqs";
    match run {
        Ok(Ok((cpus, f))) => {
            let above_200 = f
                .rates
                .iter()
                .find(|r| r.above_us == 200)
                .map_or(f64::NAN, |r| r.interruptions_per_busy_s);
            let detail = format!(
                "CPUs {cpus:?}, {:.3} s busy: {above_200:.2} interruptions > 200 µs per busy s, longest {:.0} µs",
                f.busy_s, f.max_interruption_us
            );
            if above_200 <= 1.0 && f.max_interruption_us < 1000.0 {
                pass(detail)
            } else {
                fail(detail, fix)
            }
        }
        Ok(Err(e)) => fail(e, fix),
        Err(_) => fail("the measurement did not finish", fix),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cpu_lists_parse_as_the_kernel_writes_them() {
        assert_eq!(parse_cpu_list("1\n"), Some(vec![1]));
        assert_eq!(parse_cpu_list("0-2,5"), Some(vec![0, 1, 2, 5]));
        assert_eq!(parse_cpu_list("\n"), Some(vec![]));
        assert_eq!(parse_cpu_list("3-1"), None);
        assert_eq!(parse_cpu_list("x"), None);
    }

    #[test]
    fn the_bus_root_must_be_configured_exist_and_be_private() {
        let mut cfg = Config::default();
        assert!(
            !bus_root(&cfg).pass,
            "the shared root is for the bench only"
        );
        let dir = std::env::temp_dir().join(format!("preflight-root-{}", std::process::id()));
        cfg.ipc.root_path = Some(dir.clone());
        let missing = bus_root(&cfg);
        assert!(
            !missing.pass && missing.detail.contains("does not exist"),
            "{}",
            missing.detail
        );
        assert!(!dir.exists(), "preflight makes nothing");
        std::fs::create_dir_all(&dir).unwrap();
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o750)).unwrap();
        assert!(bus_root(&cfg).pass);
        std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o777)).unwrap();
        let open = bus_root(&cfg);
        assert!(
            !open.pass && open.detail.contains("lets group or others write"),
            "{}",
            open.detail
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn every_form_the_bridge_takes_is_checked_and_another_is_named_as_syntax() {
        let held = UdpSocket::bind("127.0.0.1:0").unwrap();
        let free = UdpSocket::bind("127.0.0.1:0")
            .unwrap()
            .local_addr()
            .unwrap();
        assert!(autopilot(Some(&format!("udpin:{free}"))).pass);
        let busy = autopilot(Some(&format!("udpin:{}", held.local_addr().unwrap())));
        assert!(
            !busy.pass && busy.detail.contains("in use"),
            "{}",
            busy.detail
        );
        let listening = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
        let taken = autopilot(Some(&format!("tcpin:{}", listening.local_addr().unwrap())));
        assert!(!taken.pass, "{}", taken.detail);
        assert!(autopilot(Some("tcpin:127.0.0.1:0")).pass);
        let typo = autopilot(Some("udp:127.0.0.1:14540"));
        assert!(
            !typo.pass && typo.detail.contains("udpin:HOST:PORT"),
            "{}",
            typo.detail
        );
        assert!(typo.fix.contains("one of those forms"), "{}", typo.fix);
    }
}
