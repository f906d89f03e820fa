//! The frame knows its envelope (docs/DESIGN.md, "Envelope"): on the shipped
//! configuration (CNN cross-checked by the geometric estimator, shipped
//! weights), scans it was not built for never fly Nominal, and scans that
//! contradict the configured sensors hover.

use tunnel_executive::pairing::Pairing;
use tunnel_executive::{Config, Frame, FrameInput};
use tunnel_ipc::*;
use tunnel_tasks::synthetic::SyntheticTunnel;

/// Frames flown per case: past the watchdog's start-up and recovery.
const FRAMES: u64 = 40;

/// Flies `scan` (made new each frame) for [`FRAMES`] frames on the shipped
/// configuration; returns the last command and telemetry.
fn fly(scan: ScanSample) -> (CommandSample, TelemetrySample) {
    fly_with(&Config::default(), scan)
}

/// [`fly`] on configuration `config`.
fn fly_with(config: &Config, scan: ScanSample) -> (CommandSample, TelemetrySample) {
    let mut frame = Frame::new(config).expect("a valid configuration");
    let (mut command, mut telemetry) = (CommandSample::zeroed(), TelemetrySample::zeroed());
    for n in 1..=FRAMES {
        let mut s = scan;
        s.seq = n;
        s.stamp_ns = 1_000_000_000 + n * 16_666_667;
        let mut imu = ImuSample::zeroed();
        imu.seq = n;
        imu.stamp_ns = s.stamp_ns;
        imu.accel_mps2 = [0.0, 0.0, 9.806_65];
        let [top, bottom] = s.split(0);
        let input = FrameInput::paired(
            s.stamp_ns,
            s.stamp_ns,
            [Some(&top), Some(&bottom)],
            &Pairing::fresh_at(s.stamp_ns),
            s.stamp_ns,
        );
        frame.run(
            &input,
            &mut std::iter::once(imu),
            &mut command,
            &mut telemetry,
        );
    }
    (command, telemetry)
}

fn tunnel_scan(radius_m: f64) -> ScanSample {
    SyntheticTunnel::circle(radius_m)
        .with_attitude(0.1, 0.0, 0.0)
        .scan()
}

#[test]
fn a_tunnel_inside_the_envelope_flies_nominal() {
    let (c, t) = fly(tunnel_scan(2.0));
    assert_eq!((c.mode(), c.reason()), (Some(Mode::Nominal), Reason::NONE));
    assert_eq!(PsiSource::from_code(t.psi_source), Some(PsiSource::Cnn));
}

#[test]
fn a_tunnel_wider_than_the_cnn_was_trained_for_flies_nominal_on_the_shrunk_image() {
    // 8 m: beyond the CNN's 1–5 m; drawn shrunk to 4 m (`cnn_shrink_above_m`).
    let (c, t) = fly(tunnel_scan(8.0));
    assert_eq!((c.mode(), c.reason()), (Some(Mode::Nominal), Reason::NONE));
    assert_eq!(PsiSource::from_code(t.psi_source), Some(PsiSource::Cnn));
    assert!(
        (t.psi_cnn_rad - 0.1).abs() < 0.02,
        "the CNN on the shrunk image: {}",
        t.psi_cnn_rad
    );
}

#[test]
fn a_tunnel_wider_than_the_cnn_is_trusted_in_flies_degraded_on_the_fit() {
    // 8 m: beyond a CNN trusted to 5.5 m, within the geometric estimator's reach.
    let mut config = Config::default();
    config.envelope.max_cnn_radius_m = 5.5;
    let (c, t) = fly_with(&config, tunnel_scan(8.0));
    assert_eq!(c.mode(), Some(Mode::Degraded));
    assert!(c.reason().contains(Reason::ENVELOPE), "{:?}", c.reason());
    assert_eq!(
        PsiSource::from_code(t.psi_source),
        Some(PsiSource::Geometric)
    );
    assert!(
        (t.psi_d_rad - 0.1).abs() < 0.02,
        "steering on the fit: {}",
        t.psi_d_rad
    );
    assert!(c.vx_mps <= Config::default().health.degraded_speed_mps);
}

#[test]
fn a_tunnel_beyond_both_estimators_hovers() {
    let (c, _) = fly(tunnel_scan(14.0));
    assert_eq!(c.mode(), Some(Mode::Hover));
    assert!(
        c.reason()
            .contains(Reason::ENVELOPE | Reason::INVALID_ESTIMATE)
    );
    assert_eq!([c.vx_mps, c.vy_mps, c.vz_mps, c.yaw_rate_radps], [0.0; 4]);
}

#[test]
fn a_blind_lidar_leaves_no_valid_estimate() {
    let mut scan = tunnel_scan(2.0);
    scan.bottom.ranges_m.fill(f32::NAN);
    let (c, _) = fly(scan);
    assert_eq!(c.mode(), Some(Mode::Hover));
    assert!(c.reason().contains(Reason::ENVELOPE), "{:?}", c.reason());
}

#[test]
fn one_blind_sector_is_outside_the_envelope() {
    // The rear eighth of the top LiDAR sees nothing (an open end behind).
    let mut scan = tunnel_scan(2.0);
    let beams = scan.top.geometry.beams();
    scan.top.ranges_m[beams - beams / 8..beams].fill(f32::NAN);
    let (c, _) = fly(scan);
    assert_ne!(c.mode(), Some(Mode::Nominal));
    assert!(c.reason().contains(Reason::ENVELOPE), "{:?}", c.reason());
}

#[test]
fn readings_at_range_max_are_no_returns() {
    let mut scan = tunnel_scan(2.0);
    for l in [&mut scan.top, &mut scan.bottom] {
        let max = l.geometry.range_max_m as f32;
        l.ranges_m.fill(max);
    }
    let (c, t) = fly(scan);
    assert_eq!(t.valid_points, 0);
    assert_eq!(c.mode(), Some(Mode::Hover));
    assert!(
        c.reason().contains(Reason::TOO_FEW_POINTS),
        "{:?}",
        c.reason()
    );
}

#[test]
fn a_scan_declaring_other_sensors_hovers_implausible() {
    let wrong_tilt = {
        let mut s = tunnel_scan(2.0);
        s.bottom.geometry.tilt_rad = -30f64.to_radians();
        s
    };
    let wider_range = {
        let mut s = tunnel_scan(2.0);
        s.top.geometry.range_max_m *= 2.0;
        s
    };
    let other_mount = {
        let mut s = tunnel_scan(2.0);
        s.top.geometry.mount_offset_m[2] += 0.05;
        s
    };
    for (name, scan) in [
        ("tilt", wrong_tilt),
        ("range", wider_range),
        ("mount", other_mount),
    ] {
        let (c, _) = fly(scan);
        assert_eq!(c.mode(), Some(Mode::Hover), "{name}");
        assert!(
            c.reason().contains(Reason::IMPLAUSIBLE_SCAN),
            "{name}: {:?}",
            c.reason()
        );
    }
}
