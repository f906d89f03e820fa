//! Real-time setup of the calling thread and process: SCHED_FIFO priority, CPU affinity,
//! `mlockall`, timer slack — each step reported with what it obtained or why it could not be
//! applied.
//!
//! Scheduling, affinity and timer slack apply to the **calling thread** (call [`apply`] on the
//! frame thread); `mlockall` applies to the whole process. With `required = false` a failed step
//! becomes a warning in the report and the executive runs on; with `required = true` the first
//! failure is returned as an [`RtError`].
//!
//! ```
//! use tunnel_timing::rt::{apply, RtConfig};
//! // Ask for nothing but the read-back: never fails.
//! let report = apply(&RtConfig::default()).unwrap();
//! assert!(!report.kernel_release.is_empty());
//! assert!(report.warnings.is_empty());
//! ```

use std::io;

use thread_priority::{
    RealtimeThreadSchedulePolicy, ThreadPriority, ThreadPriorityValue, ThreadSchedulePolicy,
    set_thread_priority_and_policy, thread_native_id,
};

/// Timer slack asked for, ns (the kernel's minimum useful value; default is 50 µs).
pub const TIMER_SLACK_NS: u64 = 1;

/// Real-time settings, usually read from the executive's TOML configuration.
#[derive(Debug, Clone, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RtConfig {
    /// SCHED_FIFO priority 1..=99 for the calling thread; `None` keeps the current policy.
    pub priority: Option<u8>,
    /// Pin the calling thread to this CPU index; `None` keeps the current affinity.
    pub cpu: Option<usize>,
    /// Lock all current and future pages of the process in RAM (`mlockall`).
    pub mlockall: bool,
    /// Fail on the first step that cannot be applied instead of warning.
    pub required: bool,
}

/// A value of [`RtConfig`] that can never be applied, named by its key.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum RtConfigError {
    /// `priority` is outside SCHED_FIFO's 1..=99.
    #[error("rt.priority = {0}: must be within 1..=99 (SCHED_FIFO)")]
    Priority(u8),
    /// `cpu` is beyond the largest CPU index Linux affinity masks can hold.
    #[error("rt.cpu = {0}: must be below {max}", max = CPU_SET_CAPACITY)]
    Cpu(usize),
}

/// Number of CPU indices a `cpu_set_t` can hold (1024 with glibc).
pub const CPU_SET_CAPACITY: usize = 8 * std::mem::size_of::<libc::cpu_set_t>();

impl RtConfig {
    /// Checks values that no machine could apply (for configuration loading); a CPU that
    /// exists in the mask but not on this machine is reported by [`apply`] instead.
    pub fn validate(&self) -> Result<(), RtConfigError> {
        if let Some(p) = self.priority
            && !(1..=99).contains(&p)
        {
            return Err(RtConfigError::Priority(p));
        }
        if let Some(c) = self.cpu
            && c >= CPU_SET_CAPACITY
        {
            return Err(RtConfigError::Cpu(c));
        }
        Ok(())
    }
}

/// The outcome of one setup step.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(tag = "status", rename_all = "snake_case")]
pub enum StepStatus {
    /// The configuration did not ask for this step.
    NotRequested,
    /// The step was applied.
    Applied,
    /// The step could not be applied; `reason` says why.
    Failed {
        /// Human-readable cause (no privilege, no such CPU, ...).
        reason: String,
    },
}

/// What the real-time setup obtained, read back from the kernel after applying.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct RtReport {
    /// SCHED_FIFO step.
    pub scheduling: StepStatus,
    /// CPU affinity step.
    pub affinity: StepStatus,
    /// `mlockall` step.
    pub memory_lock: StepStatus,
    /// Timer slack step (always attempted).
    pub timer_slack: StepStatus,
    /// Policy of the calling thread read back with `sched_getscheduler`: "SCHED_FIFO",
    /// "SCHED_RR", "SCHED_OTHER", "SCHED_BATCH", "SCHED_IDLE", "SCHED_DEADLINE" or "unknown(n)".
    pub policy: String,
    /// Static priority read back with `sched_getparam` (0 for non-real-time policies).
    pub priority: i32,
    /// Priority asked for.
    pub requested_priority: Option<u8>,
    /// `mlockall(MCL_CURRENT | MCL_FUTURE)` succeeded.
    pub mlockall: bool,
    /// CPUs the calling thread may run on, read back with `sched_getaffinity`.
    pub cpus: Vec<usize>,
    /// CPUs online (`sysconf(_SC_NPROCESSORS_ONLN)`).
    pub cpus_online: usize,
    /// Timer slack read back with `PR_GET_TIMERSLACK`, ns (0 for SCHED_FIFO threads: the
    /// kernel gives real-time threads no slack).
    pub timer_slack_ns: Option<u64>,
    /// `uname -r`.
    pub kernel_release: String,
    /// `uname -v` (names PREEMPT_RT / PREEMPT_DYNAMIC).
    pub kernel_version: String,
    /// The kernel is PREEMPT_RT (`/sys/kernel/realtime` is 1, or `uname -v` says PREEMPT_RT).
    pub preempt_rt: bool,
    /// One line per step that failed while not required, for the caller to log.
    pub warnings: Vec<String>,
}

