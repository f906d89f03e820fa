//! Real-time setup: failures are warnings (or the first error when required), never panics,
//! and the report agrees with what the kernel says. Runs on the test's own thread, so it does
//! not depend on privilege either way.

use tunnel_timing::rt::{self, RtConfig, RtError, StepStatus, current_policy, policy_name};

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
    // Whatever privilege we have, the report says what the kernel says.
    assert_eq!(report.policy, policy_name(policy));
    assert_eq!(report.priority, prio);
    match &report.scheduling {
        StepStatus::Applied => {
            assert_eq!(report.policy, "SCHED_FIFO");
            assert_eq!(report.priority, 10);
        }
        StepStatus::Failed { reason } => {
            assert_ne!(report.policy, "SCHED_FIFO");
            assert!(report.warnings.iter().any(|w| w == reason));
        }
        StepStatus::NotRequested => panic!("priority was requested"),
    }
    if report.affinity == StepStatus::Applied {
        assert_eq!(report.cpus, vec![0]);
    }
    assert_eq!(report.requested_priority, Some(10));
    assert!(report.timer_slack_ns.is_some());
    if report.timer_slack == StepStatus::Applied {
        // The kernel gives real-time threads zero slack and ignores the request for them.
        assert!(
            report.timer_slack_ns <= Some(rt::TIMER_SLACK_NS),
            "{report:?}"
        );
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
fn mlockall_report_is_consistent() {
    let report = in_thread(|| {
        rt::apply(&RtConfig {
            mlockall: true,
            ..RtConfig::default()
        })
    })
    .unwrap();
    assert_eq!(report.mlockall, report.memory_lock == StepStatus::Applied);
    assert_eq!(
        report.mlockall,
        !report.warnings.iter().any(|w| w.contains("mlockall"))
    );
    // Undo, so the rest of this test binary runs unlocked.
    // SAFETY: plain syscall.
    unsafe { libc::munlockall() };
}
