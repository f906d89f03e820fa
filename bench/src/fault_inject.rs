//! The plant's side of a fault campaign flight: which fault, when, and the process-level
//! injections (a signal to the executive, a CPU hog on its CPU, the plant's own SIGKILL),
//! fired once at the fault time on the plant's simulated clock.

use crate::fault::{Fault, Injection};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};
use tunnel_ipc::{ImuSample, ScanSample, Zeroed};

/// The longest a CPU hog runs, s of wall time, whatever the flight does.
pub const HOG_MAX_S: f64 = 20.0;

/// The hog's busy slice, then its pause: short pauses let the executive start a frame that
/// the next slice then preempts, so frames overrun rather than never run.
const HOG_BUSY: Duration = Duration::from_millis(20);
const HOG_PAUSE: Duration = Duration::from_micros(500);

/// A fault to inject in one flight.
#[derive(Debug, Clone, PartialEq)]
pub struct FaultPlan {
    /// The fault.
    pub fault: Fault,
    /// Simulated time of injection, s.
    pub at_s: f64,
    /// The pid the signal faults signal: the executive's (the bridge's for `bridge-kill`).
    pub target_pid: Option<u32>,
    /// The CPU the hog is pinned to (the executive's).
    pub hog_cpu: Option<usize>,
    /// The hog's SCHED_FIFO priority.
    pub hog_priority: i32,
}

/// Why a process-level injection failed.
#[derive(Debug, thiserror::Error)]
pub enum InjectError {
    /// A signal fault without the executive's pid.
    #[error("the fault {0} needs the pid of the process it signals (--fault-pid)")]
    NoTarget(&'static str),
    /// kill(2) failed.
    #[error("signalling pid {pid}: {io_error}")]
    Signal {
        /// The target.
        pid: u32,
        /// Why.
        io_error: std::io::Error,
    },
    /// The hog thread could not be started.
    #[error("starting the CPU hog: {0}")]
    Hog(std::io::Error),
}

/// The state of one injection across the flight.
pub struct Injector {
    plan: FaultPlan,
    frozen: Option<Box<ScanSample>>,
    fired: bool,
    hog: Option<Hog>,
}

impl Injector {
    /// An injector that has not fired yet.
    pub fn new(plan: FaultPlan) -> Self {
        Self {
            plan,
            frozen: None,
            fired: false,
            hog: None,
        }
    }

    /// The plan.
    pub fn plan(&self) -> &FaultPlan {
        &self.plan
    }

    /// Whether the fault is in force at `t_s`.
    pub fn active(&self, t_s: f64) -> bool {
        self.plan.fault.active(self.plan.at_s, t_s)
    }

    /// Whether the scan due at `t_s` is withheld.
    pub fn withholds_scan(&self, t_s: f64) -> bool {
        self.plan.fault.withholds_scan() && self.active(t_s)
    }

    /// Mutates the scan due at `t_s` if the fault is in force.
    pub fn on_scan(&mut self, t_s: f64, scan: &mut ScanSample) {
        if !self.active(t_s) {
            return;
        }
        let frozen = self.frozen.get_or_insert_with(|| {
            let mut b = Box::new(ScanSample::zeroed());
            *b = *scan;
            b
        });
        self.plan.fault.mutate_scan(scan, frozen);
    }

    /// Mutates the IMU sample due at `t_s`; false when it is withheld.
    pub fn on_imu(&self, t_s: f64, imu: &mut ImuSample) -> bool {
        if !self.active(t_s) {
            return true;
        }
        self.plan.fault.mutate_imu(imu);
        !self.plan.fault.withholds_imu()
    }

    /// Fires the process-level injection once `t_s` reaches the fault time.
    pub fn on_time(&mut self, t_s: f64) -> Result<(), InjectError> {
        if self.fired || self.plan.fault.injection() != Injection::Process || t_s < self.plan.at_s {
            return Ok(());
        }
        self.fired = true;
        match self.plan.fault {
            Fault::ExecKill | Fault::BridgeKill => self.signal(libc::SIGKILL),
            Fault::ExecTerm | Fault::ExecRestart => self.signal(libc::SIGTERM),
            Fault::PlantKill => {
                // SAFETY: kill(2) on this very process.
                unsafe { libc::kill(libc::getpid(), libc::SIGKILL) };
                Ok(())
            }
            Fault::CpuHog => {
                self.hog = Some(Hog::start(self.plan.hog_cpu, self.plan.hog_priority)?);
                Ok(())
            }
            _ => Ok(()),
        }
    }

