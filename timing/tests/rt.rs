//! Real-time setup: failures are warnings (or the first error when required), never panics,
//! and the report agrees with what the kernel says. Each step runs on a fresh thread. Whether
//! SCHED_FIFO and `mlockall` must succeed is decided from this process's capabilities and
//! limits, as the kernel decides it, so each test fails when its step does not do what the
//! kernel allows (as root, CI's case: both succeed).

use tunnel_timing::rt::{self, RtConfig, RtError, StepStatus, current_policy, policy_name};

/// `CAP_IPC_LOCK`: lock memory beyond `RLIMIT_MEMLOCK`.
const CAP_IPC_LOCK: u32 = 14;
/// `CAP_SYS_NICE`: real-time policies beyond `RLIMIT_RTPRIO`.
const CAP_SYS_NICE: u32 = 23;

/// Field `key` of /proc/self/status, without its unit.
fn status_field(key: &str) -> String {
    let status = std::fs::read_to_string("/proc/self/status").expect("/proc/self/status");
    status
        .lines()
        .find_map(|l| l.strip_prefix(key)?.strip_prefix(':'))
        .unwrap_or_else(|| panic!("no {key} in /proc/self/status"))
        .trim()
        .trim_end_matches(" kB")
        .to_string()
}

/// This process holds capability `bit` in its effective set.
fn capable(bit: u32) -> bool {
    let eff = u64::from_str_radix(&status_field("CapEff"), 16).expect("CapEff is hex");
    eff & (1 << bit) != 0
}

/// Memory of this process locked in RAM (`VmLck`), kB.
fn locked_kb() -> u64 {
    status_field("VmLck").parse().expect("VmLck in kB")
}

/// The soft limit of `resource`.
fn soft_limit(resource: libc::__rlimit_resource_t) -> libc::rlim_t {
    let mut r = libc::rlimit {
        rlim_cur: 0,
        rlim_max: 0,
    };
    // SAFETY: getrlimit(2) writes one rlimit through a valid pointer.
    assert_eq!(unsafe { libc::getrlimit(resource, &mut r) }, 0);
    r.rlim_cur
}

fn in_thread<T: Send + 'static>(f: impl FnOnce() -> T + Send + 'static) -> T {
    // A fresh thread, so policy and affinity changes never leak into other tests.
    std::thread::spawn(f).join().unwrap()
}

#[test]
fn impossible_cpu_is_a_warning_not_a_panic() {
    let report = in_thread(|| {
        rt::apply(&RtConfig {
            cpu: Some(4096),
            ..RtConfig::default()
        })
    })
    .unwrap();
    match &report.affinity {
        StepStatus::Failed { reason } => assert!(reason.contains("no such CPU"), "{reason}"),
        other => panic!("expected failure, got {other:?}"),
    }
    assert!(report.warnings.iter().any(|w| w.contains("4096")));
    assert!(!report.cpus.is_empty());
}

#[test]
fn impossible_cpu_is_an_error_when_required() {
    let err = in_thread(|| {
        rt::apply(&RtConfig {
            cpu: Some(4096),
            required: true,
            ..RtConfig::default()
        })
    })
    .unwrap_err();
    assert!(
        matches!(err, RtError::NoSuchCpu { cpu: 4096, .. }),
        "{err:?}"
    );
}

#[test]
fn priority_out_of_range_is_reported() {
    let (before, report) = in_thread(|| {
        let before = current_policy();
        let r = rt::apply(&RtConfig {
            priority: Some(150),
            ..RtConfig::default()
        });
        (before, r)
    });
    let report = report.unwrap();
    match &report.scheduling {
        StepStatus::Failed { reason } => assert!(reason.contains("150"), "{reason}"),
        other => panic!("expected failure, got {other:?}"),
    }
    // The thread's policy is left as it was.
    assert_eq!(report.policy, policy_name(before.0));
    assert_eq!(report.priority, before.1);
}

