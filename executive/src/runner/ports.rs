//! The executive's ports on the bus, and what a frame takes from them: the newest sweep of
//! each LiDAR (held in place until a newer one comes), the IMU queue, the newest
//! flight-controller link report and branch command, and (bench only) the ground truth.
//! Every receive loop is bounded by its subscriber's queue; a receive error is counted,
//! never fatal.

use super::Executive;
use crate::pairing::Pairing;
use crate::tap::TapRecord;
use core::time::Duration;
use iceoryx2::identifiers::UniquePublisherId;
use iceoryx2::port::listener::{Listener, ListenerWaitError};
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use tunnel_ipc::{
    BRANCH_TOPIC, BranchSample, Bus, BusError, COMMAND, FC_LINK_TOPIC, FcLinkSample, IMU_TOPIC,
    ImuSample, LidarSample, Mount, OutputWriter, SCAN, TRUTH_TOPIC, TruthSample,
};
use tunnel_tasks::junction::Branch;
use tunnel_timing::now_ns;

/// The ports of one executive.
pub struct Ports<S: Service> {
    pub(super) scans: [Subscriber<S, LidarSample, ()>; 2],
    pub(super) imu: Subscriber<S, ImuSample, ()>,
    pub(super) fc_link: Subscriber<S, FcLinkSample, ()>,
    pub(super) branch: Subscriber<S, BranchSample, ()>,
    pub(super) truth: Option<Subscriber<S, TruthSample, ()>>,
    pub(super) outputs: OutputWriter<S>,
    pub(super) scan_listener: Listener<S>,
    pub(super) command_notifier: Notifier<S>,
}

/// How long a starting run waits for the readers of an ended run to let go of the
/// output board before the board counts as another's (start-up only).
const BOARD_CLAIM_WAIT: Duration = Duration::from_secs(2);

impl<S: Service> Ports<S> {
    /// Opens every port the executive needs on `bus`; the truth subscriber
    /// only when the truth estimator is configured. The output board is
    /// claimed for the run `epoch` ([`Bus::claim_output_board`], waiting up to
    /// [`BOARD_CLAIM_WAIT`] for an ended run's readers to let go of it).
    pub fn open(bus: &Bus<S>, with_truth: bool, epoch: u64) -> Result<Self, BusError> {
        Ok(Self {
            scans: [
                bus.subscriber(&Mount::Top.topic())?,
                bus.subscriber(&Mount::Bottom.topic())?,
            ],
            imu: bus.subscriber(&IMU_TOPIC)?,
            fc_link: bus.subscriber(&FC_LINK_TOPIC)?,
            branch: bus.subscriber(&BRANCH_TOPIC)?,
            truth: if with_truth {
                Some(bus.subscriber(&TRUTH_TOPIC)?)
            } else {
                None
            },
            outputs: bus.claim_output_board(epoch, BOARD_CLAIM_WAIT)?,
            scan_listener: bus.listener(SCAN)?,
            command_notifier: bus.notifier(COMMAND)?,
        })
    }
}

/// Most wake-ups of the scan event one lock-step wait goes through (a bound
/// on the loop; a notifier gone mad ends the wait as a timeout).
const MAX_WAKEUPS: u32 = 64;

/// Most IMU samples one frame takes: the subscriber's whole queue.
pub(super) const IMU_BATCH: usize = IMU_TOPIC.buffer + 1;

impl<S: Service> Executive<S> {
    /// Lock-step: whether a scan arrived within the data timeout from now.
    /// Wake-ups without a sample before the deadline are counted and waited
    /// through (at most [`MAX_WAKEUPS`] of them).
    pub(super) fn wait_for_scan(&mut self) -> bool {
        let deadline_ns = now_ns().saturating_add(self.config.frame.data_timeout_ns());
        let mut arrived = self.sweep_waiting();
        for _ in 0..MAX_WAKEUPS {
            let left_ns = deadline_ns.saturating_sub(now_ns());
            if arrived || left_ns == 0 {
                break;
            }
            let left = Duration::from_nanos(left_ns);
            match tunnel_ipc::wait::wait_at_most(&self.ports.scan_listener, |_| {}, left) {
                // A signal (SIGINT or SIGTERM ending the run) woke the wait:
                // no fault of the bus.
                Ok(_) | Err(ListenerWaitError::InterruptSignal) => {}
                Err(_) => self.stats.ipc_errors += 1,
            }
            arrived = self.sweep_waiting();
            if !arrived && now_ns() < deadline_ns {
                self.stats.spurious_wakeups += 1;
            }
        }
        // Consume any further wake-ups so the next wait really waits.
        let _ = self.ports.scan_listener.try_wait(|_| {});
        arrived
    }

    /// Whether either LiDAR's subscriber holds a sweep not yet taken.
    pub(super) fn sweep_waiting(&self) -> bool {
        self.ports
            .scans
            .iter()
            .any(|s| s.has_samples().unwrap_or(false))
    }

