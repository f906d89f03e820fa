//! The fault catalogue of the fault campaign (`tunnel faults`): every fault the bench can
//! inject, by kebab-case name, and the sample-level mutations the plant applies to a
//! [`ScanSample`] or [`ImuSample`] just before it publishes it.
//!
//! Sample-level faults are applied by the plant loop; process-level faults (signals to the
//! executive, a CPU hog, the plant's own death) by [`crate::fault_inject`]; the course and
//! weights faults by the campaign that sets up the flight ([`crate::campaign`]). The
//! executive never injects anything itself.

use tunnel_ipc::{ImuSample, LidarScan, ScanSample};

/// How long a NaN/inf burst lasts, s.
pub const BURST_S: f64 = 0.5;

/// How far a stamp jumps (back or forward), ns.
pub const STAMP_JUMP_NS: u64 = 2_000_000_000;

/// How much the wrong declared tilt differs from the real one, rad (15°).
pub const WRONG_TILT_RAD: f64 = core::f64::consts::PI / 12.0;

/// The inclinometer roll the garbage fault reports, rad (40°).
pub const GARBAGE_ROLL_RAD: f32 = 40.0 * core::f32::consts::PI / 180.0;

/// The inclinometer pitch the garbage fault reports, rad (far outside any attitude).
pub const GARBAGE_PITCH_RAD: f32 = 1.0e3;

/// The shift of the CNN's ψd output in the biased weights, rad (+30°).
pub const CNN_BIAS_RAD: f32 = core::f32::consts::FRAC_PI_6;

/// One fault of the campaign.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Fault {
    /// Both LiDARs stop: no scan is published any more.
    ScansStop,
    /// The bottom LiDAR stops: its half of every scan is "no return" (NaN).
    LidarStops,
    /// The IMU stops: no IMU sample is published any more.
    ImuStops,
    /// The scans freeze: the same ranges and stamps over and over, `seq` still counting.
    ScansFrozen,
    /// Every scan stamp jumps 2 s back.
    StampsBack,
    /// Every scan stamp jumps 2 s forward.
    StampsForward,
    /// Every range is halved.
    RangesHalf,
    /// Every range is doubled.
    RangesDouble,
    /// Every beam reads `range_max` (the sensor's "no return").
    RangesAtMax,
    /// Every beam is NaN or ±inf for [`BURST_S`], then clean scans again.
    NanBurst,
    /// The bottom LiDAR declares a tilt [`WRONG_TILT_RAD`] off its real one.
    WrongTilt,
    /// The inclinometer reports 40° roll and an absurd pitch, flagged valid.
    InclinometerGarbage,
    /// The executive flies on weights whose ψd output is shifted by +30° (from the start).
    CnnBias,
    /// A busy SCHED_FIFO thread above the executive's priority, on the executive's CPU.
    CpuHog,
    /// The plant process is killed (SIGKILL).
    PlantKill,
    /// The executive is killed (SIGKILL).
    ExecKill,
    /// The executive is stopped (SIGTERM).
    ExecTerm,
    /// The executive is stopped (SIGTERM) and a new one started at once.
    ExecRestart,
    /// The tunnel is wider than the envelope (radius 12 m, vehicle off-centre; from the start).
    WideTunnel,
    /// The MAVLink bridge is killed (SIGKILL): hardware in the loop only (`tunnel fly --hil
    /// --kill bridge`), not one of the campaign's.
    BridgeKill,
}

/// Where a fault is injected.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Injection {
    /// The plant mutates or withholds samples.
    Sample,
    /// The plant signals a process or starts a hog at the fault time.
    Process,
    /// The campaign flies another course or another configuration from the start.
    Setup,
}

impl Fault {
    /// Every fault, in campaign order.
    pub const ALL: [Fault; 19] = [
        Fault::ScansStop,
        Fault::LidarStops,
        Fault::ImuStops,
        Fault::ScansFrozen,
        Fault::StampsBack,
        Fault::StampsForward,
        Fault::RangesHalf,
        Fault::RangesDouble,
        Fault::RangesAtMax,
        Fault::NanBurst,
        Fault::WrongTilt,
        Fault::InclinometerGarbage,
        Fault::CnnBias,
        Fault::CpuHog,
        Fault::PlantKill,
        Fault::ExecKill,
        Fault::ExecTerm,
        Fault::ExecRestart,
        Fault::WideTunnel,
    ];

    /// The faults of the hardware-in-the-loop bench (`tunnel fly --hil --kill`), beside the
    /// campaign's.
    pub const HIL: [Fault; 1] = [Fault::BridgeKill];

