//! `Topic`: a sample type bound to its service leaf name and the queue sizes
//! its subscribers need. The inputs of the executive travel on these; its
//! outputs (command, telemetry) on the output board ([`crate::board`]).

use crate::{BranchSample, FcLinkSample, ImuSample, TruthSample};
use core::marker::PhantomData;

/// A publish–subscribe topic: payload type, leaf name and QoS.
#[derive(Debug)]
pub struct Topic<T> {
    /// Leaf of the service name (the full name is `"{prefix}/{leaf}"`).
    pub leaf: &'static str,
    /// Samples kept for subscribers that connect late.
    pub history: usize,
    /// Samples a subscriber can queue before the oldest is overwritten.
    pub buffer: usize,
    _payload: PhantomData<fn() -> T>,
}

impl<T> Topic<T> {
    /// A topic on service leaf `leaf` with the given queue sizes.
    pub const fn new(leaf: &'static str, history: usize, buffer: usize) -> Self {
        Self {
            leaf,
            history,
            buffer,
            _payload: PhantomData,
        }
    }
}

/// IMU samples: up to 1 kHz against a 60 Hz frame, and the attitude filter
/// wants every one, so the queue holds several frames' worth.
pub const IMU_TOPIC: Topic<ImuSample> = Topic::new(crate::IMU, 1, 64);
/// The flight-controller link (10 Hz and at each change): the newest one counts.
pub const FC_LINK_TOPIC: Topic<FcLinkSample> = Topic::new(crate::FC_LINK, 1, 4);
/// The mission planner's branch (at each choice): the newest one counts, and
/// one sample of history lets an executive that starts later still see it.
pub const BRANCH_TOPIC: Topic<BranchSample> = Topic::new(crate::BRANCH, 1, 4);
/// Simulator ground truth, one per LiDAR sweep published. The queue holds a second of
/// lock-step flight at 17× real time (about 1.5 s at the usual 10–20×), so the recorder,
/// which looks every few milliseconds, takes every sample even while other work holds
/// its CPU.
pub const TRUTH_TOPIC: Topic<TruthSample> = Topic::new(crate::TRUTH, 1, 1024);