    fn signal(&self, sig: libc::c_int) -> Result<(), InjectError> {
        let pid = self
            .plan
            .target_pid
            .ok_or(InjectError::NoTarget(self.plan.fault.name()))?;
        // SAFETY: kill(2) on the pid the campaign gave (the executive it started).
        if unsafe { libc::kill(pid as libc::pid_t, sig) } != 0 {
            return Err(InjectError::Signal {
                pid,
                io_error: std::io::Error::last_os_error(),
            });
        }
        Ok(())
    }
}

/// A busy SCHED_FIFO thread pinned to one CPU; stopped when dropped.
struct Hog {
    stop: Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl Hog {
    fn start(cpu: Option<usize>, priority: i32) -> Result<Hog, InjectError> {
        let stop = Arc::new(AtomicBool::new(false));
        let flag = Arc::clone(&stop);
        let thread = std::thread::Builder::new()
            .name("cpu-hog".into())
            .spawn(move || hog(cpu, priority, &flag))
            .map_err(InjectError::Hog)?;
        Ok(Hog {
            stop,
            thread: Some(thread),
        })
    }
}

impl Drop for Hog {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// The hog's body: pin, raise to SCHED_FIFO `priority` (both best effort: without them it
/// is only a busy thread, and the executive's frames say whether it bit), then spin.
fn hog(cpu: Option<usize>, priority: i32, stop: &AtomicBool) {
    // SAFETY: affinity and scheduler of the calling thread (pid 0), with initialised
    // arguments.
    unsafe {
        if let Some(cpu) = cpu {
            let mut set: libc::cpu_set_t = std::mem::zeroed();
            libc::CPU_SET(cpu, &mut set);
            libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set);
        }
        let param = libc::sched_param {
            sched_priority: priority,
        };
        libc::sched_setscheduler(0, libc::SCHED_FIFO, &param);
    }
    let start = Instant::now();
    while !stop.load(Ordering::Relaxed) && start.elapsed().as_secs_f64() < HOG_MAX_S {
        let slice = Instant::now();
        while slice.elapsed() < HOG_BUSY {
            std::hint::spin_loop();
        }
        std::thread::sleep(HOG_PAUSE);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plan(fault: Fault) -> FaultPlan {
        FaultPlan {
            fault,
            at_s: 2.0,
            target_pid: None,
            hog_cpu: None,
            hog_priority: 1,
        }
    }

    #[test]
    fn scans_are_mutated_only_from_the_fault_time_and_frozen_on_the_first() {
        let mut inj = Injector::new(plan(Fault::ScansFrozen));
        let mut s = ScanSample::zeroed();
        s.stamp_ns = 10;
        s.top.ranges_m[0] = 1.0;
        inj.on_scan(1.0, &mut s);
        assert_eq!(s.stamp_ns, 10);
        inj.on_scan(2.0, &mut s);
        let mut next = s;
        next.seq = 2;
        next.stamp_ns = 20;
        next.top.ranges_m[0] = 3.0;
        inj.on_scan(2.1, &mut next);
        assert_eq!(
            (next.seq, next.stamp_ns, next.top.ranges_m[0]),
            (2, 10, 1.0)
        );
    }

    #[test]
    fn the_imu_is_withheld_only_after_the_fault_time() {
        let inj = Injector::new(plan(Fault::ImuStops));
        let mut imu = ImuSample::zeroed();
        assert!(inj.on_imu(1.9, &mut imu));
        assert!(!inj.on_imu(2.0, &mut imu));
        assert!(!Injector::new(plan(Fault::ScansStop)).withholds_scan(1.0));
        assert!(Injector::new(plan(Fault::ScansStop)).withholds_scan(2.5));
    }

    #[test]
    fn a_signal_fault_without_a_target_is_an_error_and_fires_once() {
        let mut inj = Injector::new(plan(Fault::ExecTerm));
        assert!(inj.on_time(1.0).is_ok());
        assert!(matches!(inj.on_time(2.0), Err(InjectError::NoTarget(_))));
        assert!(inj.on_time(2.1).is_ok());
    }
}