#[test]
fn fifo_report_matches_the_kernel() {
    let (report, policy, prio) = in_thread(|| {
        let r = rt::apply(&RtConfig {
            priority: Some(10),
            cpu: Some(0),
            mlockall: false,
            required: false,
        })
        .unwrap();
        let (p, q) = current_policy();
        (r, p, q)
    });
    // The report says what the kernel says.
    assert_eq!(report.policy, policy_name(policy));
    assert_eq!(report.priority, prio);
    // The kernel grants SCHED_FIFO 10 with CAP_SYS_NICE or an RLIMIT_RTPRIO of 10 or more.
    let allowed = capable(CAP_SYS_NICE) || soft_limit(libc::RLIMIT_RTPRIO) >= 10;
    match &report.scheduling {
        StepStatus::Applied => {
            assert!(allowed, "SCHED_FIFO without CAP_SYS_NICE or RLIMIT_RTPRIO");
            assert_eq!(report.policy, "SCHED_FIFO");
            assert_eq!(report.priority, 10);
        }
        StepStatus::Failed { reason } => {
            assert!(
                !allowed,
                "SCHED_FIFO refused although allowed (a real-time cgroup without runtime?): {reason}"
            );
            assert_ne!(report.policy, "SCHED_FIFO");
            assert!(report.warnings.iter().any(|w| w == reason));
        }
        StepStatus::NotRequested => panic!("priority was requested"),
    }
    if report.affinity == StepStatus::Applied {
        assert_eq!(report.cpus, vec![0]);
    }
    assert_eq!(report.requested_priority, Some(10));
    let slack_ns = report.timer_slack_ns.expect("timer slack read back");
    if report.timer_slack == StepStatus::Applied {
        // The kernel gives real-time threads zero slack and ignores the request for them.
        assert!(slack_ns <= rt::TIMER_SLACK_NS, "{report:?}");
    }
    assert!(!report.kernel_release.is_empty());
    let json = serde_json::to_value(&report).unwrap();
    for k in [
        "policy",
        "priority",
        "mlockall",
        "cpus",
        "kernel_release",
        "preempt_rt",
    ] {
        assert!(json.get(k).is_some(), "missing {k}");
    }
    assert!(json["scheduling"]["status"].is_string());
}

#[test]
fn mlockall_locks_memory_when_the_kernel_allows_it() {
    // mlockall(MCL_CURRENT) may lock beyond RLIMIT_MEMLOCK only with CAP_IPC_LOCK; without it
    // the process's whole address space must fit under the limit.
    let limit = soft_limit(libc::RLIMIT_MEMLOCK);
    let size_bytes = status_field("VmSize").parse::<u64>().expect("VmSize in kB") * 1024;
    let must_lock = capable(CAP_IPC_LOCK) || limit == libc::RLIM_INFINITY;
    let cannot_lock = !must_lock && limit < size_bytes;
    let before_kb = locked_kb();
    let report = in_thread(|| {
        rt::apply(&RtConfig {
            mlockall: true,
            ..RtConfig::default()
        })
    })
    .unwrap();
    let (during_kb, size_during_kb) = (locked_kb(), status_field("VmSize"));
    // Undo first, so the rest of this test binary runs unlocked whatever is asserted below.
    // SAFETY: plain syscall.
    let unlocked = unsafe { libc::munlockall() } == 0;
    assert!(unlocked, "munlockall failed");
    assert_eq!(report.mlockall, report.memory_lock == StepStatus::Applied);
    assert_eq!(
        report.mlockall,
        !report.warnings.iter().any(|w| w.contains("mlockall"))
    );
    if must_lock {
        assert_eq!(report.memory_lock, StepStatus::Applied, "{report:?}");
    }
    if cannot_lock {
        assert!(
            matches!(&report.memory_lock, StepStatus::Failed { reason } if reason.to_lowercase().contains("memlock")),
            "{report:?}"
        );
    }
    // What the kernel says: the address space locked (all but the kernel's special
    // mappings such as the vDSO), or nothing more than before.
    if report.mlockall {
        let size_kb: u64 = size_during_kb.parse().expect("VmSize in kB");
        assert!(
            during_kb > 0 && during_kb >= size_kb / 2,
            "VmLck {during_kb} kB of VmSize {size_kb} kB"
        );
        assert_eq!(locked_kb(), 0, "VmLck after munlockall");
    } else {
        assert_eq!(during_kb, before_kb, "a failed mlockall locked memory");
    }
}
