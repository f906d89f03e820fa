//! Sample layouts are part of the wire contract: a change here must come with
//! a new version in the sample's `type_name`.

use core::mem::{align_of, size_of};
use tunnel_ipc::*;

#[test]
fn sizes_and_alignments_are_fixed() {
    assert_eq!(size_of::<LidarGeometry>(), 72);
    assert_eq!(size_of::<LidarScan>(), 4432);
    assert_eq!(size_of::<ScanSample>(), 8880);
    assert_eq!(size_of::<LidarSample>(), 4448);
    assert_eq!(size_of::<LidarDriverStats>(), 72);
    assert_eq!(size_of::<ImuSample>(), 56);
    assert_eq!(size_of::<FcLinkSample>(), 40);
    assert_eq!(size_of::<BranchSample>(), 24);
    assert_eq!(size_of::<CommandSample>(), 72);
    assert_eq!(size_of::<TelemetrySample>(), 224);
    assert_eq!(size_of::<TruthSample>(), 56);
    for a in [
        align_of::<LidarGeometry>(),
        align_of::<LidarScan>(),
        align_of::<ScanSample>(),
        align_of::<LidarSample>(),
        align_of::<ImuSample>(),
        align_of::<FcLinkSample>(),
        align_of::<BranchSample>(),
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
    scan.geometry.beam_count = 1081;
    assert_eq!(scan.ranges().len(), 1081);
    // A corrupt count never reads past the buffer.
    scan.geometry.beam_count = u32::MAX;
    assert_eq!(scan.ranges().len(), MAX_BEAMS);
}

#[test]
fn returns_follow_the_range_limits() {
    let mut scan = LidarScan::zeroed();
    scan.geometry.range_min_m = 0.1;
    scan.geometry.range_max_m = 30.0;
    assert!(scan.is_return(1.0));
    for bad in [f32::NAN, f32::INFINITY, -1.0, 0.05, 30.5] {
        assert!(!scan.is_return(bad), "{bad} accepted");
    }
}

/// Asserts that the listed fields (all of them, in declaration order) tile
/// the type without a gap, so no byte of the sample is implicit padding.
macro_rules! assert_no_implicit_padding {
    ($t:ty, $value:expr, [$($field:ident),+ $(,)?]) => {{
        let v: $t = $value;
        let mut end = 0;
        $(
            assert_eq!(
                core::mem::offset_of!($t, $field), end,
                "{}: gap before `{}`", stringify!($t), stringify!($field)
            );
            end += core::mem::size_of_val(&v.$field);
        )+
        assert_eq!(end, size_of::<$t>(), "{}: trailing padding", stringify!($t));
    }};
}

#[test]
fn samples_have_no_implicit_padding() {
    assert_no_implicit_padding!(
        LidarGeometry,
        LidarGeometry::ZERO,
        [
            angle_min_rad,
            angle_increment_rad,
            tilt_rad,
            mount_offset_m,
            range_min_m,
            range_max_m,
            beam_count,
            _pad,
        ]
    );
    assert_no_implicit_padding!(
        LidarScan,
        LidarScan::zeroed(),
        [stamp_ns, geometry, ranges_m]
    );
    assert_no_implicit_padding!(
        ScanSample,
        ScanSample::zeroed(),
        [seq, stamp_ns, top, bottom]
    );
    assert_no_implicit_padding!(LidarSample, LidarSample::zeroed(), [seq, sweep_ns, scan]);
    assert_no_implicit_padding!(
        TelemetrySample,
        TelemetrySample::zeroed(),
        [
            seq,
            stamp_ns,
            release_ns,
            scan_seqs,
            scan_stamp_ns,
            scan_received_ns,
            cycle_slips,
            epoch,
            record_dropped_frames,
            psi_d_rad,
            psi_cnn_rad,
            psi_geometric_rad,
            geometric_residual_m,
            forward_deviation_rad,
            free_ahead_m,
            roll_rad,
            pitch_rad,
            centre_y_m,
            centre_z_m,
            radius_m,
            vx_mps,
            vy_mps,
            vz_mps,
            yaw_rate_radps,
            pair_skew_us,
            frame_time_us,
            task_time_us,
            task_count,
            valid_points,
            vertices_before,
            vertices_after,
            reason,
            mode,
            psi_source,
            polylabel_converged,
            overrun,
            forward_held,
            wall_ahead,
            junction,
            branch,
        ]
    );
    assert_no_implicit_padding!(
        ImuSample,
        ImuSample::zeroed(),
        [
            seq,
            stamp_ns,
            gyro_radps,
            accel_mps2,
            inclinometer_rad,
            inclinometer_valid,
            _pad
        ]
    );
    assert_no_implicit_padding!(
        FcLinkSample,
        FcLinkSample::zeroed(),
        [seq, stamp_ns, heartbeat_age_ns, losses, link, _pad]
    );
    assert_no_implicit_padding!(
        BranchSample,
        BranchSample::zeroed(),
        [seq, stamp_ns, branch, _pad]
    );
    assert_no_implicit_padding!(
        CommandSample,
        CommandSample::zeroed(),
        [
            seq,
            stamp_ns,
            scan_seqs,
            scan_stamp_ns,
            epoch,
            vx_mps,
            vy_mps,
            vz_mps,
            yaw_rate_radps,
            reason,
            mode,
            _pad,
        ]
    );
    assert_no_implicit_padding!(
        TruthSample,
        TruthSample::zeroed(),
        [
            scan_seq,
            stamp_ns,
            position_m,
            attitude_rad,
            psi_d_rad,
            lateral_m,
            arc_length_m,
            _pad,
        ]
    );
}
