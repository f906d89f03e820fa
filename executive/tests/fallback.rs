//! The geometric estimator is the CNN's fallback: while the two disagree the
//! executive flies Degraded *and steers on the geometric ψd*, so a CNN that is
//! confidently wrong (weights that do not fit) cannot turn the UAV into a wall.

mod common;

use common::*;
use iceoryx2::prelude::*;
use tunnel_executive::config::Estimator;
use tunnel_executive::{Executive, Frame};
use tunnel_ipc::*;
use tunnel_tasks::synthetic::SyntheticTunnel;

/// Telemetry after 60 frames from the axis of a straight 2 m tunnel, heading
/// along it (ψd = 0), flying on a CNN biased by `bias_deg`.
fn fly(test: &str, bias_deg: f32) -> (TelemetrySample, CommandSample) {
    let p = prefix(test);
    let mut config = truth_config(&p);
    config.estimator.primary = Estimator::Cnn;
    config.estimator.cross_check = true;
    let frame = Frame::with_cnn(&config, Some(biased_cnn(&config, bias_deg))).unwrap();
    let bus = Bus::<local::Service>::open("exec", &p).unwrap();
    let mut exec = Executive::with_frame(config, Box::new(frame), &bus).unwrap();
    let mut plant = FakePlant::new(&bus);
    let scan = SyntheticTunnel::circle(2.0).scan();
    for _ in 0..60 {
        plant.publish(scan, 0.0);
        exec.step_data_triggered();
        plant.assert_answered();
    }
    (plant.outputs.telemetry(), plant.outputs.command())
}

#[test]
fn a_cnn_wrong_by_30_degrees_gives_way_to_the_geometric_estimate() {
    let (t, c) = fly("wrong-cnn", 30.0);
    assert!(t.psi_cnn_rad > 25f32.to_radians(), "cnn {}", t.psi_cnn_rad);
    assert!(t.psi_geometric_rad.abs() < 3f32.to_radians());
    assert_eq!(
        PsiSource::from_code(t.psi_source),
        Some(PsiSource::Geometric)
    );
    assert_eq!(
        t.psi_d_rad, t.psi_geometric_rad,
        "steering on the geometric ψd"
    );
    assert_eq!(c.mode(), Some(Mode::Degraded));
    assert!(c.reason().contains(Reason::ESTIMATOR_DISAGREE));
    // yaw_rate = −kψ·ψd on the geometric ψd (≈ 0), not the CNN's 30°.
    assert!(
        c.yaw_rate_radps.abs() < 0.3,
        "yaw rate {}",
        c.yaw_rate_radps
    );
}

#[test]
fn a_cnn_within_the_threshold_keeps_steering() {
    let (t, c) = fly("close-cnn", 8.0);
    assert_eq!(PsiSource::from_code(t.psi_source), Some(PsiSource::Cnn));
    assert_eq!(t.psi_d_rad, t.psi_cnn_rad);
    assert_eq!(c.mode(), Some(Mode::Nominal), "reason {}", c.reason());
    // ψd ≈ +8° (nose left): turn right.
    assert!(c.yaw_rate_radps < -0.3, "yaw rate {}", c.yaw_rate_radps);
}
