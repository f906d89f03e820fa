//! Flight modes, health reasons and yaw-estimate sources as they travel in samples.
//!
//! Samples store these as plain integers (`u8`, `u32`) so their layout is fixed
//! and any byte pattern is a valid sample; the helpers here convert back.

/// What the executive asks the vehicle to do this frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum Mode {
    /// Full speed law of the paper (Eq. 1).
    Nominal = 0,
    /// Fly on, but at vmin.
    Degraded = 1,
    /// Zero velocity, hold position.
    Hover = 2,
}

impl Mode {
    /// Decodes the `mode` byte of a sample; `None` for an unknown code.
    pub fn from_code(code: u8) -> Option<Self> {
        match code {
            0 => Some(Self::Nominal),
            1 => Some(Self::Degraded),
            2 => Some(Self::Hover),
            _ => None,
        }
    }

    /// Short lower-case name for logs and reports.
    pub fn name(self) -> &'static str {
        match self {
            Self::Nominal => "nominal",
            Self::Degraded => "degraded",
            Self::Hover => "hover",
        }
    }
}

/// Where the ψd used this frame came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum PsiSource {
    /// The yaw CNN.
    Cnn = 0,
    /// The geometric (plane-cut) estimator.
    Geometric = 1,
    /// Ground truth from the simulator (bench only).
    Truth = 2,
    /// The heading held through a junction (gyro yaw against the heading
    /// of travel), while no estimator's ψd is valid.
    Heading = 3,
    /// The multi-scan estimate (CNN and geometric ψd fused over scans with
    /// the gyro).
    MultiScan = 4,
    /// No estimate was usable this frame.
    None = 255,
}

impl PsiSource {
    /// Decodes the `psi_source` byte of a sample; `None` for an unknown code.
    pub fn from_code(code: u8) -> Option<Self> {
        match code {
            0 => Some(Self::Cnn),
            1 => Some(Self::Geometric),
            2 => Some(Self::Truth),
            3 => Some(Self::Heading),
            4 => Some(Self::MultiScan),
            255 => Some(Self::None),
            _ => None,
        }
    }

    /// Short lower-case name for logs and reports.
    pub fn name(self) -> &'static str {
        match self {
            Self::Cnn => "cnn",
            Self::Geometric => "geometric",
            Self::Truth => "truth",
            Self::Heading => "heading",
            Self::MultiScan => "multi_scan",
            Self::None => "none",
        }
    }
}

/// Health reasons as a bit set (`u32` in samples): several can hold at once.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct Reason(pub u32);

impl Reason {
    /// Everything is fine.
    pub const NONE: Reason = Reason(0);
    /// No fresh scan for more than the allowed number of frames.
    pub const STALE_SCAN: Reason = Reason(1 << 0);
    /// No fresh IMU sample.
    pub const STALE_IMU: Reason = Reason(1 << 1);
    /// A task exceeded its budget on several consecutive frames.
    pub const OVERRUN: Reason = Reason(1 << 2);
    /// A non-finite or out-of-range estimate (ψd, circle C, attitude).
    pub const INVALID_ESTIMATE: Reason = Reason(1 << 3);
    /// Too few valid LiDAR returns to trust the section.
    pub const TOO_FEW_POINTS: Reason = Reason(1 << 4);
    /// CNN and geometric ψd disagree beyond the threshold.
    pub const ESTIMATOR_DISAGREE: Reason = Reason(1 << 5);
    /// Free radius rc below the UAV half span.
    pub const NARROW: Reason = Reason(1 << 6);
    /// Recovering: waiting for enough good frames before returning to Nominal.
    pub const RECOVERING: Reason = Reason(1 << 7);
    /// The command stream went stale at the consumer (plant or bridge watchdog).
    pub const STALE_COMMAND: Reason = Reason(1 << 8);
    /// The executive is starting and has not yet seen its first sensor samples.
    pub const STARTUP: Reason = Reason(1 << 9);
    /// The executive stopped in order (a signal or its frame limit): the last
    /// command of its run. A consumer may take up a new run at once.
    pub const STOPPED: Reason = Reason(1 << 10);
    /// The scan is outside the envelope the executive was built and trained
    /// for: the section is not closed around the vehicle, rc is beyond what
    /// the sensor reaches or the CNN was trained on, or an estimator is invalid.
    pub const ENVELOPE: Reason = Reason(1 << 11);
    /// A scan contradicts the configured sensors: its declared beams, angles,
    /// mounting or range limits differ from the configuration's.
    pub const IMPLAUSIBLE_SCAN: Reason = Reason(1 << 12);
    /// One LiDAR's sweeps are missing, refused for their stamps, or too far
    /// from the other's to pair: the frame cannot see both rings.
    pub const LIDAR_MISSING: Reason = Reason(1 << 13);
    /// The flight-controller bridge reports the autopilot's heartbeat lost: setpoints may
    /// not reach it, and when it is back it is first told to hover.
    pub const FC_LINK_LOST: Reason = Reason(1 << 14);
    /// The scan's ψd would turn the UAV farther from its heading of travel
    /// than the forward guard allows (`tunnel_tasks::forward`): the frame
    /// steers along that heading instead.
    pub const HEADING_HELD: Reason = Reason(1 << 15);
    /// Both rings see a wall across the passage closing in, within the
    /// braking distance at the speed flown (`tunnel_tasks::ahead`): Hover, or
    /// Degraded with no forward speed while turning into a chosen branch.
    pub const WALL_AHEAD: Reason = Reason(1 << 16);