/// Why a required real-time step failed.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum RtError {
    /// The priority is outside SCHED_FIFO's range.
    #[error("SCHED_FIFO priority {priority} is outside {min}..={max}")]
    PriorityOutOfRange {
        /// Priority asked for.
        priority: u8,
        /// Lowest FIFO priority.
        min: i32,
        /// Highest FIFO priority.
        max: i32,
    },
    /// Switching to SCHED_FIFO was refused.
    #[error("SCHED_FIFO priority {priority} not applied: {reason}")]
    Scheduling {
        /// Priority asked for.
        priority: u8,
        /// Why (e.g. no privilege).
        reason: String,
    },
    /// The CPU does not exist (beyond the CPU set size or not online).
    #[error("cannot pin to CPU {cpu}: no such CPU ({online} online)")]
    NoSuchCpu {
        /// CPU asked for.
        cpu: usize,
        /// CPUs online.
        online: usize,
    },
    /// `sched_setaffinity` failed for another reason.
    #[error("cannot pin to CPU {cpu}: {reason}")]
    Affinity {
        /// CPU asked for.
        cpu: usize,
        /// OS error.
        reason: String,
    },
    /// `mlockall` failed.
    #[error(
        "mlockall(MCL_CURRENT|MCL_FUTURE) failed: {reason} (needs CAP_IPC_LOCK, or a locked-memory limit above the process's size: LimitMEMLOCK=infinity in its systemd unit, memlock in limits.conf)"
    )]
    Mlockall {
        /// Why (e.g. no privilege, RLIMIT_MEMLOCK too small).
        reason: String,
    },
    /// `prctl(PR_SET_TIMERSLACK)` failed.
    #[error("prctl(PR_SET_TIMERSLACK, {TIMER_SLACK_NS}) failed: {reason}")]
    TimerSlack {
        /// OS error.
        reason: String,
    },
}

/// Applies `cfg` to the calling thread (and `mlockall` to the process) and reports what was
/// obtained. Not for the frame path (allocates the report); call once before the first frame.
pub fn apply(cfg: &RtConfig) -> Result<RtReport, RtError> {
    let mut warnings = Vec::new();
    let mut step = |r: Option<Result<(), RtError>>| -> Result<StepStatus, RtError> {
        match r {
            None => Ok(StepStatus::NotRequested),
            Some(Ok(())) => Ok(StepStatus::Applied),
            Some(Err(e)) if cfg.required => Err(e),
            Some(Err(e)) => {
                let reason = e.to_string();
                warnings.push(reason.clone());
                Ok(StepStatus::Failed { reason })
            }
        }
    };

    let memory_lock = step(cfg.mlockall.then(lock_memory))?;
    let affinity = step(cfg.cpu.map(pin_to_cpu))?;
    let scheduling = step(cfg.priority.map(set_fifo))?;
    let timer_slack = step(Some(set_timer_slack()))?;

    let (policy, priority) = current_policy();
    let (kernel_release, kernel_version) = uname();
    let preempt_rt = is_preempt_rt(&kernel_version);
    Ok(RtReport {
        scheduling,
        affinity,
        mlockall: memory_lock == StepStatus::Applied,
        memory_lock,
        timer_slack,
        policy: policy_name(policy),
        priority,
        requested_priority: cfg.priority,
        cpus: current_cpus(),
        cpus_online: cpus_online(),
        timer_slack_ns: current_timer_slack_ns(),
        kernel_release,
        kernel_version,
        preempt_rt,
        warnings,
    })
}