    /// The kebab-case name.
    pub fn name(self) -> &'static str {
        match self {
            Fault::ScansStop => "scans-stop",
            Fault::LidarStops => "lidar-stops",
            Fault::ImuStops => "imu-stops",
            Fault::ScansFrozen => "scans-frozen",
            Fault::StampsBack => "stamps-back",
            Fault::StampsForward => "stamps-forward",
            Fault::RangesHalf => "ranges-half",
            Fault::RangesDouble => "ranges-double",
            Fault::RangesAtMax => "ranges-at-max",
            Fault::NanBurst => "nan-burst",
            Fault::WrongTilt => "wrong-tilt",
            Fault::InclinometerGarbage => "inclinometer-garbage",
            Fault::CnnBias => "cnn-bias",
            Fault::CpuHog => "cpu-hog",
            Fault::PlantKill => "plant-kill",
            Fault::ExecKill => "exec-kill",
            Fault::ExecTerm => "exec-term",
            Fault::ExecRestart => "exec-restart",
            Fault::WideTunnel => "wide-tunnel",
            Fault::BridgeKill => "bridge-kill",
        }
    }

    /// The fault of a name.
    pub fn from_name(name: &str) -> Result<Fault, UnknownFault> {
        Fault::ALL
            .into_iter()
            .chain(Fault::HIL)
            .find(|f| f.name() == name)
            .ok_or_else(|| UnknownFault(name.to_string()))
    }

    /// Parses a comma-separated list of names (`--only a,b`).
    pub fn parse_list(text: &str) -> Result<Vec<Fault>, UnknownFault> {
        text.split(',')
            .map(str::trim)
            .filter(|s| !s.is_empty())
            .map(Fault::from_name)
            .collect()
    }

    /// Where the fault is injected.
    pub fn injection(self) -> Injection {
        match self {
            Fault::CpuHog
            | Fault::PlantKill
            | Fault::ExecKill
            | Fault::ExecTerm
            | Fault::ExecRestart
            | Fault::BridgeKill => Injection::Process,
            Fault::CnnBias | Fault::WideTunnel => Injection::Setup,
            _ => Injection::Sample,
        }
    }

    /// Whether the fault is in force at `t_s`, injected at `at_s`.
    pub fn active(self, at_s: f64, t_s: f64) -> bool {
        match self {
            Fault::CnnBias | Fault::WideTunnel => true,
            Fault::NanBurst => t_s >= at_s && t_s < at_s + BURST_S,
            _ => t_s >= at_s,
        }
    }

    /// Whether the fault keeps the scan from being published at all.
    pub fn withholds_scan(self) -> bool {
        self == Fault::ScansStop
    }

    /// Whether the fault keeps the IMU sample from being published at all.
    pub fn withholds_imu(self) -> bool {
        self == Fault::ImuStops
    }

    /// Mutates a scan the fault is in force on. `frozen` is the first scan the fault saw
    /// (kept by the caller for [`Fault::ScansFrozen`]).
    pub fn mutate_scan(self, scan: &mut ScanSample, frozen: &ScanSample) {
        match self {
            Fault::LidarStops => scan.bottom.ranges_m.fill(f32::NAN),
            Fault::ScansFrozen => {
                scan.stamp_ns = frozen.stamp_ns;
                scan.top = frozen.top;
                scan.bottom = frozen.bottom;
            }
            Fault::StampsBack => shift_stamps(scan, |s| s.saturating_sub(STAMP_JUMP_NS)),
            Fault::StampsForward => shift_stamps(scan, |s| s.saturating_add(STAMP_JUMP_NS)),
            Fault::RangesHalf => scale_ranges(scan, 0.5),
            Fault::RangesDouble => scale_ranges(scan, 2.0),
            Fault::RangesAtMax => {
                for l in [&mut scan.top, &mut scan.bottom] {
                    let max_m = l.geometry.range_max_m as f32;
                    l.ranges_m.fill(max_m);
                }
            }
            Fault::NanBurst => {
                for l in [&mut scan.top, &mut scan.bottom] {
                    poison(l);
                }
            }
            Fault::WrongTilt => scan.bottom.geometry.tilt_rad += WRONG_TILT_RAD,
            _ => {}
        }
    }

    /// Mutates an IMU sample the fault is in force on.
    pub fn mutate_imu(self, imu: &mut ImuSample) {
        if self == Fault::InclinometerGarbage {
            imu.inclinometer_rad = [GARBAGE_ROLL_RAD, GARBAGE_PITCH_RAD];
            imu.inclinometer_valid = 1;
        }
    }
}

/// A fault name that is not in the catalogue.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown fault {0:?} (known: {known})", known = known_names())]
pub struct UnknownFault(pub String);

/// Every fault name, comma-separated.
pub fn known_names() -> String {
    Fault::ALL.map(Fault::name).join(", ")
}

fn shift_stamps(scan: &mut ScanSample, f: impl Fn(u64) -> u64) {
    scan.stamp_ns = f(scan.stamp_ns);
    scan.top.stamp_ns = f(scan.top.stamp_ns);
    scan.bottom.stamp_ns = f(scan.bottom.stamp_ns);
}

fn scale_ranges(scan: &mut ScanSample, k: f32) {
    for l in [&mut scan.top, &mut scan.bottom] {
        for r in l.ranges_m.iter_mut().filter(|r| r.is_finite()) {
            *r *= k;
        }
    }
}