    /// Every defined reason with its name, in bit order.
    pub const ALL: [(Reason, &'static str); 17] = [
        (Self::STALE_SCAN, "stale_scan"),
        (Self::STALE_IMU, "stale_imu"),
        (Self::OVERRUN, "overrun"),
        (Self::INVALID_ESTIMATE, "invalid_estimate"),
        (Self::TOO_FEW_POINTS, "too_few_points"),
        (Self::ESTIMATOR_DISAGREE, "estimator_disagree"),
        (Self::NARROW, "narrow"),
        (Self::RECOVERING, "recovering"),
        (Self::STALE_COMMAND, "stale_command"),
        (Self::STARTUP, "startup"),
        (Self::STOPPED, "stopped"),
        (Self::ENVELOPE, "envelope"),
        (Self::IMPLAUSIBLE_SCAN, "implausible_scan"),
        (Self::LIDAR_MISSING, "lidar_missing"),
        (Self::FC_LINK_LOST, "fc_link_lost"),
        (Self::HEADING_HELD, "heading_held"),
        (Self::WALL_AHEAD, "wall_ahead"),
    ];

    /// True when every bit of `other` is set in `self`.
    pub fn contains(self, other: Reason) -> bool {
        self.0 & other.0 == other.0
    }

    /// True when no reason is set.
    pub fn is_empty(self) -> bool {
        self.0 == 0
    }

    /// Iterates the names of the set reasons (no allocation).
    pub fn names(self) -> impl Iterator<Item = &'static str> {
        Self::ALL
            .into_iter()
            .filter(move |(r, _)| self.contains(*r))
            .map(|(_, n)| n)
    }
}

impl core::ops::BitOr for Reason {
    type Output = Reason;
    fn bitor(self, rhs: Reason) -> Reason {
        Reason(self.0 | rhs.0)
    }
}

impl core::ops::BitOrAssign for Reason {
    fn bitor_assign(&mut self, rhs: Reason) {
        self.0 |= rhs.0;
    }
}

impl core::fmt::Display for Reason {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        if self.is_empty() {
            return f.write_str("none");
        }
        for (i, n) in self.names().enumerate() {
            if i > 0 {
                f.write_str("+")?;
            }
            f.write_str(n)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mode_codes_round_trip() {
        for m in [Mode::Nominal, Mode::Degraded, Mode::Hover] {
            assert_eq!(Mode::from_code(m as u8), Some(m));
        }
        assert_eq!(Mode::from_code(3), None);
    }

    #[test]
    fn psi_source_codes_round_trip() {
        for s in [
            PsiSource::Cnn,
            PsiSource::Geometric,
            PsiSource::Truth,
            PsiSource::Heading,
            PsiSource::MultiScan,
            PsiSource::None,
        ] {
            assert_eq!(PsiSource::from_code(s as u8), Some(s));
        }
        assert_eq!(PsiSource::from_code(9), None);
    }

    #[test]
    fn reasons_combine_and_print() {
        let r = Reason::STALE_SCAN | Reason::NARROW;
        assert!(r.contains(Reason::NARROW));
        assert!(!r.contains(Reason::STALE_IMU));
        assert_eq!(r.to_string(), "stale_scan+narrow");
        assert_eq!(Reason::NONE.to_string(), "none");
        let bits: u32 = Reason::ALL.iter().map(|(r, _)| r.0).fold(0, |a, b| {
            assert_eq!(a & b, 0, "reason bits overlap");
            a | b
        });
        assert_eq!(bits.count_ones() as usize, Reason::ALL.len());
    }
}