fn errno_reason(err: io::Error) -> String {
    match err.raw_os_error() {
        Some(libc::EPERM) => format!(
            "no privilege ({err}); needs root or CAP_SYS_NICE / CAP_IPC_LOCK, or matching limits.conf rtprio / memlock"
        ),
        Some(libc::ENOMEM) => format!("{err}; RLIMIT_MEMLOCK too small or no memory"),
        _ => err.to_string(),
    }
}

fn lock_memory() -> Result<(), RtError> {
    // SAFETY: plain syscall with flag arguments.
    let rc = unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) };
    if rc == 0 {
        Ok(())
    } else {
        Err(RtError::Mlockall {
            reason: errno_reason(io::Error::last_os_error()),
        })
    }
}

fn cpus_online() -> usize {
    // SAFETY: sysconf has no memory side effects.
    let n = unsafe { libc::sysconf(libc::_SC_NPROCESSORS_ONLN) };
    usize::try_from(n).unwrap_or(0)
}

fn pin_to_cpu(cpu: usize) -> Result<(), RtError> {
    let online = cpus_online();
    if cpu >= CPU_SET_CAPACITY {
        return Err(RtError::NoSuchCpu { cpu, online });
    }
    // SAFETY: cpu_set_t is plain data; CPU_ZERO/CPU_SET stay in bounds (cpu < setsize).
    let rc = unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        libc::CPU_ZERO(&mut set);
        libc::CPU_SET(cpu, &mut set);
        libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set)
    };
    if rc == 0 {
        return Ok(());
    }
    let err = io::Error::last_os_error();
    if err.raw_os_error() == Some(libc::EINVAL) {
        Err(RtError::NoSuchCpu { cpu, online })
    } else {
        Err(RtError::Affinity {
            cpu,
            reason: errno_reason(err),
        })
    }
}

fn set_fifo(priority: u8) -> Result<(), RtError> {
    let policy = ThreadSchedulePolicy::Realtime(RealtimeThreadSchedulePolicy::Fifo);
    // SAFETY: plain syscalls without memory arguments.
    let (min, max) = unsafe {
        (
            libc::sched_get_priority_min(libc::SCHED_FIFO),
            libc::sched_get_priority_max(libc::SCHED_FIFO),
        )
    };
    let out_of_range = RtError::PriorityOutOfRange { priority, min, max };
    if i32::from(priority) < min || i32::from(priority) > max {
        return Err(out_of_range);
    }
    let value = ThreadPriorityValue::try_from(priority).map_err(|_| out_of_range.clone())?;
    // Note: set_current_thread_priority would keep the current (SCHED_OTHER) policy and only
    // change nice; the policy must be given explicitly.
    set_thread_priority_and_policy(
        thread_native_id(),
        ThreadPriority::Crossplatform(value),
        policy,
    )
    .map_err(|e| RtError::Scheduling {
        priority,
        reason: match e {
            thread_priority::Error::OS(code) => errno_reason(io::Error::from_raw_os_error(code)),
            thread_priority::Error::PriorityNotInRange(r) => {
                return RtError::PriorityOutOfRange {
                    priority,
                    min: *r.start(),
                    max: *r.end(),
                };
            }
            other => other.to_string(),
        },
    })
}

fn set_timer_slack() -> Result<(), RtError> {
    // SAFETY: PR_SET_TIMERSLACK takes an integer argument.
    let rc = unsafe { libc::prctl(libc::PR_SET_TIMERSLACK, TIMER_SLACK_NS as libc::c_ulong) };
    if rc == 0 {
        Ok(())
    } else {
        Err(RtError::TimerSlack {
            reason: errno_reason(io::Error::last_os_error()),
        })
    }
}

/// The calling thread's timer slack in ns, if it can be read.
pub fn current_timer_slack_ns() -> Option<u64> {
    // SAFETY: PR_GET_TIMERSLACK takes no pointer; it returns the slack.
    let v = unsafe { libc::prctl(libc::PR_GET_TIMERSLACK) };
    u64::try_from(v).ok()
}

