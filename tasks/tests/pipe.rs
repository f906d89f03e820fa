//! Geometry of analytic scans: stabilization inside a perfect pipe, the
//! section under yaw, RDP's ≥ 10× reduction on tunnel sections, and the
//! direction of the resulting commands.

use proptest::prelude::*;
use tunnel_tasks::PointCloud;
use tunnel_tasks::chain::{Chain, ChainConfig};
use tunnel_tasks::fusion::Fusion;
use tunnel_tasks::polylabel::{DEFAULT_PRECISION_M, Polylabel};
use tunnel_tasks::rdp::{DEFAULT_EPSILON_M, Rdp};
use tunnel_tasks::section::{SectionConfig, SectionExtractor, SectionPolygon};
use tunnel_tasks::synthetic::SyntheticTunnel;

const DEG: f64 = core::f64::consts::PI / 180.0;

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// Zero yaw, any roll/pitch within ±20°: after stabilization every point
    /// projects onto the pipe's circle (radius R around the axis) within 1 mm.
    #[test]
    fn stabilized_points_lie_on_the_pipe_circle(
        radius in 1.0f64..5.0,
        oy in -0.5f64..0.5,
        oz in -0.5f64..0.5,
        roll in -20.0f64..20.0,
        pitch in -20.0f64..20.0,
    ) {
        let scan = SyntheticTunnel::circle(radius)
            .with_offset(oy * radius, oz * radius)
            .with_attitude(0.0, roll * DEG, pitch * DEG)
            .scan();
        let mut cloud = PointCloud::new();
        let report = Fusion::new(&scan).step(&scan, (roll * DEG) as f32, (pitch * DEG) as f32, &mut cloud).unwrap();
        prop_assert!(report.points > 600, "only {} points", report.points);
        for p in cloud.points() {
            let r = (p[1] as f64 + oy * radius).hypot(p[2] as f64 + oz * radius);
            prop_assert!((r - radius).abs() < 1e-3, "point {p:?} at {r} from the axis, R = {radius}");
        }
    }

    /// With yaw ψd, the section (rotated by −ψd) recovers the circle and
    /// polylabel finds its centre and radius.
    #[test]
    fn section_under_yaw_recovers_the_circle(
        radius in 1.5f64..5.0,
        oy in -0.4f64..0.4,
        oz in -0.4f64..0.4,
        yaw in -30.0f64..30.0,
        roll in -10.0f64..10.0,
        pitch in -10.0f64..10.0,
    ) {
        let (oy, oz) = (oy * radius, oz * radius);
        let scan = SyntheticTunnel::circle(radius).with_offset(oy, oz).with_attitude(yaw * DEG, roll * DEG, pitch * DEG).scan();
        let mut cloud = PointCloud::new();
        Fusion::new(&scan).step(&scan, (roll * DEG) as f32, (pitch * DEG) as f32, &mut cloud).unwrap();
        let mut section = SectionExtractor::new(SectionConfig::default());
        let mut poly = SectionPolygon::new();
        section.step(cloud.points(), (yaw * DEG) as f32, &mut poly).unwrap();
        // No vertex outside the wall (filled gaps are conservative).
        for v in &poly {
            let r = (v[0] as f64 + oy).hypot(v[1] as f64 + oz);
            prop_assert!(r <= radius + 1e-3, "vertex {v:?} outside the wall ({r} > {radius})");
        }
        let mut simple = SectionPolygon::new();
        Rdp::new().step(&poly, DEFAULT_EPSILON_M, &mut simple).unwrap();
        let c = Polylabel::new().step(&simple, DEFAULT_PRECISION_M).unwrap();
        let tol = (DEFAULT_EPSILON_M + DEFAULT_PRECISION_M) as f64 + 0.01 * radius;
        prop_assert!((c.radius_m as f64 - radius).abs() < tol, "rc {} vs R {radius}", c.radius_m);
        prop_assert!((c.center_m[0] as f64 + oy).abs() < 2.0 * tol && (c.center_m[1] as f64 + oz).abs() < 2.0 * tol,
            "centre {:?} vs {:?}", c.center_m, (-oy, -oz));
    }
}

/// The paper: RDP cuts the section's edges at least tenfold.
#[test]
fn rdp_cuts_tunnel_sections_tenfold() {
    let cases = [
        SyntheticTunnel::circle(2.0),
        SyntheticTunnel::circle(5.0).with_offset(1.5, -1.0),
        SyntheticTunnel::horseshoe(2.0, 1.2).with_offset(0.3, 0.2),
        SyntheticTunnel::horseshoe(4.0, 2.5).with_attitude(0.2, 0.1, -0.1),
    ];
    for (k, tunnel) in cases.into_iter().enumerate() {
        let tunnel = tunnel.with_noise(0.01, k as u64 + 3);
        let scan = tunnel.scan();
        let mut cloud = PointCloud::new();
        Fusion::new(&scan)
            .step(
                &scan,
                tunnel.roll_rad as f32,
                tunnel.pitch_rad as f32,
                &mut cloud,
            )
            .unwrap();
        let mut poly = SectionPolygon::new();
        SectionExtractor::new(SectionConfig::default())
            .step(cloud.points(), tunnel.yaw_rad as f32, &mut poly)
            .unwrap();
        assert_eq!(poly.len(), 360);
        let mut simple = SectionPolygon::new();
        let rep = Rdp::new()
            .step(&poly, DEFAULT_EPSILON_M, &mut simple)
            .unwrap();
        assert!(
            rep.vertices_in >= 10 * rep.vertices_out,
            "case {k}: {} → {}",
            rep.vertices_in,
            rep.vertices_out
        );
        assert!(
            rep.vertices_out >= 4,
            "case {k}: over-simplified to {}",
            rep.vertices_out
        );
    }
}

/// Commands point back toward the centre and the axis.
#[test]
fn chain_commands_steer_back_to_the_centre() {
    let tunnel = SyntheticTunnel::horseshoe(2.0, 1.2)
        .with_offset(0.9, 0.5)
        .with_attitude(0.2, 0.0, 0.0);
    let scan = tunnel.scan();
    let mut chain = Box::new(Chain::new(&scan, ChainConfig::default()).unwrap());
    let mut out = chain.step(&scan, 0.0, 0.0, 0.2, 1.0 / 60.0).unwrap();
    for _ in 0..120 {
        out = chain.step(&scan, 0.0, 0.0, 0.2, 1.0 / 60.0).unwrap();
    }
    // Off to the left and high: the free centre (0, 0.4) of this horseshoe is
    // to the right (−y) and slightly lower (−z).
    assert!(
        (out.circle.center_m[0] + 0.9).abs() < 0.06 && (out.circle.center_m[1] + 0.1).abs() < 0.06,
        "{:?}",
        out.circle
    );
    assert!(!out.command.in_deadband);
    assert!(out.command.vy_mps < 0.0 && out.command.vz_mps < 0.0);
    // Nose left of the axis → turn right.
    assert!(out.command.yaw_rate_radps < 0.0);
    assert!(out.command.vx_mps > 0.0);
    assert!(chain.simplified().len() * 10 <= chain.section_polygon().len());
}