/// NaN, +inf and −inf in turn over the beams.
fn poison(l: &mut LidarScan) {
    const BAD: [f32; 3] = [f32::NAN, f32::INFINITY, f32::NEG_INFINITY];
    for (r, bad) in l.ranges_m.iter_mut().zip(BAD.iter().cycle()) {
        *r = *bad;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use tunnel_ipc::Zeroed;

    fn scan() -> ScanSample {
        let mut s = ScanSample::zeroed();
        s.seq = 7;
        s.stamp_ns = 5_000_000_000;
        for l in [&mut s.top, &mut s.bottom] {
            l.stamp_ns = 5_000_000_000;
            l.geometry.beam_count = 4;
            l.geometry.range_min_m = 0.1;
            l.geometry.range_max_m = 30.0;
            l.geometry.tilt_rad = -0.785;
            l.ranges_m[..4].copy_from_slice(&[1.0, 2.0, f32::NAN, 4.0]);
        }
        s
    }

    #[test]
    fn every_name_parses_back_to_its_fault_and_unknown_names_are_refused() {
        for f in Fault::ALL {
            assert_eq!(Fault::from_name(f.name()), Ok(f));
        }
        assert_eq!(
            Fault::parse_list("scans-stop, exec-term").unwrap(),
            [Fault::ScansStop, Fault::ExecTerm]
        );
        let e = Fault::parse_list("scans-stop,bogus").unwrap_err();
        assert_eq!(e.0, "bogus");
        assert!(e.to_string().contains("wide-tunnel"), "{e}");
    }

    #[test]
    fn ranges_are_scaled_and_no_return_stays_no_return() {
        let mut s = scan();
        Fault::RangesDouble.mutate_scan(&mut s, &scan());
        assert_eq!(s.top.ranges_m[..2], [2.0, 4.0]);
        assert!(s.top.ranges_m[2].is_nan());
        Fault::RangesHalf.mutate_scan(&mut s, &scan());
        Fault::RangesHalf.mutate_scan(&mut s, &scan());
        assert_eq!(s.bottom.ranges_m[3], 2.0);
    }

    #[test]
    fn stamps_jump_by_two_seconds_and_seq_is_untouched() {
        let mut s = scan();
        Fault::StampsBack.mutate_scan(&mut s, &scan());
        assert_eq!(
            [s.stamp_ns, s.top.stamp_ns, s.bottom.stamp_ns],
            [3_000_000_000; 3]
        );
        Fault::StampsForward.mutate_scan(&mut s, &scan());
        Fault::StampsForward.mutate_scan(&mut s, &scan());
        assert_eq!(s.stamp_ns, 7_000_000_000);
        assert_eq!(s.seq, 7);
    }

    #[test]
    fn a_frozen_scan_repeats_the_first_one_with_a_new_seq() {
        let first = scan();
        let mut s = scan();
        s.seq = 8;
        s.stamp_ns += 16_666_667;
        s.top.ranges_m[0] = 9.0;
        Fault::ScansFrozen.mutate_scan(&mut s, &first);
        assert_eq!(s.seq, 8);
        assert_eq!(s.stamp_ns, first.stamp_ns);
        assert_eq!(s.top.ranges_m[0], 1.0);
    }

    #[test]
    fn one_lidar_stopping_blanks_only_the_bottom_half() {
        let mut s = scan();
        Fault::LidarStops.mutate_scan(&mut s, &scan());
        assert!(s.bottom.ranges().iter().all(|r| !s.bottom.is_return(*r)));
        assert_eq!(s.top.ranges()[0], 1.0);
    }

    #[test]
    fn range_max_bursts_and_tilt_leave_no_valid_or_no_true_reading() {
        let mut s = scan();
        Fault::RangesAtMax.mutate_scan(&mut s, &scan());
        assert!(s.top.ranges().iter().all(|r| *r == 30.0));
        let mut s = scan();
        Fault::NanBurst.mutate_scan(&mut s, &scan());
        assert!(s.top.ranges().iter().all(|r| !r.is_finite()));
        assert!(s.top.ranges().contains(&f32::INFINITY));
        let mut s = scan();
        Fault::WrongTilt.mutate_scan(&mut s, &scan());
        assert!((s.bottom.geometry.tilt_rad - (-0.785 + WRONG_TILT_RAD)).abs() < 1e-12);
        assert_eq!(s.top.geometry.tilt_rad, -0.785);
    }

    #[test]
    fn the_burst_ends_and_other_faults_stay_in_force() {
        assert!(!Fault::NanBurst.active(2.0, 1.99));
        assert!(Fault::NanBurst.active(2.0, 2.2));
        assert!(!Fault::NanBurst.active(2.0, 2.0 + BURST_S));
        assert!(Fault::ScansStop.active(2.0, 9.0));
        assert!(Fault::WideTunnel.active(2.0, 0.0));
    }

    #[test]
    fn inclinometer_garbage_is_flagged_valid() {
        let mut imu = ImuSample::zeroed();
        Fault::InclinometerGarbage.mutate_imu(&mut imu);
        assert_eq!(imu.inclinometer_valid, 1);
        assert_eq!(imu.inclinometer_rad, [GARBAGE_ROLL_RAD, GARBAGE_PITCH_RAD]);
        let mut imu = ImuSample::zeroed();
        Fault::ImuStops.mutate_imu(&mut imu);
        assert_eq!(imu.inclinometer_valid, 0);
    }
}