    /// Takes the IMU queue into the batch (bounded by its capacity): the
    /// number of samples kept, and whether their publisher differs from the
    /// last one's (a restarted source: the samples of the old one before it
    /// are dropped, and the attitude filter starts over).
    pub(super) fn drain_imu(&mut self) -> (usize, bool) {
        let mut n = 0;
        let mut restarted = false;
        for _ in 0..IMU_BATCH {
            let sample = match self.ports.imu.receive() {
                Ok(Some(s)) => s,
                Ok(None) => break,
                Err(_) => {
                    self.stats.ipc_errors += 1;
                    break;
                }
            };
            let id = sample.header().publisher_id();
            if self.imu_writer != Some(id) {
                if self.imu_writer.is_some() {
                    restarted = true;
                    n = 0;
                    tracing::warn!(
                        "IMU samples now come from another publisher (a restarted driver or plant)"
                    );
                }
                self.imu_writer = Some(id);
            }
            if let Some(slot) = self.imu_batch.get_mut(n) {
                *slot = *sample;
                n += 1;
            }
        }
        if let Some(tap) = &mut self.tap {
            for s in self.imu_batch.iter().take(n) {
                tap.push(TapRecord::Imu(*s));
            }
        }
        (n, restarted)
    }

    /// Whether the newest flight-controller link report (kept from earlier frames when
    /// none came) says the link is lost; such frames are counted.
    pub(super) fn fc_link_lost(&mut self) -> bool {
        let now = &mut self.fc_link_lost_now;
        let errors = &mut self.stats.ipc_errors;
        drain(&self.ports.fc_link, FC_LINK_TOPIC.buffer, errors, |s| {
            *now = s.lost();
        });
        self.stats.fc_link_lost_frames += u64::from(self.fc_link_lost_now);
        self.fc_link_lost_now
    }

    /// The newest valid branch command (kept from earlier frames when none
    /// came); a code this version does not know is counted and ignored.
    pub(super) fn branch_command(&mut self) -> Option<Branch> {
        let (now, s) = (&mut self.branch_now, &mut self.stats);
        drain(
            &self.ports.branch,
            BRANCH_TOPIC.buffer,
            &mut s.ipc_errors,
            |b| match b.code() {
                Some(code) => *now = Some(crate::branch::of_code(code)),
                None => s.branch_commands_refused += 1,
            },
        );
        self.branch_now
    }

    /// Takes the newest sweep of `mount`'s subscriber in place (older queued
    /// ones are dropped; the one held is kept when nothing new came).
    pub(super) fn take_newest_sweep(&mut self, mount: Mount) {
        let k = mount.index();
        for _ in 0..=mount.topic().buffer {
            match self.ports.scans[k].receive() {
                Ok(Some(s)) => {
                    self.note_scan_writer(mount, s.header().publisher_id());
                    if let Some(tap) = &mut self.tap {
                        tap.push(TapRecord::Sweep(mount, *s));
                    }
                    self.sweeps[k] = Some(s);
                }
                Ok(None) => break,
                Err(_) => {
                    self.stats.ipc_errors += 1;
                    break;
                }
            }
        }
    }

    /// Counts what pairing refused or missed this frame.
    pub(super) fn count_pairing(&mut self, p: &Pairing) {
        if p.stale {
            self.stats.stale_stamps += 1;
        }
        if p.missing {
            self.stats.lidar_missing_frames += 1;
        }
    }

    /// The ground truth of a new pair's reference instant, if the truth
    /// estimator is in use and the plant published it (bench only).
    pub(super) fn truth_at(&mut self, p: Pairing) -> Option<f32> {
        let truth = self.ports.truth.as_ref()?;
        let mut psi = None;
        for _ in 0..=TRUTH_TOPIC.buffer {
            match truth.receive() {
                Ok(Some(t)) if p.fresh && t.stamp_ns == p.reference_ns => psi = Some(t.psi_d_rad),
                Ok(Some(_)) => {}
                _ => break,
            }
        }
        psi
    }

    /// Counts and logs a change of a LiDAR's publisher (not on its first sweep).
    pub(super) fn note_scan_writer(&mut self, mount: Mount, id: UniquePublisherId) {
        let writer = &mut self.scan_writers[mount.index()];
        if *writer == Some(id) {
            return;
        }
        if writer.is_some() {
            self.stats.scan_writer_changes += 1;
            tracing::warn!(
                lidar = mount.name(),
                changes = self.stats.scan_writer_changes,
                "sweeps now come from another publisher (a restarted driver or plant)"
            );
        }
        *writer = Some(id);
    }
}

/// Hands every sample queued on `sub` to `take`, oldest first: at most
/// `buffer + 1` (the whole queue, so the loop is bounded); a receive error is
/// counted in `ipc_errors` and ends the drain.
fn drain<S: Service, T: core::fmt::Debug + ZeroCopySend>(
    sub: &Subscriber<S, T, ()>,
    buffer: usize,
    ipc_errors: &mut u64,
    mut take: impl FnMut(&T),
) {
    for _ in 0..=buffer {
        match sub.receive() {
            Ok(Some(s)) => take(&s),
            Ok(None) => break,
            Err(_) => {
                *ipc_errors += 1;
                break;
            }
        }
    }
}
