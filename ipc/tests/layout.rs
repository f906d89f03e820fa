//! Sample layouts are part of the wire contract: a change here must come with
//! a new version in the sample's `type_name`.

use core::mem::{align_of, size_of};
use tunnel_ipc::*;

#[test]
fn sizes_and_alignments_are_fixed() {
    assert_eq!(size_of::<LidarScan>(), 4400);
    assert_eq!(size_of::<ScanSample>(), 8816);
    assert_eq!(size_of::<ImuSample>(), 56);
    assert_eq!(size_of::<CommandSample>(), 64);
    assert_eq!(size_of::<TelemetrySample>(), 200);
    assert_eq!(size_of::<TruthSample>(), 56);
    for a in [
        align_of::<LidarScan>(),
        align_of::<ScanSample>(),
        align_of::<ImuSample>(),
        align_of::<CommandSample>(),
        align_of::<TelemetrySample>(),
        align_of::<TruthSample>(),
    ] {
        assert_eq!(a, 8);
    }
}

#[test]
fn capacity_fits_a_hokuyo_ust10lx() {
    const { assert!(MAX_BEAMS >= 1081) };
    let mut scan = LidarScan::zeroed();
    scan.beam_count = 1081;
    assert_eq!(scan.ranges().len(), 1081);
    // A corrupt count never reads past the buffer.
    scan.beam_count = u32::MAX;
    assert_eq!(scan.ranges().len(), MAX_BEAMS);
}

#[test]
fn returns_follow_the_range_limits() {
    let mut scan = LidarScan::zeroed();
    scan.range_min_m = 0.1;
    scan.range_max_m = 30.0;
    assert!(scan.is_return(1.0));
    for bad in [f32::NAN, f32::INFINITY, -1.0, 0.05, 30.5] {
        assert!(!scan.is_return(bad), "{bad} accepted");
    }
}