/// The calling thread's scheduling policy (raw `SCHED_*`) and static priority, read with
/// `sched_getscheduler(0)` / `sched_getparam(0)`.
pub fn current_policy() -> (i32, i32) {
    // SAFETY: pid 0 = calling thread; `param` is a valid out pointer.
    unsafe {
        let policy = libc::sched_getscheduler(0);
        let mut param: libc::sched_param = std::mem::zeroed();
        let prio = if libc::sched_getparam(0, &mut param) == 0 {
            param.sched_priority
        } else {
            0
        };
        (policy, prio)
    }
}

/// Name of a raw `SCHED_*` policy value.
pub fn policy_name(policy: i32) -> String {
    // SCHED_RESET_ON_FORK may be or-ed in.
    let p = policy & !libc::SCHED_RESET_ON_FORK;
    match p {
        libc::SCHED_FIFO => "SCHED_FIFO".into(),
        libc::SCHED_RR => "SCHED_RR".into(),
        libc::SCHED_OTHER => "SCHED_OTHER".into(),
        libc::SCHED_BATCH => "SCHED_BATCH".into(),
        libc::SCHED_IDLE => "SCHED_IDLE".into(),
        6 => "SCHED_DEADLINE".into(),
        n => format!("unknown({n})"),
    }
}

/// CPUs the calling thread may run on (`sched_getaffinity(0)`); empty if it cannot be read.
pub fn current_cpus() -> Vec<usize> {
    // SAFETY: `set` is a valid out buffer of the size given.
    unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        if libc::sched_getaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &mut set) != 0 {
            return Vec::new();
        }
        (0..CPU_SET_CAPACITY)
            .filter(|&c| libc::CPU_ISSET(c, &set))
            .collect()
    }
}

fn c_chars_to_string(chars: &[libc::c_char]) -> String {
    let bytes: Vec<u8> = chars
        .iter()
        .take_while(|&&c| c != 0)
        .map(|&c| c as u8)
        .collect();
    String::from_utf8_lossy(&bytes).into_owned()
}

/// Kernel release and version strings (`uname -r`, `uname -v`); empty if uname fails.
pub fn uname() -> (String, String) {
    // SAFETY: `u` is a valid out buffer; the fields are NUL-terminated on success.
    unsafe {
        let mut u: libc::utsname = std::mem::zeroed();
        if libc::uname(&mut u) != 0 {
            return (String::new(), String::new());
        }
        (c_chars_to_string(&u.release), c_chars_to_string(&u.version))
    }
}

/// Whether the running kernel is PREEMPT_RT: `/sys/kernel/realtime` reads 1, or the kernel
/// version string names PREEMPT_RT.
pub fn is_preempt_rt(kernel_version: &str) -> bool {
    let sys = std::fs::read_to_string("/sys/kernel/realtime")
        .map(|s| s.trim() == "1")
        .unwrap_or(false);
    sys || kernel_version.contains("PREEMPT_RT")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn policy_names() {
        assert_eq!(policy_name(libc::SCHED_FIFO), "SCHED_FIFO");
        assert_eq!(policy_name(libc::SCHED_OTHER), "SCHED_OTHER");
        assert_eq!(
            policy_name(libc::SCHED_FIFO | libc::SCHED_RESET_ON_FORK),
            "SCHED_FIFO"
        );
        assert_eq!(policy_name(42), "unknown(42)");
    }

    #[test]
    fn preempt_rt_from_version_string() {
        assert!(is_preempt_rt("#1 SMP PREEMPT_RT Tue Dec 1"));
    }

    #[test]
    fn validate_names_the_key() {
        let bad = RtConfig {
            priority: Some(0),
            ..RtConfig::default()
        };
        assert!(
            bad.validate()
                .unwrap_err()
                .to_string()
                .contains("rt.priority")
        );
        let bad = RtConfig {
            cpu: Some(4096),
            ..RtConfig::default()
        };
        assert_eq!(bad.validate(), Err(RtConfigError::Cpu(4096)));
        let ok = RtConfig {
            priority: Some(80),
            cpu: Some(1),
            mlockall: true,
            required: true,
        };
        assert_eq!(ok.validate(), Ok(()));
    }

    #[test]
    fn config_rejects_unknown_keys() {
        let err = serde_json::from_str::<RtConfig>(r#"{"priorty": 80}"#).unwrap_err();
        assert!(err.to_string().contains("priorty"));
        let ok: RtConfig = serde_json::from_str(r#"{"priority": 80, "cpu": 1}"#).unwrap();
        assert_eq!(ok.priority, Some(80));
        assert!(!ok.mlockall && !ok.required);
    }
}
